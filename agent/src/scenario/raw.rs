//! Scenario files as written (SPEC §16): serde structs that reject unknown keys. The loader in
//! [`super`] turns them into a validated [`super::Scenario`].

use std::path::PathBuf;

use serde::Deserialize;
use wheelchair_core::map::world::WorldSpec;
use wheelchair_core::supervisor::ModeName;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub mode: ModeName,
    pub autonomous_goal: Option<String>,
    pub duration_s: f64,
    #[serde(default)]
    pub seed: u64,
    pub map: Option<RawMap>,
    pub world: Option<WorldSpec>,
    pub chair: RawChair,
    #[serde(default)]
    pub goals: Vec<RawGoal>,
    #[serde(default)]
    pub pedestrians: Vec<RawPedestrian>,
    #[serde(default)]
    pub driver: RawDriver,
    #[serde(default)]
    pub faults: Vec<RawFault>,
    #[serde(default)]
    pub requests: Vec<RawRequest>,
    pub success: Option<RawSuccess>,
    /// the Wheelchair Skills Test task and its scoring (SPEC §14; `docs/wst.md`)
    pub wst: Option<RawWst>,
    /// explore mode's object and search (SPEC §15)
    pub search: Option<RawSearch>,
    /// overrides of `config/agent.toml`, same layout (e.g. `[config.emergency]`)
    #[serde(default)]
    pub config: toml::Table,
}

/// `[search]`: where the object is, how the next pose is chosen, and the detector's
/// parameters (these are `[search]` keys of `config/agent.toml`, set here for the run).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSearch {
    /// x, y of the object in the map frame
    pub object: [f64; 2],
    #[serde(default)]
    pub strategy: wheelchair_core::search::Strategy,
    pub fov_rad: Option<f64>,
    pub range_m: Option<f64>,
    pub p_detect: Option<f64>,
    pub p_false_alarm: Option<f64>,
    pub found_threshold: Option<f64>,
    pub rate_hz: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMap {
    /// map_server YAML, relative to the scenario file
    pub yaml: Option<PathBuf>,
    /// whether the chair knows the map (default true); `false`: the simulator senses the map
    /// (or the `[world]`) but the chair starts with an empty map and builds it as it drives
    pub known: Option<bool>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawChair {
    /// x, y, theta of the axle centre
    pub start: [f64; 3],
    /// v, w
    #[serde(default)]
    pub start_velocity: [f64; 2],
    /// the odometry the controller is given drifts from the true pose (issue 14)
    pub odometry_drift: Option<RawOdometryDrift>,
}

/// `[chair] odometry_drift = { translation = 0.02, rotation = 0.01 }`: standard deviations of
/// the odometry's error after one metre travelled (m and rad; a random walk, see
/// `wheelchair_core::mapping::drift`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOdometryDrift {
    pub translation: f64,
    pub rotation: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGoal {
    pub id: String,
    pub pose: [f64; 3],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPedestrian {
    pub path: Vec<[f64; 2]>,
    pub speed_mps: f64,
    #[serde(default = "default_pedestrian_radius_m")]
    pub radius_m: f64,
    #[serde(rename = "loop", default)]
    pub looping: bool,
    /// the pedestrian stands at the first point until then
    #[serde(default)]
    pub start_s: f64,
}

fn default_pedestrian_radius_m() -> f64 {
    0.25
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawDriverKind {
    Script,
    Simulated,
    #[default]
    None,
}

/// `[driver]`: one flat table; which keys are allowed depends on `kind` (checked by the loader,
/// so the error can name the key).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDriver {
    #[serde(default)]
    pub kind: RawDriverKind,
    pub script: Option<Vec<RawScriptEntry>>,
    pub goal: Option<String>,
    pub tremor: Option<f64>,
    pub delay_s: Option<f64>,
    pub inattention: Option<f64>,
    /// a simulated user that drives backward to its goal
    pub reverse: Option<bool>,
    /// a simulated user that, after `goal`, drives to each of these in turn and back, for ever
    pub tour: Option<Vec<String>>,
    /// the chance that a simulated user first heads for another goal and changes its mind
    /// part-way, in [0, 1]
    pub change_of_mind: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScriptEntry {
    pub t: f64,
    #[serde(default)]
    pub forward: f64,
    #[serde(default)]
    pub turn: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawFaultKind {
    JoystickDropout,
    LaserDropout,
    LaserFreeze,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFault {
    pub kind: RawFaultKind,
    pub from_s: f64,
    pub to_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawRequestOp {
    Stop,
    Mode,
    AddGoal,
    MoveGoal,
    RemoveGoal,
}

/// `[[requests]]`: what a clinician or client asks for at `t` (the `ctl/*` requests).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRequest {
    pub t: f64,
    pub op: RawRequestOp,
    pub mode: Option<ModeName>,
    pub goal: Option<String>,
    pub id: Option<String>,
    pub pose: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSuccess {
    pub goal: String,
    #[serde(default = "default_position_tolerance_m")]
    pub position_tolerance_m: f64,
    #[serde(default = "default_heading_tolerance_rad")]
    pub heading_tolerance_rad: f64,
}

/// SPEC §7: a goal is reached within 0.3 m …
fn default_position_tolerance_m() -> f64 {
    0.3
}

/// … and 0.3 rad.
fn default_heading_tolerance_rad() -> f64 {
    0.3
}

/// `[wst]`: which WST task a scenario is and how a run of it is scored (docs/wst.md).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWst {
    /// the task number of the test sheet, 1–10
    pub task: u8,
    /// pass (2) needs success within this time, s
    pub pass_within_s: f64,
    /// … and at most this many emergency stops (episodes of `stop`)
    #[serde(default)]
    pub pass_max_stops: u64,
    /// … and, if given, a final clearance at most this, m (parking)
    pub pass_max_final_clearance_m: Option<f64>,
}
