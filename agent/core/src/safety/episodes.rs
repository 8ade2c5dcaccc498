//! The safety decisions of consecutive ticks as episodes a person can read. The decision of
//! every tick stays in the tick's outputs; what is *told* is debounced with hysteresis:
//!
//! - an intervention starts an episode at once (the user is warned on its first tick);
//! - during the episode, a stronger intervention, or one with a reason not yet told, is told
//!   at once; flapping between the levels already told is not;
//! - the episode ends only after `hold_s` without any intervention, and its end is told with
//!   its duration and the strongest intervention it had.
//!
//! So "obstacle ahead: slowing" and "driving freely again" alternating every 0.1 s in front of
//! a wall is one episode, counted once, with its duration.

use super::emergency::{Intervention, InterventionReason};

/// Something to tell about the interventions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EpisodeEvent {
    /// an episode started, or grew stronger, or has a new reason
    Intervened {
        intervention: Intervention,
        reason: Option<InterventionReason>,
    },
    /// the episode is over: no intervention for `hold_s`
    Ended {
        /// the strongest intervention of the episode and its reason
        strongest: Intervention,
        reason: Option<InterventionReason>,
        /// from the first intervening tick to the last, s
        duration_s: f64,
    },
}

#[derive(Debug, Clone, PartialEq)]
struct Episode {
    started_s: f64,
    last_active_s: f64,
    strongest: (Intervention, Option<InterventionReason>),
    told: Vec<(Intervention, Option<InterventionReason>)>,
}

/// The episode under way, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct InterventionEpisodes {
    hold_s: f64,
    current: Option<Episode>,
}

impl InterventionEpisodes {
    /// Episodes that end after `hold_s` without intervention.
    pub fn new(hold_s: f64) -> Self {
        Self {
            hold_s: hold_s.max(0.0),
            current: None,
        }
    }

    /// Whether an episode is under way.
    pub fn is_active(&self) -> bool {
        self.current.is_some()
    }

    /// Feeds the decision of the tick at `now_s`; returns what to tell, if anything.
    pub fn update(
        &mut self,
        now_s: f64,
        intervention: Intervention,
        reason: Option<InterventionReason>,
    ) -> Option<EpisodeEvent> {
        let decision = (intervention, reason);
        if intervention == Intervention::None {
            let episode = self.current.as_ref()?;
            if now_s - episode.last_active_s + 1e-9 < self.hold_s {
                return None;
            }
            let episode = self.current.take()?;
            return Some(EpisodeEvent::Ended {
                strongest: episode.strongest.0,
                reason: episode.strongest.1,
                duration_s: episode.last_active_s - episode.started_s,
            });
        }
        let Some(episode) = &mut self.current else {
            self.current = Some(Episode {
                started_s: now_s,
                last_active_s: now_s,
                strongest: decision,
                told: vec![decision],
            });
            return Some(EpisodeEvent::Intervened {
                intervention,
                reason,
            });
        };
        episode.last_active_s = now_s;
        if intervention > episode.strongest.0 {
            episode.strongest = decision;
        }
        let strongest_told = episode.told.iter().map(|t| t.0).max();
        let is_news = strongest_told.is_none_or(|s| intervention > s)
            || !episode.told.iter().any(|t| t.1 == reason);
        if is_news {
            episode.told.push(decision);
            Some(EpisodeEvent::Intervened {
                intervention,
                reason,
            })
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SLOW: (Intervention, Option<InterventionReason>) =
        (Intervention::Slow, Some(InterventionReason::ObstacleAhead));
    const STOP: (Intervention, Option<InterventionReason>) = (
        Intervention::Stop,
        Some(InterventionReason::CannotStopInTime),
    );
    const NONE: (Intervention, Option<InterventionReason>) = (Intervention::None, None);

    fn feed(
        e: &mut InterventionEpisodes,
        ticks: &[(f64, (Intervention, Option<InterventionReason>))],
    ) -> Vec<EpisodeEvent> {
        ticks
            .iter()
            .filter_map(|&(t, (i, r))| e.update(t, i, r))
            .collect()
    }

    /// Issue 12: "obstacle ahead: slowing" and "driving freely again" alternating every 0.1 s
    /// is one episode, told once, with its duration.
    #[test]
    fn flapping_within_the_hold_time_is_one_episode() {
        let mut e = InterventionEpisodes::new(0.5);
        let ticks: Vec<_> = (0..50)
            .map(|k| {
                let t = 0.02 * f64::from(k);
                (t, if (k / 5) % 2 == 0 { SLOW } else { NONE })
            })
            .chain((50..100).map(|k| (0.02 * f64::from(k), NONE)))
            .collect();
        let told = feed(&mut e, &ticks);
        assert_eq!(told.len(), 2, "{told:?}");
        assert_eq!(
            told[0],
            EpisodeEvent::Intervened {
                intervention: Intervention::Slow,
                reason: Some(InterventionReason::ObstacleAhead)
            }
        );
        match told[1] {
            EpisodeEvent::Ended {
                strongest,
                duration_s,
                ..
            } => {
                assert_eq!(strongest, Intervention::Slow);
                // the last slowing tick is at 0.88 s (k = 44)
                assert!((duration_s - 0.88).abs() < 1e-9, "{duration_s}");
            }
            other => panic!("expected the end, got {other:?}"),
        }
    }

    #[test]
    fn a_stronger_intervention_is_told_at_once_and_flapping_back_is_not() {
        let mut e = InterventionEpisodes::new(0.5);
        let told = feed(
            &mut e,
            &[
                (0.0, SLOW),
                (0.02, STOP),
                (0.04, SLOW),
                (0.06, STOP),
                (0.08, SLOW),
            ],
        );
        assert_eq!(told.len(), 2, "{told:?}");
        assert!(matches!(
            told[1],
            EpisodeEvent::Intervened {
                intervention: Intervention::Stop,
                ..
            }
        ));
    }

    #[test]
    fn interventions_farther_apart_than_the_hold_are_two_episodes() {
        let mut e = InterventionEpisodes::new(0.5);
        let told = feed(
            &mut e,
            &[
                (0.0, SLOW),
                (0.1, NONE),
                (0.6, NONE),
                (0.7, SLOW),
                (0.8, NONE),
                (1.4, NONE),
            ],
        );
        let starts = told
            .iter()
            .filter(|t| matches!(t, EpisodeEvent::Intervened { .. }))
            .count();
        let ends = told
            .iter()
            .filter(|t| matches!(t, EpisodeEvent::Ended { .. }))
            .count();
        assert_eq!((starts, ends), (2, 2), "{told:?}");
        assert!(!e.is_active());
    }
}
