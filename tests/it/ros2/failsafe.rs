//! SPEC §10's fail-safes from ROS 2 inputs, with numbers: a base made of this crate's own ROS
//! node feeds the agent `/odom`, `/tf`, `/scan` and `/joy` at their rates and watches
//! `/cmd_vel`, then breaks one input at a time. Times are measured from the last fresh sample
//! the base sent to the first `/cmd_vel` that shows the fail-safe.
//!
//! - the laser freezes (the driver re-sends its last scan, same stamp): creep (≤ 0.1 m/s) once
//!   the newest scan is 0.3 s old, zero once it is 1 s old;
//! - odometry stops: zero within `inputs.odometry_timeout_s` (0.2 s);
//! - the agent stops: its last `/cmd_vel` is zero.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::ros2::config::Ros2Overrides;
use wheelchair_agent::ros2::node::{RosNode, RosPublisher, now_ns};
use wheelchair_agent::runtime::{AgentOptions, SourceSpec};
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OccupancyGrid};
use wheelchair_ros2::msg;
use wheelchair_ros2::names::{Namespace, NodeName, TopicName};
use wheelchair_ros2::rmw_zenoh::{Qos, TypeHashMode};
use wheelchair_schemas::keys::ChairId;
use wheelchair_tests::repo_root;

use crate::zenoh::harness::{client, client_config, free_port, plain_router, within};

/// SPEC §10: the laser's creep limit, m/s, and when it starts and when the chair stops, s.
const CREEP_MPS: f64 = 0.1;
const LASER_CREEP_AFTER_S: f64 = 0.3;
const LASER_STOP_AFTER_S: f64 = 1.0;
/// `inputs.odometry_timeout_s`.
const ODOMETRY_TIMEOUT_S: f64 = 0.2;
/// How late a fail-safe may show on `/cmd_vel`: a tick of the agent (20 ms), one of the
/// base's feed, the network, and a loaded machine's scheduling.
const LATE_S: f64 = 0.1;
/// How early: the sample's own trip to the agent (the agent judges ages from arrival).
const EARLY_S: f64 = 0.02;

/// What the base sends.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Feed {
    odometry: bool,
    /// re-send the last scan with its old stamp instead of a new one
    frozen_scan: bool,
}

struct Base {
    odom: RosPublisher<msg::Odometry>,
    tf: RosPublisher<msg::TfMessage>,
    scan: RosPublisher<msg::LaserScan>,
    joy: RosPublisher<msg::Joy>,
}

impl Base {
    fn header(frame: &str, ns: i64) -> msg::Header {
        msg::Header {
            stamp: msg::Time::from_nanos(ns),
            frame_id: frame.into(),
        }
    }

    /// One 50 Hz tick of the base (a scan every 5th).
    fn tick(&self, state: &mut BaseState, feed: Feed) {
        let now = now_ns();
        let k = state.k;
        state.k += 1;
        if feed.odometry {
            state.last_odometry = Instant::now();
            let _ = self.odom.publish(&msg::Odometry {
                header: Self::header("odom", now),
                child_frame_id: "base_link".into(),
                pose: msg::PoseWithCovariance {
                    pose: msg::Pose {
                        position: msg::Vector3::new(5.0, 5.0, 0.0),
                        orientation: msg::Quaternion::IDENTITY,
                    },
                    ..Default::default()
                },
                ..Default::default()
            });
        }
        let _ = self.tf.publish(&msg::TfMessage {
            transforms: vec![msg::TransformStamped {
                header: Self::header("map", now),
                child_frame_id: "odom".into(),
                transform: msg::Transform::default(),
            }],
        });
        if k.is_multiple_of(5) {
            if !feed.frozen_scan {
                state.scan_stamp_ns = now;
                state.last_fresh_scan = Instant::now();
            }
            let _ = self.scan.publish(&msg::LaserScan {
                header: Self::header("base_link", state.scan_stamp_ns),
                angle_min: -std::f32::consts::PI,
                angle_increment: std::f32::consts::TAU / 360.0,
                range_min: 0.05,
                range_max: 8.0,
                ranges: vec![4.0; 360],
                ..Default::default()
            });
        }
        let _ = self.joy.publish(&msg::Joy {
            header: Self::header("", now),
            axes: vec![0.0, 0.7],
            buttons: Vec::new(),
        });
    }
}

/// The base's ticks and when it last sent something fresh.
struct BaseState {
    k: u64,
    scan_stamp_ns: i64,
    last_fresh_scan: Instant,
    last_odometry: Instant,
}

fn topic(name: &str) -> TopicName {
    TopicName::parse(name).expect("topic")
}

/// `(when it arrived, v)` of every `/cmd_vel`, and a count that changes with each.
#[derive(Clone)]
struct Commands {
    log: Arc<Mutex<Vec<(Instant, f64)>>>,
    count: Arc<tokio::sync::watch::Sender<usize>>,
}

impl Commands {
    fn push(&self, v: f64) {
        let mut log = self.log.lock().expect("lock");
        log.push((Instant::now(), v));
        self.count.send_replace(log.len());
    }

    fn first_after(&self, from: Instant, pick: impl Fn(f64) -> bool) -> Option<f64> {
        let log = self.log.lock().expect("lock");
        log.iter()
            .find(|(at, v)| *at >= from && pick(*v))
            .map(|(at, _)| (*at - from).as_secs_f64())
    }

    fn last(&self) -> Option<(usize, f64)> {
        let log = self.log.lock().expect("lock");
        log.last().map(|(_, v)| (log.len(), *v))
    }
}

/// Feeds the agent for `seconds` with `feed`.
async fn phase(base: &Base, state: &mut BaseState, feed: Feed, seconds: f64) {
    let mut interval = tokio::time::interval(Duration::from_millis(20));
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < end {
        interval.tick().await;
        base.tick(state, feed);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spec10_failsafes_from_ros2_inputs_and_a_zero_at_shutdown() {
    let port = free_port();
    let router = plain_router(port).await;
    let session = client(port, None).await;
    let base_node = RosNode::declare(
        &session,
        0,
        Namespace::root(),
        NodeName::parse("test_base").expect("name"),
        TypeHashMode::Rihs01,
    )
    .await
    .expect("node");
    let base = Base {
        odom: base_node
            .publisher(&topic("/odom"), Qos::DEFAULT, false)
            .await
            .expect("odom"),
        tf: base_node
            .publisher(&topic("/tf"), Qos::TF, false)
            .await
            .expect("tf"),
        scan: base_node
            .publisher(&topic("/scan"), Qos::SENSOR_DATA, false)
            .await
            .expect("scan"),
        joy: base_node
            .publisher(&topic("/joy"), Qos::DEFAULT, false)
            .await
            .expect("joy"),
    };
    let commands = Commands {
        log: Arc::default(),
        count: Arc::new(tokio::sync::watch::channel(0).0),
    };
    let sink = commands.clone();
    let _cmd_vel = base_node
        .subscribe::<msg::Twist, _>(&topic("/cmd_vel"), Qos::DEFAULT, move |(m, _)| {
            if let Ok(t) = m {
                sink.push(t.linear.x);
            }
        })
        .await
        .expect("cmd_vel");

    // an open 10 m room, given as a file would be (`--map`)
    let grid = OccupancyGrid::filled(
        GridGeometry {
            width: 200,
            height: 200,
            resolution_m: 0.05,
            origin: Pose::new(0.0, 0.0, 0.0),
        },
        OCCUPANCY_FREE,
    );
    let source = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let config = source.config().unwrap_or_else(|e| panic!("{e}"));
    let options = AgentOptions {
        chair: ChairId::parse("chair-ros2-failsafe").expect("id"),
        agent: source
            .agent_config(config.control_rate_hz)
            .unwrap_or_else(|e| panic!("{e}")),
        config,
        source: SourceSpec::External(Box::new(grid)),
        duration: None,
        zenoh: client_config(port, None),
        rerun: Default::default(),
        goals_file: None,
    };
    let ros2 = source
        .ros2_config(&Ros2Overrides::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let agent = within(
        20.0,
        "the agent to start",
        wheelchair_agent::runtime::start_with_ros2(options, Some(ros2)),
    )
    .await
    .unwrap_or_else(|e| panic!("{e:#}"));

    let mut state = BaseState {
        k: 0,
        scan_stamp_ns: 0,
        last_fresh_scan: Instant::now(),
        last_odometry: Instant::now(),
    };
    let fresh = Feed {
        odometry: true,
        frozen_scan: false,
    };
    let driving = |from: Instant| commands.first_after(from, |v| v > 0.3);
    let started = Instant::now();
    within(10.0, "the agent to drive on ROS inputs", async {
        while driving(started).is_none() {
            phase(&base, &mut state, fresh, 0.1).await;
        }
    })
    .await;

    // the laser freezes: its driver re-sends the last scan with the last stamp
    let frozen = Feed {
        frozen_scan: true,
        ..fresh
    };
    phase(&base, &mut state, frozen, LASER_STOP_AFTER_S + 0.3).await;
    let last_scan = state.last_fresh_scan;
    let creep = commands
        .first_after(last_scan, |v| v <= CREEP_MPS + 1e-9)
        .expect("creep");
    let stop = commands.first_after(last_scan, |v| v == 0.0).expect("stop");
    eprintln!("ROS 2 laser freeze: creep after {creep:.3} s, stop after {stop:.3} s");
    assert!(
        (LASER_CREEP_AFTER_S - EARLY_S..=LASER_CREEP_AFTER_S + LATE_S).contains(&creep),
        "creep {creep:.3} s after the last fresh scan, expected {LASER_CREEP_AFTER_S} s"
    );
    assert!(
        (LASER_STOP_AFTER_S - EARLY_S..=LASER_STOP_AFTER_S + LATE_S).contains(&stop),
        "stop {stop:.3} s after the last fresh scan, expected {LASER_STOP_AFTER_S} s"
    );

    // the laser comes back, then odometry stops
    let back = Instant::now();
    phase(&base, &mut state, fresh, 0.6).await;
    assert!(
        driving(back).is_some(),
        "no driving after the laser came back"
    );
    let no_odometry = Feed {
        odometry: false,
        ..fresh
    };
    phase(&base, &mut state, no_odometry, 0.5).await;
    let last_odometry = state.last_odometry;
    let zero = commands
        .first_after(last_odometry, |v| v == 0.0)
        .expect("zero without odometry");
    eprintln!("ROS 2 odometry lost: zero after {zero:.3} s");
    assert!(
        (ODOMETRY_TIMEOUT_S - EARLY_S..=ODOMETRY_TIMEOUT_S + LATE_S).contains(&zero),
        "zero {zero:.3} s after the last odometry, expected {ODOMETRY_TIMEOUT_S} s"
    );

    // driving again, then the agent stops: its last word is zero
    let back = Instant::now();
    phase(&base, &mut state, fresh, 0.6).await;
    assert!(
        driving(back).is_some(),
        "no driving after odometry came back"
    );
    let (count_before, v_before) = commands.last().expect("commands");
    assert!(v_before > 0.3, "driving when the agent stops: {v_before}");
    let mut count = commands.count.subscribe();
    agent.stop();
    within(10.0, "the agent to stop", agent.finished())
        .await
        .expect("stops cleanly");
    // the final zero was put before the agent's session closed; it may still be on its way
    within(5.0, "the agent's final zero", async {
        loop {
            if let Some((n, v)) = commands.last()
                && n > count_before
                && v == 0.0
            {
                break;
            }
            count.changed().await.expect("the subscription is alive");
        }
    })
    .await;
    drop(base_node);
    within(5.0, "close", session.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}
