//! The belief over goals, updated in log space (SPEC §6, eq. 6.9) with the additions SPEC §6
//! asks for beyond the thesis: evidence scaled by elapsed time, a dead band, forgetting toward
//! the uniform prior, clipping, and goals that join or return starting at their uniform share.
//!
//! The prior is uniform over the reachable goals and is never rewritten (SPEC §8, revision 2):
//! a take-over *sets* the belief of the autonomous goal ([`Belief::set_probability`]), and
//! forgetting then pulls it back toward uniform like any other evidence, so an old autonomous
//! goal never creeps back while the user rests elsewhere.
//!
//! Invariants after every operation: no value is NaN; the probabilities of the reachable
//! goals sum to 1 (when there is one); unreachable (indeterminate) goals have no mass; with
//! two or more reachable goals each lies in `[min_belief, max_belief]`.

use super::config::PredictionConfig;

/// Belief over a fixed-order list of goals (the caller keeps the ids).
#[derive(Debug, Clone, PartialEq)]
pub struct Belief {
    /// log-probabilities; `NEG_INFINITY` for unreachable goals
    log_b: Vec<f64>,
    reachable: Vec<bool>,
}

impl Belief {
    /// A uniform belief over `n` goals, all reachable.
    pub fn uniform(n: usize) -> Self {
        let mut b = Self {
            log_b: vec![0.0; n],
            reachable: vec![true; n],
        };
        b.normalize(None);
        b
    }

    pub fn len(&self) -> usize {
        self.log_b.len()
    }

    pub fn is_empty(&self) -> bool {
        self.log_b.is_empty()
    }

    /// The probability of goal `i`; `None` for an indeterminate goal or a bad index.
    pub fn probability(&self, i: usize) -> Option<f64> {
        if !*self.reachable.get(i)? {
            return None;
        }
        self.log_b.get(i).map(|l| l.exp())
    }

    /// Every goal's probability, `None` for indeterminate ones.
    pub fn probabilities(&self) -> Vec<Option<f64>> {
        (0..self.len()).map(|i| self.probability(i)).collect()
    }

    /// The most probable reachable goal.
    pub fn most_probable(&self) -> Option<usize> {
        (0..self.len())
            .filter(|&i| self.reachable[i])
            .max_by(|&a, &b| self.log_b[a].total_cmp(&self.log_b[b]))
    }

    /// Adds a goal at the end, starting at its uniform share (`1/n` of the reachable goals,
    /// the others keeping their proportions).
    pub fn push_goal(&mut self, config: &PredictionConfig) {
        self.log_b.push(f64::NEG_INFINITY);
        self.reachable.push(true);
        let i = self.len() - 1;
        self.log_b[i] = self.uniform_share_log_weight(i);
        self.normalize(Some(config));
    }

    /// Removes goal `i`.
    pub fn remove_goal(&mut self, i: usize, config: &PredictionConfig) {
        if i < self.len() {
            self.log_b.remove(i);
            self.reachable.remove(i);
            self.normalize(Some(config));
        }
    }

    /// Restarts goal `i` at its uniform share (a goal that was moved).
    pub fn reset_goal(&mut self, i: usize, config: &PredictionConfig) {
        if i < self.len() && self.reachable[i] {
            self.log_b[i] = self.uniform_share_log_weight(i);
            self.normalize(Some(config));
        }
    }

    /// Sets goal `i`'s probability to `p` (within the clip bounds), the others keeping their
    /// proportions (take-over from autonomous mode). The prior is untouched.
    pub fn set_probability(&mut self, i: usize, p: f64, config: &PredictionConfig) {
        let live = self.reachable.iter().filter(|&&r| r).count();
        if i >= self.len() || !self.reachable[i] || !(0.0..=1.0).contains(&p) || live < 2 {
            return;
        }
        let others = log_sum_exp(
            (0..self.len())
                .filter(|&j| j != i && self.reachable[j])
                .map(|j| self.log_b[j]),
        );
        let rest = (1.0 - p).max(f64::MIN_POSITIVE).ln();
        for j in 0..self.len() {
            if j != i && self.reachable[j] {
                self.log_b[j] += rest - others;
            }
        }
        self.log_b[i] = p.max(f64::MIN_POSITIVE).ln();
        self.normalize(Some(config));
    }

    /// Marks which goals are reachable from the chair. A goal that becomes reachable again
    /// starts at its uniform share; one that becomes unreachable loses its mass.
    pub fn set_reachable(&mut self, reachable: &[bool], config: &PredictionConfig) {
        let mut changed = false;
        for (i, &r) in reachable.iter().enumerate().take(self.len()) {
            if r != self.reachable[i] {
                changed = true;
                self.reachable[i] = r;
                self.log_b[i] = if r {
                    self.uniform_share_log_weight(i)
                } else {
                    f64::NEG_INFINITY
                };
            }
        }
        if changed {
            self.normalize(Some(config));
        }
    }

    /// One update from the user's input after `elapsed_s` seconds.
    ///
    /// `evidence[i]` is `V_g(x) − Q_g(x, u)` for goal `i` over the prediction step `step_s`, or
    /// `None` to leave it out (indeterminate). `informative` is false when the joystick is in
    /// its dead band: the belief then only forgets. Forgetting shrinks every log-ratio between
    /// goals by `2^(−elapsed/half-life)`: the uniform prior is where it leads.
    pub fn update(
        &mut self,
        evidence: &[Option<f64>],
        elapsed_s: f64,
        informative: bool,
        config: &PredictionConfig,
    ) {
        if !(elapsed_s.is_finite() && elapsed_s > 0.0) {
            return;
        }
        let keep = (-(elapsed_s / config.forgetting_half_life_s) * std::f64::consts::LN_2).exp();
        let scale = elapsed_s / config.step_s;
        for (i, (log_b, &reachable)) in self.log_b.iter_mut().zip(&self.reachable).enumerate() {
            if !reachable {
                continue;
            }
            // the normalised uniform prior is a constant: decaying toward it is a scale
            let mut l = *log_b * keep;
            if informative
                && let Some(Some(e)) = evidence.get(i)
                && e.is_finite()
            {
                l += e * scale;
            }
            *log_b = l;
        }
        self.normalize(Some(config));
    }

    /// The log-weight that gives goal `i` the mean weight of the other reachable goals, so that
    /// after normalising it holds `1/n` and the others keep their proportions.
    fn uniform_share_log_weight(&self, i: usize) -> f64 {
        let others: Vec<f64> = (0..self.len())
            .filter(|&j| j != i && self.reachable[j] && self.log_b[j].is_finite())
            .map(|j| self.log_b[j])
            .collect();
        if others.is_empty() {
            return 0.0;
        }
        log_sum_exp(others.iter().copied()) - (others.len() as f64).ln()
    }

    /// Normalises over the reachable goals with log-sum-exp, then clips (when a config is given
    /// and two or more goals are reachable).
    fn normalize(&mut self, config: Option<&PredictionConfig>) {
        let reachable: Vec<usize> = (0..self.len()).filter(|&i| self.reachable[i]).collect();
        for i in 0..self.len() {
            if !self.reachable[i] || self.log_b[i].is_nan() {
                self.log_b[i] = if self.reachable[i] {
                    0.0
                } else {
                    f64::NEG_INFINITY
                };
            }
        }
        if reachable.is_empty() {
            return;
        }
        let total = log_sum_exp(reachable.iter().map(|&i| self.log_b[i]));
        if !total.is_finite() {
            // every reachable goal underflowed or overflowed: restart from the uniform prior
            let uniform = -(reachable.len() as f64).ln();
            for &i in &reachable {
                self.log_b[i] = uniform;
            }
        } else {
            for &i in &reachable {
                self.log_b[i] -= total;
            }
        }
        if let Some(config) = config
            && reachable.len() >= 2
        {
            let log_p: Vec<f64> = reachable.iter().map(|&i| self.log_b[i]).collect();
            let clipped = clip_simplex(&log_p, config.min_belief, config.max_belief);
            for (&i, q) in reachable.iter().zip(clipped) {
                self.log_b[i] = q.ln();
            }
        }
    }
}

fn log_sum_exp(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = values.clone().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + values.map(|v| (v - m).exp()).sum::<f64>().ln()
}

/// Clips a probability vector, given as log-probabilities, into `[lo, hi]` and keeps it
/// summing to 1: goals above `hi` are held at `hi`, then goals below `lo` at `lo`, and the
/// remaining mass is shared among the others in proportion to their probabilities (equally
/// when they all have none), until no bound is violated. The bounds are relaxed to
/// `lo ≤ 1/n ≤ hi` so a solution always exists.
///
/// The shares are taken relative to the most probable goal still free, in the log domain: a
/// goal whose probability is subnormal (e^−731) would otherwise carry a few bits of precision
/// into its share, and the result could leave the bounds.
fn clip_simplex(log_p: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let n = log_p.len();
    let lo = lo.min(1.0 / n as f64);
    let hi = hi.max(1.0 / n as f64);
    let mut fixed: Vec<Option<f64>> = vec![None; n];
    let mut q = vec![0.0; n];
    // each round fixes at least one more goal, so n + 1 rounds always suffice
    for _ in 0..=n {
        let free: Vec<usize> = (0..n).filter(|&i| fixed[i].is_none()).collect();
        let mass = 1.0 - fixed.iter().flatten().sum::<f64>();
        let top = free
            .iter()
            .map(|&i| log_p[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let relative = |i: usize| {
            if top.is_finite() {
                (log_p[i] - top).exp()
            } else {
                0.0
            }
        };
        let weight: f64 = free.iter().map(|&i| relative(i)).sum();
        for (i, slot) in q.iter_mut().enumerate() {
            *slot = match fixed[i] {
                Some(v) => v,
                None if weight > 0.0 => relative(i) * mass / weight,
                None => mass / free.len() as f64,
            };
        }
        let high: Vec<usize> = free.iter().copied().filter(|&i| q[i] > hi).collect();
        let low: Vec<usize> = free.iter().copied().filter(|&i| q[i] < lo).collect();
        match (high.is_empty(), low.is_empty()) {
            (false, _) => high.iter().for_each(|&i| fixed[i] = Some(hi)),
            (true, false) => low.iter().for_each(|&i| fixed[i] = Some(lo)),
            (true, true) => break,
        }
    }
    let total: f64 = q.iter().sum();
    q.iter().map(|v| v / total).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sum(b: &Belief) -> f64 {
        b.probabilities().iter().flatten().sum()
    }

    #[test]
    fn evidence_for_one_goal_moves_mass_to_it() {
        let c = PredictionConfig::default();
        let mut b = Belief::uniform(2);
        // 1 s of evidence 0.135 per 0.1 s step in favour of goal 0
        for _ in 0..50 {
            b.update(&[Some(0.0), Some(-0.135)], 0.02, true, &c);
        }
        let p0 = b.probability(0).expect("reachable");
        // without forgetting: log-odds 1.35 → p = 0.794; forgetting pulls it back a little
        assert!(p0 > 0.75 && p0 < 0.7943, "{p0}");
        assert!((sum(&b) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn dead_band_input_only_forgets_toward_uniform() {
        let c = PredictionConfig::default();
        let mut b = Belief::uniform(2);
        b.set_probability(0, 0.9, &c);
        let before = b.probability(0).expect("p");
        b.update(&[Some(0.0), Some(-10.0)], 5.0, false, &c);
        let after = b.probability(0).expect("p");
        // one half-life: the log-odds ln 9 halve to ln 3, p = 0.75
        assert!((before - 0.9).abs() < 1e-12, "{before}");
        assert!((after - 0.75).abs() < 1e-9, "{before} → {after}");
    }

    #[test]
    fn set_probability_keeps_the_others_proportions() {
        let c = PredictionConfig::default();
        let mut b = Belief::uniform(3);
        for _ in 0..20 {
            b.update(&[Some(0.0), Some(-0.1), Some(-0.2)], 0.02, true, &c);
        }
        let ratio = b.probability(1).expect("p") / b.probability(2).expect("p");
        b.set_probability(0, 0.8, &c);
        assert!((b.probability(0).expect("p") - 0.8).abs() < 1e-12);
        let after = b.probability(1).expect("p") / b.probability(2).expect("p");
        assert!((ratio - after).abs() < 1e-9, "{ratio} vs {after}");
        assert!((sum(&b) - 1.0).abs() < 1e-12);
    }

    /// Issue 10: a take-over gives the autonomous goal a high belief, not a lasting prior. The
    /// user then drives to another goal and rests there: the old goal never climbs back above
    /// the new one, and the belief relaxes toward uniform.
    #[test]
    fn a_take_over_does_not_haunt_the_belief_while_the_user_rests() {
        let c = PredictionConfig::default();
        let mut b = Belief::uniform(3);
        b.set_probability(0, 0.8, &c);
        // 4 s of driving at goal 1
        for _ in 0..200 {
            b.update(&[Some(-0.13), Some(0.0), Some(-0.13)], 0.02, true, &c);
        }
        let driven = b.probabilities();
        assert!(driven[1] > driven[0], "{driven:?}");
        // 60 s at rest
        for step in 0..3000 {
            b.update(&[None, None, None], 0.02, false, &c);
            let p = b.probabilities();
            assert!(
                p[0] <= p[1],
                "old goal above the new one after {} s: {p:?}",
                0.02 * step as f64
            );
        }
        let rested = b.probabilities();
        assert!(
            rested
                .iter()
                .flatten()
                .all(|q| (q - 1.0 / 3.0).abs() < 0.02),
            "{rested:?}"
        );
        // a goal added now starts at its uniform share
        b.push_goal(&c);
        assert!((b.probability(3).expect("p") - 0.25).abs() < 1e-9);
    }

    #[test]
    fn clipping_bounds_a_runaway_goal() {
        let c = PredictionConfig::default();
        let mut b = Belief::uniform(3);
        for _ in 0..1000 {
            b.update(&[Some(0.0), Some(-1.0), Some(-1.0)], 0.02, true, &c);
        }
        let p = b.probabilities();
        assert!((p[0].expect("p") - 0.99).abs() < 1e-9, "{p:?}");
        assert!(p[1].expect("p") >= 1e-3 - 1e-12);
    }

    #[test]
    fn indeterminate_goal_has_no_mass_and_returns_at_the_prior() {
        let c = PredictionConfig::default();
        let mut b = Belief::uniform(3);
        b.set_reachable(&[true, false, true], &c);
        assert_eq!(b.probability(1), None);
        assert!((sum(&b) - 1.0).abs() < 1e-12);
        for _ in 0..100 {
            b.update(&[Some(0.0), Some(5.0), Some(-0.5)], 0.02, true, &c);
        }
        assert_eq!(b.probability(1), None);
        b.set_reachable(&[true, true, true], &c);
        assert!((b.probability(1).expect("back") - 1.0 / 3.0).abs() < 0.35);
        assert!((sum(&b) - 1.0).abs() < 1e-12);
    }

    proptest! {
        /// Never NaN, always sums to 1 over reachable goals, always within the clip bounds.
        #[test]
        fn invariants_hold_under_any_evidence(
            steps in proptest::collection::vec(
                (proptest::collection::vec(prop_oneof![Just(None), (-1e6..1e6f64).prop_map(Some), Just(Some(f64::NAN)), Just(Some(f64::NEG_INFINITY))], 4),
                 0.0..1.0f64, any::<bool>(), proptest::collection::vec(any::<bool>(), 4)),
                1..40),
        ) {
            let c = PredictionConfig::default();
            let mut b = Belief::uniform(4);
            for (evidence, dt, informative, reachable) in steps {
                b.set_reachable(&reachable, &c);
                b.update(&evidence, dt, informative, &c);
                let p = b.probabilities();
                let live: Vec<f64> = p.iter().flatten().copied().collect();
                prop_assert!(live.iter().all(|q| q.is_finite()));
                if !live.is_empty() {
                    prop_assert!((live.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{p:?}");
                }
                if live.len() >= 2 {
                    prop_assert!(live.iter().all(|q| (1e-3 - 1e-12..=0.99 + 1e-9).contains(q)), "{p:?}");
                }
                for (i, r) in reachable.iter().enumerate() {
                    prop_assert_eq!(p[i].is_some(), *r);
                }
            }
        }
    }
}
