//! Odometry that drifts, for the simulator (`[chair] odometry_drift`) and the mapping tests.
//!
//! The odometry integrates the true motion with an error that accumulates per metre
//! travelled as a random walk: over each step whose true motion is `(dx, dy, dθ)` in the chair
//! frame at the step's start, with `d = √(dx² + dy²)` its length, the odometry moves by
//! `(dx + σ_t √d n₁, dy + σ_t √d n₂, dθ + σ_r √d n₃)` with `n₁, n₂, n₃` standard normal. So
//! after a drive of `D` metres the error's standard deviation is `σ_t √D` in position (from
//! translation alone) and `σ_r √D` in heading, whatever the step length; `translation` and
//! `rotation` of the key are `σ_t` (m per √m) and `σ_r` (rad per √m), i.e. the standard
//! deviations after one metre. A turn in place accrues no error. The heading error also
//! turns every later step, so the position error grows faster than `σ_t √D`: this is what
//! bends a map built from odometry alone.
//!
//! The normal samples come from the caller (the simulator's seeded generator), which keeps the
//! core free of randomness.

use crate::geometry::{Pose, normalize_angle};

/// The error rates of `[chair] odometry_drift`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriftRates {
    /// standard deviation of the position error after one metre, m (per √m)
    pub translation: f64,
    /// standard deviation of the heading error after one metre, rad (per √m)
    pub rotation: f64,
}

/// The drifting odometry of one chair.
#[derive(Debug, Clone)]
pub struct OdometryDrift {
    rates: DriftRates,
    last_true: Pose,
    odometry: Pose,
}

/// `a ∘ b`: the pose `b`, given in the frame of `a`, in `a`'s parent frame.
pub fn compose(a: &Pose, b: &Pose) -> Pose {
    let p = a.point_in_world(b.position());
    Pose::new(p.x, p.y, normalize_angle(a.theta + b.theta))
}

/// `a⁻¹`: the parent frame's pose in the frame of `a`.
pub fn inverse(a: &Pose) -> Pose {
    let (s, c) = a.theta.sin_cos();
    Pose::new(
        -c * a.x - s * a.y,
        s * a.x - c * a.y,
        normalize_angle(-a.theta),
    )
}

impl OdometryDrift {
    /// Odometry that starts at the true pose.
    pub fn new(rates: DriftRates, start: Pose) -> Self {
        Self {
            rates,
            last_true: start,
            odometry: start,
        }
    }

    /// Advances to the new true pose with three standard-normal samples; returns the odometry
    /// pose.
    pub fn advance(&mut self, true_pose: Pose, normals: [f64; 3]) -> Pose {
        let step = compose(&inverse(&self.last_true), &true_pose);
        let d = step.x.hypot(step.y);
        let k = d.sqrt();
        let noisy = Pose::new(
            step.x + self.rates.translation * k * normals[0],
            step.y + self.rates.translation * k * normals[1],
            step.theta + self.rates.rotation * k * normals[2],
        );
        self.odometry = compose(&self.odometry, &noisy);
        self.last_true = true_pose;
        self.odometry
    }

    /// The odometry pose now.
    pub fn pose(&self) -> Pose {
        self.odometry
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_and_inverse_undo_each_other() {
        let a = Pose::new(1.0, -2.0, 0.7);
        let b = Pose::new(0.3, 0.4, -1.2);
        let ab = compose(&a, &b);
        let back = compose(&inverse(&a), &ab);
        assert!((back.x - b.x).abs() < 1e-12 && (back.y - b.y).abs() < 1e-12);
        assert!((back.theta - b.theta).abs() < 1e-12);
        let id = compose(&a, &inverse(&a));
        assert!(id.x.abs() < 1e-12 && id.y.abs() < 1e-12 && id.theta.abs() < 1e-12);
    }

    #[test]
    fn without_noise_odometry_is_the_truth_and_noise_grows_with_distance() {
        let start = Pose::new(1.0, 1.0, 0.5);
        let mut exact = OdometryDrift::new(DriftRates::default(), start);
        let rates = DriftRates {
            translation: 0.02,
            rotation: 0.01,
        };
        let mut noisy = OdometryDrift::new(rates, start);
        let mut truth = start;
        for k in 0..1000 {
            truth = compose(&truth, &Pose::new(0.01, 0.0, 0.001));
            let odometry = exact.advance(truth, [1.0, -1.0, 1.0]);
            assert!(
                odometry.distance_to(&truth) < 1e-9,
                "step {k}: {odometry:?}"
            );
            // the same sign every step: the heading error is σ_r √d per step, summed
            noisy.advance(truth, [0.0, 0.0, 1.0]);
        }
        // 1000 steps of 1 cm: heading error 1000 × 0.01 × √0.01 = 1 rad
        let err = normalize_angle(noisy.pose().theta - truth.theta);
        assert!((err - 1.0).abs() < 1e-9, "{err}");
        // a turn in place accrues nothing
        let mut spin = OdometryDrift::new(rates, start);
        let turned = compose(&start, &Pose::new(0.0, 0.0, 1.0));
        let after = spin.advance(turned, [3.0, 3.0, 3.0]);
        assert!(after.distance_to(&turned) < 1e-12 && (after.theta - turned.theta).abs() < 1e-12);
    }
}
