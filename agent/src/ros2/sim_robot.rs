//! `wheelchair sim-robot --ros2 --scenario FILE`: the simulator (real time) as a ROS 2 base
//! would appear on the graph, so the agent can be driven over ROS 2 topics with no robot.
//!
//! The node `/wheelchair_sim_robot` (in `ros2.namespace`) publishes, like a base with a laser
//! driver, a localisation and a map server:
//! - `/odom` (every tick) and `/tf` (`odom → base_link` and `map → odom`, every tick): the
//!   odometry frame starts where the chair starts, and `map → odom` is that start pose, as a
//!   perfect localisation would say;
//! - `/tf_static` (`base_link → laser`, at `[laser] mount`) and `/map` (the scenario's map),
//!   both transient local, published once;
//! - `/scan` on the simulator's laser periods, with the scan's own stamp (a frozen laser
//!   fault re-sends an old stamp, as a frozen driver would);
//! - `/joy`, the scenario's driver at every tick it delivers a sample (through
//!   `ros2.joy_*`, so the agent reads back the same stick; a joystick dropout stops it);
//!
//! and subscribes `/cmd_vel` (Twist or TwistStamped, as `ros2.cmd_vel_type`): the newest
//! command drives the simulated motors until it is older than the timeout (0.5 s by default,
//! as ros2_control's `cmd_vel_timeout`), then the motors get zero. The chair's physics, its
//! acceleration limits, the pedestrians, the faults and the collision check are the
//! simulator's. The scenario's mode, goals and requests are the agent's business, not the
//! base's, and are not used.
//!
//! The recording (`--record`) is the base's view: `cmd_user` is the driver's stick through
//! `D(u)`, `cmd_safe` the command that arrived on `/cmd_vel`; collisions and clearances are the
//! simulator's truth.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use wheelchair_core::config::Config;
use wheelchair_core::controller::{Inputs, Outputs};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::safety::emergency::{EmergencyDecision, Intervention};
use wheelchair_core::safety::failsafe::{JoystickHealth, LaserHealth, Watchdogs};
use wheelchair_core::sensing::joystick::{Joystick, manual_command};
use wheelchair_core::supervisor::Mode;
use wheelchair_ros2::msg;
use wheelchair_ros2::names::NodeName;
use wheelchair_ros2::rmw_zenoh::Qos;
use wheelchair_ros2::tf::Transform3;
use wheelchair_schemas::SummaryRecord;

use super::config::{CmdVelType, JoyMapping, Ros2Config};
use super::convert;
use super::node::{RosNode, RosPublisher, RosSubscription, now_ns};
use crate::record::{JsonlWriter, Recorder};
use crate::scenario::Scenario;
use crate::sim::{ControlTick, Simulator, scenario_grid};

/// The simulated base's node name.
pub const NODE_NAME: &str = "wheelchair_sim_robot";

/// The odometry frame and the laser's frame the base publishes.
pub const ODOM_FRAME: &str = "odom";
pub const LASER_FRAME: &str = "laser";

/// ros2_control's default `cmd_vel_timeout`.
pub const DEFAULT_CMD_VEL_TIMEOUT: Duration = Duration::from_millis(500);

/// Everything `wheelchair sim-robot` was asked to do.
#[derive(Debug)]
pub struct SimRobotOptions {
    pub scenario: Scenario,
    /// the agent configuration with the scenario's overrides (robot, laser, rate)
    pub config: Config,
    pub ros2: Ros2Config,
    pub zenoh: zenoh::Config,
    /// a command older than this stops the motors
    pub cmd_vel_timeout: Duration,
    /// start the scenario's clock at the first `/cmd_vel`, not at once
    pub wait_for_cmd_vel: bool,
    /// go on after the scenario's end, until `stop`
    pub keep_running: bool,
    /// where the base's recording goes
    pub record: Option<std::path::PathBuf>,
    /// set to end the run (Ctrl-C)
    pub stop: Arc<AtomicBool>,
}

/// The newest command from `/cmd_vel` and when it arrived.
type Latest = Arc<Mutex<Option<(Twist, Instant)>>>;

/// The base's publishers.
#[derive(Debug)]
struct Publishers {
    odom: RosPublisher<msg::Odometry>,
    tf: RosPublisher<msg::TfMessage>,
    scan: RosPublisher<msg::LaserScan>,
    joy: Option<RosPublisher<msg::Joy>>,
}

/// The simulator's control tick on a ROS 2 base: publishes what the chair senses, returns
/// what `/cmd_vel` says.
#[derive(Debug)]
struct RosBase {
    config: Config,
    mapping: JoyMapping,
    publishers: Publishers,
    latest: Latest,
    timeout: Duration,
    /// the wall clock (ns since the epoch) of the scenario's t = 0
    epoch_ns: i64,
    /// `map → odom`: where the chair started
    map_from_odom: Transform3,
    base_frame: String,
    map_frame: String,
    scan_time_s: f64,
    last_joy_stamp_s: Option<f64>,
    tick: u64,
    /// ticks on which the base followed a fresh command
    commanded_ticks: u64,
}

impl RosBase {
    fn header(&self, t_s: f64, frame: &str) -> msg::Header {
        msg::Header {
            stamp: msg::Time::from_nanos(self.epoch_ns + (t_s * 1e9).round() as i64),
            frame_id: frame.to_string(),
        }
    }

    fn command(&mut self) -> Twist {
        let latest = *self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        match latest {
            Some((cmd, at)) if at.elapsed() <= self.timeout => {
                self.commanded_ticks += 1;
                cmd
            }
            _ => Twist::ZERO,
        }
    }

    fn publish(&mut self, inputs: &Inputs) {
        let t = inputs.now_s;
        if let (Some(joy), Some(publisher)) = (&inputs.joystick, &self.publishers.joy)
            && self.last_joy_stamp_s != Some(joy.stamp_s)
        {
            self.last_joy_stamp_s = Some(joy.stamp_s);
            let header = self.header(joy.stamp_s, "");
            let _ = publisher.publish(&convert::joy_msg(joy.axes, &self.mapping, header));
        }
        if let Some(scan) = &inputs.scan {
            let header = self.header(scan.stamp_s, LASER_FRAME);
            let _ =
                self.publishers
                    .scan
                    .publish(&convert::scan_msg(scan, header, self.scan_time_s));
        }
        let odom_from_base = self
            .map_from_odom
            .inverse()
            .then(&Transform3::from_planar(
                inputs.pose.x,
                inputs.pose.y,
                inputs.pose.theta,
            ))
            .planar();
        let odom_pose = Pose::new(odom_from_base.x, odom_from_base.y, odom_from_base.yaw_rad);
        let odom = msg::Odometry {
            header: self.header(t, ODOM_FRAME),
            child_frame_id: self.base_frame.clone(),
            pose: msg::PoseWithCovariance {
                pose: convert::planar_pose(&odom_pose),
                ..Default::default()
            },
            twist: msg::TwistWithCovariance {
                twist: convert::twist(inputs.velocity),
                ..Default::default()
            },
        };
        let _ = self.publishers.odom.publish(&odom);
        let transform = |parent: &str, child: &str, pose: &msg::Pose| msg::TransformStamped {
            header: self.header(t, parent),
            child_frame_id: child.to_string(),
            transform: msg::Transform {
                translation: pose.position,
                rotation: pose.orientation,
            },
        };
        let start = self.map_from_odom.planar();
        let tf = msg::TfMessage {
            transforms: vec![
                transform(
                    &self.map_frame,
                    ODOM_FRAME,
                    &convert::planar_pose(&Pose::new(start.x, start.y, start.yaw_rad)),
                ),
                transform(ODOM_FRAME, &self.base_frame, &odom.pose.pose),
            ],
        };
        let _ = self.publishers.tf.publish(&tf);
    }
}

impl ControlTick for RosBase {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.tick += 1;
        self.publish(inputs);
        let cmd = self.command();
        let stick = inputs.joystick.map_or(Joystick::CENTERED, |j| j.axes);
        let user = manual_command(
            stick,
            self.config.joystick_dead_band,
            &self.config.robot.limits,
        );
        Outputs {
            tick: self.tick,
            pose: inputs.pose,
            mode: Mode::Manual,
            joystick: stick,
            cmd_user: user,
            cmd_assisted: cmd,
            cmd_safe: cmd,
            intervention: Intervention::None,
            reason: None,
            watchdogs: Watchdogs {
                joystick: JoystickHealth::Fresh,
                laser: LaserHealth::Fresh,
            },
            emergency: EmergencyDecision {
                command: cmd,
                ..EmergencyDecision::default()
            },
            belief: Vec::new(),
            predicted_goal: None,
            events: Vec::new(),
            assisted: None,
            leg: None,
        }
    }
}

/// What `run` reports.
#[derive(Debug, Clone)]
pub struct SimRobotReport {
    pub summary: SummaryRecord,
    /// ticks on which the motors followed a fresh `/cmd_vel`
    pub commanded_ticks: u64,
    /// when the scenario's clock started after the first command (with `wait_for_cmd_vel`)
    pub waited_s: f64,
}

/// Declares the base, runs the scenario in real time and returns its summary. Must be called
/// inside a multi-threaded tokio runtime; the simulation runs on its own thread.
pub async fn run(options: SimRobotOptions) -> Result<SimRobotReport> {
    let SimRobotOptions {
        scenario,
        config,
        ros2,
        zenoh,
        cmd_vel_timeout,
        wait_for_cmd_vel,
        keep_running,
        record,
        stop,
    } = options;
    let grid = scenario_grid(&scenario)?;
    let session = wheelchair_link::args::open(zenoh).await?;
    let name = NodeName::parse(NODE_NAME).context("the base's node name")?;
    let node = RosNode::declare(
        &session,
        ros2.domain,
        ros2.namespace.clone(),
        name,
        ros2.type_hash,
    )
    .await?;
    let t = &ros2.topics;

    // the latched topics first, so an agent that waits for the map finds it
    let mut latched_map = None;
    if let Some(map_topic) = &t.map {
        let map: RosPublisher<msg::OccupancyGrid> =
            node.publisher(map_topic, Qos::LATCHED, false).await?;
        let header = msg::Header {
            stamp: msg::Time::from_nanos(now_ns()),
            frame_id: ros2.map_frame.clone(),
        };
        map.publish(&convert::grid_msg(&grid, header))?;
        latched_map = Some(map);
    }
    let tf_static: RosPublisher<msg::TfMessage> =
        node.publisher(&t.tf_static, Qos::TF_STATIC, false).await?;
    let mount = config.laser.mount;
    tf_static.publish(&msg::TfMessage {
        transforms: vec![msg::TransformStamped {
            header: msg::Header {
                stamp: msg::Time::from_nanos(now_ns()),
                frame_id: ros2.base_frame.clone(),
            },
            child_frame_id: LASER_FRAME.into(),
            transform: {
                let p = convert::planar_pose(&mount);
                msg::Transform {
                    translation: p.position,
                    rotation: p.orientation,
                }
            },
        }],
    })?;

    let publishers = Publishers {
        odom: node.publisher(&t.odom, Qos::DEFAULT, false).await?,
        tf: node.publisher(&t.tf, Qos::TF, false).await?,
        scan: node.publisher(&t.scan, Qos::SENSOR_DATA, false).await?,
        joy: match &t.joy {
            Some(joy) => Some(node.publisher(joy, Qos::DEFAULT, false).await?),
            None => None,
        },
    };
    let latest: Latest = Arc::new(Mutex::new(None));
    let (first_tx, first_rx) = std::sync::mpsc::channel::<()>();
    let _cmd_vel = subscribe_commands(&node, &ros2, Arc::clone(&latest), first_tx).await?;

    let start = scenario.chair.pose;
    let tick = RosBase {
        mapping: ros2.joy,
        publishers,
        latest,
        timeout: cmd_vel_timeout,
        epoch_ns: 0,
        map_from_odom: Transform3::from_planar(start.x, start.y, start.theta),
        base_frame: ros2.base_frame.clone(),
        map_frame: ros2.map_frame.clone(),
        scan_time_s: 1.0 / config.laser.rate_hz,
        last_joy_stamp_s: None,
        tick: 0,
        commanded_ticks: 0,
        config: config.clone(),
    };
    let mut sim = Simulator::with_controller(scenario, config, grid, tick)?;
    if keep_running {
        sim.discard_samples();
    }
    let mut recorder = match &record {
        Some(path) => Some(
            JsonlWriter::create(path)
                .with_context(|| format!("{}: cannot create the recording", path.display()))?,
        ),
        None => None,
    };
    let report = tokio::task::spawn_blocking(move || {
        let waited = Instant::now();
        if wait_for_cmd_vel {
            while first_rx.recv_timeout(Duration::from_millis(100)).is_err() {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
            }
        }
        let waited_s = waited.elapsed().as_secs_f64();
        let summary = real_time(&mut sim, recorder.as_mut(), keep_running, &stop)?;
        if let Some(r) = recorder {
            r.finish().context("cannot finish the recording")?;
        }
        Ok::<_, anyhow::Error>(SimRobotReport {
            summary,
            commanded_ticks: sim.controller().commanded_ticks,
            waited_s,
        })
    })
    .await
    .context("the simulation thread failed")??;
    // the latched publishers (and their caches) lived until here
    drop((latched_map, tf_static));
    drop(node);
    session
        .close()
        .await
        .map_err(|e| anyhow::anyhow!("cannot close the Zenoh session: {e}"))?;
    Ok(report)
}

/// Ticks the simulator at its rate on the wall clock (late ticks are skipped, never piled up)
/// until the scenario ends (or `stop`, or for ever with `keep_running`).
fn real_time(
    sim: &mut Simulator<RosBase>,
    mut recorder: Option<&mut JsonlWriter<std::fs::File>>,
    keep_running: bool,
    stop: &AtomicBool,
) -> Result<SummaryRecord> {
    let period = Duration::from_secs_f64(sim.config().tick_s());
    sim.controller_mut().epoch_ns = now_ns();
    if let Some(r) = recorder.as_deref_mut() {
        r.world(&sim.world_view())?;
        r.event(&sim.start_event())?;
    }
    let started = Instant::now();
    let mut next = started;
    let mut ended = false;
    let is_over = |ended: bool| ended && !keep_running;
    while !stop.load(Ordering::Relaxed) && !is_over(ended) {
        let out = sim.step();
        if let Some(r) = recorder.as_deref_mut() {
            r.tick_with(&out.record, &out.scene)?;
            for e in &out.events {
                r.event(e)?;
            }
        }
        ended |= sim.is_finished();
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            // late: the next tick is the next one due, not a burst of missed ones
            let missed = ((now - next).as_secs_f64() / period.as_secs_f64()).floor() as u32;
            next += period * missed;
        }
    }
    let summary = sim.summary();
    if let Some(r) = recorder {
        r.summary(&summary)?;
    }
    Ok(summary)
}

/// Subscribes `/cmd_vel` of the configured type into `latest`; the first command is also
/// signalled on `first`.
async fn subscribe_commands(
    node: &RosNode,
    ros2: &Ros2Config,
    latest: Latest,
    first: std::sync::mpsc::Sender<()>,
) -> Result<RosSubscription> {
    let first = Mutex::new(Some(first));
    let accept = move |cmd: Option<Twist>| {
        if let Some(cmd) = cmd {
            *latest.lock().unwrap_or_else(PoisonError::into_inner) = Some((cmd, Instant::now()));
            if let Some(tx) = first.lock().unwrap_or_else(PoisonError::into_inner).take() {
                let _ = tx.send(());
            }
        }
    };
    let topic = &ros2.topics.cmd_vel;
    match ros2.cmd_vel_type {
        CmdVelType::Twist => {
            node.subscribe::<msg::Twist, _>(topic, Qos::DEFAULT, move |(m, _)| {
                accept(m.ok().as_ref().and_then(convert::command));
            })
            .await
        }
        CmdVelType::TwistStamped => {
            node.subscribe::<msg::TwistStamped, _>(topic, Qos::DEFAULT, move |(m, _)| {
                accept(m.ok().as_ref().and_then(|m| convert::command(&m.twist)));
            })
            .await
        }
    }
}

impl SimRobotReport {
    /// The summary lines `wheelchair sim-robot` prints.
    pub fn describe(&self) -> String {
        let s = &self.summary.summary;
        format!(
            "scenario   {}\noutcome    {} after {:.2} s ({} ticks, {} on a fresh /cmd_vel)\n\
             collisions {} ({} ticks in contact)\nclearance  min {:.3} m, final {:.3} m\n\
             final      pose [{:.3}, {:.3}, {:.3}], velocity [{:.3}, {:.3}]",
            s.scenario,
            s.outcome,
            s.time_s,
            s.ticks,
            self.commanded_ticks,
            s.collisions,
            s.collision_ticks,
            s.min_clearance_m,
            s.final_clearance_m,
            s.final_pose[0],
            s.final_pose[1],
            s.final_pose[2],
            s.final_velocity[0],
            s.final_velocity[1],
        )
    }
}
