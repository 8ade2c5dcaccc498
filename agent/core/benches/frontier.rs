//! Nearest-frontier exploration's time per call (`search::frontier`) on willow_garage with its
//! east half unknown: the true map as a trinary map (solid as the simulator's laser sees it),
//! every cell east of x = 28.3 m unknown, the padded chair at each pose of the mapping tests'
//! drive (`tests/it/mapping/world.rs`) that lies in the known half, one pose per metre.
//! Three timings per pose: [`frontiers`] whole (the planner's field from the chair, then the
//! frontiers and their goals), [`frontiers_in_field`] on that field (the frontiers alone), and
//! [`nearest_frontier`] whole.
//!
//! `cargo bench -p wheelchair-core --bench frontier`. The last line is the summary:
//!
//! `BENCH frontier_willow median_ms=… p99_ms=… frontiers_only_median_ms=… nearest_median_ms=… poses=…`

use std::sync::Arc;
use std::time::Instant;

mod common;
#[path = "../tests/it/mapping/world.rs"]
mod world;

use wheelchair_core::config::Config;
use wheelchair_core::costmap::LayeredCostmap;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid};
use wheelchair_core::planner::{CostField, PlannerConfig};
use wheelchair_core::search::frontier::{
    FrontierConfig, frontiers, frontiers_in_field, nearest_frontier,
};

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let yaml = common::maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml");
    let truth = world::Truth::new(&load_map(&yaml).unwrap_or_else(|e| panic!("{e}")));
    let g = truth.geometry;
    const EAST_FROM: usize = 283;
    let data = (0..g.cell_count())
        .map(|i| {
            if g.cell(i).0 >= EAST_FROM {
                OCCUPANCY_UNKNOWN
            } else if truth.solid[i] {
                OCCUPANCY_OCCUPIED
            } else {
                OCCUPANCY_FREE
            }
        })
        .collect();
    let map = OccupancyGrid { geometry: g, data };
    let config = Config::default();
    let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
    let costmap = Arc::new(layered.master().clone());
    let planner = PlannerConfig::default();
    let frontier_config = FrontierConfig::default();
    let poses: Vec<_> = truth
        .drive(&world::WILLOW_WAYPOINTS, 0.4, 0.5, 1.0)
        .into_iter()
        .filter(|p| {
            g.cell_of(p.position())
                .is_some_and(|(x, _)| x + 10 < EAST_FROM)
        })
        .collect();
    let (mut whole_ms, mut only_ms, mut nearest_ms) = (Vec::new(), Vec::new(), Vec::new());
    let mut counts = Vec::new();
    for _round in 0..3 {
        for from in &poses {
            let t0 = Instant::now();
            let found = frontiers(&map, costmap.clone(), from, &planner, &frontier_config, &[]);
            whole_ms.push(t0.elapsed().as_secs_f64() * 1e3);
            counts.push(found.len());
            let field = CostField::compute(costmap.clone(), *from, &planner);
            let t1 = Instant::now();
            let again = frontiers_in_field(&map, &field, &frontier_config, &[]);
            only_ms.push(t1.elapsed().as_secs_f64() * 1e3);
            assert_eq!(again, found);
            let t2 = Instant::now();
            let nearest =
                nearest_frontier(&map, costmap.clone(), from, &planner, &frontier_config, &[]);
            nearest_ms.push(t2.elapsed().as_secs_f64() * 1e3);
            assert_eq!(nearest.as_ref(), found.first());
        }
    }
    for v in [&mut whole_ms, &mut only_ms, &mut nearest_ms] {
        v.sort_by(f64::total_cmp);
    }
    counts.sort_unstable();
    eprintln!(
        "willow_garage {}×{} at {} m, east of x = {:.1} m unknown; {} poses × 3; \
         frontiers per pose: median {}, max {}",
        g.width,
        g.height,
        g.resolution_m,
        EAST_FROM as f64 * g.resolution_m,
        poses.len(),
        counts[counts.len() / 2],
        counts.last().copied().unwrap_or(0)
    );
    println!(
        "BENCH frontier_willow median_ms={:.2} p99_ms={:.2} frontiers_only_median_ms={:.2} \
         frontiers_only_p99_ms={:.2} nearest_median_ms={:.2} poses={}",
        percentile(&whole_ms, 0.5),
        percentile(&whole_ms, 0.99),
        percentile(&only_ms, 0.5),
        percentile(&only_ms, 0.99),
        percentile(&nearest_ms, 0.5),
        poses.len()
    );
}
