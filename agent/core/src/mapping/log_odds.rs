//! The log-odds occupancy grid the mapper builds from the laser (SPEC §15, revision 2).
//!
//! Each cell holds `l = ln(p / (1 − p))` of its being occupied; `0` (p = ½) is a cell no beam
//! has told anything about. A scan taken at a sensor pose updates it beam by beam:
//!
//! - a return (`LaserScan::is_hit`) adds `l_hit` to the cell the beam ended in and `l_miss`
//!   (negative) to every other cell the beam passed through ([`traverse_segment`], the same
//!   supercover walk the costmap's clearing uses);
//! - a beam with no return (`∞` or beyond `range_max_m`) saw free space up to `range_max_m`
//!   only: it adds `l_miss` to the cells up to there and marks no hit;
//! - an invalid reading (NaN) changes nothing.
//!
//! Within one scan each cell is updated at most once, and a hit wins over a miss (as
//! Cartographer inserts a range finder's data): the cells near the sensor, which every beam
//! crosses, are not driven to the clamp by a single scan, and a wall cell grazed by a beam that
//! ends in its neighbour keeps the hit. Log-odds are clamped to `[l_min, l_max]` so that a
//! cell can change its mind (a person who walked away) within a few scans.
//!
//! The grid grows as the chair drives: before a scan is inserted, the grid is enlarged (data
//! copied, cells aligned to one lattice anchored at [`LogOddsGrid::new`]'s `anchor`) to cover
//! everything the scan can reach, `range_max_m` around the sensor, plus `growth_margin_m` so
//! that growing is rare. A real chair does not know how large the building is, so no bound is
//! assumed; a grid that is already large enough never moves, which keeps the cells of
//! [`LogOddsGrid::occupancy_grid`] stable for the costmap.

use nalgebra::Point2;

use super::config::MappingConfig;
use crate::costmap::raytrace::traverse_segment;
use crate::geometry::{Pose, ceil_to_i64, floor_to_i64};
use crate::map::{
    GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid,
};
use crate::sensing::scan::LaserScan;

/// How far past a return its endpoint is taken along the beam, m: a simulated return lies
/// exactly on the face of the cell it hit, and rounding must not put it in the free cell before.
pub(super) const HIT_DEPTH_M: f64 = 1e-6;

/// A log-odds occupancy grid on a fixed lattice that grows to what the scans reach.
#[derive(Debug, Clone)]
pub struct LogOddsGrid {
    resolution_m: f64,
    /// map-frame point of the lattice's cell (0, 0) lower-left corner
    anchor: Point2<f64>,
    /// lattice cell of this grid's cell (0, 0)
    offset: (i64, i64),
    width: usize,
    height: usize,
    cells: Vec<f32>,
    /// the scan that last updated each cell (so a scan updates a cell once)
    stamp: Vec<u32>,
    scans: u32,
    l_hit: f32,
    l_miss: f32,
    l_min: f32,
    l_max: f32,
    l_occupied: f32,
    l_free: f32,
    growth_margin_m: f64,
}

/// `ln(p / (1 − p))`
pub fn log_odds(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// The probability of a log-odds value.
pub fn probability(l: f64) -> f64 {
    1.0 / (1.0 + (-l).exp())
}

impl LogOddsGrid {
    /// An empty grid (no cells) on the lattice of `config.resolution_m` whose cell (0, 0) has
    /// its lower-left corner at `anchor` (map frame). Maps built to be compared with a known map
    /// use that map's origin as the anchor, so that cells coincide.
    pub fn new(config: &MappingConfig, anchor: Point2<f64>) -> Self {
        Self {
            resolution_m: config.resolution_m,
            anchor,
            offset: (0, 0),
            width: 0,
            height: 0,
            cells: Vec::new(),
            stamp: Vec::new(),
            scans: 0,
            l_hit: log_odds(config.hit_probability) as f32,
            l_miss: log_odds(config.miss_probability) as f32,
            l_min: log_odds(config.clamp_min_probability) as f32,
            l_max: log_odds(config.clamp_max_probability) as f32,
            l_occupied: log_odds(config.occupied_probability) as f32,
            l_free: log_odds(config.free_probability) as f32,
            growth_margin_m: config.growth_margin_m,
        }
    }

    /// Size, resolution and placement of the grid now (origin yaw 0).
    pub fn geometry(&self) -> GridGeometry {
        GridGeometry {
            width: self.width,
            height: self.height,
            resolution_m: self.resolution_m,
            origin: Pose::new(
                self.anchor.x + self.offset.0 as f64 * self.resolution_m,
                self.anchor.y + self.offset.1 as f64 * self.resolution_m,
                0.0,
            ),
        }
    }

    /// The log-odds of every cell, row-major, row 0 at the bottom.
    pub fn cells(&self) -> &[f32] {
        &self.cells
    }

    /// The log-odds of a cell of this grid, `None` outside it.
    pub fn get(&self, ix: usize, iy: usize) -> Option<f32> {
        (ix < self.width && iy < self.height).then(|| self.cells[iy * self.width + ix])
    }

    /// The log-odds at a map-frame point (0 = unknown outside the grid).
    pub fn log_odds_at(&self, point: Point2<f64>) -> f32 {
        self.geometry()
            .cell_of(point)
            .and_then(|(ix, iy)| self.get(ix, iy))
            .unwrap_or(0.0)
    }

    /// Whether a log-odds value reads as occupied in [`LogOddsGrid::occupancy_grid`].
    pub fn is_occupied(&self, l: f32) -> bool {
        l >= self.l_occupied
    }

    /// Scans inserted so far.
    pub fn scans_inserted(&self) -> u32 {
        self.scans
    }

    /// The map as the costmap layers and the planner take it: `100` where the probability is
    /// at least `occupied_probability`, `0` where it is at most `free_probability`, `-1`
    /// (unknown, SPEC §4's 255 in the costmap) everywhere else, which includes every cell no
    /// beam reached.
    pub fn occupancy_grid(&self) -> OccupancyGrid {
        OccupancyGrid {
            geometry: self.geometry(),
            data: self.cells.iter().map(|&l| self.occupancy(l)).collect(),
        }
    }

    /// The cells `[x0, x1) × [y0, y1)` of this grid (clipped to it) as an occupancy grid of
    /// their own, placed where they lie: the patch a [`super::MapUpdate`] carries.
    pub fn occupancy_window(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> OccupancyGrid {
        let (x1, y1) = (x1.min(self.width), y1.min(self.height));
        let (x0, y0) = (x0.min(x1), y0.min(y1));
        let g = self.geometry();
        let mut data = Vec::with_capacity((x1 - x0) * (y1 - y0));
        for iy in y0..y1 {
            let row = &self.cells[iy * self.width + x0..iy * self.width + x1];
            data.extend(row.iter().map(|&l| self.occupancy(l)));
        }
        OccupancyGrid {
            geometry: GridGeometry {
                width: x1 - x0,
                height: y1 - y0,
                resolution_m: self.resolution_m,
                origin: Pose::new(
                    g.origin.x + x0 as f64 * self.resolution_m,
                    g.origin.y + y0 as f64 * self.resolution_m,
                    0.0,
                ),
            },
            data,
        }
    }

    /// The occupancy value of a log-odds (see [`LogOddsGrid::occupancy_grid`]).
    fn occupancy(&self, l: f32) -> i8 {
        if l >= self.l_occupied {
            OCCUPANCY_OCCUPIED
        } else if l <= self.l_free {
            OCCUPANCY_FREE
        } else {
            OCCUPANCY_UNKNOWN
        }
    }

    /// Lattice cell of a map-frame point (continuous lattice coordinates).
    fn lattice_coords(&self, p: Point2<f64>) -> (f64, f64) {
        (
            (p.x - self.anchor.x) / self.resolution_m,
            (p.y - self.anchor.y) / self.resolution_m,
        )
    }

    /// Enlarges the grid (never shrinks it) to hold the map-frame box `[lo, hi]` plus the
    /// growth margin; does nothing when it already holds the box.
    pub fn ensure_covers(&mut self, lo: Point2<f64>, hi: Point2<f64>) {
        let (lx, ly) = self.lattice_coords(lo);
        let (hx, hy) = self.lattice_coords(hi);
        let (x0, y0) = (floor_to_i64(lx), floor_to_i64(ly));
        let (x1, y1) = (ceil_to_i64(hx), ceil_to_i64(hy));
        let (ox, oy) = self.offset;
        let (w, h) = (self.width as i64, self.height as i64);
        if w > 0 && h > 0 && x0 >= ox && y0 >= oy && x1 <= ox + w && y1 <= oy + h {
            return;
        }
        let margin = ceil_to_i64(self.growth_margin_m / self.resolution_m);
        let (nx0, ny0, nx1, ny1) = if w > 0 && h > 0 {
            (
                ox.min(x0 - margin),
                oy.min(y0 - margin),
                (ox + w).max(x1 + margin),
                (oy + h).max(y1 + margin),
            )
        } else {
            (x0 - margin, y0 - margin, x1 + margin, y1 + margin)
        };
        let (nw, nh) = ((nx1 - nx0) as usize, (ny1 - ny0) as usize);
        let mut cells = vec![0.0f32; nw * nh];
        let mut stamp = vec![0u32; nw * nh];
        for iy in 0..self.height {
            let ny = (oy + iy as i64 - ny0) as usize;
            let nx = (ox - nx0) as usize;
            let src = iy * self.width..(iy + 1) * self.width;
            let dst = ny * nw + nx..ny * nw + nx + self.width;
            cells[dst.clone()].copy_from_slice(&self.cells[src.clone()]);
            stamp[dst].copy_from_slice(&self.stamp[src]);
        }
        self.offset = (nx0, ny0);
        self.width = nw;
        self.height = nh;
        self.cells = cells;
        self.stamp = stamp;
    }

    /// Inserts a scan as if taken at `sensor_pose` (map frame; the scan's own `sensor_pose` is
    /// not used, so a corrected pose can be given). See the module docs.
    pub fn insert(&mut self, scan: &LaserScan, sensor_pose: &Pose) {
        if !(sensor_pose.is_finite() && scan.range_max_m.is_finite() && scan.range_max_m > 0.0) {
            return;
        }
        let reach = scan.range_max_m + self.resolution_m;
        let o = sensor_pose.position();
        self.ensure_covers(
            Point2::new(o.x - reach, o.y - reach),
            Point2::new(o.x + reach, o.y + reach),
        );
        self.scans = self.scans.wrapping_add(1).max(1);
        let stamp = self.scans;
        let (gx, gy) = self.grid_coords(o);
        // hits first, so that a miss of another beam cannot undo them in this scan
        let mut ends = Vec::with_capacity(scan.ranges.len());
        for (i, &r) in scan.ranges.iter().enumerate() {
            if r.is_nan() {
                continue;
            }
            let angle = sensor_pose.theta + scan.beam_angle(i);
            let (s, c) = angle.sin_cos();
            let hit = scan.is_hit(r);
            let length = if hit {
                r + HIT_DEPTH_M
            } else {
                scan.range_max_m
            };
            let (ex, ey) = (
                gx + c * length / self.resolution_m,
                gy + s * length / self.resolution_m,
            );
            if hit {
                let (cx, cy) = (floor_to_i64(ex), floor_to_i64(ey));
                self.update(cx, cy, self.l_hit, stamp);
            }
            ends.push((ex, ey, hit));
        }
        for (ex, ey, hit) in ends {
            let end = (floor_to_i64(ex), floor_to_i64(ey));
            traverse_segment(gx, gy, ex, ey, |cx, cy| {
                if !(hit && (cx, cy) == end) {
                    self.update(cx, cy, self.l_miss, stamp);
                }
                true
            });
        }
    }

    /// A map-frame point in this grid's continuous cell coordinates.
    fn grid_coords(&self, p: Point2<f64>) -> (f64, f64) {
        let (lx, ly) = self.lattice_coords(p);
        (lx - self.offset.0 as f64, ly - self.offset.1 as f64)
    }

    /// Adds `delta` to a cell unless this scan already updated it; clamps.
    fn update(&mut self, cx: i64, cy: i64, delta: f32, stamp: u32) {
        if cx < 0 || cy < 0 || cx as usize >= self.width || cy as usize >= self.height {
            return;
        }
        let i = cy as usize * self.width + cx as usize;
        if self.stamp[i] == stamp {
            return;
        }
        self.stamp[i] = stamp;
        self.cells[i] = (self.cells[i] + delta).clamp(self.l_min, self.l_max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(ranges: Vec<f64>, angle_min: f64, increment: f64) -> LaserScan {
        LaserScan {
            stamp_s: 0.0,
            sensor_pose: Pose::default(),
            angle_min_rad: angle_min,
            angle_increment_rad: increment,
            range_max_m: 2.0,
            ranges,
        }
    }

    fn config() -> MappingConfig {
        MappingConfig {
            resolution_m: 0.1,
            growth_margin_m: 0.0,
            ..MappingConfig::default()
        }
    }

    #[test]
    fn a_return_marks_its_cell_and_clears_the_cells_before_it() {
        let mut grid = LogOddsGrid::new(&config(), Point2::origin());
        // one beam along +x from (0.05, 0.05): returns at 1.0 m, on the face of cell 10
        grid.insert(&scan(vec![0.95], 0.0, 0.1), &Pose::new(0.05, 0.05, 0.0));
        let g = grid.geometry();
        let at = |x: f64| grid.log_odds_at(Point2::new(x, 0.05));
        let (l_hit, l_miss) = (log_odds(0.7) as f32, log_odds(0.4) as f32);
        assert_eq!(at(1.05), l_hit);
        for k in 0..10 {
            assert_eq!(at(0.05 + 0.1 * k as f64), l_miss, "cell {k}");
        }
        assert_eq!(at(1.15), 0.0, "nothing beyond the return");
        assert_eq!(grid.log_odds_at(Point2::new(0.05, 0.25)), 0.0);
        // the grid covers the laser's reach around the sensor
        assert!(g.width >= 40 && g.height >= 40, "{g:?}");
        let map = grid.occupancy_grid();
        assert_eq!(
            map.value_at(Point2::new(1.05, 0.05)),
            Some(OCCUPANCY_OCCUPIED)
        );
        // one miss (p = 0.4) is not yet free
        assert_eq!(
            map.value_at(Point2::new(0.55, 0.05)),
            Some(OCCUPANCY_UNKNOWN)
        );
        grid.insert(&scan(vec![0.95], 0.0, 0.1), &Pose::new(0.05, 0.05, 0.0));
        let map = grid.occupancy_grid();
        assert_eq!(map.value_at(Point2::new(0.55, 0.05)), Some(OCCUPANCY_FREE));
        assert_eq!(
            map.value_at(Point2::new(1.55, 0.05)),
            Some(OCCUPANCY_UNKNOWN)
        );
    }

    #[test]
    fn no_return_clears_to_range_max_only_and_nan_changes_nothing() {
        let mut grid = LogOddsGrid::new(&config(), Point2::origin());
        let pose = Pose::new(0.05, 0.05, 0.0);
        grid.insert(
            &scan(
                vec![f64::INFINITY, f64::NAN, 7.0],
                0.0,
                0.5 * std::f64::consts::PI,
            ),
            &pose,
        );
        let l_miss = log_odds(0.4) as f32;
        // +x: cleared to 2 m (the cell holding 2.05), no hit anywhere
        assert_eq!(grid.log_odds_at(Point2::new(2.05, 0.05)), l_miss);
        assert_eq!(grid.log_odds_at(Point2::new(2.15, 0.05)), 0.0);
        // +y (NaN): untouched beyond the sensor's own cell
        assert_eq!(grid.log_odds_at(Point2::new(0.05, 0.55)), 0.0);
        // −x: 7 m > range max is a no-return, cleared to 2 m
        assert_eq!(grid.log_odds_at(Point2::new(-1.85, 0.05)), l_miss);
        assert_eq!(grid.log_odds_at(Point2::new(-2.05, 0.05)), 0.0);
        assert!(grid.cells().iter().all(|&l| l <= 0.0), "no hit marked");
    }

    #[test]
    fn a_hit_wins_over_a_miss_of_the_same_scan_and_values_are_clamped() {
        let mut grid = LogOddsGrid::new(&config(), Point2::origin());
        let pose = Pose::new(0.05, 0.05, 0.0);
        // beam 0 ends in cell 5; beam 1 (a hair to the side) passes through it to 1.5 m
        let s = scan(vec![0.5, 1.5], 0.0, 1e-4);
        for _ in 0..50 {
            grid.insert(&s, &pose);
        }
        let l = grid.log_odds_at(Point2::new(0.55, 0.05));
        assert_eq!(l, log_odds(0.97) as f32, "clamped at l_max");
        let free = grid.log_odds_at(Point2::new(0.25, 0.05));
        assert_eq!(free, log_odds(0.12) as f32, "clamped at l_min");
    }

    #[test]
    fn the_grid_grows_and_keeps_what_it_had() {
        let mut grid = LogOddsGrid::new(&config(), Point2::new(-0.3, 0.2));
        let s = scan(vec![0.95], 0.0, 0.1);
        grid.insert(&s, &Pose::new(0.05, 0.25, 0.0));
        let before = grid.occupancy_grid();
        let g0 = grid.geometry();
        grid.insert(&s, &Pose::new(-9.95, 7.25, 0.0));
        let g1 = grid.geometry();
        assert!(g1.width > g0.width && g1.height > g0.height);
        // cells stay on the lattice of the anchor
        let shift = (g1.origin.x - (-0.3)) / 0.1;
        assert!((shift - shift.round()).abs() < 1e-9, "{g1:?}");
        let after = grid.occupancy_grid();
        for iy in 0..g0.height {
            for ix in 0..g0.width {
                let p = g0.cell_center(ix, iy);
                assert_eq!(after.value_at(p), before.get(ix, iy), "cell {ix},{iy}");
            }
        }
        assert_eq!(
            after.value_at(Point2::new(-8.95, 7.25)),
            Some(OCCUPANCY_OCCUPIED)
        );
    }

    #[test]
    fn unknown_cells_cost_no_information_in_the_costmap() {
        let mut grid = LogOddsGrid::new(&config(), Point2::origin());
        grid.insert(&scan(vec![0.95], 0.0, 0.1), &Pose::new(0.05, 0.05, 0.0));
        let costs = crate::costmap::static_layer::static_costs(&grid.occupancy_grid(), false);
        let g = grid.geometry();
        let (ix, iy) = g.cell_of(Point2::new(0.05, 1.05)).expect("inside");
        assert_eq!(costs.cells[g.index(ix, iy)], crate::costmap::NO_INFORMATION);
        let (ix, iy) = g.cell_of(Point2::new(1.05, 0.05)).expect("inside");
        assert_eq!(costs.cells[g.index(ix, iy)], crate::costmap::LETHAL);
    }
}
