//! Behavioural (steering) entropy, Nakayama et al. (1999), as the thesis uses it (§6.5.4,
//! eq. 6.22): the prediction errors of [`super::smoothness`] are put in 9 bins whose edges are
//! `±0.5α, ±α, ±2.5α, ±5α` (the outer bins open-ended), and
//! `H = −Σ p_i · log_9 p_i` over the bins' shares `p_i` (empty bins add 0), so 0 ≤ H ≤ 1: 0
//! when every error is in one bin, 1 when they spread evenly over all nine.
//!
//! Bins, from the most negative: `(−∞, −5α)`, `[−5α, −2.5α)`, `[−2.5α, −α)`, `[−α, −0.5α)`,
//! `[−0.5α, 0.5α]`, `(0.5α, α]`, `(α, 2.5α]`, `(2.5α, 5α]`, `(5α, ∞)` — symmetric about 0, the
//! centre bin closed.

/// Number of bins.
pub const BINS: usize = 9;
/// The positive bin edges as multiples of α.
pub const EDGES_IN_ALPHA: [f64; 4] = [0.5, 1.0, 2.5, 5.0];

/// The bin of an error, 0–8 (4 is the centre).
pub fn bin(error: f64, alpha: f64) -> usize {
    let magnitude = error.abs();
    let outward = EDGES_IN_ALPHA
        .iter()
        .take_while(|&&edge| magnitude > edge * alpha)
        .count();
    if error < 0.0 {
        4 - outward
    } else {
        4 + outward
    }
}

/// Counts of the finite errors per bin; `None` when α is not positive (the bins collapse).
pub fn histogram(errors: &[f64], alpha: f64) -> Option<[u64; BINS]> {
    if !alpha.is_finite() || alpha <= 0.0 {
        return None;
    }
    let mut counts = [0u64; BINS];
    for e in errors.iter().filter(|e| e.is_finite()) {
        if let Some(c) = counts.get_mut(bin(*e, alpha)) {
            *c += 1;
        }
    }
    Some(counts)
}

/// `H = −Σ p·log_9 p` of bin counts, in [0, 1]; 0 for no counts.
pub fn entropy(counts: &[u64; BINS]) -> f64 {
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return 0.0;
    }
    let base = (BINS as f64).ln();
    -counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| {
            let p = c as f64 / total as f64;
            p * p.ln() / base
        })
        .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_fall_in_the_bins_the_edges_say() {
        let a = 0.1;
        // centre [−0.05, 0.05], both edges included
        assert_eq!(bin(0.0, a), 4);
        assert_eq!(bin(0.05, a), 4);
        assert_eq!(bin(-0.05, a), 4);
        assert_eq!(bin(0.07, a), 5); // (0.05, 0.1]
        assert_eq!(bin(0.1, a), 5);
        assert_eq!(bin(0.2, a), 6); // (0.1, 0.25]
        assert_eq!(bin(-0.3, a), 1); // [−0.5, −0.25)
        assert_eq!(bin(0.5, a), 7); // (0.25, 0.5]
        assert_eq!(bin(0.51, a), 8);
        assert_eq!(bin(-9.0, a), 0);
        assert!(histogram(&[0.1], 0.0).is_none());
    }

    #[test]
    fn entropy_is_zero_for_one_bin_one_for_all_nine_and_half_for_three_even_bins() {
        let mut one = [0u64; BINS];
        one[4] = 10;
        assert_eq!(entropy(&one), 0.0);
        assert!((entropy(&[3; BINS]) - 1.0).abs() < 1e-12);
        // three bins at 1/3 each: H = −3·(1/3)·log_9(1/3) = log_9 3 = 1/2
        let mut three = [0u64; BINS];
        three[3] = 2;
        three[4] = 2;
        three[5] = 2;
        assert!((entropy(&three) - 0.5).abs() < 1e-12);
        assert_eq!(entropy(&[0; BINS]), 0.0);
    }

    #[test]
    fn a_worked_histogram() {
        // α = 1; errors 0, 0.2, −0.7, 3, 6, −6 → bins 4, 4, 3, 7, 8, 0
        let h = histogram(&[0.0, 0.2, -0.7, 3.0, 6.0, -6.0], 1.0).expect("α > 0");
        assert_eq!(h, [1, 0, 0, 1, 2, 0, 0, 1, 1]);
        // p = 2/6 once and 1/6 four times: H = −(1/3·ln(1/3) + 4·1/6·ln(1/6)) / ln 9
        //   = (0.366204 + 1.194506) / 2.197225 = 0.710309
        assert!((entropy(&h) - 0.710309).abs() < 1e-6, "{}", entropy(&h));
    }
}
