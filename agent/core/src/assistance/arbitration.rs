//! Arbitration (SPEC §7, revision 2): how much authority the assistance has over the user's
//! command on this tick. `docs/arbitration.md` says why this rule and not another.
//!
//! The authority `α ∈ [0, 1]` scales the goal term of the assistance cost,
//! `J(a) = λ_v (v_u − v)² + λ_ω (ω_u − ω)² + α·Σ_g b(g)·V_g(T(x, a, Δt)) + μ·clearance(a)`,
//! so at `α = 0` the chosen command is the user's own `D(u)` (moved only to keep clear of
//! obstacles and to be one the emergency layer passes), and at `α = 1` it is the full
//! hindsight-optimisation argmin of the thesis (eq. 6.13–6.14).
//!
//! `α` is a ramp on the chair's confidence, the largest belief `b_max` among the goals
//! assistance serves: 0 up to `b_low`, 1 from `b_high`, smooth between (Dragan & Srinivasa's
//! arbitration as a function of confidence, here in cost space so that the argmin still
//! handles obstacles and limits). The ramp slides with the user's unsteadiness `s ∈ [0, 1]`
//! ([`super::steadiness`]): a steady hand is trusted until the chair is sure
//! (`b_low`, `b_high` of the steady user), a shaking hand gets help sooner (those of the
//! unsteady user). With one goal to serve, `b_max = 1` and the authority is full.
//!
//! Why a threshold and not a gentler scale: for a user who holds a steady line toward one of
//! two goals, the belief-weighted argmin turns the chair toward a heading between them, and
//! any positive authority only changes how fast it gets there, not where. Holding `α` at 0
//! until the belief has concentrated (the remaining goals' pull is then small) keeps the
//! chair on the user's line.

use super::config::AssistanceConfig;

/// The authority of the assistance for a belief whose largest value is `max_belief` over the
/// goals it serves, and a user of unsteadiness `unsteadiness` (0 steady, 1 shaking).
pub fn authority(max_belief: f64, unsteadiness: f64, config: &AssistanceConfig) -> f64 {
    if !max_belief.is_finite() {
        return 0.0;
    }
    let s = if unsteadiness.is_finite() {
        unsteadiness.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp = |steady: f64, unsteady: f64| steady + (unsteady - steady) * s;
    let low = lerp(config.authority_low_steady, config.authority_low_unsteady);
    let high = lerp(config.authority_high_steady, config.authority_high_unsteady);
    smoothstep((max_belief - low) / (high - low).max(1e-9))
}

/// `3x² − 2x³` on `[0, 1]`, clamped outside: a ramp with no kink at either end.
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spread_belief_gives_no_authority_and_a_sure_one_all() {
        let c = AssistanceConfig::default();
        assert_eq!(authority(0.5, 0.0, &c), 0.0);
        assert_eq!(authority(c.authority_low_steady, 0.0, &c), 0.0);
        assert_eq!(authority(1.0, 0.0, &c), 1.0);
        assert_eq!(authority(c.authority_high_steady, 0.0, &c), 1.0);
        let mid = authority(
            0.5 * (c.authority_low_steady + c.authority_high_steady),
            0.0,
            &c,
        );
        assert!((mid - 0.5).abs() < 1e-12, "{mid}");
    }

    #[test]
    fn a_shaking_hand_gets_help_sooner() {
        let c = AssistanceConfig::default();
        let b = 0.6;
        let steady = authority(b, 0.0, &c);
        let shaky = authority(b, 1.0, &c);
        assert_eq!(steady, 0.0);
        assert!(shaky > 0.2, "{shaky}");
        // monotone in both arguments
        let mut last = 0.0;
        for k in 0..=20 {
            let a = authority(0.3 + 0.035 * f64::from(k), 0.5, &c);
            assert!(a >= last);
            last = a;
        }
        assert!(authority(b, 0.5, &c) >= steady && authority(b, 0.5, &c) <= shaky);
    }

    #[test]
    fn non_finite_inputs_give_no_or_steady_authority() {
        let c = AssistanceConfig::default();
        assert_eq!(authority(f64::NAN, 0.0, &c), 0.0);
        assert_eq!(authority(0.6, f64::NAN, &c), authority(0.6, 0.0, &c));
    }
}
