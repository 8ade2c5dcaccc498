//! Paired comparisons of two conditions (SPEC §14 revision 2: the WST report compares modes
//! paired — same user, same seed, same task — with 95 % confidence intervals).
//!
//! For `n` pairs `(a_i, b_i)` the differences `d_i = b_i − a_i` have mean `d̄` and sample
//! standard deviation `s`; the 95 % interval of the mean difference is
//! `d̄ ± t_{0.975, n−1} · s / √n` (Student's t on the paired differences: the pairs share
//! everything but the condition, so their differences carry no user or seed variance).
//!
//! A ratio of positive quantities (the time ratio of two runs) is compared on the log scale:
//! `d_i = ln(b_i / a_i)`, the interval is taken on `d̄` and mapped back, so the relative
//! difference is `exp(d̄) − 1` — the geometric mean of `b_i / a_i`, minus one — with the
//! interval `[exp(lo) − 1, exp(hi) − 1]`. Unlike the mean of `b_i / a_i − 1` it treats a
//! halving and a doubling alike.
//!
//! The quantile of Student's t comes from its distribution function, the regularised
//! incomplete beta function (continued fraction, as in Numerical Recipes §6.4), inverted by
//! bisection: exact to 1e-9, no table.

/// Confidence level of every interval here.
pub const CONFIDENCE: f64 = 0.95;

/// The mean difference of paired values and its confidence interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedDifference {
    /// number of pairs
    pub n: usize,
    /// mean of the first condition's values
    pub mean_a: f64,
    /// mean of the second's
    pub mean_b: f64,
    /// mean of `b − a`
    pub mean_difference: f64,
    /// the 95 % interval of the mean difference; `None` for fewer than two pairs
    pub ci95: Option<(f64, f64)>,
}

/// `b − a` over paired values (the same index is one pair); `None` without pairs or when the
/// lengths differ. Non-finite values are not allowed: the caller leaves such pairs out.
pub fn difference(a: &[f64], b: &[f64]) -> Option<PairedDifference> {
    if a.is_empty() || a.len() != b.len() {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
    let (mean_difference, ci95) = mean_and_interval(&d);
    Some(PairedDifference {
        n: d.len(),
        mean_a: mean(a),
        mean_b: mean(b),
        mean_difference,
        ci95,
    })
}

/// The relative difference of paired positive values, `b` against `a`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeDifference {
    pub n: usize,
    /// `exp(mean ln(b/a)) − 1`: +0.1 means b is 10 % higher than a (geometric mean)
    pub relative: f64,
    /// the 95 % interval of `relative`; `None` for fewer than two pairs
    pub ci95: Option<(f64, f64)>,
}

/// `b` relative to `a` on the log scale (module docs); pairs where either value is not
/// positive are left out. `None` when no pair is left or the lengths differ.
pub fn relative_difference(a: &[f64], b: &[f64]) -> Option<RelativeDifference> {
    if a.len() != b.len() {
        return None;
    }
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| **x > 0.0 && **y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (y / x).ln())
        .collect();
    if d.is_empty() {
        return None;
    }
    let (m, ci) = mean_and_interval(&d);
    Some(RelativeDifference {
        n: d.len(),
        relative: m.exp() - 1.0,
        ci95: ci.map(|(lo, hi)| (lo.exp() - 1.0, hi.exp() - 1.0)),
    })
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The mean of `d` and its 95 % interval (`None` for fewer than two values).
fn mean_and_interval(d: &[f64]) -> (f64, Option<(f64, f64)>) {
    let n = d.len();
    let m = mean(d);
    if n < 2 {
        return (m, None);
    }
    let variance = d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half =
        student_t_quantile(0.5 + CONFIDENCE / 2.0, (n - 1) as f64) * (variance / n as f64).sqrt();
    (m, Some((m - half, m + half)))
}

/// The `p` quantile of Student's t with `df` degrees of freedom (`0 < p < 1`, `df > 0`).
pub fn student_t_quantile(p: f64, df: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && df > 0.0) {
        return f64::NAN;
    }
    if p < 0.5 {
        return -student_t_quantile(1.0 - p, df);
    }
    // the upper bound doubles until it holds the quantile (12.7 for p = 0.975, df = 1)
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while student_t_cdf(hi, df) < p && hi < 1e12 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// `P(T ≤ t)` for Student's t with `df` degrees of freedom.
pub fn student_t_cdf(t: f64, df: f64) -> f64 {
    let x = df / (df + t * t);
    let tail = 0.5 * regularized_incomplete_beta(x, 0.5 * df, 0.5);
    if t >= 0.0 { 1.0 - tail } else { tail }
}

/// `I_x(a, b)`, the regularised incomplete beta function, for `x` in [0, 1] and `a, b > 0`.
fn regularized_incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    // the continued fraction converges fast for x < (a + 1)/(a + b + 2); else use the symmetry
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(x, a, b) / a
    } else {
        1.0 - front * beta_continued_fraction(1.0 - x, b, a) / b
    }
}

/// The continued fraction of the incomplete beta function (modified Lentz).
fn beta_continued_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        let step = d * c;
        h *= step;
        if (step - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, 9 terms: ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection: Γ(x)Γ(1−x) = π / sin(πx)
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEFFICIENTS[0];
    for (i, c) in COEFFICIENTS.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // two-sided 95 % critical values (any statistics table)
        for (df, t) in [
            (1.0, 12.706_205),
            (2.0, 4.302_653),
            (4.0, 2.776_445),
            (9.0, 2.262_157),
            (29.0, 2.045_230),
            (149.0, 1.976_013),
            (1e7, 1.959_964),
        ] {
            let q = student_t_quantile(0.975, df);
            assert!((q - t).abs() < 1e-5, "df {df}: {q} vs {t}");
        }
        assert!((student_t_quantile(0.025, 9.0) + 2.262_157).abs() < 1e-5);
        assert!((student_t_cdf(0.0, 5.0) - 0.5).abs() < 1e-12);
        assert!(student_t_quantile(1.0, 3.0).is_nan());
    }

    #[test]
    fn the_paired_interval_is_t_times_the_standard_error() {
        // differences 1, 2, 3, 4, 5: mean 3, s = √2.5, t(0.975, 4) = 2.776445
        let a = [10.0, 10.0, 10.0, 10.0, 10.0];
        let b = [11.0, 12.0, 13.0, 14.0, 15.0];
        let p = difference(&a, &b).expect("pairs");
        assert_eq!(p.n, 5);
        assert!((p.mean_difference - 3.0).abs() < 1e-12);
        assert!((p.mean_a - 10.0).abs() < 1e-12 && (p.mean_b - 13.0).abs() < 1e-12);
        let half = 2.776_445 * (2.5_f64 / 5.0).sqrt();
        let (lo, hi) = p.ci95.expect("n ≥ 2");
        assert!((lo - (3.0 - half)).abs() < 1e-5 && (hi - (3.0 + half)).abs() < 1e-5);
        // one pair: no interval; no pairs or unequal lengths: nothing
        assert_eq!(difference(&[1.0], &[2.0]).and_then(|p| p.ci95), None);
        assert!(difference(&[], &[]).is_none());
        assert!(difference(&[1.0, 2.0], &[1.0]).is_none());
        // identical differences: a zero-width interval
        let p = difference(&[1.0, 2.0, 3.0], &[2.0, 3.0, 4.0]).expect("pairs");
        assert_eq!(p.ci95, Some((1.0, 1.0)));
    }

    #[test]
    fn a_relative_difference_is_a_geometric_mean_ratio() {
        // ratios 2 and 0.5: ln 2 and −ln 2 cancel — no difference on the whole
        let r = relative_difference(&[1.0, 2.0], &[2.0, 1.0]).expect("pairs");
        assert!(r.relative.abs() < 1e-12, "{r:?}");
        // every pair 10 % higher: exactly +10 %, a zero-width interval
        let r = relative_difference(&[0.3, 0.5, 0.4], &[0.33, 0.55, 0.44]).expect("pairs");
        assert!((r.relative - 0.1).abs() < 1e-12);
        let (lo, hi) = r.ci95.expect("n ≥ 2");
        assert!((lo - 0.1).abs() < 1e-9 && (hi - 0.1).abs() < 1e-9);
        // a pair with a zero is left out
        let r = relative_difference(&[0.0, 0.5], &[0.2, 0.6]).expect("one pair left");
        assert_eq!(r.n, 1);
        assert!((r.relative - 0.2).abs() < 1e-12 && r.ci95.is_none());
    }
}
