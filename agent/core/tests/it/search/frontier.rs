//! Nearest-frontier exploration (`search::frontier`) on willow_garage: with an area of the true
//! map masked to unknown, and on a map the mapper built online from a drive. Every frontier cell
//! is free with an unknown 4-neighbour, the clusters are whole (8-connected, disjoint, none
//! missed), every goal's padded footprint fits on the master costmap where the planner's field
//! from the chair is finite, and `nearest_frontier` is the first of `frontiers`.

use std::sync::Arc;

use nalgebra::Point2;
use wheelchair_core::Pose;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::footprint_cost::footprint_cost_with_outside;
use wheelchair_core::costmap::{Costmap, INSCRIBED, LETHAL, LayeredCostmap};
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid};
use wheelchair_core::mapping::{Mapper, MappingConfig};
use wheelchair_core::planner::{CostField, PlannerConfig};
use wheelchair_core::search::frontier::{Frontier, FrontierConfig, frontiers, nearest_frontier};

use crate::mapping::world::{Truth, WILLOW_WAYPOINTS};
use crate::shared_maps_dir;

fn willow() -> Truth {
    let path = shared_maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml");
    Truth::new(&load_map(&path).unwrap_or_else(|e| panic!("{e}")))
}

/// The truth as a trinary map (its walls read as unknown in the file, see SOURCES.md), with the
/// cells `masked` says unknown.
fn masked(truth: &Truth, masked: impl Fn(usize, usize) -> bool) -> OccupancyGrid {
    let g = truth.geometry;
    let data = (0..g.cell_count())
        .map(|i| {
            let (x, y) = g.cell(i);
            if masked(x, y) {
                OCCUPANCY_UNKNOWN
            } else if truth.solid[i] {
                OCCUPANCY_OCCUPIED
            } else {
                OCCUPANCY_FREE
            }
        })
        .collect();
    OccupancyGrid { geometry: g, data }
}

fn master(map: &OccupancyGrid, config: &Config) -> Arc<Costmap> {
    let layered = LayeredCostmap::new(map, &config.costmap, &config.robot.footprint);
    Arc::new(layered.master().clone())
}

fn is_frontier_cell(map: &OccupancyGrid, i: usize) -> bool {
    let g = map.geometry;
    let (x, y) = g.cell(i);
    let unknown = |dx: i64, dy: i64| {
        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
        nx < 0
            || ny < 0
            || map
                .get(nx as usize, ny as usize)
                .is_none_or(|v| v == OCCUPANCY_UNKNOWN)
    };
    map.data[i] == OCCUPANCY_FREE
        && (unknown(1, 0) || unknown(-1, 0) || unknown(0, 1) || unknown(0, -1))
}

/// Checks everything the module promises of `found` on `map` and `costmap` from `from`.
fn assert_sound(map: &OccupancyGrid, costmap: &Arc<Costmap>, from: Pose, found: &[Frontier]) {
    let config = Config::default();
    let frontier_config = FrontierConfig::default();
    let planner = PlannerConfig::default();
    let field = CostField::compute(costmap.clone(), from, &planner);
    let footprint = config.padded_footprint();
    let g = map.geometry;
    let mut owner = vec![usize::MAX; g.cell_count()];
    for (k, f) in found.iter().enumerate() {
        assert!(f.cells.len() >= frontier_config.min_frontier_cells);
        assert!(f.cells.windows(2).all(|w| w[0] < w[1]), "ascending");
        for &i in &f.cells {
            assert!(
                is_frontier_cell(map, i),
                "cell {:?} is no frontier cell",
                g.cell(i)
            );
            assert_eq!(owner[i], usize::MAX, "cell {i} in two frontiers");
            owner[i] = k;
        }
        let cost = footprint_cost_with_outside(costmap, &footprint, &f.goal, LETHAL);
        assert!(cost < INSCRIBED, "goal {:?}: footprint cost {cost}", f.goal);
        assert_eq!(map.value_at(f.goal.position()), Some(OCCUPANCY_FREE));
        let value = field.cell_value_at(f.goal.position());
        assert!(
            value.is_finite() && value == f.cost_m,
            "{value} vs {}",
            f.cost_m
        );
        let d = f.centroid - f.goal.position();
        let bearing = d.y.atan2(d.x);
        assert!(wheelchair_core::geometry::angle_diff(f.goal.theta, bearing).abs() < 1e-9);
        let n = f.cells.len() as f64;
        let mean = f.cells.iter().fold(nalgebra::Vector2::zeros(), |s, &i| {
            let (x, y) = g.cell(i);
            s + g.cell_center(x, y).coords
        }) / n;
        assert!((Point2::from(mean) - f.centroid).norm() < 1e-9);
    }
    // whole clusters: no frontier cell of a listed frontier touches (8-connected) a frontier
    // cell listed elsewhere or not at all
    for (k, f) in found.iter().enumerate() {
        for &i in &f.cells {
            let (x, y) = g.cell(i);
            for dx in -1i64..=1 {
                for dy in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx as usize >= g.width || ny as usize >= g.height {
                        continue;
                    }
                    let n = g.index(nx as usize, ny as usize);
                    if is_frontier_cell(map, n) {
                        assert_eq!(owner[n], k, "cell {:?} cut from its frontier", (nx, ny));
                    }
                }
            }
        }
    }
    assert!(
        found.windows(2).all(|w| w[0].cost_m <= w[1].cost_m),
        "nearest first"
    );
    let nearest = nearest_frontier(map, costmap.clone(), &from, &planner, &frontier_config, &[]);
    assert_eq!(nearest.as_ref(), found.first());
}

fn pose_of_cell(truth: &Truth, (x, y): (usize, usize)) -> Pose {
    let c = truth.geometry.cell_center(x, y);
    Pose::new(c.x, c.y, 0.0)
}

#[test]
fn willow_garage_with_its_east_half_unknown() {
    let truth = willow();
    let config = Config::default();
    let map = masked(&truth, |x, _| x >= 283);
    let costmap = master(&map, &config);
    let from = pose_of_cell(&truth, WILLOW_WAYPOINTS[0]);
    let found = frontiers(
        &map,
        costmap.clone(),
        &from,
        &PlannerConfig::default(),
        &FrontierConfig::default(),
        &[],
    );
    eprintln!(
        "willow_garage, east half unknown: {} frontiers, nearest {:.1} m, farthest {:.1} m",
        found.len(),
        found.first().map_or(f64::NAN, |f| f.cost_m),
        found.last().map_or(f64::NAN, |f| f.cost_m)
    );
    // the corridors the chair can reach cross the mask's edge in several places
    let on_the_edge = found
        .iter()
        .filter(|f| f.cells.iter().all(|&i| truth.geometry.cell(i).0 == 282))
        .count();
    assert!(
        on_the_edge >= 3,
        "{on_the_edge} frontiers on the mask's edge"
    );
    assert_sound(&map, &costmap, from, &found);
}

#[test]
fn willow_garage_with_a_room_masked_unknown() {
    let truth = willow();
    let config = Config::default();
    // the block around the drive's third waypoint (254, 520): a 12 m × 8 m area
    let map = masked(&truth, |x, y| {
        (200..320).contains(&x) && (500..580).contains(&y)
    });
    let costmap = master(&map, &config);
    let from = pose_of_cell(&truth, WILLOW_WAYPOINTS[0]);
    let found = frontiers(
        &map,
        costmap.clone(),
        &from,
        &PlannerConfig::default(),
        &FrontierConfig::default(),
        &[],
    );
    assert!(!found.is_empty());
    assert_sound(&map, &costmap, from, &found);
}

#[test]
fn willow_garage_mapped_online_along_part_of_the_drive() {
    let truth = willow();
    let config = Config::default();
    let g = truth.geometry;
    let poses = truth.drive(&WILLOW_WAYPOINTS[..4], 0.4, 0.5, 0.2);
    let mapping = MappingConfig {
        resolution_m: g.resolution_m,
        match_scans: false,
        ..MappingConfig::default()
    };
    let mut mapper = Mapper::new(mapping, Point2::new(g.origin.x, g.origin.y));
    for pose in &poses {
        mapper.insert(&truth.scan(pose, pose, None));
    }
    let map = mapper.occupancy_grid();
    let costmap = master(&map, &config);
    let from = poses[poses.len() - 1];
    let found = frontiers(
        &map,
        costmap.clone(),
        &from,
        &PlannerConfig::default(),
        &FrontierConfig::default(),
        &[],
    );
    eprintln!(
        "willow_garage mapped along {} poses: {} frontiers",
        poses.len(),
        found.len()
    );
    assert!(!found.is_empty());
    assert_sound(&map, &costmap, from, &found);
}
