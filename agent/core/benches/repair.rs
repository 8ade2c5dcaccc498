//! Replanning at the laser rate (SPEC §5; issue 15: ≤ 20 ms per scan for 8 goals): the fields
//! of 8 goals on `willow_garage` follow a person walking through a corridor, repaired after
//! every scan as the controller plans (a `Replanner` request per changed costmap, run as the
//! planning thread runs it: repaired into the buffers of the set before), beside the full
//! recomputation of the same 8 fields ([`FieldSet::compute`]).
//!
//! `cargo bench -p wheelchair-core --bench repair`. The master costmap is built as the
//! controller builds it: [`LayeredCostmap`] with the default `[costmap]` config and the default
//! footprint, updated by 10 Hz laser scans. The scans are ray-cast from a chair standing at the
//! corridor's end against the map and a person, a 0.4 m disc, who walks from 1 m to 5.8 m
//! away from it (within the laser's marking range) at 1.2 m/s and back (marks behind the
//! person are then cleared by the decay, not by the beams); the walk runs three times from a
//! fresh costmap. Every scan's repaired fields are checked to
//! be bit for bit those of the full recomputation, so the figure cannot be that of a wrong
//! answer. The last line is the summary `scripts/bench` reads:
//!
//! `BENCH repair_8_goals_willow p50_ms=… p99_ms=… max_ms=… full_recompute_ms=… scans=…`
//!
//! (per scan that changed the costmap, all 8 goals: percentiles of the repair, the median of
//! the full recomputation; `scans` counts those scans).

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Point2;

mod common;
use common::maps_dir;

use wheelchair_core::Pose;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::{Costmap, LayeredCostmap};
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{OCCUPANCY_FREE, OccupancyGrid};
use wheelchair_core::planner::schedule::Replanner;
use wheelchair_core::planner::{CostField, FieldSet, Goal, GoalId, PlannerConfig};
use wheelchair_core::sensing::scan::LaserScan;

const GOALS: usize = 8;
const ROUNDS: usize = 3;
const SCAN_PERIOD_S: f64 = 0.1;
const WALK_SPEED_MPS: f64 = 1.2;
const PERSON_RADIUS_M: f64 = 0.2;
const BEAMS: usize = 720;
const RANGE_MAX_M: f64 = 8.0;

/// The corridor of willow_garage that joins the map's upper and lower halves (map frame, m):
/// the chair stands at its lower end, the person walks from 1 m ahead of it to 5.8 m ahead.
const CHAIR: (f64, f64) = (31.9, 26.8);
const CORRIDOR_END: (f64, f64) = (35.3, 34.6);

/// Whether a laser beam stops in this cell of the map: anything not free (walls, and unknown
/// grey, which willow's walls mostly are).
fn blocks(map: &OccupancyGrid, p: Point2<f64>) -> bool {
    let g = map.geometry;
    match g.cell_of(p) {
        Some((ix, iy)) => map.data.get(g.index(ix, iy)) != Some(&OCCUPANCY_FREE),
        None => true,
    }
}

/// A 360° scan from `sensor` of the map and a person at `person`: each beam stops at the
/// first 1 cm sample inside a blocking cell or the person's disc (so the return lies in that
/// cell, as a real return would), or sees nothing within range.
fn scan(map: &OccupancyGrid, sensor: Pose, person: Point2<f64>, stamp_s: f64) -> LaserScan {
    let increment = std::f64::consts::TAU / BEAMS as f64;
    let angle_min = -std::f64::consts::PI;
    let ranges = (0..BEAMS)
        .map(|k| {
            let bearing = sensor.theta + angle_min + increment * k as f64;
            let (dx, dy) = (bearing.cos(), bearing.sin());
            let mut r = 0.0;
            while r < RANGE_MAX_M {
                let p = Point2::new(sensor.x + r * dx, sensor.y + r * dy);
                if blocks(map, p) || (p - person).norm() <= PERSON_RADIUS_M {
                    return r;
                }
                r += 0.01;
            }
            f64::INFINITY
        })
        .collect();
    LaserScan {
        stamp_s,
        sensor_pose: sensor,
        angle_min_rad: angle_min,
        angle_increment_rad: increment,
        range_max_m: RANGE_MAX_M,
        ranges,
    }
}

/// The person's position at each scan: out along the corridor and back at walking speed.
fn walk() -> Vec<Point2<f64>> {
    let chair = Point2::new(CHAIR.0, CHAIR.1);
    let along = (Point2::new(CORRIDOR_END.0, CORRIDOR_END.1) - chair)
        .try_normalize(1e-9)
        .expect("the corridor has a length");
    let step_m = WALK_SPEED_MPS * SCAN_PERIOD_S;
    let steps = (4.8 / step_m).round() as usize;
    let out: Vec<Point2<f64>> = (0..=steps)
        .map(|k| chair + along * (1.0 + step_m * k as f64))
        .collect();
    let back: Vec<Point2<f64>> = out.iter().rev().skip(1).copied().collect();
    out.into_iter().chain(back).collect()
}

/// 8 goals spread over the region the chair can reach: the reachable cell nearest the chair,
/// then each time the cell farthest (by the cost-to-go) from the goals chosen so far.
fn spread_goals(master: &Arc<Costmap>, config: &PlannerConfig) -> Vec<Goal> {
    let g = master.geometry;
    let chair = Pose::new(CHAIR.0, CHAIR.1, 0.0);
    let from_chair = CostField::compute(Arc::clone(master), chair, config);
    assert!(
        from_chair.cell_value_at(chair.position()).is_finite(),
        "the chair stands in a passable cell"
    );
    let mut nearest: Vec<f64> = from_chair.values_m().to_vec();
    let mut goals = Vec::new();
    for k in 0..GOALS {
        let best = (0..nearest.len())
            .filter(|&i| nearest[i].is_finite())
            .max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]))
            .expect("a reachable cell");
        let (ix, iy) = g.cell(best);
        let c = g.cell_center(ix, iy);
        let pose = Pose::new(c.x, c.y, 0.0);
        goals.push(Goal {
            id: GoalId(k as u32),
            pose,
        });
        let field = CostField::compute(Arc::clone(master), pose, config);
        for (n, &v) in nearest.iter_mut().zip(field.values_m()) {
            *n = n.min(v);
        }
    }
    goals
}

fn assert_same(repaired: &FieldSet, full: &FieldSet, scan: usize) {
    assert_eq!(repaired.len(), full.len());
    for ((id, a), (_, b)) in repaired.iter().zip(full.iter()) {
        let same = a
            .values_m()
            .iter()
            .zip(b.values_m())
            .all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(
            same,
            "scan {scan}: goal {id:?}'s repaired field differs from the full one"
        );
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = ((sorted.len() as f64 * p).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

fn main() {
    let yaml = maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml");
    let map = load_map(&yaml).unwrap_or_else(|e| panic!("{}: {e}", yaml.display()));
    let defaults = Config::default();
    let config = defaults.planner;
    let fresh = LayeredCostmap::new(&map, &defaults.costmap, &defaults.robot.footprint);
    let goals = spread_goals(&Arc::new(fresh.master().clone()), &config);
    let walk = walk();
    for p in &walk {
        assert!(!blocks(&map, *p), "the walk stays in the corridor: {p:?}");
    }
    let chair = Pose::new(
        CHAIR.0,
        CHAIR.1,
        (CORRIDOR_END.1 - CHAIR.1).atan2(CORRIDOR_END.0 - CHAIR.0),
    );
    let g = map.geometry;

    let mut repair_ms = Vec::new();
    let mut full_ms = Vec::new();
    let (mut repaired_fields, mut computed_fields, mut changed_cells) = (0, 0, 0usize);
    let mut recycled_fields = 0;
    for _ in 0..ROUNDS {
        let mut costmap = fresh.clone();
        // as the controller plans: a request per changed costmap (period 0: at the laser
        // rate), run off the tick, installed; the set it replaced is the next one's spare
        let mut replanner = Replanner::default();
        let request = |r: &mut Replanner, c: &LayeredCostmap, now_s: f64| {
            r.request(
                now_s,
                goals.clone(),
                1,
                c.master(),
                c.version(),
                &config,
                0.0,
            )
        };
        let first = request(&mut replanner, &costmap, 0.0).expect("the first request is due");
        replanner.install(first.run());
        for (k, person) in walk.iter().enumerate() {
            let version = costmap.version();
            costmap.update_scan(&scan(&map, chair, *person, k as f64 * SCAN_PERIOD_S));
            if costmap.version() == version {
                continue; // nothing to plan: not a scan the budget is about
            }
            let snapshot = Arc::new(costmap.master().clone());
            changed_cells += (replanner.fields().iter().next())
                .and_then(|(_, f)| f.changed_cells(&snapshot))
                .map_or(0, |c| c.len());
            let now_s = k as f64 * SCAN_PERIOD_S;
            let due = request(&mut replanner, &costmap, now_s).expect("a changed costmap is due");

            let t = Instant::now();
            let planned = due.run();
            repair_ms.push(t.elapsed().as_secs_f64() * 1e3);
            replanner.install(planned);
            let next = replanner.fields();

            let t = Instant::now();
            let full = FieldSet::compute(&goals, &snapshot, costmap.version(), &config);
            full_ms.push(t.elapsed().as_secs_f64() * 1e3);

            assert_same(next, &full, k);
            repaired_fields += next.work().repaired;
            computed_fields += next.work().computed;
            recycled_fields += next.work().recycled;
        }
    }

    let scans = repair_ms.len();
    repair_ms.sort_by(f64::total_cmp);
    full_ms.sort_by(f64::total_cmp);
    println!(
        "willow_garage {}×{} cells, {GOALS} goals, person walking {:.1} m/s, {scans} scans: \
         {repaired_fields} fields repaired ({recycled_fields} in the buffers of the set before), \
         {computed_fields} recomputed, \
         {:.0} cells changed weight per scan on average",
        g.width,
        g.height,
        WALK_SPEED_MPS,
        changed_cells as f64 / scans as f64
    );
    println!(
        "BENCH repair_8_goals_willow p50_ms={:.2} p99_ms={:.2} max_ms={:.2} full_recompute_ms={:.2} scans={scans}",
        percentile(&repair_ms, 0.5),
        percentile(&repair_ms, 0.99),
        percentile(&repair_ms, 1.0),
        percentile(&full_ms, 0.5),
    );
}
