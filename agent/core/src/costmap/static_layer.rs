//! Static layer: the map's occupancy values as Nav2 costs.
//!
//! Follows Nav2's `StaticLayer::interpretValue` with `track_unknown_space: true`,
//! `lethal_cost_threshold: 100` and `trinary_costmap: false`, so the values map_server writes in
//! `scale` mode keep their gradation. The `int8` occupancy value is read as an unsigned byte, as
//! Nav2 does:
//!
//! | occupancy (as byte) | cost |
//! |---|---|
//! | 255 (`-1`, unknown) | [`NO_INFORMATION`], or [`LETHAL`] when `unknown_is_lethal` |
//! | ≥ 100 (occupied; also other negative values) | [`LETHAL`] |
//! | 0 | [`FREE`](super::FREE) |
//! | 1…99 | `⌊value / 100 · 254⌋` (1…251) |

use super::{Costmap, LETHAL, NO_INFORMATION};
use crate::map::OccupancyGrid;

/// Nav2's occupancy value at which a cell is lethal.
const LETHAL_THRESHOLD: u8 = 100;

/// The Nav2 cost of one occupancy value (see the module table).
pub fn static_cost(occupancy: i8, unknown_is_lethal: bool) -> u8 {
    let value = occupancy as u8;
    if value == u8::MAX {
        if unknown_is_lethal {
            LETHAL
        } else {
            NO_INFORMATION
        }
    } else if value >= LETHAL_THRESHOLD {
        LETHAL
    } else {
        // Nav2: `scale * LETHAL_OBSTACLE` converted to unsigned char (truncation).
        (f64::from(value) / f64::from(LETHAL_THRESHOLD) * f64::from(LETHAL)) as u8
    }
}

/// Nav2 costs of an occupancy grid, cell by cell (see the module table); same geometry.
pub fn static_costs(grid: &OccupancyGrid, unknown_is_lethal: bool) -> Costmap {
    let mut table = [0u8; 256];
    for (byte, cost) in table.iter_mut().enumerate() {
        *cost = static_cost(byte as u8 as i8, unknown_is_lethal);
    }
    Costmap {
        geometry: grid.geometry,
        cells: grid
            .data
            .iter()
            .map(|&v| table[usize::from(v as u8)])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::FREE;
    use crate::geometry::Pose;
    use crate::map::GridGeometry;

    #[test]
    fn trinary_values() {
        assert_eq!(static_cost(0, false), FREE);
        assert_eq!(static_cost(100, false), LETHAL);
        assert_eq!(static_cost(-1, false), NO_INFORMATION);
        assert_eq!(static_cost(-1, true), LETHAL);
        assert_eq!(static_cost(0, true), FREE);
    }

    #[test]
    fn scale_mode_values_are_scaled_like_nav2() {
        // 50 / 100 · 254 = 127; 99 / 100 · 254 = 251.46 → 251; 1 / 100 · 254 = 2.54 → 2
        assert_eq!(static_cost(50, false), 127);
        assert_eq!(static_cost(99, false), 251);
        assert_eq!(static_cost(1, true), 2);
        // out-of-range bytes: 127 ≥ 100, and -2 reads as 254 ≥ 100
        assert_eq!(static_cost(127, false), LETHAL);
        assert_eq!(static_cost(-2, false), LETHAL);
    }

    #[test]
    fn grid_is_converted_cell_by_cell() {
        let geometry = GridGeometry {
            width: 3,
            height: 1,
            resolution_m: 0.1,
            origin: Pose::default(),
        };
        let grid = OccupancyGrid {
            geometry,
            data: vec![0, 100, -1],
        };
        assert_eq!(
            static_costs(&grid, false).cells,
            vec![FREE, LETHAL, NO_INFORMATION]
        );
        assert_eq!(static_costs(&grid, true).cells, vec![FREE, LETHAL, LETHAL]);
        assert_eq!(static_costs(&grid, true).geometry, geometry);
    }
}
