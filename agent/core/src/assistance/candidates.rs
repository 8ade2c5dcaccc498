//! The candidate commands of one tick: a grid over the dynamic window, plus the user's own
//! command and zero (SPEC §7).

use crate::config::Limits;
use crate::geometry::Twist;

/// Which way the candidates may drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// forward or backward
    Any,
    /// never backward (autonomous driving, or a user pushing forward)
    Forward,
    /// never forward (a user pulling back)
    Backward,
}

impl Direction {
    /// The direction a user's command allows: assistance never drives against the user.
    pub fn of_user(user: Twist) -> Self {
        if user.v_mps > 0.0 {
            Direction::Forward
        } else if user.v_mps < 0.0 {
            Direction::Backward
        } else {
            Direction::Any
        }
    }
}

/// `n × n` commands evenly spread over the velocities reachable within one tick of `current`
/// (± the acceleration limits × `tick_s`, clipped to the speed limits and to `direction`),
/// followed by `user` and `(0, 0)`.
pub fn dynamic_window(
    current: Twist,
    user: Twist,
    limits: &Limits,
    tick_s: f64,
    n: usize,
    direction: Direction,
) -> Vec<Twist> {
    let v_lo = match direction {
        Direction::Forward => 0.0,
        _ => -limits.max_reverse_speed_mps,
    };
    let v_hi = match direction {
        Direction::Backward => 0.0,
        _ => limits.max_forward_speed_mps,
    };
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
    let user = match direction {
        Direction::Forward if user.v_mps < 0.0 => Twist::new(0.0, user.w_radps),
        Direction::Backward if user.v_mps > 0.0 => Twist::new(0.0, user.w_radps),
        _ => user,
    };
    out.push(user);
    out.push(Twist::ZERO);
    out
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
            Direction::Any,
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
    fn window_is_clipped_to_the_limits_and_to_the_direction() {
        let limits = Config::default().robot.limits;
        let reverse = Twist::new(-0.3, 0.0);
        let c = dynamic_window(
            Twist::new(1.0, 0.8),
            reverse,
            &limits,
            0.02,
            11,
            Direction::Forward,
        );
        assert!(
            c.iter()
                .all(|t| t.v_mps <= 1.0 && t.v_mps >= 0.0 && t.w_radps <= 0.8)
        );
        let at_rest = dynamic_window(
            Twist::ZERO,
            Twist::ZERO,
            &limits,
            0.02,
            11,
            Direction::Forward,
        );
        assert!(at_rest.iter().all(|t| t.v_mps >= 0.0));
        let back = dynamic_window(
            Twist::ZERO,
            reverse,
            &limits,
            0.02,
            11,
            Direction::of_user(reverse),
        );
        assert!(back.iter().all(|t| t.v_mps <= 0.0) && back.contains(&reverse));
    }
}
