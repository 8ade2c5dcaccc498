//! Inattention: the secondary task (SPEC §14, neglect rate).
//!
//! An alternating renewal process: attending periods and secondary-task periods, each of an
//! exponentially distributed length. Secondary-task periods last [`MEAN_TASK_PERIOD_S`] on
//! average (a glance at a phone or a conversation: a few seconds), attending periods
//! `MEAN_TASK_PERIOD_S·(1 − p)/p`, so the long-run share of time on the task is `p`, the
//! user's `inattention`. What the hand does meanwhile is the user's business
//! ([`super::SimulatedUser`] holds the last intention).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Exp1;

/// Mean length of one secondary-task period, s.
pub const MEAN_TASK_PERIOD_S: f64 = 3.0;

/// Whether the user is on the secondary task, and for how much longer.
#[derive(Debug, Clone)]
pub struct Attention {
    share: f64,
    /// `None` until the first step draws the initial state
    state: Option<Period>,
}

#[derive(Debug, Clone, Copy)]
struct Period {
    is_attending: bool,
    remaining_s: f64,
}

impl Attention {
    /// A user who spends the share `inattention` ∈ [0, 1] (clamped) of the time on the task.
    pub fn new(inattention: f64) -> Self {
        let share = if inattention.is_finite() {
            inattention.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Self { share, state: None }
    }

    /// Whether the user attends to driving now (before the first step: yes).
    pub fn is_attending(&self) -> bool {
        self.state.is_none_or(|p| p.is_attending)
    }

    fn mean_period_s(&self, is_attending: bool) -> f64 {
        if is_attending {
            MEAN_TASK_PERIOD_S * (1.0 - self.share) / self.share
        } else {
            MEAN_TASK_PERIOD_S
        }
    }

    /// Advances by `dt_s`; returns whether the user attends during this tick. One random
    /// number is drawn per period change (and one for the initial state), none otherwise.
    pub fn step(&mut self, dt_s: f64, rng: &mut ChaCha8Rng) -> bool {
        if self.share <= 0.0 {
            return true;
        }
        if self.share >= 1.0 {
            return false;
        }
        let mut period = match self.state {
            Some(p) => p,
            None => {
                // the stationary state: on the task with probability `share`, with a fresh
                // (memoryless) remaining time
                let is_attending = rng.random::<f64>() >= self.share;
                Period {
                    is_attending,
                    remaining_s: self.draw_s(is_attending, rng),
                }
            }
        };
        period.remaining_s -= dt_s;
        while period.remaining_s <= 0.0 {
            period.is_attending = !period.is_attending;
            period.remaining_s += self.draw_s(period.is_attending, rng);
        }
        self.state = Some(period);
        period.is_attending
    }

    fn draw_s(&self, is_attending: bool, rng: &mut ChaCha8Rng) -> f64 {
        let e: f64 = rng.sample(Exp1);
        e * self.mean_period_s(is_attending)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn share_on_task(p: f64, seconds: f64, seed: u64) -> (f64, usize) {
        let mut a = Attention::new(p);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = (seconds / 0.02) as usize;
        let mut away = 0usize;
        let mut periods = 0usize;
        let mut was = true;
        for _ in 0..n {
            let now = a.step(0.02, &mut rng);
            if !now {
                away += 1;
            }
            if was && !now {
                periods += 1;
            }
            was = now;
        }
        (away as f64 / n as f64, periods)
    }

    #[test]
    fn the_share_of_time_on_the_task_is_the_inattention() {
        for (p, seed) in [(0.1, 1), (0.2, 2), (0.5, 3), (0.8, 4)] {
            let (share, periods) = share_on_task(p, 3000.0, seed);
            assert!(
                (share - p).abs() <= 0.05,
                "inattention {p}: share {share:.3}"
            );
            // periods of a few seconds
            let mean_s = share * 3000.0 / periods as f64;
            assert!(
                (2.0..=4.5).contains(&mean_s),
                "mean task period {mean_s:.2} s"
            );
        }
        assert_eq!(share_on_task(0.0, 100.0, 5).0, 0.0);
        assert_eq!(share_on_task(1.0, 100.0, 5).0, 1.0);
    }

    #[test]
    fn the_process_is_deterministic_for_a_seed() {
        let run = |seed| {
            let mut a = Attention::new(0.3);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..5000)
                .map(|_| a.step(0.02, &mut rng))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(8), run(8));
        assert_ne!(run(8), run(9));
    }
}
