//! Obstacle layer: laser returns marked as obstacles, free space cleared by ray tracing, and
//! marks that expire so people who walk away leave no trail (SPEC §4).
//!
//! One update, for a scan taken at `now_s = scan.stamp_s`, has the result of Nav2's obstacle
//! layer order (clear along every beam, then mark every return), plus decay:
//! 1. every return within `obstacle_marking_range_m` marks its cell, stamped `now_s`, unless
//!    the cell is one of the map's obstacles or next to one: that is the map's obstacle seen
//!    again ([`ObstacleLayer::set_map_obstacles`]);
//! 2. marks older than `obstacle_decay_s` (`now_s − stamp > decay`) are removed;
//! 3. every beam clears the cells it passes through, from the sensor to the return (the return's
//!    own cell excluded), or to `obstacle_clearing_range_m` when the return is farther or there
//!    is none; cells marked by this scan are never cleared by it. A NaN range is an invalid
//!    reading (REP 117: a laser that could not measure, perhaps because something is too
//!    close): it neither marks nor clears.
//!
//! The layer holds marks only: it never makes a cell of the map free. Cells outside the grid are
//! ignored. The layer knows nothing about the map's own costs; [`super::layered`] combines them.

use super::raytrace::traverse_segment;
use super::window::CellWindow;
use crate::config::CostmapConfig;
use crate::map::GridGeometry;
use crate::sensing::scan::LaserScan;

/// Laser marks on a grid, with the time each was last seen.
#[derive(Debug, Clone)]
pub struct ObstacleLayer {
    geometry: GridGeometry,
    marking_range_m: f64,
    clearing_range_m: f64,
    decay_s: f64,
    /// per cell: whether it is marked
    marked: Vec<bool>,
    /// per cell: when it was last marked (meaningful only while marked)
    stamp_s: Vec<f64>,
    /// per cell: whether it is in `listed_cells`
    listed: Vec<bool>,
    /// the cells that may be marked (a superset of the marked cells, without repeats)
    listed_cells: Vec<usize>,
    /// per cell: the number of the last update that marked it
    marked_by_update: Vec<u32>,
    update_number: u32,
    /// per cell: an obstacle of the map or next to one, so a return there is the map's own
    /// obstacle seen by the laser and is not marked (empty: no such cells; see
    /// [`ObstacleLayer::set_map_obstacles`])
    on_map_obstacle: Vec<bool>,
    /// tests only: trace every beam from the sensor (the reference the shortcut must match)
    #[cfg(test)]
    trace_whole_beams: bool,
}

impl ObstacleLayer {
    /// An empty layer on `geometry` with the ranges and decay of `config`.
    pub fn new(geometry: GridGeometry, config: &CostmapConfig) -> Self {
        let n = geometry.cell_count();
        Self {
            geometry,
            marking_range_m: config.obstacle_marking_range_m,
            clearing_range_m: config.obstacle_clearing_range_m,
            decay_s: config.obstacle_decay_s,
            marked: vec![false; n],
            stamp_s: vec![f64::NEG_INFINITY; n],
            listed: vec![false; n],
            listed_cells: Vec::new(),
            marked_by_update: vec![0; n],
            update_number: 0,
            on_map_obstacle: Vec::new(),
            #[cfg(test)]
            trace_whole_beams: false,
        }
    }

    /// Tells the layer which cells the map holds as obstacles (`lethal`, one entry per cell; a
    /// slice of another length is ignored). A return in such a cell or in one of its 8
    /// neighbours is the map's obstacle seen by the laser, and is not marked.
    ///
    /// The neighbours count because a return on a wall's face lands on either side of the cell
    /// boundary: exactly on it, rounding decides; a real laser's noise (±2–3 cm) and the map's
    /// own misalignment do the same. Marked, those returns flicker in and out as the chair
    /// moves, each one shifting the inflation around it by a cell, and every such change
    /// churns the master costmap and the planner's fields downstream of it. On the simulated
    /// office of `demo_collaborative.toml` (an exact laser), 2,370 cells changed planning
    /// weight per scan with only the map's own obstacle cells left unmarked, and a quarter of
    /// every goal's field changed value; with their neighbours too, 430 (the walking person),
    /// and a twentieth. Left unmarked, a real obstacle closer than one cell to a wall is
    /// missing from the layer, which moves the inflation by at most that cell; it lies inside
    /// the wall's inscribed band anyway, and the emergency layer brakes on the laser points
    /// themselves, not on this layer.
    pub fn set_map_obstacles(&mut self, lethal: &[bool]) {
        let (width, height) = (self.geometry.width, self.geometry.height);
        if lethal.len() != width * height {
            return;
        }
        let mut near = vec![false; lethal.len()];
        for index in (0..lethal.len()).filter(|&i| lethal[i]) {
            let (ix, iy) = self.geometry.cell(index);
            for y in iy.saturating_sub(1)..(iy + 2).min(height) {
                for x in ix.saturating_sub(1)..(ix + 2).min(width) {
                    near[self.geometry.index(x, y)] = true;
                }
            }
        }
        self.on_map_obstacle = near;
    }

    /// [`ObstacleLayer::set_map_obstacles`] for a map whose cells changed inside `window`
    /// only: the cells within one cell of it are told again from `is_lethal(ix, iy)` (the
    /// map's own obstacles, same grid). Marks already there are kept until they decay.
    pub fn update_map_obstacles(
        &mut self,
        window: CellWindow,
        is_lethal: impl Fn(usize, usize) -> bool,
    ) {
        let (width, height) = (self.geometry.width, self.geometry.height);
        if self.on_map_obstacle.len() != width * height {
            self.on_map_obstacle = vec![false; width * height];
        }
        let around = window.expanded(1, width, height);
        for iy in around.y_min..around.y_max {
            for ix in around.x_min..around.x_max {
                let near = (iy.saturating_sub(1)..(iy + 2).min(height))
                    .any(|y| (ix.saturating_sub(1)..(ix + 2).min(width)).any(|x| is_lethal(x, y)));
                let index = self.geometry.index(ix, iy);
                self.on_map_obstacle[index] = near;
            }
        }
    }

    /// The grid the marks live on.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Whether cell `(ix, iy)` is marked; `false` outside the grid.
    pub fn is_marked(&self, ix: usize, iy: usize) -> bool {
        ix < self.geometry.width
            && iy < self.geometry.height
            && self
                .marked
                .get(self.geometry.index(ix, iy))
                .copied()
                .unwrap_or(false)
    }

    /// Per cell, row-major: whether it is marked.
    pub fn marks(&self) -> &[bool] {
        &self.marked
    }

    /// The marked cells as `(ix, iy)`, in no particular order.
    pub fn marked_cells(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.listed_cells
            .iter()
            .filter(|&&i| self.marked.get(i).copied().unwrap_or(false))
            .map(|&i| self.geometry.cell(i))
    }

    /// How many cells are marked.
    pub fn mark_count(&self) -> usize {
        self.marked_cells().count()
    }

    /// Applies one scan (see the module docs) and returns the window of cells whose mark
    /// changed (empty if none). A scan with a non-finite stamp or sensor pose is ignored.
    pub fn update(&mut self, scan: &LaserScan) -> CellWindow {
        let now_s = scan.stamp_s;
        if !now_s.is_finite() || !scan.sensor_pose.is_finite() {
            return CellWindow::EMPTY;
        }
        self.update_number = self.update_number.wrapping_add(1);
        if self.update_number == 0 {
            // after 2³² updates: forget which update marked what, so no stale number matches
            self.marked_by_update.fill(0);
            self.update_number = 1;
        }
        let mut changed = CellWindow::EMPTY;
        let geometry = self.geometry;
        let inv_res = 1.0 / geometry.resolution_m;
        let (sensor_gx, sensor_gy) = geometry.grid_coords(scan.sensor_pose.position());
        let heading_in_grid = scan.sensor_pose.theta - geometry.origin.theta;

        // 1. mark
        for (i, &range_m) in scan.ranges.iter().enumerate() {
            if !scan.is_hit(range_m) || range_m > self.marking_range_m {
                continue;
            }
            let (s, c) = (heading_in_grid + scan.beam_angle(i)).sin_cos();
            let gx = sensor_gx + c * range_m * inv_res;
            let gy = sensor_gy + s * range_m * inv_res;
            if let Some((ix, iy)) = geometry.cell_of_grid_coords(gx, gy) {
                self.mark(geometry.index(ix, iy), now_s, &mut changed);
            }
        }

        // 2. decay
        self.expire(now_s, &mut changed);

        // 3. clear. Only marks left from earlier scans can be cleared, so each beam is
        // traversed only from just before the nearest such mark within its angular reach:
        // the cells of that tail are exactly the cells the whole beam would visit there (a
        // sub-segment's supercover is part of the segment's), so the result is the same as
        // tracing every beam from the sensor, at a fraction of the cost.
        let start_m = self.clearing_starts(scan, sensor_gx, sensor_gy, heading_in_grid);
        for (i, &range_m) in scan.ranges.iter().enumerate() {
            if range_m.is_nan() {
                continue;
            }
            let Some(&from_m) = start_m.get(i).filter(|d| d.is_finite()) else {
                continue;
            };
            let is_hit = scan.is_hit(range_m);
            let ends_at_return = is_hit && range_m <= self.clearing_range_m;
            let length_m = if ends_at_return {
                range_m
            } else {
                self.clearing_range_m
            };
            if from_m >= length_m {
                continue;
            }
            let (s, c) = (heading_in_grid + scan.beam_angle(i)).sin_cos();
            let from_gx = sensor_gx + c * from_m * inv_res;
            let from_gy = sensor_gy + s * from_m * inv_res;
            let end_gx = sensor_gx + c * length_m * inv_res;
            let end_gy = sensor_gy + s * length_m * inv_res;
            let end_cell = (end_gx.floor() as i64, end_gy.floor() as i64);
            let (width, height) = (geometry.width as i64, geometry.height as i64);
            traverse_segment(from_gx, from_gy, end_gx, end_gy, |x, y| {
                if ends_at_return && (x, y) == end_cell {
                    return true;
                }
                if (0..width).contains(&x) && (0..height).contains(&y) {
                    let index = geometry.index(x as usize, y as usize);
                    self.clear(index, &mut changed);
                }
                true
            });
        }
        changed
    }

    /// Per beam, the distance from the sensor (m) from which it must be traced to clear every
    /// mark an earlier scan left that it may pass through; `+∞` for beams that can meet none.
    /// A mark's cell is given an angular half-width of half its diagonal seen from the sensor
    /// (plus a beam), and is reached from its centre's distance less half a diagonal.
    fn clearing_starts(
        &self,
        scan: &LaserScan,
        sensor_gx: f64,
        sensor_gy: f64,
        heading_in_grid: f64,
    ) -> Vec<f64> {
        let beams = scan.ranges.len();
        let mut start_m = vec![f64::INFINITY; beams];
        #[cfg(test)]
        if self.trace_whole_beams {
            start_m.fill(0.0);
            return start_m;
        }
        let increment = scan.angle_increment_rad;
        // the shortcut needs an angular spacing to reason with, of at least a hundredth of a
        // degree and at most half a turn, and a finite start; a scan from outside that has
        // none of these (a single beam, or nonsense) has every beam traced whole
        let spacing_usable = increment.is_finite()
            && (MIN_SHORTCUT_INCREMENT_RAD..=std::f64::consts::PI).contains(&increment.abs());
        if beams < 2 || !spacing_usable || !scan.angle_min_rad.is_finite() {
            start_m.fill(0.0);
            return start_m;
        }
        let resolution_m = self.geometry.resolution_m;
        let half_diagonal_m = std::f64::consts::FRAC_1_SQRT_2 * resolution_m;
        // beams a whole turn apart look the same way: at least 2, as |increment| ≤ π
        let full_turn = ((std::f64::consts::TAU / increment.abs()).round() as i64).max(2);
        for &index in &self.listed_cells {
            let is_old_mark = self.marked.get(index) == Some(&true)
                && self.marked_by_update.get(index) != Some(&self.update_number);
            if !is_old_mark {
                continue;
            }
            let (ix, iy) = self.geometry.cell(index);
            let dx = (ix as f64 + 0.5 - sensor_gx) * resolution_m;
            let dy = (iy as f64 + 0.5 - sensor_gy) * resolution_m;
            let distance_m = dx.hypot(dy);
            let nearest_m = (distance_m - half_diagonal_m).max(0.0);
            if distance_m <= 2.0 * half_diagonal_m {
                // next to the sensor: any beam may cross it
                start_m.iter_mut().for_each(|d| *d = d.min(0.0));
                continue;
            }
            // the cell's direction from the first beam, within one turn in the beams' sense
            // of rotation (any heading and any start angle), so its beam index is in
            // [0, full_turn]
            let bearing = (dy.atan2(dx) - heading_in_grid - scan.angle_min_rad)
                .rem_euclid(std::f64::consts::TAU);
            let bearing = if increment > 0.0 {
                bearing
            } else {
                bearing - std::f64::consts::TAU
            };
            let half_width = (half_diagonal_m / distance_m).asin() + increment.abs();
            let centre = (bearing / increment).round() as i64;
            let reach = (half_width / increment.abs()).ceil() as i64;
            for k in (centre - reach)..=(centre + reach) {
                // every beam that looks along direction k: one per turn the scan covers
                let mut i = usize::try_from(k.rem_euclid(full_turn)).unwrap_or(usize::MAX);
                while let Some(d) = start_m.get_mut(i) {
                    *d = d.min(nearest_m);
                    i += full_turn as usize;
                }
            }
        }
        start_m
    }

    /// Removes the marks older than the decay time at `now_s`, without a scan (e.g. when the
    /// laser stops). Returns the window of cells whose mark changed.
    pub fn expire_marks(&mut self, now_s: f64) -> CellWindow {
        let mut changed = CellWindow::EMPTY;
        if now_s.is_finite() {
            self.expire(now_s, &mut changed);
        }
        changed
    }

    fn mark(&mut self, index: usize, now_s: f64, changed: &mut CellWindow) {
        if self.on_map_obstacle.get(index) == Some(&true) {
            return;
        }
        let (Some(marked), Some(stamp), Some(by), Some(listed)) = (
            self.marked.get_mut(index),
            self.stamp_s.get_mut(index),
            self.marked_by_update.get_mut(index),
            self.listed.get_mut(index),
        ) else {
            return;
        };
        *stamp = now_s;
        *by = self.update_number;
        if !*marked {
            *marked = true;
            let (ix, iy) = self.geometry.cell(index);
            changed.include(ix, iy);
        }
        if !*listed {
            *listed = true;
            self.listed_cells.push(index);
        }
    }

    fn clear(&mut self, index: usize, changed: &mut CellWindow) {
        let Some(marked) = self.marked.get_mut(index) else {
            return;
        };
        if *marked && self.marked_by_update.get(index) != Some(&self.update_number) {
            *marked = false;
            let (ix, iy) = self.geometry.cell(index);
            changed.include(ix, iy);
        }
    }

    fn expire(&mut self, now_s: f64, changed: &mut CellWindow) {
        let decay_s = self.decay_s;
        let geometry = self.geometry;
        let marked = &mut self.marked;
        let stamp_s = &self.stamp_s;
        let listed = &mut self.listed;
        self.listed_cells.retain(|&index| {
            let is_marked = marked.get(index).copied().unwrap_or(false);
            let is_stale = stamp_s
                .get(index)
                .is_none_or(|&stamp| now_s - stamp > decay_s);
            if is_marked && !is_stale {
                return true;
            }
            if is_marked {
                if let Some(m) = marked.get_mut(index) {
                    *m = false;
                }
                let (ix, iy) = geometry.cell(index);
                changed.include(ix, iy);
            }
            if let Some(l) = listed.get_mut(index) {
                *l = false;
            }
            false
        });
    }
}

/// The finest angular spacing between beams the clearing shortcut reasons with (a hundredth
/// of a degree; lasers have a tenth or more). A finer one would make a cell span thousands of
/// beams: such a scan has every beam traced whole.
const MIN_SHORTCUT_INCREMENT_RAD: f64 = 1.745e-4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::geometry::Pose;

    fn config() -> CostmapConfig {
        let mut c = Config::default().costmap;
        c.obstacle_marking_range_m = 6.0;
        c.obstacle_clearing_range_m = 8.0;
        c.obstacle_decay_s = 1.0;
        c
    }

    fn geometry() -> GridGeometry {
        GridGeometry {
            width: 200,
            height: 200,
            resolution_m: 0.05,
            origin: Pose::new(-5.0, -5.0, 0.0),
        }
    }

    /// A one-beam scan from `(x, y)` along `bearing_rad`.
    fn beam(stamp_s: f64, x: f64, y: f64, bearing_rad: f64, range_m: f64) -> LaserScan {
        LaserScan {
            stamp_s,
            sensor_pose: Pose::new(x, y, 0.0),
            angle_min_rad: bearing_rad,
            angle_increment_rad: 0.0,
            range_max_m: 8.0,
            ranges: vec![range_m],
        }
    }

    fn cell(layer: &ObstacleLayer, x: f64, y: f64) -> (usize, usize) {
        layer
            .geometry()
            .cell_of(nalgebra::Point2::new(x, y))
            .expect("inside the test grid")
    }

    #[test]
    fn a_return_marks_its_cell() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        let changed = layer.update(&beam(0.0, 0.0, 0.0, 0.0, 2.02));
        let (ix, iy) = cell(&layer, 2.02, 0.0);
        assert!(layer.is_marked(ix, iy));
        assert_eq!(layer.mark_count(), 1);
        assert_eq!(changed, {
            let mut w = CellWindow::EMPTY;
            w.include(ix, iy);
            w
        });
    }

    #[test]
    fn returns_beyond_the_marking_range_are_not_marked() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        assert!(layer.update(&beam(0.0, -4.0, 0.0, 0.0, 6.5)).is_empty());
        assert_eq!(layer.mark_count(), 0);
    }

    #[test]
    fn ray_clearing_removes_a_moved_obstacles_old_cells() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        // a person 1.5 m ahead, then the person walks away and the beam sees the wall at 3 m
        layer.update(&beam(0.0, 0.0, 0.0, 0.0, 1.52));
        let old = cell(&layer, 1.52, 0.0);
        assert!(layer.is_marked(old.0, old.1));
        let changed = layer.update(&beam(0.1, 0.0, 0.0, 0.0, 3.02));
        assert!(
            !layer.is_marked(old.0, old.1),
            "old cell cleared by the ray"
        );
        let wall = cell(&layer, 3.02, 0.0);
        assert!(layer.is_marked(wall.0, wall.1));
        assert_eq!(layer.mark_count(), 1);
        assert!(changed.contains(old.0, old.1) && changed.contains(wall.0, wall.1));
    }

    #[test]
    fn a_no_hit_beam_clears_to_the_clearing_range() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        layer.update(&beam(0.0, -4.0, 0.0, 0.0, 5.0)); // mark at x = 1.0
        let near = cell(&layer, 1.0, 0.0);
        assert!(layer.is_marked(near.0, near.1));
        layer.update(&beam(0.1, -4.0, 0.0, 0.0, f64::INFINITY));
        assert!(!layer.is_marked(near.0, near.1));
        // a mark beyond the clearing range (8 m) is not cleared by a no-hit beam
        let mut layer = ObstacleLayer::new(geometry(), &config());
        layer.update(&beam(0.0, 0.0, -4.5, std::f64::consts::FRAC_PI_2, 4.0));
        let far = cell(&layer, 0.0, -0.5);
        layer.update(&beam(
            0.1,
            0.0,
            -8.6,
            std::f64::consts::FRAC_PI_2,
            f64::INFINITY,
        ));
        assert!(layer.is_marked(far.0, far.1), "8.1 m away: beyond clearing");
    }

    #[test]
    fn an_invalid_reading_neither_marks_nor_clears() {
        // REP 117: NaN is a beam that could not measure; what it passes may still be there
        let mut layer = ObstacleLayer::new(geometry(), &config());
        layer.update(&beam(0.0, -4.0, 0.0, 0.0, 5.0)); // mark at x = 1.0
        let near = cell(&layer, 1.0, 0.0);
        let changed = layer.update(&beam(0.1, -4.0, 0.0, 0.0, f64::NAN));
        assert!(layer.is_marked(near.0, near.1), "a NaN beam cleared a mark");
        assert!(changed.is_empty());
        assert_eq!(layer.mark_count(), 1);
    }

    #[test]
    fn marks_decay_after_the_decay_time() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        layer.update(&beam(0.0, 0.0, 0.0, 0.0, 1.02));
        let c = cell(&layer, 1.02, 0.0);
        // a later scan that does not see the cell (looks the other way)
        layer.update(&beam(1.0, 0.0, 0.0, std::f64::consts::PI, 1.02));
        assert!(
            layer.is_marked(c.0, c.1),
            "1.0 s old: not older than the decay time"
        );
        let changed = layer.expire_marks(1.01);
        assert!(!layer.is_marked(c.0, c.1), "1.01 s old: gone");
        assert!(changed.contains(c.0, c.1));
        assert_eq!(layer.mark_count(), 1, "the other mark (1.0 s) is fresh");
    }

    #[test]
    fn seeing_a_cell_again_refreshes_its_mark() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        for k in 0..30 {
            let changed = layer.update(&beam(0.1 * k as f64, 0.0, 0.0, 0.3, 2.0));
            assert_eq!(
                changed.is_empty(),
                k > 0,
                "scan {k}: nothing changes after the first"
            );
        }
        assert_eq!(layer.mark_count(), 1);
        assert_eq!(layer.listed_cells.len(), 1, "no repeated entries");
    }

    #[test]
    fn a_grazing_beam_does_not_clear_this_scans_own_marks() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        // two beams: the first ends at (2, 0.02); the second passes through that cell
        let scan = LaserScan {
            stamp_s: 0.0,
            sensor_pose: Pose::new(0.0, 0.0, 0.0),
            angle_min_rad: 0.01,
            angle_increment_rad: -0.01,
            range_max_m: 8.0,
            ranges: vec![2.0001, 4.0],
        };
        layer.update(&scan);
        let c = cell(&layer, 2.0001 * 0.01f64.cos(), 2.0001 * 0.01f64.sin());
        assert!(layer.is_marked(c.0, c.1));
        assert_eq!(layer.mark_count(), 2);
    }

    #[test]
    fn invalid_scans_are_ignored() {
        let mut layer = ObstacleLayer::new(geometry(), &config());
        assert!(layer.update(&beam(f64::NAN, 0.0, 0.0, 0.0, 1.0)).is_empty());
        assert!(
            layer
                .update(&beam(0.0, f64::INFINITY, 0.0, 0.0, 1.0))
                .is_empty()
        );
        assert_eq!(layer.mark_count(), 0);
        // a sensor outside the grid still marks returns that land inside
        layer.update(&beam(0.0, -6.0, 0.0, 0.0, 2.0));
        assert_eq!(layer.mark_count(), 1);
    }

    proptest::proptest! {
        /// Tracing each beam only from the nearest old mark it may meet clears exactly what
        /// tracing every beam from the sensor clears.
        #[test]
        fn clearing_shortcut_matches_tracing_whole_beams(
            scans in proptest::collection::vec(
                (-1.5..1.5f64, -1.5..1.5f64, -3.2..3.2f64,
                 proptest::collection::vec(proptest::prop_oneof![0.3..7.0f64, proptest::strategy::Just(f64::INFINITY)], 90)),
                1..6),
        ) {
            let mut fast = ObstacleLayer::new(geometry(), &config());
            let mut reference = ObstacleLayer::new(geometry(), &config());
            reference.trace_whole_beams = true;
            for (k, (x, y, theta, ranges)) in scans.into_iter().enumerate() {
                let scan = LaserScan {
                    stamp_s: 0.1 * k as f64,
                    sensor_pose: Pose::new(x, y, theta),
                    angle_min_rad: 0.0,
                    angle_increment_rad: std::f64::consts::TAU / 90.0,
                    range_max_m: 8.0,
                    ranges,
                };
                let a = fast.update(&scan);
                let b = reference.update(&scan);
                proptest::prop_assert_eq!(fast.marks(), reference.marks());
                proptest::prop_assert_eq!(a, b);
            }
        }

        /// The same for scans narrower than a turn, clockwise or counter-clockwise, from any
        /// start angle and any heading: a mark behind the first beam's direction (across the
        /// ±π cut) is still found by the beams that pass through it.
        #[test]
        fn clearing_shortcut_matches_for_partial_scans_from_any_angle(
            scans in proptest::collection::vec(
                (-1.5..1.5f64, -1.5..1.5f64, -9.5..9.5f64, -9.5..9.5f64,
                 proptest::collection::vec(proptest::prop_oneof![0.3..7.0f64, proptest::strategy::Just(f64::INFINITY)], 68)),
                1..6),
            clockwise in proptest::bool::ANY,
        ) {
            let mut fast = ObstacleLayer::new(geometry(), &config());
            let mut reference = ObstacleLayer::new(geometry(), &config());
            reference.trace_whole_beams = true;
            // 270° in 68 beams
            let increment = 1.5 * std::f64::consts::PI / 67.0;
            for (k, (x, y, theta, angle_min_rad, ranges)) in scans.into_iter().enumerate() {
                let scan = LaserScan {
                    stamp_s: 0.1 * k as f64,
                    sensor_pose: Pose::new(x, y, theta),
                    angle_min_rad,
                    angle_increment_rad: if clockwise { -increment } else { increment },
                    range_max_m: 8.0,
                    ranges,
                };
                let a = fast.update(&scan);
                let b = reference.update(&scan);
                proptest::prop_assert_eq!(fast.marks(), reference.marks());
                proptest::prop_assert_eq!(a, b);
            }
        }
    }

    /// A scan from outside with absurd angles (the fuzzer's: a start of -2e300 rad, a spacing
    /// of 1e-300) after one that left marks: no overflow, no endless loop, and the marks it
    /// clears are those every beam traced whole clears.
    #[test]
    fn absurd_scan_angles_fall_back_to_tracing_every_beam() {
        for (angle_min_rad, angle_increment_rad) in [
            (-2e300, 0.35),
            (0.0, 1e-300),
            (1e300, 1e-300),
            (0.0, 7.0),
            (f64::NAN, 0.1),
        ] {
            let mut fast = ObstacleLayer::new(geometry(), &config());
            let mut reference = ObstacleLayer::new(geometry(), &config());
            reference.trace_whole_beams = true;
            let ranges: Vec<f64> = (0..40).map(|i| 1.0 + 0.1 * f64::from(i)).collect();
            let first = LaserScan {
                stamp_s: 0.0,
                sensor_pose: Pose::new(0.0, 0.0, 0.3),
                angle_min_rad: -3.0,
                angle_increment_rad: 0.15,
                range_max_m: 8.0,
                ranges: ranges.clone(),
            };
            fast.update(&first);
            reference.update(&first);
            assert!(fast.mark_count() > 0);
            let absurd = LaserScan {
                stamp_s: 0.1,
                angle_min_rad,
                angle_increment_rad,
                ranges: ranges.iter().map(|r| r + 1.0).collect(),
                ..first
            };
            assert_eq!(
                fast.update(&absurd),
                reference.update(&absurd),
                "{angle_min_rad} {angle_increment_rad}"
            );
            assert_eq!(fast.marks(), reference.marks());
        }
    }
}
