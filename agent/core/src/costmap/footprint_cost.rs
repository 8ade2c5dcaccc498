//! Footprint cost at a pose (SPEC §4, §7.1.2). (being written)

use super::{Costmap, LETHAL};
use crate::footprint::Footprint;
use crate::geometry::Pose;

/// The maximum cost over the cells crossed by the footprint's edges at `pose`.
pub fn footprint_cost(costmap: &Costmap, footprint: &Footprint, pose: &Pose) -> u8 {
    let _ = (costmap, footprint, pose);
    LETHAL
}
