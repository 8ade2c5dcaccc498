//! A planar laser scan.

use nalgebra::Point2;

use crate::geometry::Pose;

/// One 2-D laser scan, ranges counter-clockwise from `angle_min_rad`.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// time the scan was taken, seconds on the controller's clock
    pub stamp_s: f64,
    /// pose of the sensor in the map frame when the scan was taken
    pub sensor_pose: Pose,
    /// bearing of the first beam, in the sensor frame
    pub angle_min_rad: f64,
    /// angle between consecutive beams
    pub angle_increment_rad: f64,
    /// beyond this a return is "no hit"
    pub range_max_m: f64,
    /// one range per beam, metres; `f64::INFINITY` (or anything > `range_max_m`) = no hit, the
    /// beam saw free space; NaN = an invalid reading (REP 117), neither a hit nor free space
    pub ranges: Vec<f64>,
}

impl LaserScan {
    /// Bearing of beam `i` in the sensor frame.
    pub fn beam_angle(&self, i: usize) -> f64 {
        self.angle_min_rad + self.angle_increment_rad * i as f64
    }

    /// Whether a range is a real return.
    pub fn is_hit(&self, range_m: f64) -> bool {
        range_m.is_finite() && range_m >= 0.0 && range_m <= self.range_max_m
    }

    /// The map-frame points of every real return.
    pub fn hit_points(&self) -> impl Iterator<Item = Point2<f64>> + '_ {
        self.ranges
            .iter()
            .enumerate()
            .filter(|&(_, &r)| self.is_hit(r))
            .map(move |(i, &r)| {
                let a = self.beam_angle(i);
                self.sensor_pose
                    .point_in_world(Point2::new(r * a.cos(), r * a.sin()))
            })
    }
}
