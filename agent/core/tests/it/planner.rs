//! The planner on real floor plans (SPEC §5): between sampled free cells of `willow_garage` and
//! `nav2_depot` the cost-to-go field finds paths, and no path enters a lethal or inscribed cell.

use std::sync::Arc;

use wheelchair_core::Pose;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::{Costmap, INSCRIBED, LayeredCostmap};
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::planner::{CostField, PlannerConfig};

use crate::shared_maps_dir;

/// A small deterministic generator (the test needs no seed management).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 33) as usize) % n
    }
}

fn free_cells(costmap: &Costmap) -> Vec<(usize, usize)> {
    let g = &costmap.geometry;
    (0..g.cell_count())
        .filter(|&i| costmap.cells[i] < INSCRIBED)
        .map(|i| g.cell(i))
        .collect()
}

fn check_map(folder: &str, yaml: &str, wanted_paths: usize) {
    let map =
        load_map(&shared_maps_dir().join(folder).join(yaml)).unwrap_or_else(|e| panic!("{e}"));
    let config = Config::default();
    let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
    let master = Arc::new(layered.master().clone());
    let free = free_cells(&master);
    assert!(
        free.len() > 1000,
        "{folder}: only {} free cells",
        free.len()
    );
    let mut rng = Lcg(0x5eed);
    let (mut found, mut unreachable) = (0, 0);
    while found < wanted_paths {
        assert!(
            found + unreachable < 20 * wanted_paths,
            "{folder}: too few connected pairs ({found} found)"
        );
        let (gx, gy) = free[rng.below(free.len())];
        let (sx, sy) = free[rng.below(free.len())];
        let at = |ix, iy| {
            let c = master.geometry.cell_center(ix, iy);
            Pose::new(c.x, c.y, 0.0)
        };
        let field = CostField::compute(Arc::clone(&master), at(gx, gy), &PlannerConfig::default());
        let start = at(sx, sy);
        if !field.is_reachable_from(&start) {
            unreachable += 1;
            assert!(field.path_from(&start).is_none());
            continue;
        }
        let path = field
            .path_from(&start)
            .unwrap_or_else(|| panic!("{folder}: reachable but no path"));
        assert!(path.reaches_goal, "{folder}: path stops short");
        let first = path.points.first().expect("a path has points");
        let last = path.points.last().expect("a path has points");
        assert!((first - start.position()).norm() < 1e-9);
        assert!((last - at(gx, gy).position()).norm() < 1e-9);
        // walk the polyline every centimetre: never an inscribed (253) or lethal (254) cell
        for pair in path.points.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let steps = ((b - a).norm() / 0.01).ceil().max(1.0) as usize;
            for k in 0..=steps {
                let p = a + (b - a) * (k as f64 / steps as f64);
                let cost = master.cost_at(p);
                assert!(
                    cost < INSCRIBED,
                    "{folder}: path through a cell of cost {cost} at {p:?}"
                );
            }
        }
        found += 1;
    }
}

#[test]
fn willow_garage_paths_between_sampled_free_cells_avoid_inscribed_and_lethal_cells() {
    check_map("willow_garage", "willow-2010-02-18-0.10.yaml", 12);
}

#[test]
fn nav2_depot_paths_between_sampled_free_cells_avoid_inscribed_and_lethal_cells() {
    check_map("nav2_depot", "depot.yaml", 12);
}
