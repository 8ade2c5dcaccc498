//! Reaction delay (SPEC §14): the user acts on what they perceived `delay_s` ago.
//!
//! A ring buffer of time-stamped perceptions of the chair; [`Perception::perceived_at`] returns
//! the newest one stamped at or before `t − delay_s`, and nothing during the first `delay_s`
//! of the run: the user's first reaction comes `delay_s` after the start.

use std::collections::VecDeque;

use crate::sim::chair::ChairState;

/// Slack on time comparisons, s: ticks at `k / rate` are not exact binary fractions.
const TIME_SLACK_S: f64 = 1e-9;

/// What the user has seen of the chair, for the last `delay_s`.
#[derive(Debug, Clone)]
pub struct Perception {
    delay_s: f64,
    seen: VecDeque<(f64, ChairState)>,
}

impl Perception {
    /// A user reacting `delay_s` (≥ 0; negative or non-finite reads as 0) late.
    pub fn new(delay_s: f64) -> Self {
        let delay_s = if delay_s.is_finite() {
            delay_s.max(0.0)
        } else {
            0.0
        };
        Self {
            delay_s,
            seen: VecDeque::new(),
        }
    }

    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// Records what is seen at `t_s` and returns what the user acts on now (`None` while
    /// nothing was seen `delay_s` ago).
    pub fn perceived_at(&mut self, t_s: f64, chair: ChairState) -> Option<ChairState> {
        self.seen.push_back((t_s, chair));
        let due_s = t_s - self.delay_s + TIME_SLACK_S;
        // drop what is older than the newest perception that is due
        while self.seen.get(1).is_some_and(|(t, _)| *t <= due_s) {
            self.seen.pop_front();
        }
        self.seen
            .front()
            .filter(|(t, _)| *t <= due_s)
            .map(|(_, state)| *state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::geometry::Pose;

    fn at(x: f64) -> ChairState {
        ChairState {
            pose: Pose::new(x, 0.0, 0.0),
            ..ChairState::default()
        }
    }

    #[test]
    fn the_user_sees_the_chair_delay_s_late() {
        let mut p = Perception::new(0.3);
        let mut seen = Vec::new();
        for k in 0..100 {
            let t = k as f64 / 50.0;
            seen.push(p.perceived_at(t, at(t)).map(|s| s.pose.x));
        }
        for (k, x) in seen.iter().enumerate() {
            let t = k as f64 / 50.0;
            let expected = (t >= 0.3 - 1e-9).then_some(t - 0.3);
            match (x, expected) {
                (Some(x), Some(e)) => assert!((x - e).abs() < 1e-9, "at {t}: saw {x}, not {e}"),
                (None, None) => {}
                _ => panic!("at {t}: saw {x:?}, expected {expected:?}"),
            }
        }
        // the buffer holds only the delay's worth
        assert!(p.seen.len() <= 17);
        let mut now = Perception::new(0.0);
        assert_eq!(now.perceived_at(1.0, at(5.0)).map(|s| s.pose.x), Some(5.0));
    }
}
