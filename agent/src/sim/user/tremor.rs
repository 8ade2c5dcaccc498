//! Tremor: band-limited noise added to both joystick axes (SPEC §14).
//!
//! Each axis carries the sum of two zero-mean Gaussian processes, stepped once per control tick
//! of `dt_s`, each scaled so that its stationary RMS is known in closed form:
//!
//! - a **tremor oscillation**: an AR(2) resonator `x_k = a1·x_{k−1} + a2·x_{k−2} + σ_w·w_k`
//!   with poles at `r·e^{±iθ}`, `θ = 2π·f_c·dt`, `r = exp(−π·B·dt)`: a narrow band around
//!   `f_c` = 6 Hz of half-power width `B` = 3 Hz (physiological and pathological tremor lie in
//!   4–8 Hz).
//!   Its stationary variance is `σ_w²·(1 − a2) / ((1 + a2)·((1 − a2)² − a1²))`, so `σ_w` is
//!   chosen to give the wanted RMS exactly;
//! - a **drift**: an AR(1) (first-order low-pass) of time constant 1.5 s, the slow wandering of
//!   a hand that holds a stick without looking at it.
//!
//! The amplitudes scale linearly with the user's `tremor` ∈ [0, 1]. The process draws the same
//! number of random numbers every tick whatever `tremor` is, so a change of `tremor` does not
//! shift the random stream of the rest of the run.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Centre of the tremor band, Hz.
pub const TREMOR_CENTRE_HZ: f64 = 6.0;
/// Width of the tremor band between its half-power points, Hz (4.5–7.5 Hz; 63 % of the
/// oscillation's power lies in 4–8 Hz).
pub const TREMOR_BANDWIDTH_HZ: f64 = 3.0;
/// RMS of the tremor oscillation on each axis at `tremor = 1`, in stick units (see
/// docs/simulated-user.md for the calibration).
pub const TREMOR_RMS_AT_FULL: f64 = 0.2;
/// RMS of the drift on each axis at `tremor = 1`, in stick units.
pub const DRIFT_RMS_AT_FULL: f64 = 0.08;
/// Time constant of the drift, s.
pub const DRIFT_TIME_CONSTANT_S: f64 = 1.5;

/// One axis' oscillation and drift state.
#[derive(Debug, Clone, Copy, Default)]
struct AxisNoise {
    /// x_{k−1}, x_{k−2} of the resonator (unit variance)
    band: [f64; 2],
    /// drift (unit variance)
    drift: f64,
}

/// The tremor of both axes.
#[derive(Debug, Clone)]
pub struct Tremor {
    a1: f64,
    a2: f64,
    /// innovation standard deviation that gives the resonator unit variance
    band_innovation: f64,
    drift_decay: f64,
    drift_innovation: f64,
    tremor_rms: f64,
    drift_rms: f64,
    axes: [AxisNoise; 2],
}

impl Tremor {
    /// The tremor of a user of level `level` ∈ [0, 1] (clamped), stepped every `dt_s`.
    /// `dt_s` must be positive and below `1 / (2·f_c)` (the control tick, 0.02 s by default).
    pub fn new(level: f64, dt_s: f64) -> Self {
        let level = if level.is_finite() {
            level.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let theta = 2.0 * std::f64::consts::PI * TREMOR_CENTRE_HZ * dt_s;
        let r = (-std::f64::consts::PI * TREMOR_BANDWIDTH_HZ * dt_s).exp();
        let a1 = 2.0 * r * theta.cos();
        let a2 = -r * r;
        let unit_gain_variance = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2).powi(2) - a1 * a1));
        let drift_decay = (-dt_s / DRIFT_TIME_CONSTANT_S).exp();
        Self {
            a1,
            a2,
            band_innovation: (1.0 / unit_gain_variance).sqrt(),
            drift_decay,
            drift_innovation: (1.0 - drift_decay * drift_decay).sqrt(),
            tremor_rms: level * TREMOR_RMS_AT_FULL,
            drift_rms: level * DRIFT_RMS_AT_FULL,
            axes: [AxisNoise::default(); 2],
        }
    }

    /// The stationary RMS of the noise on each axis, stick units.
    pub fn rms(&self) -> f64 {
        self.tremor_rms.hypot(self.drift_rms)
    }

    /// Advances one tick; returns the noise `[forward, turn]` to add to the stick.
    pub fn step(&mut self, rng: &mut ChaCha8Rng) -> [f64; 2] {
        let mut out = [0.0; 2];
        for (axis, noise) in self.axes.iter_mut().zip(out.iter_mut()) {
            let w_band: f64 = rng.sample(StandardNormal);
            let w_drift: f64 = rng.sample(StandardNormal);
            let x = self.a1 * axis.band[0] + self.a2 * axis.band[1] + self.band_innovation * w_band;
            axis.band = [x, axis.band[0]];
            axis.drift = self.drift_decay * axis.drift + self.drift_innovation * w_drift;
            *noise = self.tremor_rms * x + self.drift_rms * axis.drift;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn series(level: f64, n: usize, seed: u64) -> Vec<[f64; 2]> {
        let mut t = Tremor::new(level, 0.02);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| t.step(&mut rng)).collect()
    }

    fn rms(xs: impl Iterator<Item = f64>) -> f64 {
        let (sum, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
        (sum / n as f64).sqrt()
    }

    /// Power of a series at frequency `f_hz` (one DFT bin, sampled every `dt_s`).
    fn power_at(xs: &[f64], f_hz: f64, dt_s: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for (k, x) in xs.iter().enumerate() {
            let phase = 2.0 * std::f64::consts::PI * f_hz * k as f64 * dt_s;
            re += x * phase.cos();
            im += x * phase.sin();
        }
        (re * re + im * im) / xs.len() as f64
    }

    #[test]
    fn amplitude_scales_with_the_tremor_level() {
        let n = 50_000;
        let zero = series(0.0, n, 3);
        assert!(zero.iter().all(|a| a[0] == 0.0 && a[1] == 0.0));
        for level in [0.25, 0.5, 1.0] {
            let s = series(level, n, 3);
            let expected = Tremor::new(level, 0.02).rms();
            for axis in 0..2 {
                let measured = rms(s.iter().map(|a| a[axis]));
                assert!(
                    (measured / expected - 1.0).abs() < 0.15,
                    "level {level} axis {axis}: rms {measured:.4} vs {expected:.4}"
                );
            }
        }
        let half = rms(series(0.5, n, 9).iter().map(|a| a[1]));
        let full = rms(series(1.0, n, 9).iter().map(|a| a[1]));
        assert!((full / half - 2.0).abs() < 1e-9, "{full} / {half}");
    }

    #[test]
    fn most_power_above_1_hz_is_in_the_tremor_band() {
        // the drift's power lies below 1 Hz (a corner at 0.1 Hz); above it, the oscillation
        let s: Vec<f64> = series(1.0, 20_000, 5).iter().map(|a| a[1]).collect();
        let dt = 0.02;
        let bins: Vec<(f64, f64)> = (2..=50)
            .map(|k| (0.5 * k as f64, power_at(&s, 0.5 * k as f64, dt)))
            .collect(); // 1–25 Hz
        let total: f64 = bins.iter().map(|b| b.1).sum();
        let band: f64 = bins
            .iter()
            .filter(|b| (4.0..=8.0).contains(&b.0))
            .map(|b| b.1)
            .sum();
        assert!(
            band > 0.55 * total,
            "4–8 Hz holds {:.2} of the power above 1 Hz",
            band / total
        );
        let peak = bins
            .iter()
            .fold((0.0, 0.0), |best, &x| if x.1 > best.1 { x } else { best });
        assert!(
            (4.0..=8.0).contains(&peak.0),
            "peak above 1 Hz at {} Hz",
            peak.0
        );
    }

    #[test]
    fn same_seed_same_noise() {
        let a = series(0.7, 500, 11);
        let b = series(0.7, 500, 11);
        assert_eq!(a, b);
        assert_ne!(a, series(0.7, 500, 12));
    }
}
