//! The fixed-rate control loop (SPEC §2, §10): one tick per period of a `tokio::time::interval`
//! with `MissedTickBehavior::Skip`, on its own thread and its own single-threaded runtime, so
//! nothing else ever runs between its ticks. The loop awaits nothing but the interval: inputs
//! come from `watch` channels, requests from a channel it drains with `try_recv`, and telemetry
//! leaves through a bounded queue with `try_send` (dropped and counted when full). Losing the
//! router or the network therefore cannot delay a tick or change a command.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;
use tokio::sync::{mpsc, watch};
use tokio::time::MissedTickBehavior;
use wheelchair_core::controller::{ControllerEvent, Inputs};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::search::{SearchSnapshot, SnapshotPacer};
use wheelchair_schemas::bus::{CertificateMsg, DetectionsHealthMsg, HealthMsg, WatchdogsMsg};
use wheelchair_schemas::{EventKind, EventRecord, InterventionKind};

use super::AgentStatus;
use super::goals_store::{GoalsStore, SaveJob};
use super::health::TickTiming;
use super::motor::MotorCommand;
use super::recording::{Line, PathLine, RecorderThread, TickLine};
use super::tick::AgentTick;
use crate::bus::config::AgentConfig;
use crate::bus::node::{ControlMsg, Outgoing};
use crate::bus::requests;
use crate::bus::telemetry::{self, Topic};
use crate::record::TickScene;
use crate::record::events::{event_kind, intervention_kind, serde_name, tick_record};
use crate::sessions::writer::{SessionLine, SessionThread};
use crate::sim::{ControlTick, SEARCH_SNAPSHOT_PERIOD_S, Simulator};

/// Where the tick's world comes from.
#[derive(Debug)]
pub enum Source {
    /// the built-in simulator, one simulated tick per wall-clock tick
    Sim(Box<Simulator<AgentTick>>),
    /// inputs over Zenoh (`input/joystick`, `input/scan`, `input/odometry`)
    External(Box<AgentTick>),
}

impl Source {
    pub fn tick(&self) -> &AgentTick {
        match self {
            Source::Sim(sim) => sim.controller(),
            Source::External(tick) => tick,
        }
    }

    fn tick_mut(&mut self) -> &mut AgentTick {
        match self {
            Source::Sim(sim) => sim.controller_mut(),
            Source::External(tick) => tick,
        }
    }

    fn name(&self) -> &'static str {
        match self {
            Source::Sim(_) => "sim",
            Source::External(_) => "external",
        }
    }
}

/// Everything the loop owns.
#[derive(Debug)]
pub struct LoopParts {
    pub source: Source,
    pub agent: AgentConfig,
    pub publish: mpsc::Sender<Outgoing>,
    pub control: mpsc::Receiver<ControlMsg>,
    pub goals_cache: watch::Sender<Arc<Vec<u8>>>,
    pub status: watch::Sender<AgentStatus>,
    pub stop: Arc<AtomicBool>,
    pub duration: Option<Duration>,
    /// what the `map` queryable answers (the newest map serialised), updated by the loop
    pub map_cache: Arc<watch::Sender<Arc<Vec<u8>>>>,
    /// the Rerun recording, when asked for
    pub recorder: Option<RecorderThread>,
    /// the session store's writer (`[sessions] dir`, `--sessions`)
    pub sessions: Option<SessionThread>,
    /// where accepted goal changes are saved before their reply (`--goals-file`)
    pub goals_store: Option<GoalsStore>,
    /// events of the start (the goals restored, or a goals file set aside), on the first tick
    pub start_events: Vec<EventKind>,
    /// the TLS certificates of the Zenoh configuration, for `health`
    pub certificates: Vec<wheelchair_link::tls::Expiry>,
    /// where the motor command goes besides `cmd/safe` (ROS 2's `/cmd_vel`), when a robot
    /// drive listens
    pub motor: Option<watch::Sender<MotorCommand>>,
}

/// The bounded, never-waiting way out.
#[derive(Debug)]
struct Outbox {
    tx: mpsc::Sender<Outgoing>,
    dropped: u64,
}

impl Outbox {
    fn send<T: Serialize>(&mut self, topic: Topic, msg: &T) {
        let Ok(bytes) = serde_json::to_vec(msg) else {
            return;
        };
        self.send_bytes(topic, bytes);
    }

    fn send_bytes(&mut self, topic: Topic, bytes: Vec<u8>) {
        match self.tx.try_send((topic, bytes)) {
            Ok(()) => {}
            Err(mpsc::error::TrySendError::Full(_)) => self.dropped += 1,
            Err(mpsc::error::TrySendError::Closed(_)) => {}
        }
    }
}

/// A tick line to the Rerun recorder and the session writer, whichever there are (copied only
/// when both want it); neither waits.
fn hand_over(
    recorder: &mut Option<RecorderThread>,
    sessions: Option<&SessionThread>,
    line: TickLine,
) {
    match (recorder, sessions) {
        (Some(r), Some(s)) => {
            s.send(SessionLine::Tick(Arc::clone(&line)));
            r.send(Line::Tick(line));
        }
        (Some(r), None) => r.send(Line::Tick(line)),
        (None, Some(s)) => s.send(SessionLine::Tick(line)),
        (None, None) => {}
    }
}

/// `map` again when the controller's map changed (a map built as the chair drives): at most
/// every `every` ticks, serialised on tokio's blocking pool, off the tick; the queryable's
/// cache is updated with the same bytes. One serialisation at a time, so the cache only ever
/// goes forward.
#[derive(Debug)]
struct MapPublisher {
    cache: Arc<watch::Sender<Arc<Vec<u8>>>>,
    tx: mpsc::Sender<Outgoing>,
    every: u64,
    /// the version published last (or being serialised)
    version: u64,
    at_tick: Option<u64>,
    job: Option<tokio::task::JoinHandle<()>>,
    /// map messages dropped because the publish queue was full
    dropped: Arc<AtomicU64>,
}

impl MapPublisher {
    /// After a tick: starts publishing the controller's map if it changed and is due; returns
    /// the map handed over then when `keep` (for the recordings), else `None`.
    fn after_tick(
        &mut self,
        controller: &wheelchair_core::controller::Controller,
        tick: u64,
        keep: bool,
    ) -> Option<wheelchair_core::map::OccupancyGrid> {
        let version = controller.map_version();
        let due = version != self.version
            && self.at_tick.is_none_or(|at| tick >= at + self.every)
            && self
                .job
                .as_ref()
                .is_none_or(tokio::task::JoinHandle::is_finished);
        if !due {
            return None;
        }
        self.version = version;
        self.at_tick = Some(tick);
        let for_job = controller.map().clone();
        let grid = keep.then(|| for_job.clone());
        let (cache, tx, dropped) = (
            Arc::clone(&self.cache),
            self.tx.clone(),
            Arc::clone(&self.dropped),
        );
        self.job = Some(tokio::task::spawn_blocking(move || {
            let Ok(bytes) = serde_json::to_vec(&telemetry::map(&for_job, version)) else {
                return;
            };
            cache.send_replace(Arc::new(bytes.clone()));
            if let Err(mpsc::error::TrySendError::Full(_)) = tx.try_send((Topic::Map, bytes)) {
                dropped.fetch_add(1, Ordering::Relaxed);
            }
        }));
        grid
    }
}

/// Explore mode's search snapshot after a tick on external inputs, when `pacer` says one is
/// due (the simulator paces its own, in its `TickScene`).
fn search_snapshot_due(
    pacer: &mut SnapshotPacer,
    controller: &wheelchair_core::controller::Controller,
    now_s: f64,
) -> Option<Arc<SearchSnapshot>> {
    pacer
        .due(now_s, controller.search_phase())
        .then(|| Arc::new(controller.search_snapshot()))
}

/// The certificates' expiry as `health` reports it, now.
fn certificates_msg(certificates: &[wheelchair_link::tls::Expiry]) -> Vec<CertificateMsg> {
    let now = wheelchair_link::tls::now_unix();
    certificates
        .iter()
        .map(|c| CertificateMsg {
            file: c.file.clone(),
            subject: c.subject.clone(),
            not_after_unix: c.not_after_unix,
            days_left: (c.days_left(now) * 10.0).round() / 10.0,
            status: c.status(now).to_string(),
        })
        .collect()
}

/// Runs the loop until `stop` is set or `duration` has passed; returns the final status.
pub async fn run(parts: LoopParts) -> AgentStatus {
    let LoopParts {
        mut source,
        agent,
        publish,
        mut control,
        goals_cache,
        status,
        stop,
        duration,
        map_cache,
        mut recorder,
        sessions,
        goals_store,
        mut start_events,
        certificates,
        motor,
    } = parts;
    let config = source.tick().controller.config().clone();
    let period = Duration::from_secs_f64(config.tick_s());
    let mut interval = tokio::time::interval(period);
    interval.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut outbox = Outbox {
        tx: publish,
        dropped: 0,
    };
    let mut timing = TickTiming::new(period, agent.health_window_ticks);
    let epoch = Instant::now();
    let mut current = AgentStatus::default();
    let mut published_goals_version = None;
    let mut published_scan_stamp = f64::NEG_INFINITY;
    let mut ended = false;
    let mut previous_start: Option<tokio::time::Instant> = None;
    let is_sim = matches!(source, Source::Sim(_));
    let mut search_pacer = SnapshotPacer::new(SEARCH_SNAPSHOT_PERIOD_S);

    outbox.send_bytes(Topic::Map, map_cache.borrow().as_ref().clone());
    let mut map_publisher = MapPublisher {
        cache: map_cache,
        tx: outbox.tx.clone(),
        every: agent.map.0,
        version: source.tick().controller.map_version(),
        at_tick: None,
        job: None,
        dropped: Arc::new(AtomicU64::new(0)),
    };
    loop {
        let scheduled = interval.tick().await;
        let started = tokio::time::Instant::now();
        if stop.load(Ordering::Relaxed) || duration.is_some_and(|d| epoch.elapsed() >= d) {
            break;
        }
        timing.started(scheduled, started);
        let mut events: Vec<EventRecord> = Vec::new();
        let now_before = match &source {
            Source::Sim(sim) => sim.time_s(),
            Source::External(_) => epoch.elapsed().as_secs_f64(),
        };
        events.extend(start_events.drain(..).map(|kind| EventRecord {
            t: now_before,
            kind,
        }));

        // requests, between two ticks; the goals queryable's cache is updated before the
        // replies go, so a client that reads `goals` after its reply sees its change
        let mut replies = Vec::new();
        while let Ok(msg) = control.try_recv() {
            // sessions are the session writer's: it replies, and records the request
            if msg.kind == requests::ControlKind::Session
                && let Some(s) = &sessions
            {
                s.send(SessionLine::Request {
                    body: msg.body,
                    t: now_before,
                    reply: msg.reply,
                });
                continue;
            }
            let applied = requests::apply(&mut source.tick_mut().controller, msg.kind, &msg.body);
            if let Some(kind) = applied.event {
                events.push(EventRecord {
                    t: now_before,
                    kind,
                });
            }
            if let Some((by, body)) = requests::requester(&msg.body) {
                events.push(EventRecord {
                    t: now_before,
                    kind: EventKind::ControlRequest {
                        request: msg.kind.name().to_string(),
                        by,
                        body,
                        ok: applied.reply.ok,
                        error: applied.reply.error.clone(),
                    },
                });
            }
            replies.push((msg.reply, applied.reply));
        }
        if !replies.is_empty() {
            let controller = &source.tick().controller;
            let goals_changed = published_goals_version != Some(controller.goals().version());
            if goals_changed {
                let bytes = serde_json::to_vec(&telemetry::goals(controller)).unwrap_or_default();
                goals_cache.send_replace(Arc::new(bytes));
            }
            // a change to the goals is answered once it is on disk (off this thread)
            let replies = match (&goals_store, goals_changed) {
                (Some(store), true) => store
                    .send(SaveJob {
                        goals: controller.goals().goals().to_vec(),
                        replies,
                    })
                    .map_or_else(|job| job.replies, |()| Vec::new()),
                _ => replies,
            };
            for (to, reply) in replies {
                let _ = to.send(reply);
            }
        }

        // the tick
        let mut search_snapshot = None;
        let t = match &mut source {
            Source::Sim(sim) => {
                let out = sim.step();
                // the simulator records the map it builds itself
                let _ =
                    map_publisher.after_tick(&sim.controller().controller, out.record.tick, false);
                search_snapshot.clone_from(&out.scene.search);
                current.contact_ticks += u64::from(out.record.collision);
                current.min_clearance_m = current.min_clearance_m.min(out.record.clearance_m);
                let t = out.record.t;
                hand_over(
                    &mut recorder,
                    sessions.as_ref(),
                    Arc::new((out.record, out.scene)),
                );
                for e in out.events {
                    let is_end =
                        matches!(e.kind, EventKind::End { .. } | EventKind::Success { .. });
                    if matches!(e.kind, EventKind::Collision { .. }) {
                        current.collisions += 1;
                    }
                    if !(is_end && ended) {
                        events.push(e);
                    }
                    ended |= is_end;
                }
                t
            }
            Source::External(tick) => {
                let now_s = epoch.elapsed().as_secs_f64();
                let odometry = tick.inputs.odometry(agent.odometry_timeout_s);
                let (pose, velocity) =
                    odometry.unwrap_or((Pose::new(f64::NAN, f64::NAN, f64::NAN), Twist::ZERO));
                let scan = match odometry {
                    Some((pose, _)) => {
                        let mount = tick.controller.config().laser.mount;
                        tick.inputs.new_scan(now_s, &pose, &mount)
                    }
                    None => None,
                };
                let inputs = Inputs {
                    now_s,
                    joystick: None,
                    scan,
                    pose,
                    velocity,
                };
                tick.plan(now_s);
                let out = tick.step(&inputs);
                let keep = recorder.is_some() || sessions.is_some();
                let built_map = map_publisher.after_tick(&tick.controller, out.tick, keep);
                search_snapshot = search_snapshot_due(&mut search_pacer, &tick.controller, now_s);
                events.extend(out.events.iter().map(|e| EventRecord {
                    t: now_s,
                    kind: event_kind(e),
                }));
                if recorder.is_some() || sessions.is_some() {
                    let record = tick_record(now_s, &inputs.pose, inputs.velocity, &out);
                    let goals_changed = out
                        .events
                        .iter()
                        .any(|e| matches!(e, ControllerEvent::GoalsChanged { .. }));
                    let scene = TickScene {
                        simulated: out.emergency.simulated,
                        scan: inputs.scan,
                        pedestrians: Vec::new(),
                        goals: goals_changed.then(|| tick.controller.goals().goals().to_vec()),
                        built_map,
                        search: search_snapshot.clone(),
                    };
                    hand_over(&mut recorder, sessions.as_ref(), Arc::new((record, scene)));
                }
                now_s
            }
        };

        // telemetry
        let tick = source.tick();
        if let Some(last) = &tick.last {
            let out = &last.outputs;
            let n = out.tick;
            // the motor command first (the robot's drive, then `cmd/safe`): nothing else of
            // this tick queues ahead of it
            if let Some(motor) = &motor {
                motor.send_replace(MotorCommand {
                    tick: n,
                    cmd: out.cmd_safe,
                    is_final: false,
                });
            }
            if agent.commands.is_due(n) {
                let j = last.joystick;
                outbox.send(Topic::CmdSafe, &telemetry::command(t, n, out.cmd_safe, j));
                outbox.send(Topic::CmdUser, &telemetry::command(t, n, out.cmd_user, j));
                outbox.send(
                    Topic::CmdAssisted,
                    &telemetry::command(t, n, out.cmd_assisted, j),
                );
            }
            if agent.state.is_due(n) {
                let msg = telemetry::state(t, &last.inputs.pose, last.inputs.velocity, out);
                outbox.send(Topic::State, &msg);
            }
            if agent.belief.is_due(n) {
                outbox.send(Topic::Belief, &telemetry::belief(t, out));
            }
            // the whole path is read down the field here, at the path's rate only (a
            // descent and its smoothing: p99 0.1 ms on the demo office, tests/it/planned_path.rs)
            if agent.path.is_due(n) {
                let planned = tick.controller.planned_path(&last.inputs.pose);
                let msg = telemetry::path(t, n, &out.mode, planned.as_ref(), agent.path_points);
                outbox.send(Topic::Path, &msg);
                // the same path, moved to the Rerun recorders' threads
                let line = |path| Box::new(PathLine { t, tick: n, path });
                match (&mut recorder, sessions.as_ref().filter(|s| s.rrd)) {
                    (Some(r), Some(s)) => {
                        s.send(SessionLine::Path(line(planned.clone())));
                        r.send(Line::Path(line(planned)));
                    }
                    (Some(r), None) => r.send(Line::Path(line(planned))),
                    (None, Some(s)) => s.send(SessionLine::Path(line(planned))),
                    (None, None) => {}
                }
            }
            if let Some(snapshot) = &search_snapshot {
                outbox.send(Topic::Search, &telemetry::search(t, n, snapshot));
            }
            if agent.footprints.is_due(n) {
                let msg = telemetry::footprints(t, &tick.controller, out, agent.footprint_poses);
                outbox.send(Topic::Footprints, &msg);
            }
            if agent.scan.is_due(n)
                && let Some(scan) = &tick.last_scan
                && scan.stamp_s > published_scan_stamp
            {
                published_scan_stamp = scan.stamp_s;
                outbox.send(Topic::Scan, &telemetry::scan(scan, agent.scan_beams));
            }
            if agent.costmap.is_due(n) {
                let msg = telemetry::costmap(t, tick.controller.costmap().master());
                outbox.send(Topic::Costmap, &msg);
            }
            let version = tick.controller.goals().version();
            if published_goals_version != Some(version) || agent.goals.is_due(n) {
                let goals = telemetry::goals(&tick.controller);
                let bytes = serde_json::to_vec(&goals).unwrap_or_default();
                if published_goals_version != Some(version) {
                    goals_cache.send_replace(Arc::new(bytes.clone()));
                    published_goals_version = Some(version);
                }
                outbox.send_bytes(Topic::Goals, bytes);
            }
            if let Some(s) = &sessions {
                for e in &events {
                    s.send(SessionLine::Event(e.clone()));
                }
                // the writer's own events (already in the session's JSONL) are published too
                events.extend(s.drain_events());
                current.dropped_session_lines = s.dropped.load(Ordering::Relaxed);
            }
            for e in &events {
                outbox.send(Topic::Events, e);
            }
            if let Some(r) = &mut recorder {
                for e in events {
                    r.send(Line::Event(e));
                }
                current.dropped_recording_lines = [r.dropped_ticks, r.dropped_events];
            }
            current.tick = n;
            current.t = t;
            current.mode = out.mode.name().to_string();
            current.cmd_safe = out.cmd_safe.as_array();
            let intervention = intervention_kind(out.intervention);
            current.intervention_ticks += u64::from(intervention != InterventionKind::None);
            current.stop_ticks += u64::from(intervention == InterventionKind::Stop);
            if agent.health.is_due(n) {
                let msg = HealthMsg {
                    t,
                    tick: n,
                    rate_hz: config.control_rate_hz,
                    source: source.name().to_string(),
                    window_ticks: u32::try_from(timing.work.len()).unwrap_or(u32::MAX),
                    tick_time: timing.work.timing(),
                    period: timing.intervals.timing(),
                    overruns: timing.overruns,
                    missed_ticks: timing.missed_ticks,
                    dropped_publishes: outbox.dropped
                        + map_publisher.dropped.load(Ordering::Relaxed),
                    invalid_inputs: tick.inputs.invalid.load(Ordering::Relaxed),
                    watchdogs: WatchdogsMsg {
                        joystick: serde_name(&out.watchdogs.joystick),
                        laser: serde_name(&out.watchdogs.laser),
                        odometry: (!is_sim).then(|| {
                            if last.inputs.pose.is_finite() {
                                "fresh"
                            } else {
                                "stale"
                            }
                            .to_string()
                        }),
                    },
                    uptime_s: epoch.elapsed().as_secs_f64(),
                    certificates: certificates_msg(&certificates),
                    mapper: tick
                        .mapper
                        .as_ref()
                        .map(super::mapper::MapperThread::health),
                    detections: DetectionsHealthMsg {
                        used: tick.detections.used,
                        ignored: tick.detections.ignored,
                    },
                };
                outbox.send(Topic::Health, &msg);
            }
        }
        let work = started.elapsed();
        timing.finished(previous_start.map(|p| started.duration_since(p)), work);
        previous_start = Some(started);
        current.overruns = timing.overruns;
        current.missed_ticks = timing.missed_ticks;
        current.dropped_publishes = outbox.dropped;
        status.send_replace(current.clone());
    }
    // the drive stops with the loop, whatever the last tick commanded
    if let Some(motor) = &motor {
        motor.send_replace(MotorCommand::shutdown(current.tick));
    }
    if let Some(r) = recorder
        && let Err(e) = r.finish()
    {
        eprintln!("error: the Rerun recording is incomplete: {e}");
    }
    if let Some(s) = sessions
        && let Err(e) = s.finish()
    {
        eprintln!("error: the session store: {e}");
    }
    current
}
