//! The mapper as it runs beside the controller ([`MapFeed`]): each new scan inserted, and what
//! it changed handed to the controller as a [`MapUpdate`] (see
//! [`crate::controller::Controller::install_map`]).

use nalgebra::Point2;

use super::{Insertion, Mapper, MappingConfig};
use crate::geometry::{Pose, ceil_to_i64, floor_to_i64};
use crate::map::{GridGeometry, OCCUPANCY_UNKNOWN, OccupancyGrid};
use crate::sensing::scan::LaserScan;

/// A change of the map for the controller: the cells that may have changed, and the correction
/// the poses are to be placed with.
#[derive(Debug, Clone, PartialEq)]
pub struct MapUpdate {
    /// a patch of the map on its lattice (what one scan can have changed), or a whole map
    pub patch: OccupancyGrid,
    /// the correction `map ← odom` (the odometry frame's pose in the map); `None` leaves the
    /// installed one
    pub map_from_odom: Option<Pose>,
}

/// The mapper fed with the controller's scans.
#[derive(Debug, Clone)]
pub struct MapFeed {
    mapper: Mapper,
    last_stamp_s: Option<f64>,
}

impl MapFeed {
    /// An empty map on the lattice anchored at `anchor` (see [`Mapper::new`]).
    pub fn new(config: MappingConfig, anchor: Point2<f64>) -> Self {
        Self {
            mapper: Mapper::new(config, anchor),
            last_stamp_s: None,
        }
    }

    pub fn mapper(&self) -> &Mapper {
        &self.mapper
    }

    /// Inserts a scan newer than the last one (an older or repeated one, as a frozen laser
    /// re-sends, is ignored: `None`) and returns the update: the cells within the scan's reach
    /// of where it was inserted, and the correction after it.
    pub fn scan(&mut self, scan: &LaserScan) -> Option<(MapUpdate, Insertion)> {
        let newer = self.last_stamp_s.is_none_or(|last| scan.stamp_s > last);
        if !(newer && scan.stamp_s.is_finite()) {
            return None;
        }
        self.last_stamp_s = Some(scan.stamp_s);
        let insertion = self.mapper.insert(scan);
        let grid = self.mapper.grid();
        let g = grid.geometry();
        let reach = if scan.range_max_m.is_finite() {
            scan.range_max_m + 2.0 * g.resolution_m
        } else {
            0.0
        };
        let o = insertion.pose.position();
        let cell = |v: f64, origin: f64| (v - origin) / g.resolution_m;
        let clip = |v: i64, n: usize| v.clamp(0, n as i64) as usize;
        let x0 = clip(floor_to_i64(cell(o.x - reach, g.origin.x)), g.width);
        let y0 = clip(floor_to_i64(cell(o.y - reach, g.origin.y)), g.height);
        let x1 = clip(ceil_to_i64(cell(o.x + reach, g.origin.x)), g.width);
        let y1 = clip(ceil_to_i64(cell(o.y + reach, g.origin.y)), g.height);
        let update = MapUpdate {
            patch: grid.occupancy_window(x0, y0, x1, y1),
            map_from_odom: Some(self.mapper.map_from_odom()),
        };
        Some((update, insertion))
    }
}

/// An all-unknown map on the lattice of `resolution_m` anchored at `anchor` that holds every
/// point of `points` with `margin_m` around it: where a controller that builds its map starts.
pub fn unknown_grid(
    resolution_m: f64,
    anchor: Point2<f64>,
    points: &[Point2<f64>],
    margin_m: f64,
) -> OccupancyGrid {
    let cell = |v: f64, a: f64| (v - a) / resolution_m;
    let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
    for p in points.iter().filter(|p| p.x.is_finite() && p.y.is_finite()) {
        x0 = x0.min(floor_to_i64(cell(p.x - margin_m, anchor.x)));
        y0 = y0.min(floor_to_i64(cell(p.y - margin_m, anchor.y)));
        x1 = x1.max(ceil_to_i64(cell(p.x + margin_m, anchor.x)));
        y1 = y1.max(ceil_to_i64(cell(p.y + margin_m, anchor.y)));
    }
    if x0 > x1 {
        (x0, y0, x1, y1) = (0, 0, 1, 1);
    }
    let geometry = GridGeometry {
        width: (x1 - x0).max(1) as usize,
        height: (y1 - y0).max(1) as usize,
        resolution_m,
        origin: Pose::new(
            anchor.x + x0 as f64 * resolution_m,
            anchor.y + y0 as f64 * resolution_m,
            0.0,
        ),
    };
    OccupancyGrid::filled(geometry, OCCUPANCY_UNKNOWN)
}
