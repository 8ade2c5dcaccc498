//! The Zenoh messages of SPEC §11: one JSON payload type per key under `wheelchair/<chair-id>/`.
//!
//! Units: seconds, metres, radians; poses are `[x, y, theta]` in the map frame, commands and
//! velocities `[v, w]` (m/s, rad/s). `t` is the agent's controller clock (the simulator's
//! virtual clock with `--sim`, else seconds since the agent started) and `tick` the controller's
//! tick number, so messages of one tick can be matched across keys.
//!
//! Grids (map, costmap) and scans are sent compactly: the cell bytes (or ranges in millimetres
//! as little-endian `u16`) base64-encoded, with the geometry beside them. Every type derives
//! `JsonSchema`; [`crate::json_schema`] writes the schemas committed under `schemas/json/`.
//!
//! Request bodies accept more fields than they name (SPEC §11: "more fields may be added"),
//! so an older agent ignores a newer client's extras; telemetry types are strict.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::recording::InterventionKind;

/// `input/joystick` (→ agent): the joystick axes of a remote or simulated joystick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JoystickMsg {
    /// forward deflection in [-1, 1] (SPEC §16); out-of-range values are clamped
    pub forward: f64,
    /// turn deflection in [-1, 1], positive turns left
    pub turn: f64,
    /// optional sequence number, echoed as `joystick_seq` on `cmd/*` (latency measurements)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seq: Option<u64>,
}

/// `input/odometry` (→ agent): the chair's pose in the map frame and measured velocity, from a
/// robot bridge (localisation + wheel odometry); with `--build-map`, the pose in the odometry
/// frame (wheel odometry alone: the agent's mapper places it in the map it builds). Stale
/// odometry stops the chair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct OdometryMsg {
    /// `[x, y, theta]`, map frame (odometry frame with `--build-map`)
    pub pose: [f64; 3],
    /// `[v, w]`, m/s and rad/s
    pub velocity: [f64; 2],
}

/// `input/scan` (→ agent): one planar laser scan from a robot bridge, in the sensor frame; the
/// sensor sits at `[laser] mount` on the chair at the newest odometry pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ScanInputMsg {
    /// bearing of the first beam, rad
    pub angle_min_rad: f64,
    /// angle between consecutive beams, rad
    pub angle_increment_rad: f64,
    /// beyond this a return is "no hit", m
    pub range_max_m: f64,
    /// one range per beam, m; `null` = no hit
    pub ranges_m: Vec<Option<f64>>,
}

/// `input/detection` (→ agent): one observation of a real chair's object detector (SPEC §15,
/// explore mode): whether it sees the object in its sector now. Used in explore mode only
/// (ignored, and counted in `health`, in the other modes); the detector's field of view and
/// probabilities are `[search]` of the configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DetectionMsg {
    pub detected: bool,
    /// when the detector looked, on the agent's clock (the `t` of `state`), s; omitted or
    /// `null`: when the message arrived. A stamp not newer than the previous observation's,
    /// or ahead of the agent's clock, is not used
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp_s: Option<f64>,
}

/// `state` (agent →): pose, velocity, mode, tick and time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StateMsg {
    pub t: f64,
    pub tick: u64,
    pub pose: [f64; 3],
    pub velocity: [f64; 2],
    /// `manual` | `collaborative` | `autonomous` | `stopped`
    pub mode: String,
    /// the autonomous goal (autonomous mode only)
    pub goal: Option<String>,
    pub intervention: InterventionKind,
    /// why the command was changed, in the controller's vocabulary
    pub reason: Option<String>,
    /// the joystick as the tick used it, `[forward, turn]`
    pub joystick: [f64; 2],
}

/// `cmd/user`, `cmd/assisted`, `cmd/safe` (agent →): the command at one stage of the tick.
/// `cmd/safe` is what goes to the motors: finite and within the limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandMsg {
    pub t: f64,
    pub tick: u64,
    /// `[v, w]`, m/s and rad/s
    pub cmd: [f64; 2],
    /// `seq` of the `input/joystick` message this tick used, if it carried one
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joystick_seq: Option<u64>,
    /// how long that joystick message waited in the agent for this tick, s
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joystick_wait_s: Option<f64>,
}

/// One goal's line of [`BeliefMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GoalBeliefMsg {
    pub id: String,
    /// `null` when the goal is indeterminate (cannot be reached from here)
    pub probability: Option<f64>,
    pub indeterminate: bool,
    pub reached: bool,
}

/// `belief` (agent →): per goal, the probability and flags, and the predicted goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BeliefMsg {
    pub t: f64,
    pub tick: u64,
    pub goals: Vec<GoalBeliefMsg>,
    /// the most probable reachable goal
    pub predicted_goal: Option<String>,
}

/// `footprints` (agent →, decimated): what the emergency layer simulated (SPEC §9 step 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FootprintsMsg {
    pub t: f64,
    pub tick: u64,
    /// the padded footprint polygon in the chair frame, `[x, y]` vertices
    pub footprint: Vec<[f64; 2]>,
    /// forward-simulated poses of the incoming command (at most `[telemetry] footprint_poses`)
    pub simulated: Vec<[f64; 3]>,
    /// the last pose before the first collision
    pub safe_pose: Option<[f64; 3]>,
    /// the first pose in collision
    pub collision_pose: Option<[f64; 3]>,
    /// where the incoming command would take the chair in 1 s
    pub pose_after_1s: Option<[f64; 3]>,
    pub intervention: InterventionKind,
}

/// One goal of [`GoalsMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GoalMsg {
    pub id: String,
    /// `[x, y, theta]`, map frame
    pub pose: [f64; 3],
}

/// `goals` (agent →, and queryable): the goal set, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GoalsMsg {
    /// changes with every accepted change of the set
    pub version: u64,
    pub goals: Vec<GoalMsg>,
}

/// Which path [`PathMsg`] carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PathKind {
    /// down the field of the most probable reachable goal: where prediction thinks the user
    /// is heading (every mode but autonomous)
    Predicted,
    /// down the field of the goal autonomous driving is taking the chair to
    Followed,
}

/// `path` (agent →, revision 2): the steepest-descent path the chair plans from where it is,
/// to the likeliest goal or to the goal it drives to in autonomous mode (SPEC §5). A smoothed
/// polyline, its vertices rounded to the millimetre and at most `[telemetry] path_points`
/// (evenly decimated, both ends kept). Empty `points` and a `null` goal: no path (no goal can
/// be reached, or its field is not computed yet).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PathMsg {
    pub t: f64,
    pub tick: u64,
    /// the goal the path leads to
    pub goal: Option<String>,
    pub kind: PathKind,
    /// whether the last point is the goal (false for no path)
    pub reaches_goal: bool,
    /// length of the polyline as computed (before decimation), m
    pub length_m: f64,
    /// `[x, y]` vertices in the map frame, m, from the chair's position to the goal
    pub points: Vec<[f64; 2]>,
}

/// Size, resolution and placement of a grid (row-major, row 0 at the bottom, as a
/// map_server map flipped right way up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GridGeometryMsg {
    pub width: u32,
    pub height: u32,
    pub resolution_m: f64,
    /// pose of the lower-left corner of cell (0, 0) in the map frame
    pub origin: [f64; 3],
}

/// `map` (queryable, and published at start): the occupancy map the chair drives on. A chair
/// that builds its map as it drives (`[map] known = false`, `wheelchair agent --build-map`)
/// publishes it again when it changed, at most at `telemetry.map_hz`; its size and origin
/// may change from one message to the next (the map grows), the map frame never does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MapMsg {
    /// 0 for the map the chair started with, one more for each change installed since: of
    /// two maps of one run, the larger version is the newer (an older agent omits it: 0)
    #[serde(default)]
    pub version: u64,
    pub geometry: GridGeometryMsg,
    /// `width × height` bytes, base64: 0 free … 100 occupied (nav_msgs values), 255 unknown
    pub cells_base64: String,
}

/// `costmap` (agent →, decimated): the layered costmap the controller uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CostmapMsg {
    pub t: f64,
    pub geometry: GridGeometryMsg,
    /// `width × height` bytes, base64: Nav2 costs 0 free … 252 inflated, 253 inscribed,
    /// 254 lethal, 255 unknown
    pub cells_base64: String,
}

/// `scan` (agent →, decimated): the newest scan, compact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScanMsg {
    /// when the scan was taken, controller clock
    pub t: f64,
    /// sensor pose in the map frame when the scan was taken
    pub sensor_pose: [f64; 3],
    pub angle_min_rad: f64,
    /// angle between consecutive published beams (after decimation), rad
    pub angle_increment_rad: f64,
    pub range_max_m: f64,
    /// number of published beams
    pub beams: u32,
    /// `beams` ranges as little-endian u16 millimetres, base64; 0 = no hit
    pub ranges_mm_base64: String,
}

/// Where the object search of explore mode is, in [`SearchMsg`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SearchStateMsg {
    /// explore mode, still looking
    Searching,
    /// over: the object was found (`estimate` says where)
    Found,
    /// over: nothing reachable is left to see, the object was not found
    Exhausted,
}

/// `search` (agent →, explore mode; issue 14): what the object search is doing — its belief
/// over where the object is as a heat map, the next pose the chair drives to, the poses given
/// up, and the find. Published at most once a second while the chair explores, and once more
/// when the search ends (found or exhausted); never outside explore mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SearchMsg {
    pub t: f64,
    pub tick: u64,
    /// `pomdp` | `frontier`
    pub strategy: String,
    pub state: SearchStateMsg,
    /// the heat map's grid: blocks of `block_cells × block_cells` map cells (row-major, row 0
    /// at the bottom, origin at the map's), at most 65 536 of them whatever the map's size;
    /// its last row and column may reach past the map
    pub geometry: GridGeometryMsg,
    /// map cells per block side
    pub block_cells: u32,
    /// the probability of the likeliest block (the blocks' probabilities sum to 1 over the
    /// support: free and unknown space joined to the free space)
    pub p_max: f64,
    /// `width × height` bytes, base64, one per block: `0..=254` linear in `p / p_max`
    /// (`round(254 · p / p_max)`: 254 is the likeliest block, 0 a block the search has all but
    /// ruled out), `255` for a block outside the belief's support (walls, sealed-off space)
    pub heat_base64: String,
    /// `[x, y, theta]` where the chair drives to look next, map frame; `null` while it is being
    /// chosen and once the search is over
    pub next_pose: Option<[f64; 3]>,
    /// `[x, y]` poses given up (unreachable, not reached in time, no progress, reached but not
    /// turned to, stopped short of) or already reached, oldest first, the newest 64 at most
    pub given_up: Vec<[f64; 2]>,
    pub found: bool,
    /// `[x, y]` the object's estimated position once found (the belief-weighted centre of the
    /// detector's view), map frame
    pub estimate: Option<[f64; 2]>,
    /// the belief within the view when the object was found
    pub found_belief: Option<f64>,
}

/// Percentiles of a duration over the health window, ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimingMsg {
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
}

/// Watchdog states in [`HealthMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WatchdogsMsg {
    /// `fresh` | `stale`
    pub joystick: String,
    /// `fresh` | `stale` | `lost`
    pub laser: String,
    /// `fresh` | `stale` (external inputs only; `null` on the simulator)
    pub odometry: Option<String>,
}

/// `health` (agent →): tick timing, overruns, dropped publishes, watchdog state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HealthMsg {
    pub t: f64,
    pub tick: u64,
    pub rate_hz: f64,
    /// `sim` (the built-in simulator) or `external` (inputs over Zenoh)
    pub source: String,
    /// ticks in the window the timings are taken over
    pub window_ticks: u32,
    /// work time of one tick
    pub tick_time: TimingMsg,
    /// time between the starts of consecutive ticks
    pub period: TimingMsg,
    /// ticks whose work took longer than the period, since start
    pub overruns: u64,
    /// ticks skipped because the loop was late (never queued), since start
    pub missed_ticks: u64,
    /// telemetry messages dropped because the publish queue was full, since start
    pub dropped_publishes: u64,
    /// input messages that could not be parsed, since start
    pub invalid_inputs: u64,
    pub watchdogs: WatchdogsMsg,
    pub uptime_s: f64,
    /// the TLS certificates of the agent's Zenoh configuration (CA, its own), so that an
    /// expiry is seen before it bites; empty without TLS
    #[serde(default)]
    pub certificates: Vec<CertificateMsg>,
    /// the mapper's thread of an agent that builds its map on external inputs
    /// (`--build-map`); absent otherwise
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mapper: Option<MapperHealthMsg>,
    /// `input/detection` messages since start
    #[serde(default)]
    pub detections: DetectionsHealthMsg,
}

/// The mapper's thread in [`HealthMsg`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MapperHealthMsg {
    /// scans inserted into the map, since start
    pub scans: u64,
    /// scans the mapper never saw because a newer one replaced them while it was busy
    pub skipped_scans: u64,
    /// the mapper's time per scan (match and insert) over the last scans of the health window
    pub scan_time: TimingMsg,
}

/// `input/detection` in [`HealthMsg`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DetectionsHealthMsg {
    /// observations given to the search (explore mode)
    pub used: u64,
    /// observations ignored: not in explore mode, or a stamp not newer than the last one
    pub ignored: u64,
}

/// One certificate's expiry in [`HealthMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CertificateMsg {
    /// the file it was read from
    pub file: String,
    /// its subject's common name
    pub subject: String,
    /// end of validity, Unix time, s
    pub not_after_unix: i64,
    /// days until then (negative once expired), one decimal
    pub days_left: f64,
    /// `ok` | `expiring` (under 30 days) | `expired`
    pub status: String,
}

/// What `ctl/goals` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum GoalOp {
    Add,
    Move,
    Remove,
}

/// `ctl/goals` request body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct GoalRequest {
    pub op: GoalOp,
    pub id: String,
    /// `[x, y, theta]`, map frame; required for `add` and `move`
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<[f64; 3]>,
}

/// A mode a client may choose: the one vocabulary of the modes, shared by the core's
/// supervisor, the scenario files (`mode = "…"`) and `ctl/mode` requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModeName {
    #[default]
    Manual,
    Collaborative,
    Autonomous,
    /// the chair searches for an object (SPEC §15): it drives itself to where its detector
    /// should look next, and stops when the object is found
    Explore,
}

impl ModeName {
    /// The name as written in files and requests.
    pub fn as_str(self) -> &'static str {
        match self {
            ModeName::Manual => "manual",
            ModeName::Collaborative => "collaborative",
            ModeName::Autonomous => "autonomous",
            ModeName::Explore => "explore",
        }
    }
}

/// `ctl/mode` request body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ModeRequestMsg {
    pub mode: ModeName,
    /// autonomous only: the goal to drive to; default the most probable goal
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<String>,
}

/// `ctl/stop` request body: `{}`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct StopRequest {}

/// The reply to every `ctl/*` request: `{"ok": true, ...new state...}` or
/// `{"ok": false, "error": "what was wrong"}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlReply {
    pub ok: bool,
    /// what was wrong (refused requests only)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// the mode after the request (accepted requests)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// the autonomous goal after the request, if any
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<String>,
    /// the goal set after the request (accepted requests)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goals: Option<GoalsMsg>,
    /// `ctl/session`: the session the request started, ended or changed (accepted requests)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session: Option<Box<crate::sessions::SessionMeta>>,
}

impl ControlReply {
    pub fn refused(error: impl Into<String>) -> Self {
        Self {
            ok: false,
            error: Some(error.into()),
            mode: None,
            goal: None,
            goals: None,
            session: None,
        }
    }
}
