//! The hand on the stick: how the stick follows what the user means to do (SPEC §14, dead-band
//! overshoot).
//!
//! Each axis is a second-order system driven by the intended deflection `u`:
//! `ẍ = ω²·(u − x) − 2·ζ·ω·ẋ`, integrated exactly enough by semi-implicit Euler at the control
//! tick (ω·dt ≈ 0.25–0.4 ≪ 2). Two natural frequencies: `ω_push` when the stick moves away
//! from centre (`|u| > |x|`), and the faster `ω_release` when it returns toward it, because a
//! released stick is pushed back by its spring (the WHILL logs: median 0.4 s from the dead
//! band to the plateau, 0.2 s back). The damping `ζ = 1 − 0.6·tremor` is critical for a steady
//! hand and falls to 0.4 at full tremor: a shaky user's stick then overshoots every step of
//! intent by up to `exp(−πζ/√(1−ζ²))` ≈ 25 % — releasing a full-forward stick springs it past
//! centre through the dead band into a brief reverse command, and a small correction
//! overshoots its mark.

/// Natural frequency of a push away from centre, rad/s (10–90 % rise ≈ 3.36/ω ≈ 0.3 s when
/// critically damped, the WHILL logs' median push of 0.4 s from the dead band to the plateau).
pub const PUSH_NATURAL_FREQUENCY_RADPS: f64 = 12.0;
/// Natural frequency of a return toward centre, rad/s (≈ 0.2 s, the logs' median release).
pub const RELEASE_NATURAL_FREQUENCY_RADPS: f64 = 18.0;
/// Damping at `tremor = 0`; it falls by [`DAMPING_LOSS_AT_FULL_TREMOR`] at `tremor = 1`.
pub const DAMPING_STEADY: f64 = 1.0;
pub const DAMPING_LOSS_AT_FULL_TREMOR: f64 = 0.6;

/// Both axes of the hand: position and velocity, stick units.
#[derive(Debug, Clone)]
pub struct Hand {
    damping: f64,
    position: [f64; 2],
    velocity_per_s: [f64; 2],
}

impl Hand {
    /// A hand at rest at centre, for a user of tremor `level` ∈ [0, 1] (clamped).
    pub fn new(level: f64) -> Self {
        let level = if level.is_finite() {
            level.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Self {
            damping: DAMPING_STEADY - DAMPING_LOSS_AT_FULL_TREMOR * level,
            position: [0.0; 2],
            velocity_per_s: [0.0; 2],
        }
    }

    pub fn damping(&self) -> f64 {
        self.damping
    }

    /// The stick `[forward, turn]` after `dt_s` of moving toward `intended`.
    pub fn step(&mut self, intended: [f64; 2], dt_s: f64) -> [f64; 2] {
        for (axis, &u) in intended.iter().enumerate() {
            let (x, v) = (self.position[axis], self.velocity_per_s[axis]);
            let omega = if u.abs() > x.abs() && u * x >= 0.0 {
                PUSH_NATURAL_FREQUENCY_RADPS
            } else {
                RELEASE_NATURAL_FREQUENCY_RADPS
            };
            let accel = omega * omega * (u - x) - 2.0 * self.damping * omega * v;
            let v = v + accel * dt_s;
            self.velocity_per_s[axis] = v;
            self.position[axis] = x + v * dt_s;
        }
        self.position
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn respond(level: f64, from: [f64; 2], to: [f64; 2], settle: usize, n: usize) -> Vec<[f64; 2]> {
        let mut hand = Hand::new(level);
        for _ in 0..settle {
            hand.step(from, 0.02);
        }
        (0..n).map(|_| hand.step(to, 0.02)).collect()
    }

    #[test]
    fn a_steady_hand_ramps_to_full_forward_in_about_the_logged_time() {
        let s = respond(0.0, [0.0; 2], [1.0, 0.0], 0, 100);
        let first = |level: f64| {
            s.iter()
                .position(|a| a[0] >= level)
                .map(|k| (k + 1) as f64 * 0.02)
        };
        let rise_s = first(0.9).unwrap() - first(0.1).unwrap();
        assert!((0.2..=0.4).contains(&rise_s), "10–90 % rise {rise_s} s");
        // critically damped: no overshoot
        assert!(s.iter().all(|a| a[0] <= 1.0 + 1e-9));
        assert!((s[99][0] - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_shaky_hand_releasing_full_forward_springs_past_centre_through_the_dead_band() {
        let steady = respond(0.0, [1.0, 0.0], [0.0; 2], 200, 100);
        let shaky = respond(1.0, [1.0, 0.0], [0.0; 2], 200, 100);
        let min = |s: &[[f64; 2]]| s.iter().map(|a| a[0]).fold(f64::INFINITY, f64::min);
        assert!(
            min(&steady) > -0.01,
            "steady hand undershoots to {}",
            min(&steady)
        );
        assert!(
            min(&shaky) < -0.1,
            "shaky hand only reaches {}",
            min(&shaky)
        );
        assert!(min(&shaky) > -0.4);
        // and it settles at centre
        assert!(shaky[99][0].abs() < 0.01);
        // a small correction overshoots its mark too
        let small = respond(1.0, [0.0; 2], [0.0, 0.2], 0, 100);
        let peak = small.iter().map(|a| a[1]).fold(0.0, f64::max);
        assert!(peak > 0.22, "a 0.2 correction peaks at {peak}");
    }
}
