//! Getting a stalled chair moving (SPEC §7, revision 2): when the user pushes but no candidate
//! of the dynamic window moves the chair — every forward command is one the emergency layer
//! would stop, as against a table 6 cm ahead — the chair turns in place or backs off along the
//! goal's field instead of sitting there while the user keeps pushing.
//!
//! A stall begins when the argmin finds no clear way on and the chair does not make way
//! ([`makes_way`]: it stands still, or creeps as it does when the layer stops it tick after tick
//! against a wall it is turning into); only making way ends it, not a few clear ticks between
//! stops. After [`AssistanceConfig::escape_after_s`] of such a stall,
//! the escape manoeuvres — turning
//! in place either way, backing off straight or turning either way — are each checked against
//! the emergency layer and compared by the belief-weighted goal value where they take the chair
//! after [`AssistanceConfig::escape_horizon_s`]; the best one that the layer lets move the
//! chair is held for at least [`AssistanceConfig::escape_min_s`] (so the chair does not dither
//! between a centimetre back and a centimetre forward), until the ordinary argmin finds a clear
//! way on again, or for at most [`AssistanceConfig::escape_max_s`] before the manoeuvres are
//! compared anew.
//!
//! Nothing here moves a chair whose user has let go: the supervisor never asks for assistance
//! then, and [`Escape::release`] forgets any manoeuvre.

use super::config::AssistanceConfig;
use crate::geometry::Twist;

/// A command counts as moving the chair above these, m/s and rad/s.
pub const MOVING_SPEED_MPS: f64 = 0.02;
pub const MOVING_TURN_RADPS: f64 = 0.04;

/// Whether a command (or a velocity) moves the chair.
pub fn is_moving(t: Twist) -> bool {
    t.v_mps.abs() >= MOVING_SPEED_MPS || t.w_radps.abs() >= MOVING_TURN_RADPS
}

/// A chair slower than these creeps (it may be stopped and let go again every few ticks), m/s
/// and rad/s.
pub const MAKING_WAY_SPEED_MPS: f64 = 0.1;
pub const MAKING_WAY_TURN_RADPS: f64 = 0.2;

/// Whether a chair at `velocity` makes way, faster than a creep: a chair that does is not
/// stalled, even when its next command is blocked (it is being braked, not stuck).
pub fn makes_way(velocity: Twist) -> bool {
    velocity.v_mps.abs() >= MAKING_WAY_SPEED_MPS || velocity.w_radps.abs() >= MAKING_WAY_TURN_RADPS
}

/// The manoeuvres an escape chooses from: turn in place left and right, back off straight,
/// back off turning left and right.
pub fn manoeuvres(config: &AssistanceConfig) -> [Twist; 5] {
    let (v, w) = (config.escape_speed_mps, config.escape_turn_radps);
    [
        Twist::new(0.0, w),
        Twist::new(0.0, -w),
        Twist::new(-v, 0.0),
        Twist::new(-v, w),
        Twist::new(-v, -w),
    ]
}

/// The manoeuvre under way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manoeuvre {
    pub command: Twist,
    pub since_s: f64,
}

/// What an escape decides on one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EscapeStep {
    /// nothing to escape from: the ordinary argmin drives
    None,
    /// keep going with this manoeuvre
    Hold(Twist),
    /// stalled long enough: choose a manoeuvre now
    Choose,
}

/// Stall detection and the manoeuvre in progress.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Escape {
    stalled_since_s: Option<f64>,
    active: Option<Manoeuvre>,
}

impl Escape {
    pub fn is_active(&self) -> bool {
        self.active.is_some()
    }

    /// The command of the manoeuvre under way.
    pub fn manoeuvre(&self) -> Option<Twist> {
        self.active.map(|m| m.command)
    }

    /// The user let go (or assistance is not driving): forget everything.
    pub fn release(&mut self) {
        *self = Self::default();
    }

    /// Starts a manoeuvre at `now_s`.
    pub fn start(&mut self, command: Twist, now_s: f64) {
        self.active = Some(Manoeuvre {
            command,
            since_s: now_s,
        });
        self.stalled_since_s = None;
    }

    /// One tick: `way_on_is_clear` says whether the ordinary argmin found a command the
    /// emergency layer passes unchanged and that moves the chair, `manoeuvre_is_free` whether
    /// the manoeuvre under way (if any) is still one the layer lets move the chair, and
    /// `chair_makes_way` whether the chair is faster than a creep now ([`makes_way`]).
    pub fn step(
        &mut self,
        config: &AssistanceConfig,
        now_s: f64,
        way_on_is_clear: bool,
        manoeuvre_is_free: bool,
        chair_makes_way: bool,
    ) -> EscapeStep {
        if let Some(m) = self.active {
            let elapsed_s = now_s - m.since_s;
            if !manoeuvre_is_free {
                // blocked on its way: choose again at once
                self.active = None;
                return EscapeStep::Choose;
            }
            if elapsed_s < config.escape_min_s {
                return EscapeStep::Hold(m.command);
            }
            if way_on_is_clear {
                self.active = None;
                self.stalled_since_s = None;
                return EscapeStep::None;
            }
            if elapsed_s < config.escape_max_s {
                return EscapeStep::Hold(m.command);
            }
            self.active = None;
            return EscapeStep::Choose;
        }
        // Only making way ends a stall: a chair let go by the layer after a stop moves off
        // clear for a few ticks, then is stopped again — it never makes way.
        if chair_makes_way {
            self.stalled_since_s = None;
            return EscapeStep::None;
        }
        if !way_on_is_clear {
            self.stalled_since_s.get_or_insert(now_s);
        }
        match self.stalled_since_s {
            Some(since) if now_s - since >= config.escape_after_s => EscapeStep::Choose,
            _ => EscapeStep::None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stall_is_escaped_after_its_delay_and_held_for_its_minimum() {
        let c = AssistanceConfig::default();
        let mut e = Escape::default();
        let blocked = |e: &mut Escape, t: f64| e.step(&c, t, false, true, false);
        assert_eq!(blocked(&mut e, 0.0), EscapeStep::None);
        assert_eq!(blocked(&mut e, c.escape_after_s - 0.02), EscapeStep::None);
        assert_eq!(blocked(&mut e, c.escape_after_s), EscapeStep::Choose);
        let back = Twist::new(-0.15, 0.0);
        e.start(back, c.escape_after_s);
        // held even when the way on looks clear, until the minimum has passed
        let t = c.escape_after_s + 0.5 * c.escape_min_s;
        assert_eq!(e.step(&c, t, true, true, true), EscapeStep::Hold(back));
        let t = c.escape_after_s + c.escape_min_s;
        assert_eq!(e.step(&c, t, true, true, true), EscapeStep::None);
        assert!(!e.is_active());
    }

    #[test]
    fn a_blocked_manoeuvre_is_chosen_again_and_letting_go_forgets_it() {
        let c = AssistanceConfig::default();
        let mut e = Escape::default();
        e.start(Twist::new(0.0, 0.4), 1.0);
        assert_eq!(e.step(&c, 1.1, false, false, true), EscapeStep::Choose);
        e.start(Twist::new(0.0, -0.4), 1.1);
        e.release();
        assert!(!e.is_active());
        assert_eq!(e.step(&c, 1.2, false, true, false), EscapeStep::None);
    }

    #[test]
    fn a_moving_chair_is_not_stalled() {
        let c = AssistanceConfig::default();
        let mut e = Escape::default();
        for k in 0..200 {
            let t = 0.02 * f64::from(k);
            assert_eq!(e.step(&c, t, false, true, true), EscapeStep::None);
        }
    }

    #[test]
    fn a_creeping_chair_does_not_make_way() {
        // stopped and let go again against a wall: 0.09 rad/s on the spot, 0.04 m/s forward
        assert!(!makes_way(Twist::new(0.0, 0.09)));
        assert!(!makes_way(Twist::new(0.04, 0.0)));
        assert!(makes_way(Twist::new(0.0, 0.3)));
        assert!(makes_way(Twist::new(-0.15, 0.0)));
    }

    #[test]
    fn clear_ticks_between_stops_do_not_end_a_stall() {
        // the layer lets a creeping chair off for three ticks, then stops it again
        let c = AssistanceConfig::default();
        let mut e = Escape::default();
        let mut chosen_at = None;
        for k in 0..100 {
            let t = 0.02 * f64::from(k);
            let is_clear = k % 5 != 0;
            if e.step(&c, t, is_clear, true, false) == EscapeStep::Choose {
                chosen_at = Some(t);
                break;
            }
        }
        let at = chosen_at.expect("a stall");
        assert!((at - c.escape_after_s).abs() < 0.021, "chosen at {at} s");
    }
}
