//! The agent's side of the ROS 2 graph: its node, what it subscribes (`/tf_static`, `/tf`,
//! `/odom`, `/scan`, `/joy`, and `/map` when no map file is given) and `/cmd_vel`.
//!
//! Inputs go into the same `watch` channels as the Zenoh `input/*` keys
//! ([`crate::runtime::inputs`]), stamped with their arrival, so every fail-safe of the tick —
//! the joystick's 200 ms, the laser's 0.3 s and 1 s, stale odometry — judges ROS inputs
//! exactly as it judges Zenoh ones. On top of that:
//! - odometry is placed in the map with TF's newest `map → odom` (REP 105); without it the
//!   pose is unknown and the chair stays stopped, which the agent says once;
//! - the laser's mounting comes from TF (`base_link → laser`), else `[laser] mount`;
//! - a message that repeats its predecessor's non-zero header stamp (a frozen driver
//!   re-sending its last sample) is dropped, so the input goes stale instead of looking fresh;
//! - a message that does not decode or cannot be used is counted in `health.invalid_inputs`
//!   and named once on stderr.
//!
//! `/cmd_vel` is published from a task fed by the control loop's `watch` channel: every tick's
//! `cmd_safe`, and a zero when the loop stops (or vanishes), so the robot's drive always
//! hears the last word. The robot's own `cmd_vel` timeout covers the agent's process dying.

use std::collections::HashSet;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use tokio::sync::{oneshot, watch};
use wheelchair_core::map::OccupancyGrid;
use wheelchair_ros2::msg::{self, Message};
use wheelchair_ros2::rmw_zenoh::{EntityKind, Qos};
use wheelchair_ros2::tf::{TfBuffer, frame_key};
use wheelchair_schemas::bus::JoystickMsg;
use zenoh::Session;

use super::config::{CmdVelType, Ros2Config};
use super::convert;
use super::graph::{Expected, Graph};
use super::node::{Received, RosNode, RosPublisher, RosSubscription, now_ns};
use crate::runtime::inputs::InputSenders;
use crate::runtime::motor::MotorCommand;

/// Frames the TF tree may hold (a robot has tens).
const MAX_TF_FRAMES: usize = 1024;

/// How long stopping waits for the last zero to be published.
const STOP_TIMEOUT: Duration = Duration::from_secs(2);

/// The agent's ROS 2 node and everything it declared.
#[derive(Debug)]
pub struct Ros2Agent {
    node: RosNode,
    config: Ros2Config,
    subscriptions: Vec<RosSubscription>,
    commands: Option<tokio::task::JoinHandle<()>>,
    graph: Graph,
    _graph_watch: zenoh::pubsub::Subscriber<()>,
    /// see [`Ros2Agent::build_map`]
    builds_map: bool,
}

/// Conditions worth one line on stderr when they start (and one when they end).
#[derive(Debug, Default)]
struct Conditions(Mutex<HashSet<&'static str>>);

impl Conditions {
    fn start(&self, what: &'static str, message: impl FnOnce() -> String) {
        let mut on = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if on.insert(what) {
            eprintln!("ros2: {}", message());
        }
    }

    fn end(&self, what: &'static str, message: impl FnOnce() -> String) {
        let mut on = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if on.remove(what) {
            eprintln!("ros2: {}", message());
        }
    }
}

/// What the subscriptions' callbacks share.
#[derive(Debug)]
struct Shared {
    inputs: InputSenders,
    tf: Mutex<TfBuffer>,
    map_frame: String,
    base_frame: String,
    /// the agent builds its own map (`--build-map`): odometry is used in its own frame
    builds_map: bool,
    /// the previous header stamp (ns) of `/odom`, `/scan`, `/joy`
    stamps: Mutex<[i64; 3]>,
    conditions: Conditions,
}

const ODOM: usize = 0;
const SCAN: usize = 1;
const JOY: usize = 2;

impl Shared {
    /// Whether `stamp` repeats the previous non-zero stamp of `slot`.
    fn is_repeat(&self, slot: usize, stamp: &msg::Time, topic: &str) -> bool {
        if stamp.is_zero() {
            return false;
        }
        let ns = stamp.as_nanos();
        let mut stamps = self.stamps.lock().unwrap_or_else(PoisonError::into_inner);
        let repeat = stamps[slot] == ns;
        stamps[slot] = ns;
        drop(stamps);
        let what = ["repeat /odom", "repeat /scan", "repeat /joy"][slot];
        if repeat {
            self.conditions.start(what, || {
                format!("{topic} repeats its previous stamp (a frozen driver?): ignored until it moves on")
            });
        } else {
            self.conditions
                .end(what, || format!("{topic} moves on again"));
        }
        repeat
    }

    /// A message on `topic` that could not be used: counted, and named once per `what`.
    fn reject(&self, what: &'static str, topic: &str, error: impl std::fmt::Display) {
        self.inputs.reject();
        self.conditions
            .start(what, || format!("{topic}: {error} (ignored)"));
    }
}

impl Ros2Agent {
    /// Declares the node and starts watching the graph.
    pub async fn declare(session: &Session, config: Ros2Config) -> Result<Self> {
        let node = RosNode::declare(
            session,
            config.domain,
            config.namespace.clone(),
            config.node_name.clone(),
            config.type_hash,
        )
        .await?;
        let t = &config.topics;
        let publisher = |topic: &wheelchair_ros2::names::TopicName, ty| Expected {
            topic: topic.clone(),
            ty,
            counterpart: EntityKind::Publisher,
        };
        let mut expected = vec![
            publisher(&t.scan, msg::LaserScan::TYPE),
            publisher(&t.odom, msg::Odometry::TYPE),
            publisher(&t.tf, msg::TfMessage::TYPE),
            publisher(&t.tf_static, msg::TfMessage::TYPE),
            Expected {
                topic: t.cmd_vel.clone(),
                ty: match config.cmd_vel_type {
                    CmdVelType::Twist => msg::Twist::TYPE,
                    CmdVelType::TwistStamped => msg::TwistStamped::TYPE,
                },
                counterpart: EntityKind::Subscription,
            },
        ];
        expected.extend(t.joy.iter().map(|j| publisher(j, msg::Joy::TYPE)));
        expected.extend(t.map.iter().map(|m| publisher(m, msg::OccupancyGrid::TYPE)));
        let (graph, graph_watch) = Graph::watch(
            session,
            config.domain,
            session.zid().to_string(),
            expected,
            config.type_hash,
        )
        .await?;
        Ok(Self {
            node,
            config,
            subscriptions: Vec::new(),
            commands: None,
            graph,
            _graph_watch: graph_watch,
            builds_map: false,
        })
    }

    /// The graph as this node sees it.
    pub fn graph(&self) -> Graph {
        self.graph.clone()
    }

    pub fn node(&self) -> &RosNode {
        &self.node
    }

    /// One line for the start-up message.
    pub fn describe(&self) -> String {
        let t = &self.config.topics;
        let mut inputs = vec![t.scan.to_string(), t.odom.to_string()];
        inputs.extend(t.joy.iter().map(ToString::to_string));
        inputs.push(t.tf.to_string());
        inputs.push(t.tf_static.to_string());
        format!(
            "ROS 2 node {} in domain {}: {} → {}",
            self.node.fqn(),
            self.config.domain,
            inputs.join(" "),
            t.cmd_vel
        )
    }

    /// Subscribes the map topic (transient local: a map published before the agent started
    /// arrives too) and waits, at most `ros2.map_wait_s`, for a usable map. Later maps are
    /// reported but not used: the controller keeps the map it started with.
    pub async fn wait_for_map(&mut self) -> Result<OccupancyGrid> {
        let topic = self.config.topics.map.clone().ok_or_else(|| {
            anyhow!("no map: give --map MAP.yaml, or set ros2.map_topic to the robot's map topic")
        })?;
        let (first_tx, first_rx) = oneshot::channel();
        let first = Mutex::new(Some(first_tx));
        let name = topic.to_string();
        let subscription = self
            .node
            .subscribe::<msg::OccupancyGrid, _>(&topic, Qos::LATCHED, move |(decoded, _)| {
                let grid = decoded
                    .map_err(|e| e.to_string())
                    .and_then(|m| convert::grid(&m).map_err(|e| e.to_string()));
                match grid {
                    Ok(grid) => {
                        let sender = first.lock().unwrap_or_else(PoisonError::into_inner).take();
                        match sender {
                            Some(sender) => {
                                let _ = sender.send(grid);
                            }
                            None => eprintln!(
                                "ros2: a new map on {name} ({} × {} cells): the agent keeps \
                                 the map it started with; restart it to use the new one",
                                grid.geometry.width, grid.geometry.height
                            ),
                        }
                    }
                    Err(e) => eprintln!("ros2: {name}: {e} (ignored)"),
                }
            })
            .await?;
        self.subscriptions.push(subscription);
        let wait = self.config.map_wait;
        tokio::time::timeout(wait, first_rx)
            .await
            .map_err(|_| {
                anyhow!(
                    "no usable map on {topic} within {} s: start the robot's map_server or \
                     slam_toolbox, or give --map MAP.yaml",
                    wait.as_secs_f64()
                )
            })?
            .context("the map subscription ended")
    }

    /// The agent builds its own map (`--build-map`): `/odom` is used in its own frame (no
    /// `map → odom` is looked up on TF; the agent's mapper corrects it), and no `/map` is read.
    pub fn build_map(&mut self) {
        self.builds_map = true;
    }

    /// Subscribes the inputs and starts publishing `motor` on the command topic.
    pub async fn start(
        &mut self,
        inputs: InputSenders,
        motor: watch::Receiver<MotorCommand>,
    ) -> Result<()> {
        let shared = Arc::new(Shared {
            inputs,
            tf: Mutex::new(TfBuffer::new(MAX_TF_FRAMES)),
            map_frame: self.config.map_frame.clone(),
            base_frame: self.config.base_frame.clone(),
            builds_map: self.builds_map,
            stamps: Mutex::new([0; 3]),
            conditions: Conditions::default(),
        });
        let topics = self.config.topics.clone();

        for (topic, qos, is_static) in [
            (&topics.tf_static, Qos::TF_STATIC, true),
            (&topics.tf, Qos::TF, false),
        ] {
            let s = Arc::clone(&shared);
            let name = topic.to_string();
            let sub = self
                .node
                .subscribe::<msg::TfMessage, _>(topic, qos, move |(decoded, _)| {
                    on_tf(&s, decoded, is_static, &name);
                })
                .await?;
            self.subscriptions.push(sub);
        }

        let s = Arc::clone(&shared);
        let name = topics.odom.to_string();
        let sub = self
            .node
            .subscribe::<msg::Odometry, _>(&topics.odom, Qos::DEFAULT, move |received| {
                on_odometry(&s, received, &name);
            })
            .await?;
        self.subscriptions.push(sub);

        let s = Arc::clone(&shared);
        let name = topics.scan.to_string();
        let sub = self
            .node
            .subscribe::<msg::LaserScan, _>(&topics.scan, Qos::SENSOR_DATA, move |received| {
                on_scan(&s, received, &name);
            })
            .await?;
        self.subscriptions.push(sub);

        if let Some(joy) = &topics.joy {
            let s = Arc::clone(&shared);
            let mapping = self.config.joy;
            let name = joy.to_string();
            let sub = self
                .node
                .subscribe::<msg::Joy, _>(joy, Qos::DEFAULT, move |(decoded, attachment)| {
                    let joy = match decoded {
                        Ok(joy) => joy,
                        Err(e) => return s.reject("joy", &name, e),
                    };
                    if s.is_repeat(JOY, &joy.header.stamp, &name) {
                        return;
                    }
                    match convert::joystick(&joy, &mapping) {
                        Ok(stick) => {
                            let msg = JoystickMsg {
                                forward: stick.forward,
                                turn: stick.turn,
                                seq: attachment.and_then(|a| u64::try_from(a.sequence_number).ok()),
                            };
                            s.inputs.deliver(&s.inputs.joystick, msg);
                        }
                        Err(e) => s.reject("joy", &name, e),
                    }
                })
                .await?;
            self.subscriptions.push(sub);
        }

        let commands = match self.config.cmd_vel_type {
            CmdVelType::Twist => Commands::Twist(
                self.node
                    .publisher(&topics.cmd_vel, Qos::DEFAULT, true)
                    .await?,
            ),
            CmdVelType::TwistStamped => Commands::Stamped(
                self.node
                    .publisher(&topics.cmd_vel, Qos::DEFAULT, true)
                    .await?,
                self.config.base_frame.clone(),
            ),
        };
        self.commands = Some(tokio::spawn(publish_commands(commands, motor)));
        Ok(())
    }

    /// Waits (bounded) until the command task has published the final zero, then undeclares
    /// everything.
    pub async fn stop(mut self) {
        if let Some(task) = self.commands.take()
            && tokio::time::timeout(STOP_TIMEOUT, task).await.is_err()
        {
            eprintln!(
                "ros2: the last zero on {} was not published within {} s",
                self.config.topics.cmd_vel,
                STOP_TIMEOUT.as_secs_f64()
            );
        }
    }
}

fn on_tf(
    shared: &Shared,
    decoded: Result<msg::TfMessage, wheelchair_ros2::cdr::CdrError>,
    is_static: bool,
    topic: &str,
) {
    let what = if is_static { "tf_static" } else { "tf" };
    let message = match decoded {
        Ok(m) => m,
        Err(e) => return shared.reject(what, topic, e),
    };
    let mut tf = shared.tf.lock().unwrap_or_else(PoisonError::into_inner);
    for t in &message.transforms {
        if let Err(e) = tf.insert(t, is_static) {
            drop(tf);
            return shared.reject(what, topic, e);
        }
    }
}

fn on_odometry(shared: &Shared, (decoded, _): Received<msg::Odometry>, topic: &str) {
    let odom = match decoded {
        Ok(odom) => odom,
        Err(e) => return shared.reject("odom", topic, e),
    };
    if shared.is_repeat(ODOM, &odom.header.stamp, topic) {
        return;
    }
    let frame = match frame_key(&odom.header.frame_id) {
        "" => "odom",
        f => f,
    };
    // an agent that builds its map places the odometry itself (its mapper's map ← odom)
    let map_from_frame = if shared.builds_map {
        Some(wheelchair_ros2::tf::Transform3::IDENTITY)
    } else {
        shared
            .tf
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .lookup(&shared.map_frame, frame)
    };
    let Some(map_from_frame) = map_from_frame else {
        shared.conditions.start("no map ← odom", || {
            format!(
                "no transform {} ← {frame} on TF yet: the pose in the map is unknown and the \
                 chair stays stopped until localisation publishes it",
                shared.map_frame
            )
        });
        return;
    };
    shared.conditions.end("no map ← odom", || {
        format!("{} ← {frame} found: odometry in use", shared.map_frame)
    });
    match convert::odometry(&odom, &map_from_frame) {
        Ok(msg) => shared.inputs.deliver(&shared.inputs.odometry, msg),
        Err(e) => shared.reject("odom", topic, e),
    }
}

fn on_scan(shared: &Shared, (decoded, _): Received<msg::LaserScan>, topic: &str) {
    let scan = match decoded {
        Ok(scan) => scan,
        Err(e) => return shared.reject("scan", topic, e),
    };
    if shared.is_repeat(SCAN, &scan.header.stamp, topic) {
        return;
    }
    let frame = frame_key(&scan.header.frame_id);
    let mount = if frame.is_empty() || frame == shared.base_frame {
        None
    } else {
        let found = shared
            .tf
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .lookup(&shared.base_frame, frame)
            .map(|t| t.planar());
        if found.is_none() {
            shared.conditions.start("no base ← laser", || {
                format!(
                    "no transform {} ← {frame} on TF: the scan is placed at [laser] mount",
                    shared.base_frame
                )
            });
        }
        found
    };
    match convert::scan(&scan, mount) {
        Ok(input) => shared.inputs.deliver(&shared.inputs.scan, input),
        Err(e) => shared.reject("scan", topic, e),
    }
}

/// The command publisher, of the configured type.
#[derive(Debug)]
enum Commands {
    Twist(RosPublisher<msg::Twist>),
    Stamped(RosPublisher<msg::TwistStamped>, String),
}

impl Commands {
    fn publish(&self, cmd: &MotorCommand) {
        let twist = convert::twist(cmd.cmd);
        let _ = match self {
            Commands::Twist(p) => p.publish(&twist),
            Commands::Stamped(p, frame) => p.publish(&msg::TwistStamped {
                header: msg::Header {
                    stamp: msg::Time::from_nanos(now_ns()),
                    frame_id: frame.clone(),
                },
                twist,
            }),
        };
    }
}

/// Publishes every command the loop hands over; a zero at the end, whether the loop said
/// goodbye (a final command) or vanished (the channel closed).
async fn publish_commands(commands: Commands, mut motor: watch::Receiver<MotorCommand>) {
    loop {
        if motor.changed().await.is_err() {
            commands.publish(&MotorCommand::shutdown(motor.borrow().tick));
            return;
        }
        let cmd = *motor.borrow_and_update();
        commands.publish(&cmd);
        if cmd.is_final {
            return;
        }
    }
}
