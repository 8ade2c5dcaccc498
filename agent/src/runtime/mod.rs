//! The onboard agent (`wheelchair agent`): the fixed-rate control loop around the core's
//! controller, fed by the built-in simulator in real time or by inputs over Zenoh or ROS 2
//! ([`crate::ros2`]), with telemetry, control requests and a liveliness token under
//! `wheelchair/<chair-id>/`, and with ROS 2 the motor command on `/cmd_vel`.
//!
//! Threads: `control-tick` runs the loop ([`control_loop`]) on its own single-threaded tokio
//! runtime; `planner` computes cost-to-go fields ([`planner`]); with `--build-map`, `mapper`
//! builds the map from the scans ([`mapper`]); the caller's tokio runtime
//! runs Zenoh and the bus tasks ([`crate::bus::node`]). Only channels that never block the tick
//! connect them.

pub mod control_loop;
pub mod goals_store;
pub mod health;
pub mod inputs;
pub mod mapper;
pub mod motor;
pub mod planner;
pub mod recording;
pub mod tick;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use tokio::sync::{mpsc, oneshot, watch};
use wheelchair_core::config::Config;
use wheelchair_core::controller::Controller;
use wheelchair_core::map::OccupancyGrid;
use wheelchair_core::mapping::unknown_grid;
use wheelchair_schemas::EventRecord;
use wheelchair_schemas::keys::ChairId;

use crate::bus::config::AgentConfig;
use crate::bus::node::{self, BusNode, ZenohInputs};
use crate::bus::telemetry;
use crate::record::{RerunSinks, WorldView};
use crate::ros2::agent::Ros2Agent;
use crate::ros2::config::Ros2Config;
use crate::ros2::graph::Graph;
use crate::scenario::Scenario;
use crate::sessions::store::SessionStore;
use crate::sessions::writer::{OwnedWorld, SessionStart, SessionThread};
use crate::sim::{Simulator, scenario_controller, scenario_grid};
use control_loop::{LoopParts, Source};
use mapper::MapperThread;
use motor::MotorCommand;
use planner::PlannerThread;
use recording::RecorderThread;
use tick::AgentTick;

/// Requests that may wait for the tick at once.
const CONTROL_QUEUE: usize = 32;

/// Where the lattice of a map built on external inputs is anchored, and the point its first
/// all-unknown grid holds: the odometry frame's origin.
const BUILT_MAP_ANCHOR: nalgebra::Point2<f64> = nalgebra::Point2::new(0.0, 0.0);

/// What the loop reports after every tick (for tests, tools and the exit summary).
#[derive(Debug, Clone, PartialEq)]
pub struct AgentStatus {
    pub tick: u64,
    /// controller clock, s
    pub t: f64,
    pub mode: String,
    pub cmd_safe: [f64; 2],
    /// ticks on which a safety rule slowed or stopped the command
    pub intervention_ticks: u64,
    pub stop_ticks: u64,
    /// simulator only: collisions (episodes), ticks in contact, smallest clearance, m
    pub collisions: u64,
    pub contact_ticks: u64,
    pub min_clearance_m: f64,
    pub overruns: u64,
    pub missed_ticks: u64,
    pub dropped_publishes: u64,
    /// Rerun recording lines dropped because the recorder fell behind: `[ticks, events]`
    pub dropped_recording_lines: [u64; 2],
    /// session lines dropped because the session writer fell behind
    pub dropped_session_lines: u64,
}

impl Default for AgentStatus {
    fn default() -> Self {
        Self {
            tick: 0,
            t: 0.0,
            mode: String::new(),
            cmd_safe: [0.0, 0.0],
            intervention_ticks: 0,
            stop_ticks: 0,
            collisions: 0,
            contact_ticks: 0,
            min_clearance_m: f64::INFINITY,
            overruns: 0,
            missed_ticks: 0,
            dropped_publishes: 0,
            dropped_recording_lines: [0, 0],
            dropped_session_lines: 0,
        }
    }
}

/// Where the agent's world comes from.
#[derive(Debug, Clone)]
pub enum SourceSpec {
    /// `--sim SCENARIO`: the simulator in real time (config already has the scenario's
    /// overrides)
    Sim(Box<Scenario>),
    /// inputs over Zenoh or ROS 2, on this map
    External(Box<OccupancyGrid>),
    /// inputs over ROS 2, on the map the ROS graph publishes (`ros2.map_topic`)
    MapFromRos2,
    /// inputs over Zenoh or ROS 2 with no map (`--build-map`): the chair starts from an
    /// all-unknown map around the odometry frame's origin and builds it from its scans on the
    /// `mapper` thread; the odometry is taken in its own frame (ROS 2: `odom`, no `map → odom`
    /// needed), the mapper's correction places it in the map
    BuildMap,
}

/// Everything `wheelchair agent` was asked to do.
#[derive(Debug)]
pub struct AgentOptions {
    pub chair: ChairId,
    pub config: Config,
    pub agent: AgentConfig,
    pub source: SourceSpec,
    /// stop after this long (wall clock); `None` runs until [`AgentHandle::stop`]
    pub duration: Option<Duration>,
    pub zenoh: zenoh::Config,
    /// where a Rerun recording of the run goes (none when empty)
    pub rerun: RerunSinks,
    /// where the goal set is kept across restarts (`--goals-file`); `None`: in memory only
    pub goals_file: Option<std::path::PathBuf>,
}

/// A running agent.
#[derive(Debug)]
pub struct AgentHandle {
    /// updated after every tick
    pub status: watch::Receiver<AgentStatus>,
    stop: Arc<AtomicBool>,
    done: oneshot::Receiver<AgentStatus>,
    session: zenoh::Session,
    node: BusNode,
    ros2: Option<Ros2Agent>,
}

/// Opens the Zenoh session, declares the key space and starts the loop. Must be called
/// inside a multi-threaded tokio runtime (it runs the bus tasks).
pub async fn start(options: AgentOptions) -> Result<AgentHandle> {
    start_with_ros2(options, None).await
}

/// As [`start`], and with `ros2` the agent is also a ROS 2 node on the same session: inputs
/// from the ROS topics instead of `input/scan` and `input/odometry` (and `input/joystick`
/// unless the joystick is not on ROS), and the motor command on `/cmd_vel`.
pub async fn start_with_ros2(
    options: AgentOptions,
    ros2: Option<Ros2Config>,
) -> Result<AgentHandle> {
    let AgentOptions {
        chair,
        config,
        agent,
        source,
        duration,
        zenoh,
        rerun,
        goals_file,
    } = options;
    let certificates =
        wheelchair_link::tls::expiries(&wheelchair_link::tls::zenoh_certificate_files(&zenoh))?;
    for w in wheelchair_link::tls::warnings(&certificates, wheelchair_link::tls::now_unix()) {
        eprintln!("warning: {w}");
    }
    let mut start_events = Vec::new();
    // the goals of the last run replace the configured ones
    let mut restore = |controller: &mut Controller| {
        if let Some(file) = &goals_file {
            let restored = goals_store::restore(file, chair.as_str(), controller);
            if let Some(event) = restored.event(file) {
                eprintln!("{}", describe_restore(&restored, file));
                start_events.push(event);
            }
        }
    };
    let session = wheelchair_link::args::open(zenoh).await?;
    let zenoh_inputs = match &ros2 {
        Some(config) => ZenohInputs {
            joystick: config.topics.joy.is_none(),
            odometry: false,
            scan: false,
        },
        None => ZenohInputs::ALL,
    };
    let mut ros2 = match ros2 {
        Some(config) => Some(Ros2Agent::declare(&session, config).await?),
        None => None,
    };
    let grid = match &source {
        SourceSpec::Sim(scenario) => scenario_grid(scenario)?,
        SourceSpec::External(grid) => grid.as_ref().clone(),
        SourceSpec::MapFromRos2 => match ros2.as_mut() {
            Some(ros2) => ros2.wait_for_map().await?,
            None => return Err(anyhow!("the map from ROS 2 needs the agent's ROS 2 side")),
        },
        SourceSpec::BuildMap => {
            if let Some(ros2) = ros2.as_mut() {
                ros2.build_map();
            }
            unknown_grid(
                config.mapping.resolution_m,
                BUILT_MAP_ANCHOR,
                &[BUILT_MAP_ANCHOR],
                config.mapping.growth_margin_m,
            )
        }
    };
    let (input_senders, input_board) = inputs::input_channels();
    let planner = PlannerThread::spawn().context("cannot start the planning thread")?;
    let initial_goals;
    let recorder;
    let store = match &agent.sessions.dir {
        Some(dir) => {
            let (store, notes) =
                SessionStore::open(dir, chair.as_str(), agent.sessions.budget_bytes)
                    .with_context(|| format!("the session store in {}", dir.display()))?;
            for note in notes {
                eprintln!("{note}");
            }
            Some(Arc::new(store))
        }
        None => None,
    };
    let owned = |view: &WorldView<'_>| OwnedWorld {
        name: view.scenario.to_string(),
        grid: view.grid.clone(),
        footprint_in_chair: view.footprint_in_chair.to_vec(),
        goals: view.goals.to_vec(),
    };
    let session_start = |first: Option<EventRecord>, controller: &Controller| SessionStart {
        first,
        max_speed_mps: controller.config().robot.limits.max_forward_speed_mps,
        dead_band: controller.config().joystick_dead_band,
        mode: controller.mode().name().to_string(),
    };
    let world_and_start;
    let builds = matches!(source, SourceSpec::BuildMap);
    let source = match source {
        SourceSpec::Sim(scenario) => {
            let mut controller = scenario_controller(&scenario, &config, &grid)?;
            restore(&mut controller);
            initial_goals = serde_json::to_vec(&telemetry::goals(&controller))?;
            let tick = AgentTick::new(controller, planner, input_board);
            let mut sim = Simulator::with_controller(*scenario, config, grid, tick)?;
            // the agent runs for hours: no per-tick metrics history
            sim.discard_samples();
            recorder = start_recorder(&rerun, &chair, &sim.world_view(), Some(sim.start_event()))?;
            world_and_start = (
                owned(&sim.world_view()),
                session_start(Some(sim.start_event()), &sim.controller().controller),
            );
            Source::Sim(Box::new(sim))
        }
        SourceSpec::External(_) | SourceSpec::MapFromRos2 | SourceSpec::BuildMap => {
            let mapping = config.mapping;
            let mut controller = if builds {
                Controller::building_map(config, &grid)
            } else {
                Controller::new(config, &grid)
            };
            restore(&mut controller);
            initial_goals = serde_json::to_vec(&telemetry::goals(&controller))?;
            let view = WorldView {
                scenario: chair.as_str(),
                grid: &grid,
                footprint_in_chair: controller.config().robot.footprint.vertices(),
                goals: controller.goals().goals(),
            };
            recorder = start_recorder(&rerun, &chair, &view, None)?;
            world_and_start = (owned(&view), session_start(None, &controller));
            let mut tick = AgentTick::new(controller, planner, input_board);
            if builds {
                let mapper =
                    MapperThread::spawn(mapping, BUILT_MAP_ANCHOR, agent.health_window_ticks)
                        .context("cannot start the mapping thread")?;
                tick = tick.with_mapper(mapper);
            }
            Source::External(Box::new(tick))
        }
    };

    let sessions = match &store {
        Some(store) => {
            let (world, start) = world_and_start;
            Some(
                SessionThread::start(Arc::clone(store), world, start, agent.sessions.rrd)
                    .context("cannot start the session writer")?,
            )
        }
        None => None,
    };
    let (publish_tx, publish_rx) = mpsc::channel(agent.publish_queue);
    let (control_tx, control_rx) = mpsc::channel(CONTROL_QUEUE);
    // the goals queryable answers from the first moment with the initial set
    let (goals_tx, goals_rx) = watch::channel(Arc::new(initial_goals));
    // the map queryable answers with the newest map the loop serialised
    let controller = &source.tick().controller;
    let initial_map = telemetry::map(controller.map(), controller.map_version());
    let (map_tx, map_rx) = watch::channel(Arc::new(serde_json::to_vec(&initial_map)?));
    let node = node::start(
        &session,
        &chair,
        publish_rx,
        control_tx,
        input_senders.clone(),
        zenoh_inputs,
        goals_rx,
        map_rx,
        store,
    )
    .await?;
    let motor = match ros2.as_mut() {
        Some(ros2) => {
            let (motor_tx, motor_rx) = watch::channel(MotorCommand::IDLE);
            ros2.start(input_senders, motor_rx).await?;
            Some(motor_tx)
        }
        None => None,
    };

    let (status_tx, status_rx) = watch::channel(AgentStatus::default());
    let stop = Arc::new(AtomicBool::new(false));
    let (done_tx, done_rx) = oneshot::channel();
    let parts = LoopParts {
        source,
        agent,
        publish: publish_tx,
        control: control_rx,
        goals_cache: goals_tx,
        status: status_tx,
        stop: Arc::clone(&stop),
        duration,
        map_cache: Arc::new(map_tx),
        recorder,
        sessions,
        goals_store: match goals_file {
            Some(file) => Some(goals_store::GoalsStore::spawn(
                file,
                chair.as_str().to_string(),
            )?),
            None => None,
        },
        start_events,
        certificates,
        motor,
    };
    std::thread::Builder::new()
        .name("control-tick".into())
        .spawn(move || {
            let runtime = match tokio::runtime::Builder::new_current_thread()
                .enable_time()
                .build()
            {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: cannot start the control loop's runtime: {e}");
                    return;
                }
            };
            let status = runtime.block_on(control_loop::run(parts));
            let _ = done_tx.send(status);
        })
        .context("cannot start the control thread")?;
    Ok(AgentHandle {
        status: status_rx,
        stop,
        done: done_rx,
        session,
        node,
        ros2,
    })
}

/// What restoring the goals did, in a line for the operator.
fn describe_restore(restored: &goals_store::Restored, file: &std::path::Path) -> String {
    match restored {
        goals_store::Restored::Absent => String::new(),
        goals_store::Restored::Goals { restored, refused } => {
            let mut line = format!("goals: {restored} restored from {}", file.display());
            for r in refused {
                line.push_str(&format!("; not restored: {r}"));
            }
            line
        }
        goals_store::Restored::Unusable { error, kept_as } => format!(
            "warning: goals file {} cannot be used ({error}): kept as {}; starting with the configured goals",
            file.display(),
            kept_as.display()
        ),
    }
}

/// The Rerun recording of the run, when `sinks` asks for one: the static world drawn, then
/// `start` (the simulator's start event).
fn start_recorder(
    sinks: &RerunSinks,
    chair: &ChairId,
    world: &WorldView<'_>,
    start: Option<EventRecord>,
) -> Result<Option<RecorderThread>> {
    if sinks.is_empty() {
        return Ok(None);
    }
    let mut recorder =
        RecorderThread::start(sinks, chair.as_str(), world).context("Rerun recording")?;
    if let Some(event) = start {
        recorder.send(recording::Line::Event(event));
    }
    Ok(Some(recorder))
}

impl AgentHandle {
    /// Asks the loop to stop after its current tick.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// The ROS 2 graph as the agent's node sees it (with `--ros2`).
    pub fn ros2_graph(&self) -> Option<Graph> {
        self.ros2.as_ref().map(Ros2Agent::graph)
    }

    /// One line about the ROS 2 node (with `--ros2`).
    pub fn ros2_description(&self) -> Option<String> {
        self.ros2.as_ref().map(Ros2Agent::describe)
    }

    /// Whether the loop has ended (by `duration` or [`AgentHandle::stop`]).
    pub fn is_finished(&mut self) -> bool {
        !matches!(
            self.done.try_recv(),
            Err(oneshot::error::TryRecvError::Empty)
        )
    }

    /// Waits for the loop to end (call [`AgentHandle::stop`] first, or give a duration), then
    /// (with ROS 2, once the last zero is on `/cmd_vel`) closes the Zenoh session. Returns
    /// the final status.
    pub async fn finished(self) -> Result<AgentStatus> {
        let status = self
            .done
            .await
            .map_err(|_| anyhow!("the control loop ended without a status"))?;
        if let Some(ros2) = self.ros2 {
            ros2.stop().await;
        }
        for task in &self.node.tasks {
            task.abort();
        }
        drop(self.node.token);
        self.session
            .close()
            .await
            .map_err(|e| anyhow!("cannot close the Zenoh session: {e}"))?;
        Ok(status)
    }

    /// Waits for the loop to end or Ctrl-C, whichever comes first, then stops cleanly.
    pub async fn run_until_ctrl_c(mut self) -> Result<AgentStatus> {
        let stop = Arc::clone(&self.stop);
        tokio::select! {
            r = tokio::signal::ctrl_c() => {
                r.context("cannot listen for Ctrl-C")?;
                stop.store(true, Ordering::Relaxed);
            }
            _ = self.status.wait_for(|_| false) => {}
        }
        self.finished().await
    }
}
