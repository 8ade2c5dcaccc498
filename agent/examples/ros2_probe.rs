//! Measures an agent running with `--ros2` (issue 11's numbers): a joystick sample on `/joy` →
//! the `/cmd_vel` that answers it, on loopback. The probe is the robot: it publishes `/map`
//! (an empty 10 m room, latched), `/tf_static`, `/odom` and `/tf` at 50 Hz, `/scan` at 10 Hz
//! and `/joy`, all with rmw_zenoh's attachments, so the agent runs on ROS 2 inputs only.
//!
//! ```text
//! wheelchair router -l tcp/127.0.0.1:7447 --no-multicast-scouting &
//! cargo run --release -p wheelchair-agent --example ros2_probe -- \
//!     -m client -e tcp/127.0.0.1:7447 --no-multicast-scouting --samples 10000 &
//! wheelchair agent --ros2 -m client -e tcp/127.0.0.1:7447 --no-multicast-scouting &
//! cargo run --release -p wheelchair-agent --example zenoh_probe -- cpu --pid $! --seconds 60
//! ```
//!
//! Each `/joy` sample turns the stick the other way (turn ±0.5, forward 0) after a
//! pseudo-random delay spread over the tick period; it ends at the first `/cmd_vel` whose turn
//! rate has the new sign. The end-to-end time includes the wait for the agent's next 50 Hz tick
//! (0 to 20 ms), which the agent reports on `wheelchair/<id>/cmd/safe` as `joystick_wait_s`
//! for the sample (`joystick_seq` is the `/joy` sample's rmw_zenoh sequence number): end to
//! end minus that wait is the pipeline — network in, decoding, the tick's work, the command
//! task, network out.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use clap::Parser;
use tokio::sync::mpsc;
use wheelchair_agent::ros2::node::{RosNode, RosPublisher, now_ns};
use wheelchair_link::args::ZenohArgs;
use wheelchair_ros2::msg;
use wheelchair_ros2::names::{Namespace, NodeName, TopicName};
use wheelchair_ros2::rmw_zenoh::{Qos, TypeHashMode};
use wheelchair_schemas::bus::CommandMsg;

#[derive(Debug, Parser)]
struct Cli {
    #[command(flatten)]
    zenoh: ZenohArgs,
    /// the agent's chair id (for its cmd/safe telemetry)
    #[arg(long, default_value = "chair-1")]
    chair_id: String,
    /// joystick samples to time
    #[arg(long, default_value_t = 10_000)]
    samples: usize,
    /// only feed the agent (for a CPU measurement), for this many seconds
    #[arg(long)]
    feed_only_s: Option<f64>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

fn report(name: &str, mut v: Vec<f64>) {
    v.sort_by(f64::total_cmp);
    println!(
        "{name:<34} p50 {:>7.3} ms  p99 {:>7.3} ms  max {:>7.3} ms  (n = {})",
        percentile(&v, 0.5),
        percentile(&v, 0.99),
        v.last().copied().unwrap_or(f64::NAN),
        v.len()
    );
}

fn topic(name: &str) -> Result<TopicName> {
    TopicName::parse(name).map_err(|e| anyhow!("{e}"))
}

fn header(frame: &str) -> msg::Header {
    msg::Header {
        stamp: msg::Time::from_nanos(now_ns()),
        frame_id: frame.into(),
    }
}

/// The robot's steady sensors: odometry and TF at 50 Hz, a scan of a 10 m room at 10 Hz.
async fn feed(
    odom: RosPublisher<msg::Odometry>,
    tf: RosPublisher<msg::TfMessage>,
    scan: RosPublisher<msg::LaserScan>,
) {
    let mut interval = tokio::time::interval(Duration::from_millis(20));
    let mut k: u64 = 0;
    let at_rest = msg::Pose {
        position: msg::Vector3::new(5.0, 5.0, 0.0),
        orientation: msg::Quaternion::IDENTITY,
    };
    loop {
        interval.tick().await;
        let _ = odom.publish(&msg::Odometry {
            header: header("odom"),
            child_frame_id: "base_link".into(),
            pose: msg::PoseWithCovariance {
                pose: at_rest,
                ..Default::default()
            },
            ..Default::default()
        });
        let _ = tf.publish(&msg::TfMessage {
            transforms: vec![msg::TransformStamped {
                header: header("map"),
                child_frame_id: "odom".into(),
                transform: msg::Transform::default(),
            }],
        });
        if k.is_multiple_of(5) {
            let beams = 720;
            let _ = scan.publish(&msg::LaserScan {
                header: header("base_link"),
                angle_min: -std::f32::consts::PI,
                angle_max: std::f32::consts::PI,
                angle_increment: std::f32::consts::TAU / beams as f32,
                scan_time: 0.1,
                range_min: 0.05,
                range_max: 8.0,
                ranges: vec![4.5; beams],
                ..Default::default()
            });
        }
        k += 1;
    }
}

async fn run(cli: Cli) -> Result<()> {
    let session = wheelchair_link::args::open(cli.zenoh.config()?).await?;
    let node = RosNode::declare(
        &session,
        0,
        Namespace::root(),
        NodeName::parse("ros2_probe").map_err(|e| anyhow!("{e}"))?,
        TypeHashMode::Rihs01,
    )
    .await?;
    // the robot's latched topics
    let map: RosPublisher<msg::OccupancyGrid> =
        node.publisher(&topic("/map")?, Qos::LATCHED, false).await?;
    let (w, h) = (200u32, 200u32);
    let mut data = vec![0i8; (w * h) as usize];
    for i in 0..w as usize {
        data[i] = 100;
        data[(h as usize - 1) * w as usize + i] = 100;
        data[i * w as usize] = 100;
        data[i * w as usize + w as usize - 1] = 100;
    }
    map.publish(&msg::OccupancyGrid {
        header: header("map"),
        info: msg::MapMetaData {
            resolution: 0.05,
            width: w,
            height: h,
            ..Default::default()
        },
        data,
    })?;
    let tf_static: RosPublisher<msg::TfMessage> = node
        .publisher(&topic("/tf_static")?, Qos::TF_STATIC, false)
        .await?;
    tf_static.publish(&msg::TfMessage::default())?;
    let odom = node
        .publisher(&topic("/odom")?, Qos::DEFAULT, false)
        .await?;
    let tf = node.publisher(&topic("/tf")?, Qos::TF, false).await?;
    let scan = node
        .publisher(&topic("/scan")?, Qos::SENSOR_DATA, false)
        .await?;
    let joy: RosPublisher<msg::Joy> = node.publisher(&topic("/joy")?, Qos::DEFAULT, true).await?;
    tokio::spawn(feed(odom, tf, scan));

    if let Some(seconds) = cli.feed_only_s {
        // the stick held still at a small deflection: a 50 Hz joystick stream
        let mut interval = tokio::time::interval(Duration::from_millis(20));
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        while Instant::now() < end {
            interval.tick().await;
            joy.publish(&msg::Joy {
                header: header(""),
                axes: vec![0.2, 0.0],
                buttons: Vec::new(),
            })?;
        }
        return Ok(());
    }

    // /cmd_vel: the turn rate's sign and when it arrived
    let (cmd_tx, mut cmd_rx) = mpsc::unbounded_channel::<(Instant, f64)>();
    let _cmd_vel = node
        .subscribe::<msg::Twist, _>(&topic("/cmd_vel")?, Qos::DEFAULT, move |(m, _)| {
            if let Ok(t) = m {
                let _ = cmd_tx.send((Instant::now(), t.angular.z));
            }
        })
        .await?;
    // cmd/safe: the wait of each joystick sample, by its sequence number
    let waits: Arc<Mutex<std::collections::HashMap<u64, f64>>> = Arc::default();
    let w2 = Arc::clone(&waits);
    let _safe = session
        .declare_subscriber(format!("wheelchair/{}/cmd/safe", cli.chair_id))
        .callback(move |sample| {
            if let Ok(cmd) = serde_json::from_slice::<CommandMsg>(&sample.payload().to_bytes())
                && let (Some(seq), Some(wait)) = (cmd.joystick_seq, cmd.joystick_wait_s)
                && let Ok(mut m) = w2.lock()
            {
                m.entry(seq).or_insert(wait);
            }
        })
        .await
        .map_err(|e| anyhow!("{e}"))?;

    // the agent is there when its commands are
    tokio::time::timeout(Duration::from_secs(60), cmd_rx.recv())
        .await
        .context("no /cmd_vel from the agent within 60 s")?;
    let mut end_to_end = Vec::with_capacity(cli.samples);
    let mut pipeline = Vec::with_capacity(cli.samples);
    let mut unanswered = 0usize;
    // the sign of the turn rate the agent commands now (0: none)
    let mut commanded = 0.0f64;
    let mut lcg: u64 = 0x2545_f491_4f6c_dd1d;
    for i in 0..cli.samples {
        lcg = lcg.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        tokio::time::sleep(Duration::from_micros((lcg >> 33) % 20_000)).await;
        while let Ok((_, w)) = cmd_rx.try_recv() {
            commanded = w.signum() * f64::from(u8::from(w != 0.0));
        }
        // always the other way from what the agent commands now, so the answer is a change
        let turn = if commanded > 0.0 { -0.5 } else { 0.5 };
        // the sequence number this sample's attachment carries (the publisher counts from 1)
        let seq = i as u64 + 1;
        let sent = Instant::now();
        joy.publish(&msg::Joy {
            header: header(""),
            axes: vec![turn as f32, 0.0],
            buttons: Vec::new(),
        })?;
        // an answer within a few ticks, or the sample counts as unanswered
        let deadline = tokio::time::Instant::now() + Duration::from_millis(150);
        let answered = loop {
            match tokio::time::timeout_at(deadline, cmd_rx.recv()).await {
                Ok(Some((at, w))) => {
                    commanded = w.signum() * f64::from(u8::from(w != 0.0));
                    if w * turn > 0.0 {
                        break Some(at);
                    }
                }
                Ok(None) => return Err(anyhow!("the /cmd_vel subscription ended")),
                Err(_) => break None,
            }
        };
        let Some(at) = answered else {
            unanswered += 1;
            continue;
        };
        let e2e = (at - sent).as_secs_f64() * 1e3;
        end_to_end.push(e2e);
        // the cmd/safe of the same tick may arrive a little after /cmd_vel
        let mut wait = None;
        for _ in 0..50 {
            wait = waits.lock().ok().and_then(|m| m.get(&seq).copied());
            if wait.is_some() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        if let Some(wait) = wait {
            pipeline.push(e2e - wait * 1e3);
        }
        if (i + 1) % 1000 == 0 {
            eprintln!("{} samples, {unanswered} unanswered", i + 1);
        }
    }
    println!(
        "{unanswered} of {} samples unanswered within 150 ms",
        cli.samples
    );
    report("/joy → /cmd_vel (end to end)", end_to_end);
    report("… minus the wait for a tick", pipeline);
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(run(cli))
}
