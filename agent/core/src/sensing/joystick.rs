//! Joystick input and the manual mapping `D(u)` from axes to a velocity command (SPEC §6, §16).

use serde::{Deserialize, Serialize};

use crate::config::Limits;
use crate::geometry::Twist;

/// Normalised joystick axes: `forward` and `turn` in [−1, 1], `turn > 0` turns left.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Joystick {
    pub forward: f64,
    pub turn: f64,
}

impl Joystick {
    pub const CENTERED: Joystick = Joystick {
        forward: 0.0,
        turn: 0.0,
    };

    pub const fn new(forward: f64, turn: f64) -> Self {
        Self { forward, turn }
    }

    /// The axes with NaN replaced by 0 and each clamped to [−1, 1]: a broken joystick reads as
    /// centred, never as full deflection.
    pub fn sanitized(self) -> Joystick {
        let clean = |a: f64| {
            if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        Joystick::new(clean(self.forward), clean(self.turn))
    }

    /// Deflection of the stick, 0 (centred) to √2 (a corner).
    pub fn magnitude(&self) -> f64 {
        self.forward.hypot(self.turn)
    }

    /// Whether the stick is inside the dead band (carries no intent).
    pub fn is_in_dead_band(&self, dead_band: f64) -> bool {
        self.sanitized().magnitude() <= dead_band
    }

    pub fn as_array(&self) -> [f64; 2] {
        [self.forward, self.turn]
    }
}

/// The manual mapping `D(u)`: dead band removed radially (the stick's direction is kept and
/// its deflection beyond the band rescaled to [0, 1]), then forward scaled by the forward or
/// reverse speed limit and turn by the turn-rate limit.
pub fn manual_command(joystick: Joystick, dead_band: f64, limits: &Limits) -> Twist {
    let j = joystick.sanitized();
    let magnitude = j.magnitude();
    if magnitude <= dead_band {
        return Twist::ZERO;
    }
    let gain = ((magnitude - dead_band) / (1.0 - dead_band)).min(magnitude) / magnitude;
    let forward = (j.forward * gain).clamp(-1.0, 1.0);
    let turn = (j.turn * gain).clamp(-1.0, 1.0);
    let v = if forward >= 0.0 {
        forward * limits.max_forward_speed_mps
    } else {
        forward * limits.max_reverse_speed_mps
    };
    Twist::new(v, turn * limits.max_turn_rate_radps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn full_forward_is_max_speed_and_dead_band_is_zero() {
        let limits = Config::default().robot.limits;
        let full = manual_command(Joystick::new(1.0, 0.0), 0.1, &limits);
        assert!((full.v_mps - 1.0).abs() < 1e-12 && full.w_radps.abs() < 1e-12);
        assert_eq!(
            manual_command(Joystick::new(0.05, 0.05), 0.1, &limits),
            Twist::ZERO
        );
        let back = manual_command(Joystick::new(-1.0, 0.0), 0.1, &limits);
        assert!((back.v_mps + 0.5).abs() < 1e-12);
        let left = manual_command(Joystick::new(0.0, 1.0), 0.1, &limits);
        assert!((left.w_radps - 0.8).abs() < 1e-12);
    }

    #[test]
    fn garbage_axes_read_as_centred_or_clamped() {
        let limits = Config::default().robot.limits;
        assert_eq!(
            manual_command(Joystick::new(f64::NAN, f64::INFINITY), 0.1, &limits),
            Twist::ZERO
        );
        let clamped = manual_command(Joystick::new(7.0, 0.0), 0.1, &limits);
        assert!((clamped.v_mps - 1.0).abs() < 1e-12);
    }

    #[test]
    fn mapping_is_continuous_at_the_dead_band_edge() {
        let limits = Config::default().robot.limits;
        let just_out = manual_command(Joystick::new(0.1001, 0.0), 0.1, &limits);
        assert!(just_out.v_mps > 0.0 && just_out.v_mps < 1e-3);
    }
}
