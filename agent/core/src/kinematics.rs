//! Differential-drive kinematics (thesis eq. 4.4–4.6, SPEC §3).
//!
//! `ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω`, integrated exactly over a step with a constant command.

use crate::geometry::{Pose, Twist, normalize_angle};

/// Below this `|ω t|` the arc is evaluated by its series expansion, which has no 0/0.
const SMALL_TURN_RAD: f64 = 1e-4;

/// The pose reached from `pose` after holding `cmd` for `t_s` seconds, on the exact arc.
///
/// For `ω ≠ 0` (eq. 4.6): `x_t = x_0 + (v/ω)(sin θ_t − sin θ_0)`,
/// `y_t = y_0 − (v/ω)(cos θ_t − cos θ_0)`. It is written here in the equivalent, well-conditioned
/// form `Δ = v t · (sin(φ/2)/(φ/2)) · (cos, sin)(θ_0 + φ/2)` with `φ = ω t`; for tiny `φ` the
/// ratio `sin(φ/2)/(φ/2)` is replaced by its Taylor series `1 − φ²/24`, so a straight line
/// (`ω = 0`, eq. 4.5) is the same formula's limit and nothing divides by zero.
///
/// ```
/// use wheelchair_core::{geometry::{Pose, Twist}, kinematics::transition};
/// let end = transition(Pose::new(0.0, 0.0, 0.0), Twist::new(1.0, 0.0), 2.0);
/// assert!((end.x - 2.0).abs() < 1e-12 && end.y.abs() < 1e-12);
/// ```
pub fn transition(pose: Pose, cmd: Twist, t_s: f64) -> Pose {
    let phi = cmd.w_radps * t_s;
    let chord_over_arc = chord_ratio(phi);
    let distance = cmd.v_mps * t_s * chord_over_arc;
    let mid_heading = pose.theta + 0.5 * phi;
    Pose::new(
        pose.x + distance * mid_heading.cos(),
        pose.y + distance * mid_heading.sin(),
        normalize_angle(pose.theta + phi),
    )
}

/// `sin(φ/2) / (φ/2)`: the ratio of an arc's chord to its length.
fn chord_ratio(phi: f64) -> f64 {
    let half = 0.5 * phi;
    if phi.abs() < SMALL_TURN_RAD {
        1.0 - half * half / 6.0
    } else {
        half.sin() / half
    }
}

/// The arc of a constant command, sampled so that consecutive poses are at most
/// `max_step_m` apart along the path and `max_step_rad` apart in heading (SPEC §9, fig. 6.6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcSampling {
    /// number of steps after the start pose
    pub steps: usize,
    /// time between consecutive samples
    pub dt_s: f64,
}

impl ArcSampling {
    /// Plans the sampling of `cmd` over `horizon_s`. Always at least one step.
    pub fn new(cmd: Twist, horizon_s: f64, max_step_m: f64, max_step_rad: f64) -> Self {
        let length_m = cmd.v_mps.abs() * horizon_s;
        let turn_rad = cmd.w_radps.abs() * horizon_s;
        let by_length = (length_m / max_step_m).ceil();
        let by_turn = (turn_rad / max_step_rad).ceil();
        let steps = by_length.max(by_turn).max(1.0);
        // A horizon of thousands of samples is a configuration mistake; cap it defensively.
        let steps = steps.min(100_000.0) as usize;
        Self {
            steps,
            dt_s: horizon_s / steps as f64,
        }
    }

    /// The poses at sample `1..=steps` (the start pose is not included).
    pub fn poses(self, start: Pose, cmd: Twist) -> impl Iterator<Item = Pose> {
        (1..=self.steps).map(move |i| transition(start, cmd, self.dt_s * i as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    /// Eq. 4.6 as printed in the thesis, for comparison away from ω = 0.
    fn thesis_arc(p: Pose, cmd: Twist, t: f64) -> Pose {
        let theta_t = p.theta + cmd.w_radps * t;
        let r = cmd.v_mps / cmd.w_radps;
        Pose::new(
            p.x + r * (theta_t.sin() - p.theta.sin()),
            p.y - r * (theta_t.cos() - p.theta.cos()),
            normalize_angle(theta_t),
        )
    }

    #[test]
    fn quarter_circle_ends_where_geometry_says() {
        // radius 1 m, quarter turn counter-clockwise from the origin facing +x.
        let end = transition(Pose::default(), Twist::new(PI / 2.0, PI / 2.0), 1.0);
        assert!((end.x - 1.0).abs() < 1e-12, "x = {}", end.x);
        assert!((end.y - 1.0).abs() < 1e-12, "y = {}", end.y);
        assert!((end.theta - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn rotation_in_place_keeps_position() {
        let start = Pose::new(1.0, 2.0, 0.3);
        let end = transition(start, Twist::new(0.0, 0.8), 1.5);
        assert!((end.x - 1.0).abs() < 1e-15 && (end.y - 2.0).abs() < 1e-15);
        assert!((end.theta - normalize_angle(0.3 + 1.2)).abs() < 1e-12);
    }

    #[test]
    fn tiny_turn_rate_is_continuous_with_straight_line() {
        let start = Pose::new(0.0, 0.0, 0.2);
        let straight = transition(start, Twist::new(1.0, 0.0), 2.0);
        for w in [1e-12, 1e-9, 1e-6, 4.9e-5, 5.1e-5] {
            let arc = transition(start, Twist::new(1.0, w), 2.0);
            // lateral deviation of an arc is about v t² ω / 2
            let expected_gap = 2.0 * w + 1e-12;
            assert!(
                arc.distance_to(&straight) <= expected_gap,
                "w = {w}: gap {} > {expected_gap}",
                arc.distance_to(&straight)
            );
            assert!(arc.is_finite());
        }
    }

    #[test]
    fn arc_sampling_respects_both_spacings() {
        let cmd = Twist::new(1.0, 0.8);
        let s = ArcSampling::new(cmd, 4.0, 0.03, 2f64.to_radians());
        assert!(cmd.v_mps * s.dt_s <= 0.03 + 1e-12);
        assert!(cmd.w_radps * s.dt_s <= 2f64.to_radians() + 1e-12);
        assert_eq!(s.poses(Pose::default(), cmd).count(), s.steps);
        // 4 m at 3 cm is 134 steps; 3.2 rad at 2° is 92 steps: length dominates.
        assert_eq!(s.steps, 134);
    }

    proptest! {
        #[test]
        fn matches_thesis_formula_away_from_zero_turn(
            x in -10.0..10.0f64, y in -10.0..10.0f64, th in -PI..PI,
            v in -1.0..1.0f64, w in prop_oneof![-1.0..-0.01f64, 0.01..1.0f64], t in 0.0..3.0f64,
        ) {
            let p = Pose::new(x, y, th);
            let a = transition(p, Twist::new(v, w), t);
            let b = thesis_arc(p, Twist::new(v, w), t);
            prop_assert!(a.distance_to(&b) < 1e-9, "{a:?} vs {b:?}");
            prop_assert!(crate::geometry::angle_diff(a.theta, b.theta).abs() < 1e-9);
        }

        #[test]
        fn composing_steps_equals_one_long_step(
            th in -PI..PI, v in -1.0..1.0f64, w in -1.0..1.0f64, t1 in 0.0..2.0f64, t2 in 0.0..2.0f64,
        ) {
            let p = Pose::new(0.5, -0.5, th);
            let cmd = Twist::new(v, w);
            let two = transition(transition(p, cmd, t1), cmd, t2);
            let one = transition(p, cmd, t1 + t2);
            prop_assert!(two.distance_to(&one) < 1e-9);
            prop_assert!(crate::geometry::angle_diff(two.theta, one.theta).abs() < 1e-9);
        }

        #[test]
        fn path_length_never_exceeds_arc_length(v in -1.0..1.0f64, w in -2.0..2.0f64, t in 0.0..4.0f64) {
            let end = transition(Pose::default(), Twist::new(v, w), t);
            prop_assert!(end.position().coords.norm() <= v.abs() * t + 1e-12);
        }
    }
}
