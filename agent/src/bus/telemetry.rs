//! What one tick publishes: the core's [`Outputs`] (and the map, costmap, scan and goals) in the
//! wire types of `wheelchair_schemas::bus`. Pure conversions, no Zenoh, so they are tested
//! without a network.

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use wheelchair_core::controller::{Controller, Outputs, PlannedPath};
use wheelchair_core::costmap::Costmap;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::{GridGeometry, OccupancyGrid};
use wheelchair_core::search::SearchSnapshot;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_core::supervisor::Mode;
use wheelchair_schemas::bus::{
    BeliefMsg, CommandMsg, CostmapMsg, FootprintsMsg, GoalBeliefMsg, GoalMsg, GoalsMsg,
    GridGeometryMsg, MapMsg, PathKind, PathMsg, ScanMsg, SearchMsg, SearchStateMsg, StateMsg,
};
use wheelchair_schemas::keys::suffix;

pub use crate::record::events::pose_array;
use crate::record::events::{intervention_kind, serde_name};

/// The telemetry topics the agent publishes, one Zenoh publisher each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    State,
    CmdUser,
    CmdAssisted,
    CmdSafe,
    Belief,
    Footprints,
    Goals,
    Scan,
    Map,
    Costmap,
    Events,
    Health,
    Path,
    Search,
}

impl Topic {
    pub const ALL: [Topic; 14] = [
        Topic::State,
        Topic::CmdUser,
        Topic::CmdAssisted,
        Topic::CmdSafe,
        Topic::Belief,
        Topic::Footprints,
        Topic::Goals,
        Topic::Scan,
        Topic::Map,
        Topic::Costmap,
        Topic::Events,
        Topic::Health,
        Topic::Path,
        Topic::Search,
    ];

    /// The commands, sent unbatched on a higher-priority lane (`cmd/safe` is what the motors
    /// get; a remote view of it should not queue behind a costmap).
    pub fn is_urgent(self) -> bool {
        matches!(self, Topic::CmdUser | Topic::CmdAssisted | Topic::CmdSafe)
    }

    pub fn suffix(self) -> &'static str {
        match self {
            Topic::State => suffix::STATE,
            Topic::CmdUser => suffix::CMD_USER,
            Topic::CmdAssisted => suffix::CMD_ASSISTED,
            Topic::CmdSafe => suffix::CMD_SAFE,
            Topic::Belief => suffix::BELIEF,
            Topic::Footprints => suffix::FOOTPRINTS,
            Topic::Goals => suffix::GOALS,
            Topic::Scan => suffix::SCAN,
            Topic::Map => suffix::MAP,
            Topic::Costmap => suffix::COSTMAP,
            Topic::Events => suffix::EVENTS,
            Topic::Health => suffix::HEALTH,
            Topic::Path => suffix::PATH,
            Topic::Search => suffix::SEARCH,
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// The joystick message a tick used, when it came over Zenoh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JoystickTrace {
    pub seq: Option<u64>,
    /// time between its arrival and the tick, s
    pub wait_s: f64,
}

pub fn state(t: f64, pose: &Pose, velocity: Twist, out: &Outputs) -> StateMsg {
    StateMsg {
        t,
        tick: out.tick,
        pose: pose_array(pose),
        velocity: velocity.as_array(),
        mode: out.mode.name().to_string(),
        goal: match &out.mode {
            Mode::Autonomous { goal } => Some(goal.clone()),
            _ => None,
        },
        intervention: intervention_kind(out.intervention),
        reason: out.reason.as_ref().map(serde_name),
        joystick: out.joystick.as_array(),
    }
}

pub fn command(t: f64, tick: u64, cmd: Twist, trace: Option<JoystickTrace>) -> CommandMsg {
    CommandMsg {
        t,
        tick,
        cmd: cmd.as_array(),
        joystick_seq: trace.and_then(|j| j.seq),
        joystick_wait_s: trace.map(|j| j.wait_s),
    }
}

pub fn belief(t: f64, out: &Outputs) -> BeliefMsg {
    BeliefMsg {
        t,
        tick: out.tick,
        goals: out
            .belief
            .iter()
            .map(|g| GoalBeliefMsg {
                id: g.id.clone(),
                probability: g.probability,
                indeterminate: g.probability.is_none(),
                reached: g.reached,
            })
            .collect(),
        predicted_goal: out.predicted_goal.clone(),
    }
}

/// The path the chair plans, as `path` carries it: at most `max_points` vertices (evenly
/// decimated, both ends kept), rounded to the millimetre. Without a path (`None`) the message
/// says so with no points and no goal, its kind still that of the mode (`autonomous` follows),
/// so a view drops the path it drew.
pub fn path(
    t: f64,
    tick: u64,
    mode: &Mode,
    planned: Option<&PlannedPath>,
    max_points: usize,
) -> PathMsg {
    let millimetre = |v: f64| (v * 1000.0).round() / 1000.0;
    let Some(planned) = planned else {
        let kind = match mode {
            Mode::Autonomous { .. } => PathKind::Followed,
            _ => PathKind::Predicted,
        };
        return PathMsg {
            t,
            tick,
            goal: None,
            kind,
            reaches_goal: false,
            length_m: 0.0,
            points: Vec::new(),
        };
    };
    PathMsg {
        t,
        tick,
        goal: Some(planned.goal.clone()),
        kind: planned.kind,
        reaches_goal: planned.path.reaches_goal,
        length_m: millimetre(planned.path.length_m()),
        points: decimate(&planned.path.points, max_points)
            .iter()
            .map(|p| [millimetre(p.x), millimetre(p.y)])
            .collect(),
    }
}

/// Explore mode's search as `search` carries it: the belief per block as one byte each
/// (`BeliefSnapshot::heat_bytes`: 0..=254 linear in p / p_max, 255 outside the support),
/// base64, with the block grid's geometry; the next pose, the poses given up and the find.
/// Poses rounded to the millimetre. One pass over at most 65 536 blocks: the snapshot, this
/// encoding and the JSON together take 0.5 ms at the median on willow_garage (344 k cells,
/// 189 × 203 blocks, 51 KB; the optimised test profile, `tests/it/zenoh/search.rs`), on the
/// control thread once a second.
pub fn search(t: f64, tick: u64, snapshot: &SearchSnapshot) -> SearchMsg {
    let millimetre = |v: f64| (v * 1000.0).round() / 1000.0;
    let b = &snapshot.belief;
    let state = match (&snapshot.found, snapshot.exhausted) {
        (Some(_), _) => SearchStateMsg::Found,
        (None, true) => SearchStateMsg::Exhausted,
        (None, false) => SearchStateMsg::Searching,
    };
    SearchMsg {
        t,
        tick,
        strategy: serde_name(&snapshot.strategy),
        state,
        geometry: geometry(&b.geometry),
        block_cells: u32::try_from(b.block_cells).unwrap_or(u32::MAX),
        p_max: b.max_probability(),
        heat_base64: BASE64.encode(b.heat_bytes()),
        next_pose: snapshot
            .next_pose
            .map(|p| [millimetre(p.x), millimetre(p.y), millimetre(p.theta)]),
        given_up: snapshot
            .given_up
            .iter()
            .map(|p| [millimetre(p.x), millimetre(p.y)])
            .collect(),
        found: snapshot.found.is_some(),
        estimate: snapshot
            .found
            .map(|f| [millimetre(f.object.x), millimetre(f.object.y)]),
        found_belief: snapshot.found.map(|f| f.belief),
    }
}

/// Every `n`-th element so that at most `max` remain, keeping the last.
fn decimate<T: Clone>(items: &[T], max: usize) -> Vec<T> {
    if items.len() <= max {
        return items.to_vec();
    }
    if max < 2 {
        return items.iter().take(max).cloned().collect();
    }
    let step = (items.len() - 1) as f64 / (max - 1) as f64;
    (0..max)
        .filter_map(|i| items.get((i as f64 * step).round() as usize).cloned())
        .collect()
}

pub fn footprints(
    t: f64,
    controller: &Controller,
    out: &Outputs,
    max_poses: usize,
) -> FootprintsMsg {
    let e = &out.emergency;
    FootprintsMsg {
        t,
        tick: out.tick,
        footprint: controller
            .config()
            .padded_footprint()
            .vertices()
            .iter()
            .map(|p| [p.x, p.y])
            .collect(),
        simulated: decimate(&e.simulated, max_poses)
            .iter()
            .map(pose_array)
            .collect(),
        safe_pose: e.safe_pose.as_ref().map(pose_array),
        collision_pose: e.collision_pose.as_ref().map(pose_array),
        pose_after_1s: e.pose_after_1s.as_ref().map(pose_array),
        intervention: intervention_kind(out.intervention),
    }
}

pub fn goals(controller: &Controller) -> GoalsMsg {
    GoalsMsg {
        version: controller.goals().version(),
        goals: controller
            .goals()
            .goals()
            .iter()
            .map(|g| GoalMsg {
                id: g.id.clone(),
                pose: pose_array(&g.pose),
            })
            .collect(),
    }
}

fn geometry(g: &GridGeometry) -> GridGeometryMsg {
    GridGeometryMsg {
        width: u32::try_from(g.width).unwrap_or(u32::MAX),
        height: u32::try_from(g.height).unwrap_or(u32::MAX),
        resolution_m: g.resolution_m,
        origin: pose_array(&g.origin),
    }
}

/// The static map: nav_msgs values as bytes, unknown (−1) as 255.
/// The map as `map` carries it; `version`: [`Controller::map_version`] of the controller that
/// holds it.
pub fn map(grid: &OccupancyGrid, version: u64) -> MapMsg {
    let bytes: Vec<u8> = grid.data.iter().map(|&v| v as u8).collect();
    MapMsg {
        version,
        geometry: geometry(&grid.geometry),
        cells_base64: BASE64.encode(bytes),
    }
}

pub fn costmap(t: f64, costmap: &Costmap) -> CostmapMsg {
    CostmapMsg {
        t,
        geometry: geometry(&costmap.geometry),
        cells_base64: BASE64.encode(&costmap.cells),
    }
}

/// The scan with at most `max_beams` beams (every n-th), ranges in millimetres.
pub fn scan(scan: &LaserScan, max_beams: usize) -> ScanMsg {
    let step = scan.ranges.len().div_ceil(max_beams.max(1)).max(1);
    let mut bytes = Vec::with_capacity(2 * scan.ranges.len() / step + 2);
    let mut beams = 0u32;
    for &r in scan.ranges.iter().step_by(step) {
        let mm = if scan.is_hit(r) {
            (r * 1000.0).round().clamp(1.0, f64::from(u16::MAX)) as u16
        } else {
            0
        };
        bytes.extend_from_slice(&mm.to_le_bytes());
        beams += 1;
    }
    ScanMsg {
        t: scan.stamp_s,
        sensor_pose: pose_array(&scan.sensor_pose),
        angle_min_rad: scan.angle_min_rad,
        angle_increment_rad: scan.angle_increment_rad * step as f64,
        range_max_m: scan.range_max_m,
        beams,
        ranges_mm_base64: BASE64.encode(bytes),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_ends_and_bounds_the_count() {
        let v: Vec<u32> = (0..100).collect();
        let d = decimate(&v, 5);
        assert_eq!(d, vec![0, 25, 50, 74, 99]);
        assert_eq!(decimate(&v[..3], 5), vec![0, 1, 2]);
    }

    #[test]
    fn scan_is_decimated_and_round_trips_in_millimetres() {
        let s = LaserScan {
            stamp_s: 1.0,
            sensor_pose: Pose::new(1.0, 2.0, 0.0),
            angle_min_rad: -1.0,
            angle_increment_rad: 0.01,
            range_max_m: 8.0,
            ranges: (0..720)
                .map(|i| if i % 2 == 0 { 1.234 } else { f64::INFINITY })
                .collect(),
        };
        let m = scan(&s, 180);
        assert_eq!(m.beams, 180);
        assert!((m.angle_increment_rad - 0.04).abs() < 1e-12);
        let bytes = BASE64.decode(&m.ranges_mm_base64).expect("base64");
        assert_eq!(bytes.len(), 360);
        assert_eq!(u16::from_le_bytes([bytes[0], bytes[1]]), 1234);
    }
}
