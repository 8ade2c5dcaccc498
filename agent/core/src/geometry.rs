//! Poses and velocity commands in the map frame.
//!
//! Units: metres, radians, seconds. Angles are counter-clockwise positive.

use nalgebra::{Isometry2, Point2, Vector2};
use serde::{Deserialize, Serialize};

/// A planar pose `(x, y, θ)` of the axle centre in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// metres
    pub x: f64,
    /// metres
    pub y: f64,
    /// radians, counter-clockwise from the map's x axis
    pub theta: f64,
}

impl Pose {
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    pub fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }

    /// The rigid transform taking chair-frame points to the map frame.
    pub fn world_from_chair(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.theta)
    }

    /// Transforms a point given in the chair frame into the map frame.
    pub fn point_in_world(&self, point_in_chair: Point2<f64>) -> Point2<f64> {
        let (s, c) = self.theta.sin_cos();
        Point2::new(
            self.x + c * point_in_chair.x - s * point_in_chair.y,
            self.y + s * point_in_chair.x + c * point_in_chair.y,
        )
    }

    /// Transforms a map-frame point into the chair frame.
    pub fn point_in_chair(&self, point_in_world: Point2<f64>) -> Point2<f64> {
        self.chair_frame().point(point_in_world)
    }

    /// [`Pose::point_in_chair`] for many points: the sine and cosine are taken once.
    pub fn chair_frame(&self) -> ChairFrame {
        let (sin, cos) = self.theta.sin_cos();
        ChairFrame {
            x: self.x,
            y: self.y,
            sin,
            cos,
        }
    }

    pub fn distance_to(&self, other: &Pose) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// A velocity command or measured velocity of a differential-drive chair.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// linear speed along the chair's heading, m/s (negative = reverse)
    pub v_mps: f64,
    /// angular speed, rad/s, counter-clockwise positive
    pub w_radps: f64,
}

impl Twist {
    pub const ZERO: Twist = Twist {
        v_mps: 0.0,
        w_radps: 0.0,
    };

    pub const fn new(v_mps: f64, w_radps: f64) -> Self {
        Self { v_mps, w_radps }
    }

    pub fn is_finite(&self) -> bool {
        self.v_mps.is_finite() && self.w_radps.is_finite()
    }

    pub fn is_zero(&self) -> bool {
        self.v_mps == 0.0 && self.w_radps == 0.0
    }

    /// Both components multiplied by `factor` (the arc stays the same).
    pub fn scaled(&self, factor: f64) -> Twist {
        Twist::new(self.v_mps * factor, self.w_radps * factor)
    }

    pub fn as_array(&self) -> [f64; 2] {
        [self.v_mps, self.w_radps]
    }
}

/// Wraps an angle into (−π, π].
pub fn normalize_angle(theta: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let wrapped = theta.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// The signed smallest rotation taking `from` to `to`, in (−π, π].
pub fn angle_diff(to: f64, from: f64) -> f64 {
    normalize_angle(to - from)
}

/// The transform from the map frame into the chair frame of one pose
/// ([`Pose::chair_frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChairFrame {
    x: f64,
    y: f64,
    sin: f64,
    cos: f64,
}

impl ChairFrame {
    /// A map-frame point in the chair frame; the same arithmetic as [`Pose::point_in_chair`].
    pub fn point(&self, point_in_world: Point2<f64>) -> Point2<f64> {
        let dx = point_in_world.x - self.x;
        let dy = point_in_world.y - self.y;
        Point2::new(
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        )
    }
}

/// `x.floor() as i64`, without a call: on x86-64's baseline instruction set (no SSE4.1
/// `roundsd`) `f64::floor` is a library call, and the grid walks take it for every cell.
/// Equal for every input, NaN (0) and the infinities (saturated) included.
pub fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.ceil() as i64`, without a call (see [`floor_to_i64`]); equal for every input.
pub fn ceil_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) < x {
        t.saturating_add(1)
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn normalize_angle_wraps_into_half_open_interval() {
        assert!((normalize_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(-PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(0.5) - 0.5).abs() < 1e-12);
        assert!((normalize_angle(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-12);
    }

    #[test]
    fn point_transforms_are_inverse() {
        let pose = Pose::new(1.0, -2.0, 0.7);
        let p = Point2::new(0.3, 0.4);
        let back = pose.point_in_chair(pose.point_in_world(p));
        assert!((back - p).norm() < 1e-12);
        let iso = pose.world_from_chair() * p;
        assert!((iso - pose.point_in_world(p)).norm() < 1e-12);
    }

    #[test]
    fn floor_and_ceil_to_i64_equal_the_library_calls() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON,
            2.5e15 + 0.5,
            -2.5e15 - 0.5,
            9.007_199_254_740_993e15,
            9.223_372_036_854_775e18,
            -9.223_372_036_854_775e18,
            1e19,
            -1e19,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut x = -7.3;
        while x < 7.3 {
            xs.push(x);
            x += 0.01;
        }
        for x in xs {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "floor of {x:e}");
            assert_eq!(ceil_to_i64(x), x.ceil() as i64, "ceil of {x:e}");
        }
    }
}
