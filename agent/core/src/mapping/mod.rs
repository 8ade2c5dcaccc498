//! Online mapping (SPEC §15, revision 2): the map the chair builds from its laser as it drives
//! through a place it does not know.
//!
//! - [`log_odds`]: the log-odds occupancy grid, updated from each scan (hits, free space along
//!   each beam, range-max beams clearing only), growing as the chair drives, and converted to
//!   the [`OccupancyGrid`] the costmap layers and the planner take (unknown stays unknown:
//!   cost 255, SPEC §4);
//! - [`matcher`]: the correlative scan matcher that corrects the odometry's pose against the
//!   map built so far;
//! - [`drift`]: the drifting odometry the simulator gives the chair (`[chair] odometry_drift`),
//!   and pose composition;
//! - [`Mapper`]: the three together. It keeps the correction `map ← odom` (the transform a
//!   SLAM front end publishes as `map → odom`): each scan arrives at the sensor's odometry pose,
//!   is placed with the correction so far, matched, and inserted at the matched pose, and the
//!   correction is updated to it. The chair's pose in the built map is
//!   [`Mapper::corrected`] of its odometry pose;
//! - [`feed`]: the mapper beside the controller ([`MapFeed`]): each new scan inserted and the
//!   cells it can have changed handed over as a [`MapUpdate`], which
//!   [`crate::controller::Controller::install_map`] installs between two ticks.

pub mod config;
pub mod drift;
pub mod feed;
pub mod log_odds;
pub mod matcher;

use nalgebra::Point2;

pub use config::MappingConfig;
pub use drift::{DriftRates, OdometryDrift, compose, inverse};
pub use feed::{MapFeed, MapUpdate, unknown_grid};
pub use log_odds::LogOddsGrid;
pub use matcher::{LikelihoodGrid, Match, match_scan};

use crate::geometry::Pose;
use crate::map::OccupancyGrid;
use crate::sensing::scan::LaserScan;

/// What inserting one scan did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Insertion {
    /// the sensor pose the scan came with (odometry frame)
    pub odometry_pose: Pose,
    /// where the correction so far put it in the map
    pub predicted_pose: Pose,
    /// where it was inserted
    pub pose: Pose,
    /// the matcher's result, when it ran (warm-up over, matching on, returns in the scan)
    pub matched: Option<Match>,
    /// whether the match was good enough to move the pose
    pub accepted: bool,
}

/// The online mapper: a log-odds grid, the scan matcher and the `map ← odom` correction.
#[derive(Debug, Clone)]
pub struct Mapper {
    config: MappingConfig,
    grid: LogOddsGrid,
    map_from_odom: Pose,
    /// returns of the scan being matched, sensor frame (kept to reuse the allocation)
    points: Vec<Point2<f64>>,
}

impl Mapper {
    /// An empty map on the lattice anchored at `anchor` (see [`LogOddsGrid::new`]); the
    /// odometry frame starts on the map frame.
    pub fn new(config: MappingConfig, anchor: Point2<f64>) -> Self {
        Self {
            grid: LogOddsGrid::new(&config, anchor),
            config,
            map_from_odom: Pose::default(),
            points: Vec::new(),
        }
    }

    /// The map built so far.
    pub fn grid(&self) -> &LogOddsGrid {
        &self.grid
    }

    /// The map built so far as an occupancy grid.
    pub fn occupancy_grid(&self) -> OccupancyGrid {
        self.grid.occupancy_grid()
    }

    /// The correction: the odometry frame's pose in the map.
    pub fn map_from_odom(&self) -> Pose {
        self.map_from_odom
    }

    /// A pose given by odometry, placed in the built map.
    pub fn corrected(&self, odometry_pose: &Pose) -> Pose {
        compose(&self.map_from_odom, odometry_pose)
    }

    /// Inserts a scan whose `sensor_pose` is the sensor's odometry pose: matched against the map
    /// built so far (once `warmup_scans` are in and when `match_scans` is on), inserted at the
    /// matched pose, and the correction updated. See the module docs.
    pub fn insert(&mut self, scan: &LaserScan) -> Insertion {
        let odometry_pose = scan.sensor_pose;
        let predicted = self.corrected(&odometry_pose);
        let mut insertion = Insertion {
            odometry_pose,
            predicted_pose: predicted,
            pose: predicted,
            matched: None,
            accepted: false,
        };
        if self.config.match_scans && self.grid.scans_inserted() >= self.config.warmup_scans {
            self.points.clear();
            self.points.extend(matcher::returns(scan));
            let half =
                scan.range_max_m + self.config.search_xy_m + self.grid.geometry().resolution_m;
            let likelihood = LikelihoodGrid::around(
                &self.grid,
                predicted.position(),
                half,
                self.config.likelihood_sigma_m,
            );
            if !likelihood.is_empty() {
                insertion.matched = match_scan(&self.points, &predicted, &likelihood, &self.config);
            }
            if let Some(m) = insertion.matched
                && m.score >= self.config.min_match_score
            {
                insertion.pose = m.pose;
                insertion.accepted = true;
                self.map_from_odom = compose(&m.pose, &inverse(&odometry_pose));
            }
        }
        self.grid.insert(scan, &insertion.pose);
        insertion
    }
}
