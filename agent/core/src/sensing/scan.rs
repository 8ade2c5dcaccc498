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

    /// The map-frame points of every real return: [`Pose::point_in_world`] of each return in
    /// the sensor frame, with the sensor's sine and cosine taken once per scan.
    pub fn hit_points(&self) -> impl Iterator<Item = Point2<f64>> + '_ {
        let Pose { x, y, theta } = self.sensor_pose;
        let (s, c) = theta.sin_cos();
        self.ranges
            .iter()
            .enumerate()
            .filter(|&(_, &r)| self.is_hit(r))
            .map(move |(i, &r)| {
                let a = self.beam_angle(i);
                let (px, py) = (r * a.cos(), r * a.sin());
                Point2::new(x + c * px - s * py, y + s * px + c * py)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hit_points_are_the_returns_placed_by_the_sensor_pose() {
        let scan = LaserScan {
            stamp_s: 0.0,
            sensor_pose: Pose::new(2.0, -1.0, 2.3),
            angle_min_rad: -3.0,
            angle_increment_rad: 0.01,
            range_max_m: 8.0,
            ranges: (0..600)
                .map(|i| match i % 7 {
                    0 => f64::INFINITY,
                    1 => f64::NAN,
                    2 => 9.0,
                    _ => 0.3 + 0.01 * i as f64,
                })
                .collect(),
        };
        let expected: Vec<Point2<f64>> = (scan.ranges.iter().enumerate())
            .filter(|&(_, &r)| scan.is_hit(r))
            .map(|(i, &r)| {
                let a = scan.beam_angle(i);
                scan.sensor_pose
                    .point_in_world(Point2::new(r * a.cos(), r * a.sin()))
            })
            .collect();
        let points: Vec<Point2<f64>> = scan.hit_points().collect();
        assert_eq!(points.len(), 600 - 3 * 600 / 7 - 1);
        assert_eq!(points, expected);
    }
}
