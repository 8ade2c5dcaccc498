//! Smoothness of driving (SPEC §14, thesis Table 6.1): the second-order Taylor prediction of
//! each joystick axis `J_p,t = 5/2·J_{t−1} − 2·J_{t−2} + 1/2·J_{t−3}` (Nakayama et al. 1999),
//! its error `e_t = J_t − J_p,t`, and α, the 90th percentile of `|e|`: a steady hand gives a
//! small α. A stick held still or moved at a constant rate is predicted exactly (e = 0).

/// The share of `|e|` below α.
pub const ALPHA_QUANTILE: f64 = 0.9;

/// The signed prediction errors `e_t` for `t ≥ 3` of a series sampled at a fixed period.
pub fn prediction_errors(series: &[f64]) -> Vec<f64> {
    series
        .windows(4)
        .map(|w| w[3] - (2.5 * w[2] - 2.0 * w[1] + 0.5 * w[0]))
        .collect()
}

/// The `q`-quantile (0–1) of the finite values by the nearest rank of the sorted values:
/// the value at index `round(q·(n − 1))`; NaN for no finite values.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted.sort_by(f64::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted.get(rank).copied().unwrap_or(f64::NAN)
}

/// α of signed errors: the [`ALPHA_QUANTILE`] quantile of their magnitudes; 0 for no errors.
pub fn alpha(errors: &[f64]) -> f64 {
    let magnitudes: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
    let a = quantile(&magnitudes, ALPHA_QUANTILE);
    if a.is_finite() { a } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_stick_and_a_ramp_are_predicted_exactly() {
        assert!(prediction_errors(&[0.4; 6]).iter().all(|e| e.abs() < 1e-12));
        let ramp: Vec<f64> = (0..10).map(|k| 0.1 * k as f64).collect();
        assert!(prediction_errors(&ramp).iter().all(|e| e.abs() < 1e-12));
        // a parabola J = k² is not: J_p,3 = 2.5·4 − 2·1 + 0.5·0 = 8, e = 9 − 8 = 1
        assert_eq!(prediction_errors(&[0.0, 1.0, 4.0, 9.0]), vec![1.0]);
    }

    #[test]
    fn a_step_gives_one_then_minus_one_and_a_half() {
        // J = 0, 0, 0, 1, 1, 1: e_3 = 1 − 0 = 1; e_4 = 1 − (2.5 − 0 + 0) = −1.5;
        // e_5 = 1 − (2.5 − 2 + 0) = 0.5
        let e = prediction_errors(&[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        assert_eq!(e, vec![1.0, -1.5, 0.5]);
    }

    #[test]
    fn alpha_is_the_nearest_rank_ninetieth_percentile_of_the_magnitudes() {
        // |e| = 0.0, 0.1, …, 1.0 (11 values): rank round(0.9·10) = 9 → 0.9
        let errors: Vec<f64> = (0..=10)
            .map(|k| if k % 2 == 0 { 0.1 } else { -0.1 } * k as f64)
            .collect();
        assert!((alpha(&errors) - 0.9).abs() < 1e-12);
        // 4 values 1, 2, 3, 4: rank round(0.9·3) = round(2.7) = 3 → 4
        assert_eq!(alpha(&[-1.0, 2.0, -3.0, 4.0]), 4.0);
        assert_eq!(alpha(&[]), 0.0);
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), 2.0);
        assert!(quantile(&[f64::NAN], 0.5).is_nan());
    }
}
