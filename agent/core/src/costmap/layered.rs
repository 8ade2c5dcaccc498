//! The stack of layers and the master costmap the tick reads (SPEC §4).
//!
//! master = inflation(static ⊕ obstacle), where `⊕` is Nav2's `updateWithMax` for a layer that
//! holds only marks: a marked cell is [`LETHAL`], any other cell keeps the static cost (an
//! unknown map cell stays unknown). The inflation follows [`super::inflation`].
//!
//! After a scan, only the cells within the inflation radius of a cell whose mark changed can
//! change, so only that window is recomputed, from the layers within the inflation radius of it.
//! The result is the same as a full recompute ([`LayeredCostmap::full_master`]; tested).

use super::footprint_cost::footprint_cost_with_outside;
use super::inflation::{Inflater, InflationKernel};
use super::obstacle_layer::ObstacleLayer;
use super::window::CellWindow;
use super::{Costmap, LETHAL, NO_INFORMATION};
use crate::config::CostmapConfig;
use crate::footprint::Footprint;
use crate::geometry::Pose;
use crate::map::OccupancyGrid;
use crate::sensing::scan::LaserScan;

/// Static + obstacle + inflation layers combined into one master costmap.
#[derive(Debug, Clone)]
pub struct LayeredCostmap {
    unknown_is_lethal: bool,
    static_costs: Costmap,
    obstacles: ObstacleLayer,
    inflater: Inflater,
    master: Costmap,
    version: u64,
    last_window: CellWindow,
    /// reused buffer for the combined layers of the window being recomputed
    scratch: Vec<u8>,
}

impl LayeredCostmap {
    /// Builds the static and inflation layers for a map; `footprint` gives the inscribed radius
    /// (pass the footprint the planner plans for, padded or not).
    pub fn new(map: &OccupancyGrid, config: &CostmapConfig, footprint: &Footprint) -> Self {
        let geometry = map.geometry;
        let static_costs = super::static_layer::static_costs(map, config.unknown_is_lethal);
        let kernel = InflationKernel::new(
            geometry.resolution_m,
            footprint.inscribed_radius_m(),
            config.inflation_radius_m,
            config.cost_scaling_factor,
        );
        let mut obstacles = ObstacleLayer::new(geometry, config);
        let map_obstacles: Vec<bool> = static_costs.cells.iter().map(|&c| c == LETHAL).collect();
        obstacles.set_map_obstacles(&map_obstacles);
        let mut layered = Self {
            unknown_is_lethal: config.unknown_is_lethal,
            master: static_costs.clone(),
            static_costs,
            obstacles,
            inflater: Inflater::new(kernel),
            version: 0,
            last_window: CellWindow::EMPTY,
            scratch: Vec::new(),
        };
        layered.refresh(CellWindow::full(geometry.width, geometry.height));
        layered.version = 0;
        layered
    }

    /// Replaces the static layer's cells inside `window` with those of `map`, which must have
    /// this costmap's geometry (the rest of `map` is not read; another geometry changes
    /// nothing and returns `false`): the map the chair builds as it drives
    /// ([`crate::mapping`]), installed a window at a time. The obstacle layer is told the map's
    /// new obstacles there and the master is updated around the cells whose cost changed, as a
    /// scan updates it. Returns whether any static cost changed (the version then goes up).
    pub fn update_static(&mut self, map: &OccupancyGrid, window: CellWindow) -> bool {
        let g = self.static_costs.geometry;
        if map.geometry != g || map.data.len() != g.cell_count() {
            return false;
        }
        let window = window.expanded(0, g.width, g.height);
        let mut changed = CellWindow::EMPTY;
        for iy in window.y_min..window.y_max {
            for ix in window.x_min..window.x_max {
                let i = g.index(ix, iy);
                let cost = super::static_layer::static_cost(map.data[i], self.unknown_is_lethal);
                if self.static_costs.cells[i] != cost {
                    self.static_costs.cells[i] = cost;
                    changed.include(ix, iy);
                }
            }
        }
        if changed.is_empty() {
            return false;
        }
        let costs = &self.static_costs;
        self.obstacles
            .update_map_obstacles(changed, |x, y| costs.get(x, y) == Some(LETHAL));
        self.refresh_around(changed);
        true
    }

    /// Carries the version on from a costmap this one replaces (a map of another geometry):
    /// the version is then `previous + 1`, so a planner that planned on the old one sees a
    /// change.
    pub fn continue_versions_from(&mut self, previous: u64) {
        self.version = previous + 1;
    }

    /// Marks and clears the obstacle layer from one scan taken at `scan.stamp_s`, decays old
    /// marks, and updates the master costmap around the cells that changed.
    pub fn update_scan(&mut self, scan: &LaserScan) {
        let changed = self.obstacles.update(scan);
        self.refresh_around(changed);
    }

    /// Decays marks older than the decay time at `now_s` without a new scan.
    pub fn expire_marks(&mut self, now_s: f64) {
        let changed = self.obstacles.expire_marks(now_s);
        self.refresh_around(changed);
    }

    /// The combined costs.
    pub fn master(&self) -> &Costmap {
        &self.master
    }

    /// The static layer alone (the map's costs, not inflated).
    pub fn static_costmap(&self) -> &Costmap {
        &self.static_costs
    }

    /// The obstacle layer (laser marks).
    pub fn obstacles(&self) -> &ObstacleLayer {
        &self.obstacles
    }

    /// The inflation kernel in use.
    pub fn inflation(&self) -> &InflationKernel {
        self.inflater.kernel()
    }

    /// Goes up by one every time the master changes; 0 right after [`LayeredCostmap::new`].
    /// A planner recomputes when it differs from the one it planned on.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// The window of master cells the last update recomputed (empty if it changed nothing).
    pub fn last_update_window(&self) -> CellWindow {
        self.last_window
    }

    /// What a cell outside the map costs: [`LETHAL`] when `unknown_is_lethal`, else
    /// [`NO_INFORMATION`].
    pub fn outside_cost(&self) -> u8 {
        if self.unknown_is_lethal {
            LETHAL
        } else {
            NO_INFORMATION
        }
    }

    /// The footprint cost at `pose` on the master, outside the map costing
    /// [`LayeredCostmap::outside_cost`] (see [`mod@super::footprint_cost`]).
    pub fn footprint_cost(&self, footprint: &Footprint, pose: &Pose) -> u8 {
        footprint_cost_with_outside(&self.master, footprint, pose, self.outside_cost())
    }

    /// The master recomputed from scratch over the whole map (allocates; for tests and
    /// checks — [`LayeredCostmap::master`] is always equal to it).
    pub fn full_master(&self) -> Costmap {
        let mut combined = self.static_costs.clone();
        for (cost, &marked) in combined.cells.iter_mut().zip(self.obstacles.marks()) {
            if marked {
                *cost = LETHAL;
            }
        }
        super::inflation::inflate(&combined, self.inflater.kernel())
    }

    fn refresh_around(&mut self, changed: CellWindow) {
        let g = self.master.geometry;
        let window = changed.expanded(self.inflater.kernel().radius_cells(), g.width, g.height);
        self.last_window = window;
        if !window.is_empty() {
            self.refresh(window);
            self.version += 1;
        }
    }

    /// Recomputes the master inside `window` from the layers within the radius of it.
    fn refresh(&mut self, window: CellWindow) {
        let g = self.master.geometry;
        let source = window.expanded(self.inflater.kernel().radius_cells(), g.width, g.height);
        if source.is_empty() {
            return;
        }
        let (sw, sh) = (source.width(), source.height());
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.clear();
        scratch.reserve(sw * sh);
        let marks = self.obstacles.marks();
        for y in source.y_min..source.y_max {
            let row = g.index(source.x_min, y)..g.index(source.x_max, y);
            let (Some(costs), Some(marked)) =
                (self.static_costs.cells.get(row.clone()), marks.get(row))
            else {
                continue;
            };
            scratch.extend(
                costs
                    .iter()
                    .zip(marked)
                    .map(|(&cost, &m)| if m { LETHAL } else { cost }),
            );
        }
        if scratch.len() == sw * sh {
            self.inflater.inflate_in_place(&mut scratch, sw, sh);
            let (dx, dy) = (window.x_min - source.x_min, window.y_min - source.y_min);
            for y in 0..window.height() {
                let from = (y + dy) * sw + dx;
                let to = g.index(window.x_min, window.y_min + y);
                let n = window.width();
                if let (Some(src), Some(dst)) = (
                    scratch.get(from..from + n),
                    self.master.cells.get_mut(to..to + n),
                ) {
                    dst.copy_from_slice(src);
                }
            }
        }
        self.scratch = scratch;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::costmap::{FREE, INSCRIBED};
    use crate::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN};
    use nalgebra::Point2;
    use proptest::prelude::*;

    fn chair() -> Footprint {
        Footprint::rectangle(-0.24, 0.48, -0.25, 0.25).expect("valid rectangle")
    }

    /// A 10 m × 10 m room on a 5 cm grid, walls one cell thick, an unknown block in a corner.
    fn room() -> OccupancyGrid {
        let geometry = GridGeometry {
            width: 200,
            height: 200,
            resolution_m: 0.05,
            origin: Pose::new(-5.0, -5.0, 0.0),
        };
        let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
        for i in 0..200 {
            for (x, y) in [(i, 0), (i, 199), (0, i), (199, i)] {
                let index = geometry.index(x, y);
                grid.data[index] = OCCUPANCY_OCCUPIED;
            }
        }
        for y in 150..190 {
            for x in 150..190 {
                let index = geometry.index(x, y);
                grid.data[index] = OCCUPANCY_UNKNOWN;
            }
        }
        grid
    }

    fn config(unknown_is_lethal: bool) -> CostmapConfig {
        let mut c = Config::default().costmap;
        c.unknown_is_lethal = unknown_is_lethal;
        c.inflation_radius_m = 0.55;
        c.cost_scaling_factor = 3.0;
        c
    }

    fn scan(stamp_s: f64, pose: Pose, ranges: Vec<f64>) -> LaserScan {
        let n = ranges.len().max(1) as f64;
        LaserScan {
            stamp_s,
            sensor_pose: pose,
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: std::f64::consts::TAU / n,
            range_max_m: 8.0,
            ranges,
        }
    }

    fn cost_at(c: &LayeredCostmap, x: f64, y: f64) -> u8 {
        c.master().cost_at(Point2::new(x, y))
    }

    #[test]
    fn static_walls_are_inflated() {
        let c = LayeredCostmap::new(&room(), &config(false), &chair());
        assert_eq!(c.version(), 0);
        assert_eq!(*c.master(), c.full_master());
        // wall cell 0 at x ∈ [−5, −4.95); cell 4 is 4 cells = 0.20 m away: inscribed
        assert_eq!(c.master().get(0, 100), Some(LETHAL));
        assert_eq!(c.master().get(4, 100), Some(INSCRIBED));
        // cell 8: 0.40 m: 252·exp(−3·(0.40 − 0.24)) = 155.9 → 155
        assert_eq!(c.master().get(8, 100), Some(155));
        assert_eq!(c.master().get(12, 100), Some(FREE));
    }

    #[test]
    fn unknown_handling_with_and_without_unknown_is_lethal() {
        let tracked = LayeredCostmap::new(&room(), &config(false), &chair());
        assert_eq!(tracked.master().get(170, 170), Some(NO_INFORMATION));
        // unknown is not a seed: the free cell 3 cells left of the unknown block is free
        assert_eq!(tracked.master().get(147, 170), Some(FREE));
        assert_eq!(tracked.outside_cost(), NO_INFORMATION);

        let lethal = LayeredCostmap::new(&room(), &config(true), &chair());
        assert_eq!(lethal.master().get(170, 170), Some(LETHAL));
        assert_eq!(lethal.master().get(147, 170), Some(INSCRIBED));
        assert_eq!(lethal.outside_cost(), LETHAL);
        let outside = Pose::new(4.9, 0.0, 0.0);
        assert_eq!(lethal.footprint_cost(&chair(), &outside), LETHAL);
        assert_eq!(
            tracked.footprint_cost(&chair(), &outside),
            LETHAL,
            "the wall is under it"
        );
    }

    #[test]
    fn a_person_is_inflated_then_leaves_no_trail() {
        let mut c = LayeredCostmap::new(&room(), &config(true), &chair());
        // one beam straight ahead sees a person 2 m in front
        let pose = Pose::new(0.0, 0.0, 0.0);
        let mut ranges = vec![f64::INFINITY; 720];
        ranges[360] = 2.0;
        c.update_scan(&scan(0.0, pose, ranges));
        assert_eq!(c.version(), 1);
        assert_eq!(cost_at(&c, 2.0, 0.0), LETHAL);
        assert_eq!(cost_at(&c, 1.8, 0.0), INSCRIBED);
        assert_eq!(*c.master(), c.full_master());
        // the person walks off: the beam now sees the wall, the old cells are cleared
        let mut ranges = vec![f64::INFINITY; 720];
        ranges[360] = 4.9;
        c.update_scan(&scan(0.1, pose, ranges));
        assert_eq!(cost_at(&c, 2.0, 0.0), FREE);
        assert_eq!(*c.master(), c.full_master());
        // nothing seen for 2 s: the decayed marks leave only the map
        c.expire_marks(2.5);
        assert_eq!(c.obstacles().mark_count(), 0);
        assert_eq!(*c.master(), c.full_master());
        let fresh = LayeredCostmap::new(&room(), &config(true), &chair());
        assert_eq!(c.master(), fresh.master());
    }

    #[test]
    fn returns_on_a_walls_face_are_the_wall_and_one_cell_out_is_an_obstacle() {
        let mut c = LayeredCostmap::new(&room(), &config(false), &chair());
        let fresh = c.master().clone();
        // The east wall is cell 199, x ∈ [4.95, 5.0). Beams straight east from the centre
        // hitting its face just short of the boundary, on it, and in the free cell before it
        // (a real laser's noise, or the map off by a cell): the wall, nothing marked.
        let pose = Pose::new(0.0, 0.0, 0.0);
        for (k, range_m) in [4.951, 4.95, 4.949, 4.91].into_iter().enumerate() {
            let mut ranges = vec![f64::INFINITY; 720];
            ranges[360] = range_m;
            c.update_scan(&scan(0.1 * k as f64, pose, ranges));
            assert_eq!(
                c.obstacles().mark_count(),
                0,
                "return at {range_m} m marked"
            );
            assert_eq!(
                *c.master(),
                fresh,
                "return at {range_m} m changed the master"
            );
        }
        // two cells in front of the wall (cell 197) it is something else: marked and inflated
        let mut ranges = vec![f64::INFINITY; 720];
        ranges[360] = 4.87;
        c.update_scan(&scan(1.0, pose, ranges));
        assert_eq!(c.obstacles().mark_count(), 1);
        assert_eq!(c.master().get(197, 100), Some(LETHAL));
        assert_eq!(*c.master(), c.full_master());
    }

    #[test]
    fn unchanged_scans_keep_the_version() {
        let mut c = LayeredCostmap::new(&room(), &config(false), &chair());
        let ranges = vec![1.0; 720];
        c.update_scan(&scan(0.0, Pose::default(), ranges.clone()));
        let v = c.version();
        c.update_scan(&scan(0.1, Pose::default(), ranges));
        assert_eq!(c.version(), v);
        assert!(c.last_update_window().is_empty());
    }

    #[test]
    fn a_window_of_the_static_map_is_replaced_as_a_full_rebuild_would_have_it() {
        let mut c = LayeredCostmap::new(&room(), &config(false), &chair());
        // a person seen in the middle: marked
        let mut ranges = vec![f64::INFINITY; 720];
        ranges[360] = 2.0;
        c.update_scan(&scan(0.0, Pose::default(), ranges.clone()));
        let v = c.version();
        // the map learns a wall across x = 3 m (column 160, rows 60..140), and the unknown block
        // becomes free
        let mut map = room();
        let g = map.geometry;
        for y in 60..140 {
            map.data[g.index(160, y)] = OCCUPANCY_OCCUPIED;
        }
        for y in 150..190 {
            for x in 150..190 {
                map.data[g.index(x, y)] = OCCUPANCY_FREE;
            }
        }
        let window = CellWindow {
            x_min: 130,
            y_min: 50,
            x_max: 195,
            y_max: 195,
        };
        assert!(c.update_static(&map, window));
        assert_eq!(c.version(), v + 1);
        assert_eq!(c.master().get(160, 100), Some(LETHAL));
        assert_eq!(c.master().get(170, 170), Some(FREE));
        assert_eq!(cost_at(&c, 2.0, 0.0), LETHAL, "the person's mark is kept");
        assert_eq!(*c.master(), c.full_master());
        let mut rebuilt = LayeredCostmap::new(&map, &config(false), &chair());
        rebuilt.update_scan(&scan(0.0, Pose::default(), ranges));
        assert_eq!(c.master(), rebuilt.master());
        assert_eq!(c.static_costmap(), rebuilt.static_costmap());
        // a return on the new wall is the map's wall, not a mark
        let mut ranges = vec![f64::INFINITY; 720];
        ranges[360] = 3.025;
        c.update_scan(&scan(0.1, Pose::new(0.0, 0.0, 0.0), ranges));
        assert!(!c.obstacles().is_marked(160, 100), "the wall was marked");
        assert_eq!(*c.master(), c.full_master());
        // the same map again changes nothing; another geometry is refused
        let v = c.version();
        assert!(!c.update_static(&map, window));
        assert_eq!(c.version(), v);
        let mut other = map.clone();
        other.geometry.width = 10;
        assert!(!c.update_static(&other, window));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// The windowed update equals a full recompute after any sequence of random scans.
        #[test]
        fn windowed_update_equals_full_recompute(
            scans in proptest::collection::vec(
                (-4.5..4.5f64, -4.5..4.5f64, -3.2..3.2f64, 0.0..0.5f64,
                 proptest::collection::vec(
                     prop_oneof![3 => 0.1..9.0f64, 1 => Just(f64::INFINITY)], 1..90)),
                1..6),
            unknown_is_lethal in any::<bool>(),
        ) {
            let mut c = LayeredCostmap::new(&room(), &config(unknown_is_lethal), &chair());
            let mut t = 0.0;
            for (x, y, theta, dt, ranges) in scans {
                t += dt;
                c.update_scan(&scan(t, Pose::new(x, y, theta), ranges));
                prop_assert!(*c.master() == c.full_master(), "after the scan at t = {}", t);
            }
            c.expire_marks(t + 1.5);
            prop_assert!(*c.master() == c.full_master());
        }
    }
}
