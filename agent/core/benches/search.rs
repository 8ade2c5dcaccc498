//! What the object search costs (issue 14): the Bayes update of one detector observation, on
//! the loop between two ticks, and the choice of the next pose, off the tick (the POMDP's value
//! iteration and the field to the chosen pose; the frontier baseline for comparison), on
//! willow_garage — the whole floor known, and with its east half unknown (the belief then
//! covers unknown space too, as when the map is built online).
//!
//! The chair follows the mapping tests' drive (`tests/it/mapping/world.rs`), observing
//! twice a metre (`search.rate_hz` = 2 at about 1 m/s): every observation a miss, so the
//! belief keeps all its mass to spread; every tenth position it asks for a next pose, as the
//! controller does on arrival.
//!
//! `cargo bench -p wheelchair-core --bench search`. The summary lines:
//!
//! `BENCH search_observe_willow median_us=… p99_us=… max_us=…`
//! `BENCH search_pomdp_willow median_ms=… p99_ms=… max_ms=… states=… sweeps=…` (and `_half_unknown`)
//! `BENCH search_frontier_willow_half_unknown median_ms=… max_ms=…`

use std::sync::Arc;
use std::time::Instant;

mod common;
#[path = "../tests/it/mapping/world.rs"]
mod world;

use wheelchair_core::config::Config;
use wheelchair_core::costmap::LayeredCostmap;
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid};
use wheelchair_core::search::{Detection, Explorer, SearchConfig, Strategy};

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

struct Timings {
    observe_us: Vec<f64>,
    choose_ms: Vec<f64>,
    states: usize,
    sweeps: usize,
}

/// The drive with an explorer of `strategy` on `map`, timed.
fn drive(map: &OccupancyGrid, poses: &[Pose], strategy: Strategy) -> Timings {
    let config = Config::default();
    let search = SearchConfig::default();
    let layered = LayeredCostmap::new(map, &config.costmap, &config.robot.footprint);
    let costmap = Arc::new(layered.master().clone());
    let map = Arc::new(map.clone());
    let footprint = config.padded_footprint();
    let mut explorer = Explorer::new(search, strategy, &map);
    let mut t = Timings {
        observe_us: Vec::new(),
        choose_ms: Vec::new(),
        states: 0,
        sweeps: 0,
    };
    for (k, pose) in poses.iter().enumerate() {
        for half in 0..2 {
            let detection = Detection {
                stamp_s: (2 * k + half) as f64 * 0.5,
                pose: *pose,
                detected: false,
            };
            let t0 = Instant::now();
            let found = explorer.observe(&map, &detection);
            t.observe_us.push(t0.elapsed().as_secs_f64() * 1e6);
            assert!(found.is_none());
        }
        if k % 10 == 0 {
            explorer.arrived(pose);
            let request = explorer
                .request(&map, &costmap, *pose, &config.planner, &footprint)
                .expect("a request once arrived");
            let t0 = Instant::now();
            let plan = request.run();
            t.choose_ms.push(t0.elapsed().as_secs_f64() * 1e3);
            t.states = t.states.max(plan.states);
            t.sweeps = t.sweeps.max(plan.sweeps);
            explorer.install(plan, k as f64);
        }
    }
    t.observe_us.sort_by(f64::total_cmp);
    t.choose_ms.sort_by(f64::total_cmp);
    t
}

fn main() {
    let yaml = common::maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml");
    let truth = world::Truth::new(&load_map(&yaml).unwrap_or_else(|e| panic!("{e}")));
    let g = truth.geometry;
    const EAST_FROM: usize = 283;
    let trinary = |east_unknown: bool| OccupancyGrid {
        geometry: g,
        data: (0..g.cell_count())
            .map(|i| {
                if east_unknown && g.cell(i).0 >= EAST_FROM {
                    OCCUPANCY_UNKNOWN
                } else if truth.solid[i] {
                    OCCUPANCY_OCCUPIED
                } else {
                    OCCUPANCY_FREE
                }
            })
            .collect(),
    };
    let all: Vec<Pose> = truth.drive(&world::WILLOW_WAYPOINTS, 0.4, 0.5, 1.0);
    let west: Vec<Pose> = all
        .iter()
        .copied()
        .filter(|p| {
            g.cell_of(p.position())
                .is_some_and(|(x, _)| x + 10 < EAST_FROM)
        })
        .collect();
    let known = drive(&trinary(false), &all, Strategy::Pomdp);
    let half = drive(&trinary(true), &west, Strategy::Pomdp);
    let frontier = drive(&trinary(true), &west, Strategy::Frontier);
    eprintln!(
        "willow_garage {}×{} at {} m; {} poses known, {} in the known west half",
        g.width,
        g.height,
        g.resolution_m,
        all.len(),
        west.len()
    );
    let o = &known.observe_us;
    println!(
        "BENCH search_observe_willow median_us={:.1} p99_us={:.1} max_us={:.1} n={}",
        percentile(o, 0.5),
        percentile(o, 0.99),
        o[o.len() - 1],
        o.len()
    );
    for (name, t) in [
        ("search_pomdp_willow", &known),
        ("search_pomdp_willow_half_unknown", &half),
    ] {
        let c = &t.choose_ms;
        println!(
            "BENCH {name} median_ms={:.1} p99_ms={:.1} max_ms={:.1} n={} states={} sweeps={}",
            percentile(c, 0.5),
            percentile(c, 0.99),
            c[c.len() - 1],
            c.len(),
            t.states,
            t.sweeps
        );
    }
    let c = &frontier.choose_ms;
    println!(
        "BENCH search_frontier_willow_half_unknown median_ms={:.1} max_ms={:.1} n={}",
        percentile(c, 0.5),
        c[c.len() - 1],
        c.len()
    );
}
