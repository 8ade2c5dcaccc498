//! The stack of layers and the master costmap the tick reads. (being written)

use super::Costmap;
use crate::config::CostmapConfig;
use crate::footprint::Footprint;
use crate::map::OccupancyGrid;
use crate::sensing::scan::LaserScan;

/// Static + obstacle + inflation layers combined into one master costmap.
#[derive(Debug, Clone)]
pub struct LayeredCostmap {
    master: Costmap,
}

impl LayeredCostmap {
    /// Builds the static and inflation layers for a map; `footprint` gives the inscribed radius.
    pub fn new(map: &OccupancyGrid, config: &CostmapConfig, footprint: &Footprint) -> Self {
        let _ = (config, footprint);
        Self {
            master: super::static_layer::static_costs(map, true),
        }
    }

    /// Marks and clears the obstacle layer from one scan, decays old marks, and updates the
    /// master costmap around the scan.
    pub fn update_scan(&mut self, scan: &LaserScan) {
        let _ = scan;
    }

    /// The combined costs.
    pub fn master(&self) -> &Costmap {
        &self.master
    }
}
