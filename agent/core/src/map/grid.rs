//! Grid geometry shared by occupancy maps and costmaps.
//!
//! Cell `(ix, iy)` covers `[ix·r, (ix+1)·r) × [iy·r, (iy+1)·r)` in the grid frame, whose origin is
//! the lower-left corner of cell `(0, 0)`; row `iy = 0` is the bottom of the map (map_server
//! flips the image so that image row 0, the top, becomes the last grid row). The grid frame is
//! placed in the map frame by `origin` (x, y, yaw), as in a map_server YAML.

use nalgebra::Point2;

use crate::geometry::Pose;

/// Size, resolution and placement of a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    /// number of cells along the grid's x axis
    pub width: usize,
    /// number of cells along the grid's y axis
    pub height: usize,
    /// edge length of one square cell, metres
    pub resolution_m: f64,
    /// pose of the lower-left corner of cell (0, 0) in the map frame
    pub origin: Pose,
}

impl GridGeometry {
    /// `width × height`
    pub fn cell_count(&self) -> usize {
        self.width * self.height
    }

    /// Row-major index of a cell (row 0 at the bottom).
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.width + ix
    }

    /// The cell coordinates of a row-major index.
    pub fn cell(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// A map-frame point in continuous grid coordinates (cells, not metres).
    pub fn grid_coords(&self, point_in_world: Point2<f64>) -> (f64, f64) {
        // Most maps have no origin yaw: skip the rotation (this runs in the tick's hot loops).
        let local = if self.origin.theta == 0.0 {
            Point2::new(
                point_in_world.x - self.origin.x,
                point_in_world.y - self.origin.y,
            )
        } else {
            self.origin.point_in_chair(point_in_world)
        };
        (local.x / self.resolution_m, local.y / self.resolution_m)
    }

    /// The cell that contains a map-frame point, or `None` outside the grid.
    pub fn cell_of(&self, point_in_world: Point2<f64>) -> Option<(usize, usize)> {
        let (gx, gy) = self.grid_coords(point_in_world);
        self.cell_of_grid_coords(gx, gy)
    }

    /// The cell containing continuous grid coordinates, or `None` outside the grid.
    pub fn cell_of_grid_coords(&self, gx: f64, gy: f64) -> Option<(usize, usize)> {
        if !(gx >= 0.0 && gy >= 0.0) {
            return None;
        }
        // non-negative: the cast truncates, which is the floor (and no library call)
        let (ix, iy) = (gx as usize, gy as usize);
        (ix < self.width && iy < self.height).then_some((ix, iy))
    }

    /// The centre of a cell in the map frame.
    pub fn cell_center(&self, ix: usize, iy: usize) -> Point2<f64> {
        let local = Point2::new(
            (ix as f64 + 0.5) * self.resolution_m,
            (iy as f64 + 0.5) * self.resolution_m,
        );
        self.origin.point_in_world(local)
    }

    /// Whether the grid is axis-aligned with the map frame (origin yaw zero).
    pub fn is_axis_aligned(&self) -> bool {
        self.origin.theta == 0.0
    }

    /// Width and height in metres.
    pub fn size_m(&self) -> (f64, f64) {
        (
            self.width as f64 * self.resolution_m,
            self.height as f64 * self.resolution_m,
        )
    }
}

/// An occupancy grid with `nav_msgs/OccupancyGrid` values, as map_server produces them:
/// `-1` unknown, `0` free, `100` occupied, and in `scale` mode the values in between.
/// In `raw` mode pixel values 0–100 are kept as they are and every other value reads as `-1`
/// (as Nav2's map_server does).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    pub geometry: GridGeometry,
    /// one value per cell, row-major, row 0 at the bottom
    pub data: Vec<i8>,
}

/// `OccupancyGrid` value of an unknown cell.
pub const OCCUPANCY_UNKNOWN: i8 = -1;
/// `OccupancyGrid` value of a free cell.
pub const OCCUPANCY_FREE: i8 = 0;
/// `OccupancyGrid` value of an occupied cell.
pub const OCCUPANCY_OCCUPIED: i8 = 100;

impl OccupancyGrid {
    /// A grid of the given geometry filled with one value.
    pub fn filled(geometry: GridGeometry, value: i8) -> Self {
        Self {
            geometry,
            data: vec![value; geometry.cell_count()],
        }
    }

    /// The value of a cell, `None` outside the grid.
    pub fn get(&self, ix: usize, iy: usize) -> Option<i8> {
        if ix >= self.geometry.width || iy >= self.geometry.height {
            return None;
        }
        self.data.get(self.geometry.index(ix, iy)).copied()
    }

    /// The value at a map-frame point, `None` outside the grid.
    pub fn value_at(&self, point_in_world: Point2<f64>) -> Option<i8> {
        let (ix, iy) = self.geometry.cell_of(point_in_world)?;
        self.get(ix, iy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_lookup_round_trips_through_centres() {
        let g = GridGeometry {
            width: 10,
            height: 5,
            resolution_m: 0.05,
            origin: Pose::new(-1.0, 2.0, 0.0),
        };
        for (ix, iy) in [(0, 0), (9, 4), (3, 2)] {
            assert_eq!(g.cell_of(g.cell_center(ix, iy)), Some((ix, iy)));
        }
        assert_eq!(g.cell_of(Point2::new(-1.01, 2.0)), None);
        assert_eq!(g.cell_of(Point2::new(-0.5, 2.25)), None);
    }

    #[test]
    fn rotated_origin_places_cells_along_its_axes() {
        let g = GridGeometry {
            width: 4,
            height: 4,
            resolution_m: 1.0,
            origin: Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        };
        // grid +x points along map +y
        let c = g.cell_center(2, 0);
        assert!(
            (c.x + 0.5).abs() < 1e-12 && (c.y - 2.5).abs() < 1e-12,
            "{c:?}"
        );
        assert_eq!(g.cell_of(c), Some((2, 0)));
    }
}
