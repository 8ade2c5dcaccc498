//! The candidate commands of one tick: a grid over the dynamic window, plus the user's own
//! command and zero (SPEC §7).

use crate::config::Limits;
use crate::geometry::Twist;

/// The linear speeds candidates may take, m/s: `lo ≤ v ≤ hi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedRange {
    pub lo_mps: f64,
    pub hi_mps: f64,
}

impl SpeedRange {
    /// Anything within the speed limits (autonomous driving: it may back up to line up with
    /// a goal; the emergency layer guards the rear as it does the front).
    pub fn full(limits: &Limits) -> Self {
        Self {
            lo_mps: -limits.max_reverse_speed_mps,
            hi_mps: limits.max_forward_speed_mps,
        }
    }

    /// Between standstill and the user's own speed, in the user's direction: assistance may
    /// steer and slow the chair, never drive it faster than or against the user.
    pub fn of_user(user: Twist) -> Self {
        Self {
            lo_mps: user.v_mps.min(0.0),
            hi_mps: user.v_mps.max(0.0),
        }
    }
}

/// `n × n` commands evenly spread over the velocities reachable within one tick of `current`
/// (± the acceleration limits × `tick_s`, clipped to the turn-rate limit and to `speeds`),
/// followed by `user` and `(0, 0)`.
pub fn dynamic_window(
    current: Twist,
    user: Twist,
    limits: &Limits,
    tick_s: f64,
    n: usize,
    speeds: SpeedRange,
) -> Vec<Twist> {
    let v_lo = speeds.lo_mps.max(-limits.max_reverse_speed_mps);
    let v_hi = speeds.hi_mps.min(limits.max_forward_speed_mps);
    let span = |value: f64, reach: f64, lo: f64, hi: f64| -> (f64, f64) {
        ((value - reach).clamp(lo, hi), (value + reach).clamp(lo, hi))
    };
    let (va, vb) = span(current.v_mps, limits.accel_limit_mps2 * tick_s, v_lo, v_hi);
    let (wa, wb) = span(
        current.w_radps,
        limits.angular_accel_limit_radps2 * tick_s,
        -limits.max_turn_rate_radps,
        limits.max_turn_rate_radps,
    );
    let at = |a: f64, b: f64, i: usize| {
        if n > 1 {
            a + (b - a) * i as f64 / (n - 1) as f64
        } else {
            a
        }
    };
    let mut out = Vec::with_capacity(n * n + 2);
    for i in 0..n {
        for j in 0..n {
            out.push(Twist::new(at(va, vb, i), at(wa, wb, j)));
        }
    }
    out.push(Twist::new(user.v_mps.clamp(v_lo, v_hi), user.w_radps));
    out.push(Twist::ZERO);
    out
}

/// Drops the candidates that turn against a hard user turn (SPEC §7 revision 2: never against
/// the sign of the user's turn when `|turn| ≥ hard_turn` of full turn). Turning less, or not at
/// all, stays allowed.
pub fn keep_turn_sign(candidates: &mut Vec<Twist>, user: Twist, limits: &Limits, hard_turn: f64) {
    let full = limits.max_turn_rate_radps;
    if full <= 0.0 || user.w_radps.abs() < hard_turn * full {
        return;
    }
    let sign = user.w_radps.signum();
    candidates.retain(|a| a.w_radps * sign >= 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn window_spans_one_tick_of_acceleration_and_holds_user_and_zero() {
        let limits = Config::default().robot.limits;
        let user = Twist::new(1.0, 0.2);
        let c = dynamic_window(
            Twist::new(0.5, 0.0),
            user,
            &limits,
            0.02,
            11,
            SpeedRange {
                lo_mps: -0.5,
                hi_mps: 1.0,
            },
        );
        assert_eq!(c.len(), 123);
        let v_min = c[..121].iter().map(|t| t.v_mps).fold(f64::MAX, f64::min);
        let v_max = c[..121].iter().map(|t| t.v_mps).fold(f64::MIN, f64::max);
        assert!((v_min - 0.48).abs() < 1e-12 && (v_max - 0.52).abs() < 1e-12);
        let w_max = c[..121].iter().map(|t| t.w_radps).fold(f64::MIN, f64::max);
        assert!((w_max - 0.03).abs() < 1e-12);
        assert!(c.contains(&user) && c.contains(&Twist::ZERO));
    }

    #[test]
    fn a_hard_turn_keeps_its_sign_and_a_soft_one_does_not_bind() {
        let limits = Config::default().robot.limits;
        let window = |user: Twist| {
            let mut c = dynamic_window(
                Twist::new(0.5, 0.0),
                user,
                &limits,
                0.02,
                11,
                SpeedRange::full(&limits),
            );
            keep_turn_sign(&mut c, user, &limits, 0.5);
            c
        };
        let hard_right = window(Twist::new(0.5, -0.5));
        assert!(hard_right.iter().all(|a| a.w_radps <= 0.0));
        assert!(
            hard_right.iter().any(|a| a.w_radps == 0.0),
            "not turning stays allowed"
        );
        let soft_right = window(Twist::new(0.5, -0.3));
        assert!(soft_right.iter().any(|a| a.w_radps > 0.0));
    }

    #[test]
    fn window_is_clipped_to_the_limits_and_to_the_speed_range() {
        let limits = Config::default().robot.limits;
        let reverse = Twist::new(-0.3, 0.0);
        let full = SpeedRange::full(&limits);
        let fast = dynamic_window(Twist::new(1.0, 0.8), reverse, &limits, 0.02, 11, full);
        assert!(
            fast[..121]
                .iter()
                .all(|t| t.v_mps <= 1.0 && t.v_mps >= 0.98 && t.w_radps <= 0.8)
        );
        let back = dynamic_window(
            Twist::ZERO,
            reverse,
            &limits,
            0.02,
            11,
            SpeedRange::of_user(reverse),
        );
        assert!(back.iter().all(|t| t.v_mps <= 0.0) && back.contains(&reverse));
        // never faster than the user: a window above the user's speed collapses onto it
        let slow_user = Twist::new(0.4, 0.0);
        let capped = dynamic_window(
            Twist::new(0.9, 0.0),
            slow_user,
            &limits,
            0.02,
            11,
            SpeedRange::of_user(slow_user),
        );
        assert!(
            capped
                .iter()
                .all(|t| t.v_mps <= 0.4 + 1e-12 && t.v_mps >= 0.0)
        );
    }
}
