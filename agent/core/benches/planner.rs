//! One cost-to-go field on real maps (SPEC §5; targets: willow_garage ≤ 30 ms, and ≥ 3× faster
//! than the `pathfinding` crate's `dijkstra_all` on the same grid and step costs).
//!
//! `cargo bench -p wheelchair-core --bench planner`. Besides criterion's own report, the run
//! prints one line per map and costmap with both medians and their ratio, and the largest
//! difference between the two fields (the `pathfinding` run uses integer micro-units, so they
//! agree to the accumulated rounding), and a `BENCH` line for `scripts/bench`.
//!
//! Each map is planned on two costmaps: the static layer alone (two cost values: free and
//! lethal; see [`costmap`]) and the master costmap the controller plans on — static and
//! inflation layers through `LayeredCostmap`, with the default costmap configuration and
//! footprint — where every cell near a wall has its own cost and so its own step weight.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use criterion::Criterion;
use pathfinding::directed::dijkstra::dijkstra_all;

mod common;
use common::maps_dir;

use wheelchair_core::Pose;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::static_layer::static_costs;
use wheelchair_core::costmap::{Costmap, FREE, LETHAL, LayeredCostmap};
use wheelchair_core::map::OCCUPANCY_FREE;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::planner::search::SearchGrid;
use wheelchair_core::planner::{CostField, CostWeights, PlannerConfig};

/// The map's costmap through `map_server::load_map` and `static_layer::static_costs`, unknown
/// cells lethal (willow's walls are mostly unknown grey). While `static_costs` is still a stub
/// (a costmap without one free cell), free cells map to `FREE` and all others to `LETHAL` here.
fn costmap(yaml_path: &Path) -> (Costmap, &'static str) {
    let grid = load_map(yaml_path).expect("map loads");
    let map = static_costs(&grid, true);
    if map.cells.contains(&FREE) {
        return (map, "load_map + static_costs");
    }
    let mut map = Costmap::filled(grid.geometry, LETHAL);
    for (cost, &occupancy) in map.cells.iter_mut().zip(&grid.data) {
        if occupancy == OCCUPANCY_FREE {
            *cost = FREE;
        }
    }
    (
        map,
        "load_map, free/else-lethal (static layer still a stub)",
    )
}

// ---------------------------------------------------------------------------------------------

/// A free cell of the largest 8-connected free region, nearest the map centre, as a goal.
fn goal_in_largest_region(map: &Costmap) -> Pose {
    let g = map.geometry;
    let grid = SearchGrid {
        width: g.width,
        height: g.height,
        cell_size_m: g.resolution_m,
    };
    let free = |i: usize| map.cells.get(i) == Some(&FREE);
    let mut label = vec![usize::MAX; map.cells.len()];
    let (mut best_size, mut best_label) = (0, 0);
    for seed in 0..map.cells.len() {
        if !free(seed) || label[seed] != usize::MAX {
            continue;
        }
        let mut queue = VecDeque::from([seed]);
        label[seed] = seed;
        let mut size = 0;
        while let Some(i) = queue.pop_front() {
            size += 1;
            for (n, _) in grid.moves(i, free) {
                if label[n] == usize::MAX {
                    label[n] = seed;
                    queue.push_back(n);
                }
            }
        }
        if size > best_size {
            (best_size, best_label) = (size, seed);
        }
    }
    let (cx, cy) = (g.width as f64 / 2.0, g.height as f64 / 2.0);
    let best = (0..map.cells.len())
        .filter(|&i| label[i] == best_label)
        .min_by(|&a, &b| {
            let d = |i: usize| {
                let (x, y) = g.cell(i);
                (x as f64 - cx).hypot(y as f64 - cy)
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(best_label);
    let (ix, iy) = g.cell(best);
    let c = g.cell_center(ix, iy);
    Pose::new(c.x, c.y, 0.0)
}

/// The same field through `pathfinding::dijkstra_all`: same moves (no corner cutting), same
/// step costs, in integer micro-units.
fn pathfinding_field(map: &Costmap, weights: &CostWeights, goal: usize) -> Vec<f64> {
    let g = map.geometry;
    let grid = SearchGrid {
        width: g.width,
        height: g.height,
        cell_size_m: g.resolution_m,
    };
    let weight = |i: usize| map.cells.get(i).and_then(|&c| weights.of_cost(c));
    let parents = dijkstra_all(&goal, |&n: &usize| {
        let w = weight(n).unwrap_or(f64::INFINITY);
        grid.moves(n, |i| weight(i).is_some())
            .map(move |(c, len)| (c, (len * w * 1e6).round() as u64))
    });
    let mut values = vec![f64::INFINITY; map.cells.len()];
    values[goal] = 0.0;
    for (node, (_, cost)) in parents {
        values[node] = cost as f64 * 1e-6;
    }
    values
}

fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

/// The master costmap the controller plans on: static + inflation, default configuration.
fn master_costmap(yaml_path: &Path) -> Costmap {
    let grid = load_map(yaml_path).expect("map loads");
    let config = Config::default();
    LayeredCostmap::new(&grid, &config.costmap, &config.robot.footprint)
        .master()
        .clone()
}

fn bench_map(c: &mut Criterion, name: &str, yaml: &str) {
    let (map, source) = costmap(&maps_dir().join(yaml));
    bench_field(c, name, map, source);
    let master = master_costmap(&maps_dir().join(yaml));
    let inflated = master
        .cells
        .iter()
        .filter(|&&c| c > FREE && c < 253)
        .count();
    assert!(
        inflated > 0,
        "{name}: the master costmap must have inflated cells"
    );
    bench_field(
        c,
        &format!("{name}_master"),
        master,
        "master costmap: static + inflation",
    );
}

fn bench_field(c: &mut Criterion, name: &str, map: Costmap, source: &str) {
    let map = Arc::new(map);
    let config = PlannerConfig::default();
    let weights = CostWeights::new(&config, map.geometry.resolution_m);
    let goal = goal_in_largest_region(&map);
    let g = map.geometry;
    let goal_index = g
        .cell_of(goal.position())
        .map(|(ix, iy)| g.index(ix, iy))
        .expect("goal in the grid");

    let ours = CostField::compute(Arc::clone(&map), goal, &config);
    let theirs = pathfinding_field(&map, &weights, goal_index);
    let reached = ours.values_m().iter().filter(|v| v.is_finite()).count();
    let max_diff = ours
        .values_m()
        .iter()
        .zip(&theirs)
        .filter(|(a, _)| a.is_finite())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let ours_ms = median_ms(21, || {
        std::hint::black_box(CostField::compute(Arc::clone(&map), goal, &config));
    });
    let theirs_ms = median_ms(5, || {
        std::hint::black_box(pathfinding_field(&map, &weights, goal_index));
    });
    println!(
        "{name}: {}×{} cells at {} m ({source}), {reached} reached; \
         ours {ours_ms:.2} ms, pathfinding::dijkstra_all {theirs_ms:.2} ms, \
         ratio {:.1}×; max field difference {max_diff:.2e} m",
        g.width,
        g.height,
        g.resolution_m,
        theirs_ms / ours_ms
    );
    println!(
        "BENCH field_{name} ours_ms={ours_ms:.2} pathfinding_ms={theirs_ms:.2} ratio={:.1} max_diff_m={max_diff:.1e}",
        theirs_ms / ours_ms
    );

    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    group.bench_function("cost_to_go_field", |b| {
        b.iter(|| CostField::compute(Arc::clone(&map), goal, &config))
    });
    group.bench_function("pathfinding_dijkstra_all", |b| {
        b.iter(|| pathfinding_field(&map, &weights, goal_index))
    });
    group.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_map(
        &mut c,
        "willow_garage",
        "willow_garage/willow-2010-02-18-0.10.yaml",
    );
    bench_map(&mut c, "nav2_warehouse", "nav2_warehouse/warehouse.yaml");
    c.final_summary();
}
