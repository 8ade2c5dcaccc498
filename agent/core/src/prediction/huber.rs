//! The user's cost model of one step and its closed-form sum along a path (SPEC §6, thesis
//! §6.4.7): a Huber function, as in Javdani et al.'s `HuberAssistancePolicy.py`.

/// One Huber term: a constant cost per second `c + k` far from the target (`d > δ`), falling
/// linearly to `k` at the target (`C = Δt·((c/δ)·d + k)` for `d ≤ δ`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Huber {
    /// cost rate far from the target
    pub c: f64,
    /// where the quadratic bowl starts (metres for translation, radians for rotation)
    pub delta: f64,
    /// constant cost rate
    pub k: f64,
}

impl Huber {
    /// The cost of one step of `dt_s` seconds with `d` still to go (the thesis' `c1`, or
    /// `c2 + c3·d` inside `δ`).
    pub fn step_cost(&self, d: f64, dt_s: f64) -> f64 {
        let d = d.max(0.0);
        if d > self.delta {
            dt_s * (self.c + self.k)
        } else {
            dt_s * ((self.c / self.delta) * d + self.k)
        }
    }

    /// The cost to go from `d` to 0 at unit rate: `½(c/δ)d² + k·d` for `d ≤ δ`, else
    /// `(c + k)·d − c·δ/2` (continuous, with a continuous slope, at `δ`).
    ///
    /// ```
    /// use wheelchair_core::prediction::huber::Huber;
    /// let h = Huber { c: 1.0, delta: 1.0, k: 0.2 };
    /// assert!((h.value(1.0) - 0.7).abs() < 1e-12);
    /// assert!((h.value(3.0) - (1.2 * 3.0 - 0.5)).abs() < 1e-12);
    /// ```
    pub fn value(&self, d: f64) -> f64 {
        let d = d.max(0.0);
        if d <= self.delta {
            0.5 * (self.c / self.delta) * d * d + self.k * d
        } else {
            (self.c + self.k) * d - self.c * self.delta / 2.0
        }
    }
}

/// `softmin_i f_i = −log Σ_i exp(−f_i)` (eq. 6.20), computed stably; `+∞` for no finite term.
pub fn softmin(values: impl IntoIterator<Item = f64>) -> f64 {
    let values: Vec<f64> = values.into_iter().filter(|v| !v.is_nan()).collect();
    let m = values.iter().copied().fold(f64::INFINITY, f64::min);
    if !m.is_finite() {
        return m;
    }
    m - values.iter().map(|v| (-(v - m)).exp()).sum::<f64>().ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn value_is_the_sum_of_step_costs_along_a_straight_run() {
        // Numerically sum Δt·C(d) while d falls from 2.5 to 0 at 1 unit/s: equals V(2.5).
        let h = Huber { c: 1.0, delta: 1.0, k: 0.2 };
        let dt = 1e-5;
        let mut d: f64 = 2.5;
        let mut sum = 0.0;
        while d > 0.0 {
            sum += h.step_cost(d, dt);
            d -= dt;
        }
        assert!((sum - h.value(2.5)).abs() < 1e-4, "{sum} vs {}", h.value(2.5));
    }

    #[test]
    fn softmin_of_equal_values_is_lower_by_log_n() {
        let s = softmin([2.0, 2.0, 2.0, 2.0]);
        assert!((s - (2.0 - 4f64.ln())).abs() < 1e-12);
        assert!((softmin([3.0]) - 3.0).abs() < 1e-12);
        assert_eq!(softmin([f64::INFINITY, f64::INFINITY]), f64::INFINITY);
        assert!((softmin([1.0, f64::INFINITY]) - 1.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn value_is_continuous_and_increasing(c in 0.01..5.0f64, delta in 0.01..3.0f64, k in 0.0..1.0f64) {
            let h = Huber { c, delta, k };
            let below = h.value(delta * (1.0 - 1e-9));
            let above = h.value(delta * (1.0 + 1e-9));
            prop_assert!((below - above).abs() < 1e-6);
            prop_assert!(h.value(0.5 * delta) < h.value(delta) && h.value(delta) < h.value(2.0 * delta));
        }

        #[test]
        fn softmin_is_below_min_and_above_min_minus_log_n(v in proptest::collection::vec(-50.0..50.0f64, 1..10)) {
            let m = v.iter().copied().fold(f64::INFINITY, f64::min);
            let s = softmin(v.iter().copied());
            prop_assert!(s <= m + 1e-12 && s >= m - (v.len() as f64).ln() - 1e-12);
        }
    }
}
