//! Static layer: map occupancy to Nav2 costs. (being written)

use super::{Costmap, NO_INFORMATION};
use crate::map::OccupancyGrid;

/// Nav2 costs of an occupancy grid: free → 0, occupied → 254, unknown → 255, or 254 when
/// `unknown_is_lethal`.
pub fn static_costs(grid: &OccupancyGrid, unknown_is_lethal: bool) -> Costmap {
    let _ = unknown_is_lethal;
    Costmap::filled(grid.geometry, NO_INFORMATION)
}
