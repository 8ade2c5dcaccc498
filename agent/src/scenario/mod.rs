//! Scenario files (SPEC §16): parsed in two steps (STYLE 10), raw serde structs in [`raw`] that
//! reject unknown keys, then a validated [`Scenario`] that the simulator uses. Every error names
//! the file, the full dotted key (`pedestrians[1].speed_mps`) and the problem.
//!
//! Conventions: distances in metres, angles in radians, times in seconds; paths relative to the
//! scenario file; joystick axes `forward`, `turn` in [−1, 1], `turn > 0` turns left.
//!
//! What parses but is not supported yet (autonomous mode without goals) is
//! refused in one place, [`support::ensure_supported`].

pub mod raw;
pub mod support;

use std::path::{Path, PathBuf};

use nalgebra::Point2;
use thiserror::Error;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::world::{WorldError, WorldSpec};
use wheelchair_core::mapping::DriftRates;
use wheelchair_core::sensing::joystick::Joystick;

use crate::config_file::{self, ConfigFileError};
use raw::{RawDriverKind, RawFaultKind, RawRequestOp, RawScenario};

/// A scenario that cannot be used; always names the file.
#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not valid TOML: {message}", file.display())]
    Syntax { file: PathBuf, message: String },
    #[error("{}: `{key}`: {message}", file.display())]
    Invalid {
        file: PathBuf,
        key: String,
        message: String,
    },
    /// an error in the `[config]` overrides
    #[error(transparent)]
    Config(#[from] ConfigFileError),
}

/// Who drives: the mode names of the core and the wire (`manual | collaborative | autonomous`).
pub use wheelchair_core::supervisor::ModeName as Mode;

/// Where the map comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum MapSource {
    /// a map_server YAML, resolved against the scenario file's folder
    Yaml(PathBuf),
    /// a world of shapes (already checked: it rasterises)
    World(WorldSpec),
}

/// Whether the chair knows the map (`[map] known`, default true).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKnowledge {
    /// the controller is given the map the simulator senses
    Known,
    /// `known = false`: the controller starts with an empty map and builds it from the scans
    /// (`wheelchair_core::mapping`); the simulator still senses the true map
    Unknown,
}

/// `[chair]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChairStart {
    pub pose: Pose,
    pub velocity: Twist,
    /// `odometry_drift`: the controller is given a drifting odometry pose instead of the true
    /// one (`None`: the true pose)
    pub odometry_drift: Option<DriftRates>,
}

/// `[[goals]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    pub id: String,
    pub pose: Pose,
}

/// `[[pedestrians]]`: a disc walking along a polyline (see `sim::pedestrians` for the motion).
#[derive(Debug, Clone, PartialEq)]
pub struct PedestrianSpec {
    /// at least one point; one point = standing still
    pub path: Vec<Point2<f64>>,
    pub speed_mps: f64,
    pub radius_m: f64,
    /// `true`: walk back to the first point and go round again; `false`: stop at the last point
    pub looping: bool,
    /// stands at the first point until this time
    pub start_s: f64,
}

/// One step of a scripted joystick: the axes hold from `t_s` until the next entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptEntry {
    pub t_s: f64,
    pub axes: Joystick,
}

/// `[driver] kind = "simulated"`: the user model of `sim::user`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedDriverSpec {
    pub goal: String,
    /// amplitude of the band-limited noise on the axes, in [0, 1]
    pub tremor: f64,
    /// reaction delay, s
    pub delay_s: f64,
    /// share of the time spent on the secondary task, in [0, 1]
    pub inattention: f64,
    /// the user drives backward to the goal (the WST reverse tasks)
    pub reverse: bool,
    /// after reaching `goal`, the user pauses and drives on to each of these in turn, then back
    /// to `goal`, for ever (a chair that keeps moving for a live demo); empty: stays at `goal`
    pub tour: Vec<String>,
    /// the chance, in [0, 1], that the user first heads for another of the scenario's goals
    /// and changes its mind for `goal` part-way (drawn from the run's seed; `sim::user::mind`)
    pub change_of_mind: f64,
}

/// `[driver]`: who holds the joystick.
#[derive(Debug, Clone, PartialEq)]
pub enum DriverSpec {
    /// piecewise-constant axes; centred before the first entry
    Script(Vec<ScriptEntry>),
    Simulated(SimulatedDriverSpec),
    /// nobody: the stick stays centred
    None,
}

/// The faults a scenario can inject (SPEC §10 fail-safe tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// no joystick samples are delivered
    JoystickDropout,
    /// no scans are delivered
    LaserDropout,
    /// the last scan before the fault is delivered again every laser period, old stamp and all
    LaserFreeze,
}

impl FaultKind {
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::JoystickDropout => "joystick_dropout",
            FaultKind::LaserDropout => "laser_dropout",
            FaultKind::LaserFreeze => "laser_freeze",
        }
    }
}

/// `[[faults]]`: active during `[from_s, to_s)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub from_s: f64,
    pub to_s: f64,
}

impl Fault {
    pub fn is_active(&self, t_s: f64) -> bool {
        self.from_s <= t_s && t_s < self.to_s
    }
}

/// What a timed request asks for (the scenario's stand-in for the `ctl/*` requests).
#[derive(Debug, Clone, PartialEq)]
pub enum RequestAction {
    Stop,
    Mode { mode: Mode, goal: Option<String> },
    AddGoal { id: String, pose: Pose },
    MoveGoal { id: String, pose: Pose },
    RemoveGoal { id: String },
}

/// `[[requests]]`: `action` is asked for at the first tick at or after `t_s`. A request the
/// controller refuses is recorded as a `request_rejected` event, as on the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub t_s: f64,
    pub action: RequestAction,
}

/// `[search]`: the object explore mode looks for, and how it chooses where to look.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSpec {
    pub object: nalgebra::Point2<f64>,
    pub strategy: wheelchair_core::search::Strategy,
}

/// `[success]`: the run succeeds when the chair is within both tolerances of the goal's pose.
#[derive(Debug, Clone, PartialEq)]
pub struct SuccessSpec {
    pub goal: String,
    pub pose: Pose,
    pub position_tolerance_m: f64,
    pub heading_tolerance_rad: f64,
}

/// `[wst]`: the Wheelchair Skills Test task a scenario stands for and its scoring rule
/// (`docs/wst.md`): **fail (0)** when the run did not succeed or touched anything; **pass (2)**
/// when it succeeded within `pass_within_s`, with at most `pass_max_stops` emergency stops and,
/// if set, a final clearance of at most `pass_max_final_clearance_m`; **pass with difficulty
/// (1)** otherwise (succeeded, safely, but slowly, with more stops or too far from the wall).
#[derive(Debug, Clone, PartialEq)]
pub struct WstSpec {
    /// 1–10, the test sheet's number
    pub task: u8,
    pub pass_within_s: f64,
    pub pass_max_stops: u64,
    pub pass_max_final_clearance_m: Option<f64>,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// the file it came from (for error messages)
    pub file: PathBuf,
    pub name: String,
    pub description: String,
    pub mode: Mode,
    /// the goal autonomous mode drives to: the key, else the first goal, else none
    pub autonomous_goal: Option<String>,
    pub duration_s: f64,
    pub seed: u64,
    pub map: MapSource,
    /// `[map] known`
    pub map_knowledge: MapKnowledge,
    pub chair: ChairStart,
    pub goals: Vec<Goal>,
    pub pedestrians: Vec<PedestrianSpec>,
    pub driver: DriverSpec,
    pub faults: Vec<Fault>,
    /// in time order
    pub requests: Vec<Request>,
    pub success: Option<SuccessSpec>,
    /// `[wst]`, for the WST battery
    pub wst: Option<WstSpec>,
    /// `[search]`: explore mode's object and strategy (the detector keys are in
    /// `config_overrides`, under `search`)
    pub search: Option<SearchSpec>,
    /// `[config]`: overrides of the agent configuration (keys already checked)
    pub config_overrides: toml::Table,
}

impl Scenario {
    /// Reads, validates and checks support for a scenario file.
    pub fn load(file: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(file).map_err(|source| ScenarioError::Io {
            file: file.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, file)
    }

    /// Parses, validates and checks support for scenario text; `file` names it in errors and
    /// anchors relative paths.
    pub fn from_toml(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let scenario = Self::parse(text, file)?;
        support::ensure_supported(&scenario)?;
        Ok(scenario)
    }

    /// Parses and validates scenario text *without* [`support::ensure_supported`]: every key
    /// is checked, including those of features not built yet.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let table = text
            .parse::<toml::Table>()
            .map_err(|e| ScenarioError::Syntax {
                file: file.to_path_buf(),
                message: e.to_string().trim_end().to_string(),
            })?;
        let raw: RawScenario = serde_path_to_error::deserialize(table).map_err(|e| {
            let path = e.path().to_string();
            ScenarioError::Invalid {
                file: file.to_path_buf(),
                key: if path == "." {
                    "(top level)".into()
                } else {
                    path
                },
                message: e.into_inner().to_string().trim_end().to_string(),
            }
        })?;
        validate(raw, file)
    }

    /// An error about one of this scenario's keys.
    pub fn invalid(&self, key: impl Into<String>, message: impl Into<String>) -> ScenarioError {
        invalid(&self.file, key, message)
    }

    pub fn goal(&self, id: &str) -> Option<&Goal> {
        self.goals.iter().find(|g| g.id == id)
    }
}

fn invalid(file: &Path, key: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        message: message.into(),
    }
}

/// Checks of single values; each returns the error message.
fn finite(values: &[f64]) -> Result<(), String> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(format!("must be finite numbers, got {values:?}"))
    }
}

fn at_least(value: f64, lo: f64, unit: &str) -> Result<(), String> {
    if value.is_finite() && value >= lo {
        Ok(())
    } else {
        Err(format!("must be ≥ {lo} {unit}, got {value}"))
    }
}

fn positive(value: f64, unit: &str) -> Result<(), String> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(format!("must be > 0 {unit}, got {value}"))
    }
}

fn unit_interval(value: f64) -> Result<(), String> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(format!("must be in [0, 1], got {value}"))
    }
}

fn axis(value: f64) -> Result<(), String> {
    if (-1.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(format!("must be in [-1, 1], got {value}"))
    }
}

fn validate(mut raw: RawScenario, file: &Path) -> Result<Scenario, ScenarioError> {
    let err = |key: String, message: String| invalid(file, key, message);
    let check = |key: &str, result: Result<(), String>| result.map_err(|m| err(key.into(), m));

    if raw.name.trim().is_empty() {
        return Err(err("name".into(), "must not be empty".into()));
    }
    check("duration_s", positive(raw.duration_s, "s"))?;

    let map_known = raw.map.as_ref().and_then(|m| m.known).unwrap_or(true);
    // `[map] known = false` beside a `[world]`: the world is sensed, the chair does not know it
    let yaml = raw.map.and_then(|m| m.yaml);
    let map = match (yaml, raw.world) {
        (Some(yaml), None) => {
            let folder = file.parent().unwrap_or_else(|| Path::new(""));
            MapSource::Yaml(folder.join(yaml))
        }
        (None, None) if !map_known => {
            return Err(err(
                "map.known".into(),
                "`known = false` needs a world to sense: give `[map] yaml = ...` or a `[world]`"
                    .into(),
            ));
        }
        (None, Some(world)) => {
            world
                .shapes()
                .and_then(|_| world.geometry())
                .map_err(|e| match e {
                    WorldError::Invalid { key, message } => err(format!("world.{key}"), message),
                })?;
            MapSource::World(world)
        }
        (Some(_), Some(_)) => {
            return Err(err(
                "map".into(),
                "give either `[map] yaml` or `[world]`, not both".into(),
            ));
        }
        (None, None) => {
            return Err(err(
                "map".into(),
                "missing: give `[map] yaml = ...` or a `[world]`".into(),
            ));
        }
    };

    check("chair.start", finite(&raw.chair.start))?;
    check("chair.start_velocity", finite(&raw.chair.start_velocity))?;
    let [x, y, theta] = raw.chair.start;
    let [v, w] = raw.chair.start_velocity;
    let odometry_drift = match raw.chair.odometry_drift {
        None => None,
        Some(d) => {
            let rate = |value: f64, unit: &str| {
                if value.is_finite() && (0.0..=1.0).contains(&value) {
                    Ok(())
                } else {
                    Err(format!("must be in [0, 1] {unit} per √m, got {value}"))
                }
            };
            check("chair.odometry_drift.translation", rate(d.translation, "m"))?;
            check("chair.odometry_drift.rotation", rate(d.rotation, "rad"))?;
            Some(DriftRates {
                translation: d.translation,
                rotation: d.rotation,
            })
        }
    };
    let chair = ChairStart {
        pose: Pose::new(x, y, theta),
        velocity: Twist::new(v, w),
        odometry_drift,
    };

    let mut goals: Vec<Goal> = Vec::with_capacity(raw.goals.len());
    for (i, g) in raw.goals.iter().enumerate() {
        if g.id.trim().is_empty() {
            return Err(err(format!("goals[{i}].id"), "must not be empty".into()));
        }
        if goals.iter().any(|other| other.id == g.id) {
            return Err(err(
                format!("goals[{i}].id"),
                format!("`{}` is used by an earlier goal", g.id),
            ));
        }
        check(&format!("goals[{i}].pose"), finite(&g.pose))?;
        goals.push(Goal {
            id: g.id.clone(),
            pose: Pose::new(g.pose[0], g.pose[1], g.pose[2]),
        });
    }
    let goal_exists = |key: &str, id: &str| {
        if goals.iter().any(|g| g.id == id) {
            Ok(())
        } else {
            Err(err(
                key.into(),
                format!("no goal has the id `{id}` (see [[goals]])"),
            ))
        }
    };

    let autonomous_goal = match raw.autonomous_goal {
        Some(id) => {
            goal_exists("autonomous_goal", &id)?;
            Some(id)
        }
        None => goals.first().map(|g| g.id.clone()),
    };

    let mut pedestrians = Vec::with_capacity(raw.pedestrians.len());
    for (i, p) in raw.pedestrians.iter().enumerate() {
        if p.path.is_empty() {
            return Err(err(
                format!("pedestrians[{i}].path"),
                "needs at least one point".into(),
            ));
        }
        for (j, point) in p.path.iter().enumerate() {
            check(&format!("pedestrians[{i}].path[{j}]"), finite(point))?;
        }
        check(
            &format!("pedestrians[{i}].speed_mps"),
            at_least(p.speed_mps, 0.0, "m/s"),
        )?;
        check(
            &format!("pedestrians[{i}].radius_m"),
            positive(p.radius_m, "m"),
        )?;
        check(
            &format!("pedestrians[{i}].start_s"),
            at_least(p.start_s, 0.0, "s"),
        )?;
        pedestrians.push(PedestrianSpec {
            path: p.path.iter().map(|q| Point2::new(q[0], q[1])).collect(),
            speed_mps: p.speed_mps,
            radius_m: p.radius_m,
            looping: p.looping,
            start_s: p.start_s,
        });
    }

    let d = &raw.driver;
    let refuse = |key: &str, kind: &str| {
        Err(err(
            format!("driver.{key}"),
            format!("not a key of driver kind `{kind}`"),
        ))
    };
    let driver = match d.kind {
        RawDriverKind::Script => {
            for (key, present) in [
                ("goal", d.goal.is_some()),
                ("tremor", d.tremor.is_some()),
                ("delay_s", d.delay_s.is_some()),
                ("inattention", d.inattention.is_some()),
                ("reverse", d.reverse.is_some()),
                ("tour", d.tour.is_some()),
                ("change_of_mind", d.change_of_mind.is_some()),
            ] {
                if present {
                    return refuse(key, "script");
                }
            }
            let Some(script) = &d.script else {
                return Err(err(
                    "driver.script".into(),
                    "missing: a script driver needs `script = [{ t, forward, turn }, ...]`".into(),
                ));
            };
            let mut entries = Vec::with_capacity(script.len());
            let mut previous_t = f64::NEG_INFINITY;
            for (i, e) in script.iter().enumerate() {
                let key = |k: &str| format!("driver.script[{i}].{k}");
                check(&key("t"), at_least(e.t, 0.0, "s"))?;
                if e.t <= previous_t {
                    return Err(err(
                        key("t"),
                        format!("must be after the previous entry's t = {previous_t}"),
                    ));
                }
                previous_t = e.t;
                check(&key("forward"), axis(e.forward))?;
                check(&key("turn"), axis(e.turn))?;
                entries.push(ScriptEntry {
                    t_s: e.t,
                    axes: Joystick::new(e.forward, e.turn),
                });
            }
            DriverSpec::Script(entries)
        }
        RawDriverKind::Simulated => {
            if d.script.is_some() {
                return refuse("script", "simulated");
            }
            let goal = match &d.goal {
                Some(id) => {
                    goal_exists("driver.goal", id)?;
                    id.clone()
                }
                None => match goals.first() {
                    Some(g) => g.id.clone(),
                    None => {
                        return Err(err(
                            "driver.goal".into(),
                            "a simulated driver needs a goal, and the scenario has none".into(),
                        ));
                    }
                },
            };
            let tremor = d.tremor.unwrap_or(0.0);
            check("driver.tremor", unit_interval(tremor))?;
            let delay_s = d.delay_s.unwrap_or(0.0);
            check("driver.delay_s", at_least(delay_s, 0.0, "s"))?;
            let inattention = d.inattention.unwrap_or(0.0);
            check("driver.inattention", unit_interval(inattention))?;
            let tour = d.tour.clone().unwrap_or_default();
            for (i, id) in tour.iter().enumerate() {
                goal_exists(&format!("driver.tour[{i}]"), id)?;
            }
            let change_of_mind = d.change_of_mind.unwrap_or(0.0);
            check("driver.change_of_mind", unit_interval(change_of_mind))?;
            DriverSpec::Simulated(SimulatedDriverSpec {
                goal,
                tremor,
                delay_s,
                inattention,
                reverse: d.reverse.unwrap_or(false),
                tour,
                change_of_mind,
            })
        }
        RawDriverKind::None => {
            for (key, present) in [
                ("script", d.script.is_some()),
                ("goal", d.goal.is_some()),
                ("tremor", d.tremor.is_some()),
                ("delay_s", d.delay_s.is_some()),
                ("inattention", d.inattention.is_some()),
                ("reverse", d.reverse.is_some()),
                ("tour", d.tour.is_some()),
                ("change_of_mind", d.change_of_mind.is_some()),
            ] {
                if present {
                    return refuse(key, "none");
                }
            }
            DriverSpec::None
        }
    };

    let mut faults = Vec::with_capacity(raw.faults.len());
    for (i, f) in raw.faults.iter().enumerate() {
        check(&format!("faults[{i}].from_s"), at_least(f.from_s, 0.0, "s"))?;
        if !(f.to_s.is_finite() && f.to_s > f.from_s) {
            return Err(err(
                format!("faults[{i}].to_s"),
                format!("must be after from_s = {}, got {}", f.from_s, f.to_s),
            ));
        }
        faults.push(Fault {
            kind: match f.kind {
                RawFaultKind::JoystickDropout => FaultKind::JoystickDropout,
                RawFaultKind::LaserDropout => FaultKind::LaserDropout,
                RawFaultKind::LaserFreeze => FaultKind::LaserFreeze,
            },
            from_s: f.from_s,
            to_s: f.to_s,
        });
    }

    let mut requests = Vec::with_capacity(raw.requests.len());
    for (i, r) in raw.requests.iter().enumerate() {
        check(&format!("requests[{i}].t"), at_least(r.t, 0.0, "s"))?;
        let key = |k: &str| format!("requests[{i}].{k}");
        let needs = |k: &str, present: bool| -> Result<(), ScenarioError> {
            if present {
                Ok(())
            } else {
                Err(err(
                    key(k),
                    format!("`op = \"{}\"` needs `{k}`", op_name(r.op)),
                ))
            }
        };
        let unused = |k: &str, present: bool| -> Result<(), ScenarioError> {
            if present {
                Err(err(
                    key(k),
                    format!("not used by `op = \"{}\"`", op_name(r.op)),
                ))
            } else {
                Ok(())
            }
        };
        let pose = r.pose.map(|p| Pose::new(p[0], p[1], p[2]));
        let action = match r.op {
            RawRequestOp::Stop => {
                for (k, present) in [
                    ("mode", r.mode.is_some()),
                    ("goal", r.goal.is_some()),
                    ("id", r.id.is_some()),
                    ("pose", r.pose.is_some()),
                ] {
                    unused(k, present)?;
                }
                RequestAction::Stop
            }
            RawRequestOp::Mode => {
                needs("mode", r.mode.is_some())?;
                unused("id", r.id.is_some())?;
                unused("pose", r.pose.is_some())?;
                let mode = r.mode.unwrap_or_default();
                if mode != Mode::Autonomous {
                    unused("goal", r.goal.is_some())?;
                }
                RequestAction::Mode {
                    mode,
                    goal: r.goal.clone(),
                }
            }
            RawRequestOp::AddGoal | RawRequestOp::MoveGoal => {
                needs("id", r.id.is_some())?;
                needs("pose", r.pose.is_some())?;
                unused("mode", r.mode.is_some())?;
                unused("goal", r.goal.is_some())?;
                let (id, pose) = (r.id.clone().unwrap_or_default(), pose.unwrap_or_default());
                if r.op == RawRequestOp::AddGoal {
                    RequestAction::AddGoal { id, pose }
                } else {
                    RequestAction::MoveGoal { id, pose }
                }
            }
            RawRequestOp::RemoveGoal => {
                needs("id", r.id.is_some())?;
                for (k, present) in [
                    ("mode", r.mode.is_some()),
                    ("goal", r.goal.is_some()),
                    ("pose", r.pose.is_some()),
                ] {
                    unused(k, present)?;
                }
                RequestAction::RemoveGoal {
                    id: r.id.clone().unwrap_or_default(),
                }
            }
        };
        requests.push(Request { t_s: r.t, action });
    }
    requests.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));

    let success = match &raw.success {
        None => None,
        Some(s) => {
            let Some(goal) = goals.iter().find(|g| g.id == s.goal) else {
                return Err(err(
                    "success.goal".into(),
                    format!("no goal has the id `{}` (see [[goals]])", s.goal),
                ));
            };
            check(
                "success.position_tolerance_m",
                positive(s.position_tolerance_m, "m"),
            )?;
            check(
                "success.heading_tolerance_rad",
                positive(s.heading_tolerance_rad, "rad"),
            )?;
            Some(SuccessSpec {
                goal: s.goal.clone(),
                pose: goal.pose,
                position_tolerance_m: s.position_tolerance_m,
                heading_tolerance_rad: s.heading_tolerance_rad,
            })
        }
    };

    let wst = match &raw.wst {
        None => None,
        Some(w) => {
            if !(1..=10).contains(&w.task) {
                return Err(err(
                    "wst.task".into(),
                    format!("must be a task of the test sheet, 1–10, got {}", w.task),
                ));
            }
            check("wst.pass_within_s", positive(w.pass_within_s, "s"))?;
            if let Some(c) = w.pass_max_final_clearance_m {
                check("wst.pass_max_final_clearance_m", positive(c, "m"))?;
            }
            if success.is_none() {
                return Err(err(
                    "wst".into(),
                    "a WST task needs a `[success]` criterion to score".into(),
                ));
            }
            Some(WstSpec {
                task: w.task,
                pass_within_s: w.pass_within_s,
                pass_max_stops: w.pass_max_stops,
                pass_max_final_clearance_m: w.pass_max_final_clearance_m,
            })
        }
    };

    let search = match raw.search.clone() {
        None => None,
        Some(s) => {
            check("search.object", finite(&s.object))?;
            let s = &s;
            let detector_keys = [
                ("fov_rad", s.fov_rad),
                ("range_m", s.range_m),
                ("p_detect", s.p_detect),
                ("p_false_alarm", s.p_false_alarm),
                ("found_threshold", s.found_threshold),
                ("rate_hz", s.rate_hz),
            ];
            let table = raw
                .config
                .entry("search")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let toml::Value::Table(t) = table {
                for (k, v) in detector_keys {
                    if let Some(v) = v {
                        if t.contains_key(k) {
                            return Err(err(
                                format!("search.{k}"),
                                format!("also set as `config.search.{k}`: set it once"),
                            ));
                        }
                        t.insert(k.into(), toml::Value::Float(v));
                    }
                }
            }
            Some(SearchSpec {
                object: nalgebra::Point2::new(s.object[0], s.object[1]),
                strategy: s.strategy,
            })
        }
    };

    // The overrides must be keys of the agent configuration with the right types.
    if !raw.config.is_empty() {
        config_file::raw_from_table(raw.config.clone(), file, "config.")?;
    }

    Ok(Scenario {
        file: file.to_path_buf(),
        name: raw.name,
        description: raw.description,
        mode: raw.mode,
        autonomous_goal,
        duration_s: raw.duration_s,
        seed: raw.seed,
        map,
        map_knowledge: if map_known {
            MapKnowledge::Known
        } else {
            MapKnowledge::Unknown
        },
        chair,
        goals,
        pedestrians,
        driver,
        faults,
        requests,
        success,
        wst,
        search,
        config_overrides: raw.config,
    })
}

fn op_name(op: RawRequestOp) -> &'static str {
    match op {
        RawRequestOp::Stop => "stop",
        RawRequestOp::Mode => "mode",
        RawRequestOp::AddGoal => "add_goal",
        RawRequestOp::MoveGoal => "move_goal",
        RawRequestOp::RemoveGoal => "remove_goal",
    }
}

#[cfg(test)]
mod tests;
