//! The candidate commands of one tick: a grid over the dynamic window, plus the user's own
//! command and zero (SPEC §7).

use crate::config::Limits;
use crate::geometry::Twist;

/// `n × n` commands evenly spread over the velocities reachable within one tick of `current`
/// (± the acceleration limits × `tick_s`, clipped to the speed limits), followed by `user`
/// and `(0, 0)`. With `forward_only` no reversing candidate is offered (autonomous driving).
pub fn dynamic_window(
    current: Twist,
    user: Twist,
    limits: &Limits,
    tick_s: f64,
    n: usize,
    forward_only: bool,
) -> Vec<Twist> {
    let v_lo = if forward_only {
        0.0
    } else {
        -limits.max_reverse_speed_mps
    };
    let span = |value: f64, reach: f64, lo: f64, hi: f64| -> (f64, f64) {
        let a = (value - reach).clamp(lo, hi);
        let b = (value + reach).clamp(lo, hi);
        (a, b)
    };
    let (va, vb) = span(
        current.v_mps,
        limits.accel_limit_mps2 * tick_s,
        v_lo,
        limits.max_forward_speed_mps,
    );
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
    let user = if forward_only && user.v_mps < 0.0 {
        Twist::new(0.0, user.w_radps)
    } else {
        user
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
        let c = dynamic_window(
            Twist::new(0.5, 0.0),
            Twist::new(1.0, 0.2),
            &limits,
            0.02,
            11,
            false,
        );
        assert_eq!(c.len(), 123);
        let v_min = c[..121].iter().map(|t| t.v_mps).fold(f64::MAX, f64::min);
        let v_max = c[..121].iter().map(|t| t.v_mps).fold(f64::MIN, f64::max);
        assert!((v_min - 0.48).abs() < 1e-12 && (v_max - 0.52).abs() < 1e-12);
        let w_max = c[..121].iter().map(|t| t.w_radps).fold(f64::MIN, f64::max);
        assert!((w_max - 0.03).abs() < 1e-12);
        assert!(c.contains(&Twist::new(1.0, 0.2)) && c.contains(&Twist::ZERO));
    }

    #[test]
    fn window_is_clipped_to_the_limits_and_forward_only_when_asked() {
        let limits = Config::default().robot.limits;
        let c = dynamic_window(
            Twist::new(1.0, 0.8),
            Twist::new(-0.3, 0.0),
            &limits,
            0.02,
            11,
            true,
        );
        assert!(
            c.iter()
                .all(|t| t.v_mps <= 1.0 && t.v_mps >= 0.0 && t.w_radps <= 0.8)
        );
        let at_rest = dynamic_window(Twist::ZERO, Twist::ZERO, &limits, 0.02, 11, true);
        assert!(at_rest.iter().all(|t| t.v_mps >= 0.0));
    }
}
