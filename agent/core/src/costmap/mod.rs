//! The layered costmap (SPEC §4) with Nav2's cost values.
//!
//! Layers: [`static_layer`] (the map), [`obstacle_layer`] (laser marking and ray-traced clearing,
//! with decay), [`inflation`], stacked by [`layered`]. [`footprint_cost()`] reads the result at a
//! chair pose; [`raytrace`] walks segments over cells for it and for the obstacle layer.
//! This module knows nothing about where scans come from or how often they arrive.

pub mod footprint_cost;
pub mod inflation;
pub mod layered;
pub mod obstacle_layer;
pub mod raytrace;
pub mod static_layer;
pub mod window;

pub use footprint_cost::footprint_cost;
pub use layered::LayeredCostmap;
pub use window::CellWindow;

use nalgebra::Point2;

use crate::map::GridGeometry;

/// Nav2 cost of a free cell.
pub const FREE: u8 = 0;
/// Highest cost of an inflated (near-obstacle) cell.
pub const MAX_INFLATED: u8 = 252;
/// Nav2 cost of a cell within the inscribed radius of an obstacle.
pub const INSCRIBED: u8 = 253;
/// Nav2 cost of an obstacle cell.
pub const LETHAL: u8 = 254;
/// Nav2 cost of a cell with no information.
pub const NO_INFORMATION: u8 = 255;

/// A grid of Nav2 costs (0 free … 252 inflated, 253 inscribed, 254 lethal, 255 unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct Costmap {
    /// size, resolution and placement of the grid
    pub geometry: GridGeometry,
    /// one cost per cell, row-major, row 0 at the bottom
    pub cells: Vec<u8>,
}

impl Costmap {
    /// A costmap of `geometry` with every cell at `cost`.
    pub fn filled(geometry: GridGeometry, cost: u8) -> Self {
        Self {
            geometry,
            cells: vec![cost; geometry.cell_count()],
        }
    }

    /// The cost of cell `(ix, iy)`, `None` outside the grid.
    pub fn get(&self, ix: usize, iy: usize) -> Option<u8> {
        if ix >= self.geometry.width || iy >= self.geometry.height {
            return None;
        }
        self.cells.get(self.geometry.index(ix, iy)).copied()
    }

    /// The indices of the cells whose cost differs in `other`, ascending; `None` when the two
    /// grids differ in geometry. This is how a planner learns what changed between the
    /// snapshot it planned on and a newer one, however many updates lie between them: the
    /// comparison runs 64 cells at a time and takes a few tens of µs on a 566 × 608 map, less
    /// than keeping a history of update windows would save.
    pub fn differing_cells(&self, other: &Costmap) -> Option<Vec<usize>> {
        const CHUNK: usize = 64;
        if self.geometry != other.geometry || self.cells.len() != other.cells.len() {
            return None;
        }
        let mut differing = Vec::new();
        for (k, (a, b)) in self
            .cells
            .chunks(CHUNK)
            .zip(other.cells.chunks(CHUNK))
            .enumerate()
        {
            if a != b {
                let unequal = a.iter().zip(b).enumerate().filter(|(_, (x, y))| x != y);
                differing.extend(unequal.map(|(i, _)| k * CHUNK + i));
            }
        }
        Some(differing)
    }

    /// The cost at a map-frame point; outside the grid counts as [`NO_INFORMATION`].
    pub fn cost_at(&self, point_in_world: Point2<f64>) -> u8 {
        self.geometry
            .cell_of(point_in_world)
            .and_then(|(ix, iy)| self.get(ix, iy))
            .unwrap_or(NO_INFORMATION)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    #[test]
    fn differing_cells_lists_every_changed_cell_in_order() {
        let geometry = GridGeometry {
            width: 30,
            height: 7,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        let a = Costmap::filled(geometry, FREE);
        let mut b = a.clone();
        assert_eq!(a.differing_cells(&b), Some(vec![]));
        // first cell, two in one 64-cell chunk, the chunk border, the last cell
        for i in [0, 70, 71, 127, 128, 209] {
            b.cells[i] = LETHAL;
        }
        assert_eq!(a.differing_cells(&b), Some(vec![0, 70, 71, 127, 128, 209]));
        let other = Costmap::filled(
            GridGeometry {
                width: 31,
                ..geometry
            },
            FREE,
        );
        assert_eq!(a.differing_cells(&other), None);
    }
}
