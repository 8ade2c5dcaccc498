//! How steady the user's hand is, from the stick alone: the RMS of the stick's second-order
//! prediction error at 10 Hz, `e_t = J_t − (5/2·J_{t−1} − 2·J_{t−2} + 1/2·J_{t−3})` — the
//! error of the steering entropy of SPEC §14 (Nakayama et al. 1999), which the thesis uses to
//! tell a smooth driver from a shaky one — averaged exponentially over a few seconds.
//!
//! A deliberate, smooth movement of the stick is well predicted by the second-order Taylor
//! step and barely moves the error; tremor (4–8 Hz) and jerky corrections do. The stick is
//! sampled at 10 Hz like the real logs the simulated users are calibrated on (α ≈ 0.04 for
//! able-bodied drivers, ≈ 1.2 × tremor for the model), so the same numbers mean the same here.
//! Samples whose window touches the dead band are left out (pushing off and letting go are
//! steps, not shaking), and one error counts at most [`MAX_ERROR`].
//!
//! This module knows nothing about goals or commands: it watches axes and a clock.

use crate::sensing::joystick::Joystick;

/// The sampling period of the error, s (the logs' 10 Hz).
pub const SAMPLE_PERIOD_S: f64 = 0.1;
/// One sample's error counts at most this much (a stray step must not read as a tremor).
pub const MAX_ERROR: f64 = 0.5;

/// The running estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Steadiness {
    window_s: f64,
    next_sample_s: Option<f64>,
    /// the last four samples, newest first; `None` for a sample inside the dead band
    history: [Option<[f64; 2]>; 4],
    /// exponential mean of `e_forward² + e_turn²`
    mean_square: f64,
    /// how much of the window the mean has seen (0 → 1), so a fresh estimate is not trusted
    /// more than its samples allow
    seen: f64,
}

impl Steadiness {
    /// An estimate averaging over about `window_s` seconds.
    pub fn new(window_s: f64) -> Self {
        Self {
            window_s: window_s.max(SAMPLE_PERIOD_S),
            next_sample_s: None,
            history: [None; 4],
            mean_square: 0.0,
            seen: 0.0,
        }
    }

    /// Feeds the stick as read on a tick at `now_s` (increasing times); `dead_band` as the
    /// joystick's.
    pub fn observe(&mut self, now_s: f64, joystick: Joystick, dead_band: f64) {
        if !now_s.is_finite() {
            return;
        }
        if let Some(next) = self.next_sample_s
            && now_s + 1e-9 < next
        {
            return;
        }
        // sample-and-hold on a 10 Hz grid; a long gap restarts the grid
        self.next_sample_s = Some(match self.next_sample_s {
            Some(next) if now_s - next < SAMPLE_PERIOD_S => next + SAMPLE_PERIOD_S,
            _ => now_s + SAMPLE_PERIOD_S,
        });
        let j = joystick.sanitized();
        let sample = (!j.is_in_dead_band(dead_band)).then_some([j.forward, j.turn]);
        self.history.rotate_right(1);
        self.history[0] = sample;
        if let [Some(j0), Some(j1), Some(j2), Some(j3)] = self.history {
            let error = |k: usize| {
                let predicted = 2.5 * j1[k] - 2.0 * j2[k] + 0.5 * j3[k];
                (j0[k] - predicted).clamp(-MAX_ERROR, MAX_ERROR)
            };
            let square = error(0).powi(2) + error(1).powi(2);
            let gain = SAMPLE_PERIOD_S / self.window_s;
            self.mean_square += gain * (square - self.mean_square);
            self.seen = (self.seen + gain).min(1.0);
        }
    }

    /// The RMS prediction error over the window (0 before any sample), normalised per axis.
    pub fn rms_error(&self) -> f64 {
        // an unbiased mean of an exponential average that has seen only part of its window
        let mean = if self.seen > 0.0 {
            self.mean_square / self.seen
        } else {
            0.0
        };
        (mean / 2.0).sqrt()
    }

    /// Unsteadiness in [0, 1]: 0 at or below `steady_error` RMS, 1 at or above
    /// `unsteady_error`, linear between. Until a window's worth of samples has been seen it
    /// leans toward steady (the user is trusted until the stick says otherwise).
    pub fn unsteadiness(&self, steady_error: f64, unsteady_error: f64) -> f64 {
        let span = (unsteady_error - steady_error).max(1e-9);
        let raw = ((self.rms_error() - steady_error) / span).clamp(0.0, 1.0);
        raw * self.seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(s: &mut Steadiness, seconds: f64, axes: impl Fn(f64) -> Joystick) {
        let mut t = 0.0;
        while t < seconds {
            s.observe(t, axes(t), 0.1);
            t += 0.02;
        }
    }

    #[test]
    fn a_smooth_push_is_steady_and_a_tremor_is_not() {
        let mut smooth = Steadiness::new(1.5);
        // a slow sweep of the turn axis while pushing forward
        feed(&mut smooth, 6.0, |t| {
            Joystick::new(0.8, 0.5 * (0.5 * t).sin())
        });
        assert!(smooth.rms_error() < 0.01, "{}", smooth.rms_error());
        assert_eq!(smooth.unsteadiness(0.03, 0.25), 0.0);

        let mut shaky = Steadiness::new(1.5);
        // a 6 Hz tremor of amplitude 0.2 on both axes
        feed(&mut shaky, 6.0, |t| {
            let w = (2.0 * std::f64::consts::PI * 6.0 * t).sin();
            Joystick::new(0.7 + 0.2 * w, 0.2 * w)
        });
        assert!(shaky.rms_error() > 0.25, "{}", shaky.rms_error());
        assert!(shaky.unsteadiness(0.03, 0.25) > 0.99);
    }

    #[test]
    fn pushing_off_and_letting_go_are_not_shaking() {
        let mut s = Steadiness::new(1.5);
        // pushes of 1 s separated by 1 s at rest, five times
        feed(&mut s, 10.0, |t| {
            if (t as usize).is_multiple_of(2) {
                Joystick::new(1.0, 0.0)
            } else {
                Joystick::CENTERED
            }
        });
        assert!(s.rms_error() < 1e-9, "{}", s.rms_error());
    }

    #[test]
    fn a_fresh_estimate_leans_to_steady() {
        let mut s = Steadiness::new(1.5);
        assert_eq!(s.unsteadiness(0.03, 0.25), 0.0);
        // 0.5 s of tremor: some, not all, of the window
        feed(&mut s, 0.5, |t| {
            Joystick::new(0.7, 0.3 * (2.0 * std::f64::consts::PI * 6.0 * t).sin())
        });
        let u = s.unsteadiness(0.03, 0.25);
        assert!(u > 0.0 && u < 0.5, "{u}");
    }
}
