//! A chair that pulls the wrong way: what a person does when the chair's motion goes against
//! what they ask for a while — it turns right while they steer left, or backs while they push
//! forward. They push harder; if that does not win, they let go of the stick for a moment,
//! tired of fighting, and try again. Each such **fight** is counted (the `fights` metric).
//!
//! **Against.** On a tick, the chair the user sees (late by its reaction delay) goes against
//! what it wants when it turns the other way — the wanted turn rate is at least
//! [`AGAINST_WANTED_TURN_RADPS`], the chair's at least [`AGAINST_SEEN_TURN_RADPS`], of opposite
//! signs —, when it swings the user off a straight line (the user drives, at least
//! [`AGAINST_WANTED_SPEED_MPS`], without turning, and the chair turns at
//! [`AGAINST_SWING_RADPS`] or more), or when it moves the other way along its heading (at least
//! [`AGAINST_WANTED_SPEED_MPS`] wanted, [`AGAINST_SEEN_SPEED_MPS`] seen, opposite signs).
//!
//! **A while.** A leaky count: `+dt` on a tick against, `−dt` on one that is not (never below
//! 0). A fight begins when it reaches [`ONSET_S`]. That is longer than a chair that does
//! exactly what it is told can seem to go against its user when the user reverses its turn:
//! the user sees the chair `delay_s` late (0.5 s for the slowest user of the battery), and the
//! drive's angular acceleration limit (1.5 rad/s²) takes 0.47 s to bring a full turn (0.8 rad/s)
//! down through 0.1 rad/s — so a manual chair following its user is not a fight (none in the
//! manual runs of the battery), while a chair that keeps turning the other way for 1.2 s, or
//! swings the user off its line again and again, is.
//!
//! **Reaction.**
//! 1. **Pushing harder** for `PUSH_S − PATIENCE_LOSS_S · (fights before)` (at least
//!    [`MIN_PUSH_S`]): the stick goes to full turn against the chair's turn, the speed halved
//!    (or to full speed in the wanted direction, when the fight is over the speed), to take the
//!    chair back. If the count falls back to 0 the chair gave in: the fight is over.
//! 2. **Letting go** for [`LET_GO_S`]: the stick centred. Then the user drives on, the count at
//!    0. Patience wears thin: every fight makes the next push shorter.

use wheelchair_core::config::Limits;
use wheelchair_core::geometry::Twist;

/// A wanted turn rate at least this can be gone against, rad/s.
pub const AGAINST_WANTED_TURN_RADPS: f64 = 0.15;
/// The chair turning at least this the other way goes against it, rad/s.
pub const AGAINST_SEEN_TURN_RADPS: f64 = 0.1;
/// A wanted speed at least this can be gone against, m/s.
pub const AGAINST_WANTED_SPEED_MPS: f64 = 0.1;
/// The chair moving at least this the other way goes against it, m/s.
pub const AGAINST_SEEN_SPEED_MPS: f64 = 0.05;
/// The chair turning at least this while the user drives straight swings it off its line,
/// rad/s (half the top turn rate).
pub const AGAINST_SWING_RADPS: f64 = 0.4;
/// The leaky count that starts a fight, s.
pub const ONSET_S: f64 = 1.2;
/// How long the user first pushes harder, s.
pub const PUSH_S: f64 = 2.0;
/// How much shorter each fight makes the next push, s.
pub const PATIENCE_LOSS_S: f64 = 0.5;
/// The shortest push, s.
pub const MIN_PUSH_S: f64 = 0.5;
/// How long the user lets go of the stick, s.
pub const LET_GO_S: f64 = 1.5;

/// What the user does in a fight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reaction {
    /// pushing harder: the twist to ask for instead
    PushingHarder(Twist),
    /// the stick let go
    LettingGo,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Calm,
    Pushing { until_s: f64 },
    LettingGo { until_s: f64 },
}

/// The fight detector and the user's reaction.
#[derive(Debug, Clone)]
pub struct Fight {
    against_s: f64,
    state: State,
    fights: u64,
}

impl Default for Fight {
    fn default() -> Self {
        Self {
            against_s: 0.0,
            state: State::Calm,
            fights: 0,
        }
    }
}

/// Whether the chair seen goes against the wanted twist on one tick (module docs).
pub fn is_against(wanted: Twist, seen: Twist) -> bool {
    let turn = wanted.w_radps * seen.w_radps < 0.0
        && wanted.w_radps.abs() >= AGAINST_WANTED_TURN_RADPS
        && seen.w_radps.abs() >= AGAINST_SEEN_TURN_RADPS;
    let swing = wanted.w_radps.abs() < AGAINST_WANTED_TURN_RADPS
        && wanted.v_mps.abs() >= AGAINST_WANTED_SPEED_MPS
        && seen.w_radps.abs() >= AGAINST_SWING_RADPS;
    let speed = wanted.v_mps * seen.v_mps < 0.0
        && wanted.v_mps.abs() >= AGAINST_WANTED_SPEED_MPS
        && seen.v_mps.abs() >= AGAINST_SEEN_SPEED_MPS;
    turn || swing || speed
}

impl Fight {
    /// Fights begun so far.
    pub fn count(&self) -> u64 {
        self.fights
    }

    /// Watches one tick of `dt_s`: what the user wants and the chair's velocity as it sees it.
    /// Returns what the user does instead of `wanted`, during a fight.
    pub fn react(
        &mut self,
        t_s: f64,
        dt_s: f64,
        wanted: Twist,
        seen: Twist,
        limits: &Limits,
    ) -> Option<Reaction> {
        if let State::LettingGo { until_s } = self.state {
            if t_s < until_s - 1e-9 {
                return Some(Reaction::LettingGo);
            }
            self.state = State::Calm;
            self.against_s = 0.0;
        }
        let against = is_against(wanted, seen);
        self.against_s = if against {
            (self.against_s + dt_s).min(ONSET_S)
        } else {
            (self.against_s - dt_s).max(0.0)
        };
        match self.state {
            State::Calm if self.against_s >= ONSET_S - 1e-9 => {
                let push_s = (PUSH_S - PATIENCE_LOSS_S * self.fights as f64).max(MIN_PUSH_S);
                self.fights += 1;
                self.state = State::Pushing {
                    until_s: t_s + push_s,
                };
            }
            State::Pushing { .. } if self.against_s <= 1e-9 => self.state = State::Calm,
            State::Pushing { until_s } if t_s >= until_s - 1e-9 => {
                self.state = State::LettingGo {
                    until_s: t_s + LET_GO_S,
                };
                return Some(Reaction::LettingGo);
            }
            _ => {}
        }
        match self.state {
            State::Pushing { .. } => Some(Reaction::PushingHarder(harder(wanted, seen, limits))),
            State::Calm | State::LettingGo { .. } => None,
        }
    }

    /// Ends a fight (the user set off for another goal).
    pub fn reset(&mut self) {
        self.against_s = 0.0;
        self.state = State::Calm;
    }
}

/// Pushing harder: full turn against the chair's turn at half the speed, or full speed in the
/// wanted direction when the chair goes the other way along its heading.
fn harder(wanted: Twist, seen: Twist, limits: &Limits) -> Twist {
    let is_speed_fight = wanted.v_mps * seen.v_mps < 0.0
        && wanted.v_mps.abs() >= AGAINST_WANTED_SPEED_MPS
        && seen.v_mps.abs() >= AGAINST_SEEN_SPEED_MPS;
    if !is_speed_fight {
        Twist::new(
            0.5 * wanted.v_mps,
            -limits.max_turn_rate_radps * seen.w_radps.signum(),
        )
    } else {
        let full = if wanted.v_mps >= 0.0 {
            limits.max_forward_speed_mps
        } else {
            -limits.max_reverse_speed_mps
        };
        Twist::new(full, wanted.w_radps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::Config;

    const DT: f64 = 0.02;

    /// Runs `ticks` ticks from `t0` with the same wanted and seen twists; the reactions.
    fn run(
        fight: &mut Fight,
        t0: f64,
        ticks: usize,
        wanted: Twist,
        seen: Twist,
    ) -> Vec<Option<Reaction>> {
        let limits = Config::default().robot.limits;
        (0..ticks)
            .map(|k| fight.react(t0 + DT * k as f64, DT, wanted, seen, &limits))
            .collect()
    }

    /// Ticks in `s` seconds.
    fn ticks(s: f64) -> usize {
        (s / DT).round() as usize
    }

    #[test]
    fn a_chair_turning_right_while_the_user_steers_left_is_a_fight_after_1_2_s() {
        let mut fight = Fight::default();
        let left = Twist::new(0.6, 0.4);
        let right = Twist::new(0.6, -0.3);
        let out = run(&mut fight, 0.0, 400, left, right);
        // 60 ticks against (1.2 s) start it on the 60th
        let onset = ticks(ONSET_S) - 1;
        assert_eq!(onset, 59);
        assert!(out[..onset].iter().all(Option::is_none));
        let Some(Reaction::PushingHarder(push)) = out[onset] else {
            panic!("pushing harder at 1.2 s: {:?}", out[onset]);
        };
        assert!(
            (push.w_radps - 0.8).abs() < 1e-12 && (push.v_mps - 0.3).abs() < 1e-12,
            "full left, half speed: {push:?}"
        );
        // for 2 s, then letting go for 1.5 s, then calm and counting again
        let push_end = onset + ticks(PUSH_S);
        assert!(matches!(
            out[push_end - 1],
            Some(Reaction::PushingHarder(_))
        ));
        assert_eq!(out[push_end], Some(Reaction::LettingGo));
        let calm = push_end + ticks(LET_GO_S);
        assert_eq!(out[calm - 1], Some(Reaction::LettingGo));
        assert_eq!(out[calm], None);
        // the second fight starts 1.2 s later and its push is 0.5 s shorter
        let second = calm + ticks(ONSET_S) - 1;
        assert!(out[calm..second].iter().all(Option::is_none));
        assert!(matches!(out[second], Some(Reaction::PushingHarder(_))));
        assert_eq!(fight.count(), 2);
        let shorter = ticks(PUSH_S - PATIENCE_LOSS_S);
        assert!(matches!(
            out[second + shorter - 1],
            Some(Reaction::PushingHarder(_))
        ));
        assert_eq!(out[second + shorter], Some(Reaction::LettingGo));
    }

    #[test]
    fn a_chair_that_follows_or_merely_lags_is_no_fight() {
        let mut fight = Fight::default();
        // the same way, slower: never
        assert!(
            run(
                &mut fight,
                0.0,
                1000,
                Twist::new(0.8, 0.4),
                Twist::new(0.3, 0.1)
            )
            .iter()
            .all(Option::is_none)
        );
        // a reversal of the turn the chair follows within 1 s (the angular acceleration
        // limit and a 0.5 s delay): the count reaches 1 s and decays
        let mut t = 0.0;
        for _ in 0..5 {
            run(
                &mut fight,
                t,
                50,
                Twist::new(0.5, 0.4),
                Twist::new(0.5, -0.4),
            );
            run(
                &mut fight,
                t + 1.0,
                200,
                Twist::new(0.5, 0.4),
                Twist::new(0.5, 0.4),
            );
            t += 5.0;
        }
        assert_eq!(fight.count(), 0);
        // but short swings against the user close together add up: 0.8 s against, 0.2 s not
        let mut t = 0.0;
        for _ in 0..3 {
            run(
                &mut fight,
                t,
                40,
                Twist::new(0.5, 0.4),
                Twist::new(0.5, -0.4),
            );
            run(
                &mut fight,
                t + 0.8,
                10,
                Twist::new(0.5, 0.4),
                Twist::new(0.5, 0.4),
            );
            t += 1.0;
        }
        assert_eq!(fight.count(), 1);
        // turning the other way slowly, below 0.1 rad/s, or a tiny wanted turn: not against
        assert!(!is_against(Twist::new(0.5, 0.4), Twist::new(0.5, -0.05)));
        assert!(!is_against(Twist::new(0.5, 0.1), Twist::new(0.5, -0.3)));
        // backing while the user pushes forward is, and so is swinging a user who drives
        // straight (backing out of a desk) at 0.4 rad/s or more — but not the chair's lag
        // behind a user who stops turning
        assert!(is_against(Twist::new(0.5, 0.0), Twist::new(-0.1, 0.0)));
        assert!(is_against(Twist::new(-0.3, 0.0), Twist::new(-0.2, -0.75)));
        assert!(!is_against(Twist::new(-0.3, 0.0), Twist::new(-0.2, -0.3)));
        assert!(!is_against(Twist::new(0.0, 0.0), Twist::new(0.0, -0.75)));
        let mut fight = Fight::default();
        let out = run(
            &mut fight,
            0.0,
            200,
            Twist::new(-0.3, 0.0),
            Twist::new(-0.2, -0.75),
        );
        let Some(Reaction::PushingHarder(push)) = out[ticks(ONSET_S) - 1] else {
            panic!("{:?}", out[ticks(ONSET_S) - 1]);
        };
        assert!(push.w_radps > 0.7, "full turn against the swing: {push:?}");
    }

    #[test]
    fn a_chair_that_gives_in_ends_the_fight() {
        let mut fight = Fight::default();
        run(
            &mut fight,
            0.0,
            60,
            Twist::new(0.5, 0.4),
            Twist::new(0.5, -0.4),
        );
        assert_eq!(fight.count(), 1);
        // the chair now turns the wanted way: the count falls to 0 in 1.2 s and the fight ends
        // before the push would turn into letting go
        let out = run(
            &mut fight,
            1.2,
            200,
            Twist::new(0.5, 0.4),
            Twist::new(0.5, 0.3),
        );
        assert!(
            out[..59]
                .iter()
                .all(|r| matches!(r, Some(Reaction::PushingHarder(_))))
        );
        assert!(out[60..].iter().all(Option::is_none));
    }
}
