//! A chair that will not move: what a person does after pushing for a while against a chair
//! that stays where it is (the emergency layer vetoing every command toward a table, a
//! pedestrian in the way, assistance that holds the chair still): they **back off and turn**.
//!
//! **Detection.** The user asks for motion — the speed it wants is at least
//! [`ASKS_SPEED_MPS`] or its turn rate at least [`ASKS_TURN_RADPS`] — and the chair it sees
//! does not move the asked way: its speed the asked way is below [`FOLLOW_SPEED_MPS`] and its
//! turn rate the asked way below [`FOLLOW_TURN_RADPS`] (a chair standing still, or creeping
//! the other way while the user wants to turn on the spot). A leaky count (`+dt` on such a
//! tick, `−dt` on one where the chair moves the asked way, reset when the user asks for
//! nothing) reaching [`STALL_S`] is a stall. The user sees only the chair's pose and velocity,
//! late by its reaction delay, as a person would; it knows nothing of why the chair did not
//! move.
//!
//! **Recovery**, two phases:
//! 1. **Back off** straight for `BACK_OFF_S · min(n, 3)` — `n` counts the stalls in a row, each
//!    less than [`IN_A_ROW_S`] after the previous recovery ended — at [`BACK_OFF_SPEED_MPS`],
//!    away from where it was pushing (backward for a user driving forward, forward for one
//!    reversing); when it was turning on the spot, toward the side the map shows more room on
//!    (the user knows the room, as a person sees it), forward for a reversing user and
//!    backward for the others when both are as free. Straight, because an arc swings the
//!    footprint's corners toward what stopped it.
//! 2. **Turn** on the spot toward the target of its way (`Pursuit::target_bearing`) until it
//!    faces it within [`FACING_RAD`], for at most [`TURN_MAX_S`]. From the second stall in a
//!    row on it aims [`ASIDE_RAD`] to one side of its way, alternating sides: a person who
//!    bumped twice into the same thing tries another line.
//!
//! Then it drives on along its way (and may stall again). The timers advance only while the
//! user attends to driving: on the secondary task it does not notice.

use wheelchair_core::config::Limits;
use wheelchair_core::geometry::Twist;

use super::super::chair::ChairState;
use super::pursuit::{Pursuit, ROTATE_STICK};

/// The user has pushed this long against a still chair before it tries something else, s.
pub const STALL_S: f64 = 2.0;
/// A wanted speed at least this asks for motion, m/s.
pub const ASKS_SPEED_MPS: f64 = 0.08;
/// A wanted turn rate at least this asks for motion, rad/s.
pub const ASKS_TURN_RADPS: f64 = 0.15;
/// The chair moves the asked way at this speed or more …, m/s
pub const FOLLOW_SPEED_MPS: f64 = 0.03;
/// … or turns the asked way at this rate or more, rad/s.
pub const FOLLOW_TURN_RADPS: f64 = 0.05;
/// How long the first back-off lasts, s (× the stalls in a row, up to 3).
pub const BACK_OFF_S: f64 = 1.2;
/// Speed of the back-off, m/s.
pub const BACK_OFF_SPEED_MPS: f64 = 0.3;
/// The turn ends when the target is within this of the way the user travels, rad (15°).
pub const FACING_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// The turn ends after this at the latest, s.
pub const TURN_MAX_S: f64 = 3.0;
/// A stall less than this after the previous recovery is one more in a row, s.
pub const IN_A_ROW_S: f64 = 15.0;
/// From the second stall in a row, the user aims this far to one side of its way, rad (35°).
pub const ASIDE_RAD: f64 = 35.0 * std::f64::consts::PI / 180.0;

/// The free room ahead of the footprint's front and behind its back, on the map, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Room {
    pub ahead_m: f64,
    pub behind_m: f64,
}

/// Where a recovery is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    BackingOff,
    Turning,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Recovery {
    phase: Phase,
    /// when the current phase ends at the latest, s
    until_s: f64,
    /// the sign of the back-off's speed
    back_off_sign: f64,
    /// the heading offset it aims at, rad (0 on the first stall in a row)
    aside_rad: f64,
}

/// The stall detector and the recovery manoeuvre.
#[derive(Debug, Clone, Default)]
pub struct Stall {
    /// the leaky count of ticks the chair did not move the asked way, s
    refused_s: f64,
    recovery: Option<Recovery>,
    in_a_row: u32,
    last_end_s: Option<f64>,
    stalls: u64,
}

impl Stall {
    /// Stalls detected so far.
    pub fn count(&self) -> u64 {
        self.stalls
    }

    /// The recovery's phase, when recovering.
    pub fn phase(&self) -> Option<Phase> {
        self.recovery.map(|r| r.phase)
    }

    /// During a recovery, what the user does instead of following its way; `None` when it is
    /// not recovering. `seen`: the chair as the user perceives it.
    pub fn recover(
        &mut self,
        t_s: f64,
        seen: &ChairState,
        pursuit: &Pursuit,
        limits: &Limits,
    ) -> Option<Twist> {
        let mut recovery = self.recovery?;
        if recovery.phase == Phase::BackingOff && t_s >= recovery.until_s - 1e-9 {
            recovery.phase = Phase::Turning;
            recovery.until_s = t_s + TURN_MAX_S;
        }
        let twist = match recovery.phase {
            Phase::BackingOff => Twist::new(recovery.back_off_sign * BACK_OFF_SPEED_MPS, 0.0),
            Phase::Turning => {
                let error = pursuit.target_bearing(&seen.pose) + recovery.aside_rad;
                if error.abs() < FACING_RAD || t_s >= recovery.until_s - 1e-9 {
                    self.recovery = None;
                    self.last_end_s = Some(t_s);
                    return None;
                }
                Twist::new(
                    0.0,
                    ROTATE_STICK * limits.max_turn_rate_radps * error.signum(),
                )
            }
        };
        self.recovery = Some(recovery);
        Some(twist)
    }

    /// Watches what the user asks (`wanted`) and what the chair does over one tick of `dt_s`;
    /// starts a recovery when the chair has stayed still for [`STALL_S`]. `is_reverse`: the
    /// user travels backward; `room`: the room around the chair it sees, asked for only when a
    /// stall on the spot starts. Returns whether a recovery started.
    pub fn observe(
        &mut self,
        t_s: f64,
        dt_s: f64,
        wanted: Twist,
        seen: &ChairState,
        is_reverse: bool,
        room: impl FnOnce() -> Room,
    ) -> bool {
        if self.recovery.is_some() {
            return false;
        }
        let asks_speed = wanted.v_mps.abs() >= ASKS_SPEED_MPS;
        let asks_turn = wanted.w_radps.abs() >= ASKS_TURN_RADPS;
        if !(asks_speed || asks_turn) {
            self.refused_s = 0.0;
            return false;
        }
        let v = seen.velocity.v_mps * wanted.v_mps.signum();
        let w = seen.velocity.w_radps * wanted.w_radps.signum();
        let follows =
            (asks_speed && v >= FOLLOW_SPEED_MPS) || (asks_turn && w >= FOLLOW_TURN_RADPS);
        self.refused_s = if follows {
            (self.refused_s - dt_s).max(0.0)
        } else {
            self.refused_s + dt_s
        };
        if self.refused_s < STALL_S - 1e-9 {
            return false;
        }
        self.refused_s = 0.0;
        self.in_a_row = match self.last_end_s {
            Some(end) if t_s - end < IN_A_ROW_S => self.in_a_row + 1,
            _ => 1,
        };
        self.stalls += 1;
        let n = self.in_a_row;
        let aside_rad = match n {
            1 => 0.0,
            n if n % 2 == 0 => ASIDE_RAD,
            _ => -ASIDE_RAD,
        };
        self.recovery = Some(Recovery {
            phase: Phase::BackingOff,
            until_s: t_s + BACK_OFF_S * f64::from(n.min(3)),
            back_off_sign: back_off_sign(wanted, is_reverse, room),
            aside_rad,
        });
        true
    }

    /// Forgets how long the chair has refused (the user was busy with something else: a
    /// fight), keeping a recovery under way.
    pub fn forget_refusal(&mut self) {
        self.refused_s = 0.0;
    }

    /// Forgets a recovery under way (the user set off for another goal).
    pub fn reset(&mut self) {
        self.refused_s = 0.0;
        self.recovery = None;
    }
}

/// Which way to back off (step 1 of the module docs): `+1` forward, `−1` backward.
fn back_off_sign(wanted: Twist, is_reverse: bool, room: impl FnOnce() -> Room) -> f64 {
    if wanted.v_mps.abs() >= ASKS_SPEED_MPS / 2.0 {
        return -wanted.v_mps.signum();
    }
    let room = room();
    if room.ahead_m > room.behind_m + 1e-9 {
        1.0
    } else if room.behind_m > room.ahead_m + 1e-9 {
        -1.0
    } else if is_reverse {
        1.0
    } else {
        -1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::Config;
    use wheelchair_core::geometry::Pose;
    use wheelchair_core::map::world::{WorldSpec, rasterize};

    fn pursuit(is_reverse: bool) -> Pursuit {
        let spec: WorldSpec =
            toml::from_str("size_m = [12.0, 8.0]\nresolution_m = 0.05").expect("world spec");
        let grid = rasterize(&spec).expect("world");
        // the goal 6 m ahead (or behind, for the reversing user) of a chair at (5, 4) facing +x
        let goal = if is_reverse { 1.0 } else { 11.0 };
        Pursuit::driving(
            &grid,
            Pose::new(goal, 4.0, 0.0),
            &Config::default(),
            is_reverse,
        )
    }

    /// As much room ahead as behind.
    fn open() -> Room {
        Room {
            ahead_m: 1.0,
            behind_m: 1.0,
        }
    }

    fn still(theta: f64) -> ChairState {
        ChairState {
            pose: Pose::new(5.0, 4.0, theta),
            ..ChairState::default()
        }
    }

    #[test]
    fn pushing_a_still_chair_for_two_seconds_is_a_stall_and_the_user_backs_off_then_turns() {
        let limits = Config::default().robot.limits;
        let p = pursuit(false);
        let mut stall = Stall::default();
        let push = Twist::new(0.6, 0.0);
        // the chair faces 60° left of the way: still for 1.98 s, nothing
        let chair = still(1.05);
        let mut t = 0.0;
        for _ in 0..99 {
            assert!(!stall.observe(t, 0.02, push, &chair, false, open));
            t += 0.02;
        }
        // a tick of motion the asked way takes one off the count; a tick asking nothing
        // resets it
        let moving = ChairState {
            velocity: Twist::new(0.1, 0.0),
            ..chair
        };
        assert!(!stall.observe(t, 0.02, push, &moving, false, open));
        t += 0.02;
        assert!(!stall.observe(t, 0.02, push, &chair, false, open));
        t += 0.02;
        assert!(
            stall.observe(t, 0.02, push, &chair, false, open),
            "1.98 − 0.02 + 0.04 s"
        );
        stall.reset();
        assert!(!stall.observe(t, 0.02, Twist::ZERO, &chair, false, open));
        let mut started = None;
        for k in 0..200 {
            if stall.observe(t, 0.02, push, &chair, false, open) {
                started = Some(k);
                break;
            }
            t += 0.02;
        }
        assert_eq!(
            started,
            Some(99),
            "the 100th still tick (2.0 s) starts the recovery"
        );
        assert_eq!(stall.count(), 2);
        let mut stall = Stall::default();
        for _ in 0..99 {
            stall.observe(t, 0.02, push, &chair, false, open);
        }
        assert!(stall.observe(t, 0.02, push, &chair, false, open));
        assert_eq!(stall.count(), 1);
        // backing off: straight backward
        let back = stall.recover(t, &chair, &p, &limits).expect("recovering");
        assert_eq!(stall.phase(), Some(Phase::BackingOff));
        assert!(back.v_mps < -0.2 && back.w_radps == 0.0, "{back:?}");
        // after 1.2 s: turning on the spot to the right
        let turn = stall
            .recover(t + 1.2, &chair, &p, &limits)
            .expect("recovering");
        assert_eq!(stall.phase(), Some(Phase::Turning));
        assert!(turn.v_mps == 0.0 && turn.w_radps < -0.4, "{turn:?}");
        // facing the way: done
        assert_eq!(stall.recover(t + 1.3, &still(0.0), &p, &limits), None);
        assert_eq!(stall.phase(), None);
        // a second stall soon after backs off twice as long and aims 35° to the left
        let t2 = t + 5.0;
        for k in 0..100 {
            stall.observe(t2 + 0.02 * k as f64, 0.02, push, &still(0.0), false, open);
        }
        assert_eq!(stall.count(), 2);
        let t3 = t2 + 2.0;
        assert_eq!(
            stall
                .recover(t3 + 2.3, &still(0.0), &p, &limits)
                .map(|_| stall.phase()),
            Some(Some(Phase::BackingOff)),
            "still backing off at 2.3 s of 2.4 s"
        );
        let turn = stall
            .recover(t3 + 2.5, &still(0.0), &p, &limits)
            .expect("turning");
        assert!(turn.w_radps > 0.0, "aims left of the way: {turn:?}");
    }

    #[test]
    fn a_reversing_user_backs_off_forward_and_a_user_who_lets_go_never_stalls() {
        let limits = Config::default().robot.limits;
        let p = pursuit(true);
        let mut stall = Stall::default();
        let chair = still(0.0);
        for k in 0..100 {
            stall.observe(
                0.02 * k as f64,
                0.02,
                Twist::new(-0.4, 0.0),
                &chair,
                true,
                open,
            );
        }
        let back = stall.recover(2.0, &chair, &p, &limits).expect("recovering");
        assert!(back.v_mps > 0.2, "{back:?}");
        let mut calm = Stall::default();
        for k in 0..1000 {
            assert!(!calm.observe(0.02 * k as f64, 0.02, Twist::ZERO, &chair, false, open));
        }
        // a chair creeping the wrong way (0.1 rad/s left) while the user wants to turn right on
        // the spot does not follow either: a stall after 2 s
        let mut creep = Stall::default();
        let creeping = ChairState {
            velocity: Twist::new(0.0, 0.1),
            ..chair
        };
        let starts: Vec<usize> = (0..100)
            .filter(|&k| {
                creep.observe(
                    0.02 * k as f64,
                    0.02,
                    Twist::new(0.0, -0.5),
                    &creeping,
                    false,
                    open,
                )
            })
            .collect();
        assert_eq!(starts, [99]);
        // turning on the spot against a chair that does not turn is a stall too; a reversing
        // user then backs off forward, a forward one backward
        for (is_reverse, sign) in [(true, 1.0), (false, -1.0)] {
            let mut stuck = Stall::default();
            let starts = (0..100)
                .filter(|&k| {
                    stuck.observe(
                        0.02 * k as f64,
                        0.02,
                        Twist::new(0.0, 0.5),
                        &chair,
                        is_reverse,
                        open,
                    )
                })
                .count();
            assert_eq!(starts, 1);
            let back = stuck
                .recover(2.0, &chair, &pursuit(is_reverse), &limits)
                .expect("recovering");
            assert_eq!(back.v_mps.signum(), sign, "reverse {is_reverse}: {back:?}");
        }
        // turning on the spot with a wall just ahead: it backs off backward, even reversing
        let mut cornered = Stall::default();
        for k in 0..100 {
            cornered.observe(
                0.02 * k as f64,
                0.02,
                Twist::new(0.0, 0.5),
                &chair,
                true,
                || Room {
                    ahead_m: 0.1,
                    behind_m: 0.6,
                },
            );
        }
        let back = cornered
            .recover(2.0, &chair, &pursuit(true), &limits)
            .expect("recovering");
        assert!(back.v_mps < 0.0, "{back:?}");
    }
}
