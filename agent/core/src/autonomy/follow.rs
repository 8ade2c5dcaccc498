//! The control laws of autonomous driving, as pure functions of the chair's driving frame
//! (the chair's own frame, or its flipped frame when a leg is driven in reverse: a chair at
//! `θ` backing at `(−v, ω)` moves exactly as one at `θ + π` driving at `(v, ω)`).
//!
//! - [`pursue`]: regulated pure pursuit (Nav2's Regulated Pure Pursuit controller): the arc
//!   through a look-ahead point on the path, at a speed that falls for tight curvature, for
//!   nearby obstacles and on the approach to the goal, and that can always stop gently before
//!   the goal; a look-ahead point far off the nose is first turned to in place.
//! - [`go_to_point`]: the last half metre, straight at the goal's position, backing a little
//!   when it lies behind, so the chair settles within centimetres instead of circling it.
//! - [`align`]: turning in place to the goal's heading, slowing so it can stop gently.

use nalgebra::Point2;

use super::config::AutonomyConfig;
use crate::config::Limits;
use crate::geometry::Twist;

/// What the speed regulation of [`pursue`] looks at besides the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regulation {
    /// the top speed in the driving direction, m/s
    pub top_speed_mps: f64,
    /// distance still to go to the goal along the path, m
    pub remaining_m: f64,
    /// distance from the footprint's edge to the nearest obstacle, m (∞ when none is near)
    pub clearance_m: f64,
    /// the gentle deceleration the approach profile may use, m/s²
    pub gentle_decel_mps2: f64,
}

/// The command toward `target` (the look-ahead point, in the driving frame), and whether it
/// turns in place. `rotating` says whether the previous tick turned in place: it goes on until
/// the point is within a fifth of the threshold, so the chair does not dither at its edge.
pub fn pursue(
    target: Point2<f64>,
    rotating: bool,
    regulation: &Regulation,
    config: &AutonomyConfig,
    limits: &Limits,
) -> (Twist, bool) {
    let bearing = target.y.atan2(target.x);
    if turns_in_place(bearing, rotating, config) {
        let top = config.rotate_speed_radps.min(limits.max_turn_rate_radps);
        return (
            Twist::new(0.0, bearing.signum() * top.min(1.5 * bearing.abs())),
            true,
        );
    }
    let distance_sq = target.x * target.x + target.y * target.y;
    if distance_sq <= 1e-12 {
        return (Twist::ZERO, false);
    }
    let curvature = 2.0 * target.y / distance_sq;
    let mut v = regulation.top_speed_mps;
    // curvature: slower on arcs tighter than the minimum radius
    let radius = 1.0 / curvature.abs().max(1e-9);
    if radius < config.min_turning_radius_m {
        v *= radius / config.min_turning_radius_m;
    }
    // obstacles: slower with the footprint's edge near one
    if regulation.clearance_m < config.slow_near_obstacle_m {
        v *= (regulation.clearance_m / config.slow_near_obstacle_m).max(0.0);
    }
    v = v.max(config.min_regulated_speed_mps.min(regulation.top_speed_mps));
    // approach: in proportion to the distance left, and always able to stop gently
    let left = regulation.remaining_m.max(0.0);
    if left < config.approach_distance_m {
        let approach = regulation.top_speed_mps * left / config.approach_distance_m.max(1e-9);
        v = v.min(approach.max(config.min_approach_speed_mps));
    }
    let braking = (2.0 * regulation.gentle_decel_mps2 * left).sqrt();
    v = v.min(braking.max(config.min_approach_speed_mps));
    // the turn-rate limit keeps the arc: slower rather than wider
    let mut w = curvature * v;
    if w.abs() > limits.max_turn_rate_radps {
        v *= limits.max_turn_rate_radps / w.abs();
        w = w.signum() * limits.max_turn_rate_radps;
    }
    (Twist::new(v, w), false)
}

/// Whether [`pursue`] turns in place toward a look-ahead point at `bearing` off the nose, rad:
/// beyond `rotate_to_heading_rad`, and, once turning (`rotating`), until within a fifth of it.
pub fn turns_in_place(bearing: f64, rotating: bool, config: &AutonomyConfig) -> bool {
    let threshold = if rotating {
        0.2 * config.rotate_to_heading_rad
    } else {
        config.rotate_to_heading_rad
    };
    bearing.abs() > threshold
}

/// Straight at `goal` (in the driving frame, within the final approach): forward when it lies
/// ahead, backing slowly when it lies behind, with the speed in proportion to the distance.
pub fn go_to_point(
    goal: Point2<f64>,
    top_speed_mps: f64,
    config: &AutonomyConfig,
    limits: &Limits,
) -> Twist {
    let distance = goal.x.hypot(goal.y);
    if distance <= 1e-9 {
        return Twist::ZERO;
    }
    let bearing = goal.y.atan2(goal.x);
    let ahead = bearing.cos();
    // the heading error of whichever end of the chair faces the goal
    let error = if ahead >= 0.0 {
        bearing
    } else {
        crate::geometry::normalize_angle(bearing + std::f64::consts::PI)
    };
    let speed = (distance * ahead.abs())
        .max(config.min_approach_speed_mps)
        .min(top_speed_mps);
    // facing well away from the goal: turn first
    let v = if error.abs() > std::f64::consts::FRAC_PI_4 {
        0.0
    } else {
        ahead.signum() * speed
    };
    let w = (1.5 * error).clamp(-config.rotate_speed_radps, config.rotate_speed_radps);
    Twist::new(
        v,
        w.clamp(-limits.max_turn_rate_radps, limits.max_turn_rate_radps),
    )
}

/// Turning in place by `error` rad: proportional, at least a slow creep so it finishes, and
/// never faster than it can stop gently (`gentle_decel_radps2`).
pub fn align(
    error: f64,
    gentle_decel_radps2: f64,
    config: &AutonomyConfig,
    limits: &Limits,
) -> Twist {
    let top = config.rotate_speed_radps.min(limits.max_turn_rate_radps);
    let gentle = (2.0 * gentle_decel_radps2 * error.abs()).sqrt();
    let w = (1.5 * error.abs())
        .min(gentle)
        .min(top)
        .max(MIN_ALIGN_RADPS.min(top));
    Twist::new(0.0, error.signum() * w)
}

/// The slowest turn of [`align`], rad/s.
pub const MIN_ALIGN_RADPS: f64 = 0.08;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    fn regulation(remaining_m: f64, clearance_m: f64) -> Regulation {
        Regulation {
            top_speed_mps: 0.9,
            remaining_m,
            clearance_m,
            gentle_decel_mps2: 0.25,
        }
    }

    #[test]
    fn pursuit_slows_for_curvature_obstacles_and_the_approach() {
        let c = AutonomyConfig::default();
        let limits = Config::default().robot.limits;
        let straight = pursue(
            Point2::new(1.0, 0.0),
            false,
            &regulation(10.0, 5.0),
            &c,
            &limits,
        )
        .0;
        assert!((straight.v_mps - 0.9).abs() < 1e-12 && straight.w_radps == 0.0);
        // a 0.75 m radius: 0.75 of the speed by curvature, then slower still to keep the arc
        // within the turn-rate limit (0.8 rad/s × 0.75 m)
        let tight = pursue(
            Point2::new(0.6, 0.3),
            false,
            &regulation(10.0, 5.0),
            &c,
            &limits,
        )
        .0;
        assert!((tight.v_mps - 0.6).abs() < 1e-9, "{tight:?}");
        assert!(
            (tight.w_radps - limits.max_turn_rate_radps).abs() < 1e-9,
            "{tight:?}"
        );
        let near_wall = pursue(
            Point2::new(1.0, 0.0),
            false,
            &regulation(10.0, 0.15),
            &c,
            &limits,
        )
        .0;
        assert!((near_wall.v_mps - 0.45).abs() < 1e-9, "{near_wall:?}");
        let touching = pursue(
            Point2::new(1.0, 0.0),
            false,
            &regulation(10.0, 0.0),
            &c,
            &limits,
        )
        .0;
        assert!((touching.v_mps - c.min_regulated_speed_mps).abs() < 1e-12);
        let arriving = pursue(
            Point2::new(0.4, 0.0),
            false,
            &regulation(0.2, 5.0),
            &c,
            &limits,
        )
        .0;
        assert!(arriving.v_mps <= 0.9 * 0.2 + 1e-12 && arriving.v_mps >= c.min_approach_speed_mps);
    }

    #[test]
    fn a_point_far_off_the_nose_is_turned_to_first_with_hysteresis() {
        let c = AutonomyConfig::default();
        let limits = Config::default().robot.limits;
        let (cmd, rotating) = pursue(
            Point2::new(0.0, 1.0),
            false,
            &regulation(5.0, 5.0),
            &c,
            &limits,
        );
        assert!(rotating && cmd.v_mps == 0.0 && cmd.w_radps > 0.0);
        // 30° off: pursued when not rotating, still turned to in place while rotating
        let p = Point2::new(30f64.to_radians().cos(), 30f64.to_radians().sin());
        assert!(!pursue(p, false, &regulation(5.0, 5.0), &c, &limits).1);
        assert!(pursue(p, true, &regulation(5.0, 5.0), &c, &limits).1);
    }

    #[test]
    fn go_to_point_backs_onto_a_goal_just_behind() {
        let c = AutonomyConfig::default();
        let limits = Config::default().robot.limits;
        let ahead = go_to_point(Point2::new(0.3, 0.05), 0.3, &c, &limits);
        assert!(ahead.v_mps > 0.0 && ahead.w_radps > 0.0);
        let behind = go_to_point(Point2::new(-0.2, 0.0), 0.3, &c, &limits);
        assert!(
            behind.v_mps < 0.0 && behind.w_radps.abs() < 1e-9,
            "{behind:?}"
        );
        let beside = go_to_point(Point2::new(0.0, 0.3), 0.3, &c, &limits);
        assert!(beside.v_mps == 0.0 && beside.w_radps > 0.0);
    }

    #[test]
    fn align_turns_toward_the_heading_and_can_stop_gently() {
        let c = AutonomyConfig::default();
        let limits = Config::default().robot.limits;
        let big = align(2.0, 0.125, &c, &limits);
        assert!((big.w_radps - c.rotate_speed_radps).abs() < 1e-12);
        let small = align(-0.1, 0.125, &c, &limits);
        // √(2·0.125·0.1) = 0.158, 1.5·0.1 = 0.15
        assert!((small.w_radps + 0.15).abs() < 1e-12, "{small:?}");
        let tiny = align(0.01, 0.125, &c, &limits);
        assert!((tiny.w_radps - MIN_ALIGN_RADPS).abs() < 1e-12);
    }
}
