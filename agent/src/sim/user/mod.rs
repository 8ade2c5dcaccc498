//! The simulated wheelchair user (SPEC §14): a goal-directed driver with tremor, reaction
//! delay, dead-band overshoot and inattention, who reacts as a person does to a chair that
//! does not do what it is told — deterministic from the run's random source.
//!
//! One call of [`SimulatedUser::axes_at`] per control tick, in this order:
//!
//! 1. **perceive** ([`delay`]): the chair state is recorded; the user acts on the one seen
//!    `delay_s` ago (until `delay_s` has passed, it has not reacted yet: the stick stays
//!    centred);
//! 2. **attend** ([`attention`]): the secondary-task process advances; on the task, the user
//!    keeps the *intention* they last had (the hand holds the stick where it was, tremor
//!    and all) — the neglect the assistance and the emergency layer have to cover;
//! 3. **decide** (only when attending): [`mind`] picks the goal (a change of mind, the next stop
//!    of a tour); the user wants the `(v, ω)` of pure pursuit along that goal's cost-to-go path
//!    ([`pursuit`]) — unless it is backing out of a goal it reached facing a wall
//!    ([`departure`]) or recovering from a chair that would not move ([`stall`]: back off, turn);
//!    then [`fight`] compares what it wants with what the chair does, and a user whose chair
//!    pulls the wrong way for a while pushes harder, then lets go. The user re-decides every
//!    tick (intermittent decisions every 0.3 s were tried and doubled α against the logs; see
//!    the doc);
//! 4. **move the hand** ([`hand`]): the stick follows the intention — the wanted `(v, ω)` turned
//!    into axes through the inverse of the chair's manual mapping — through a second-order
//!    hand, which ramps like the logged users and, with tremor, overshoots (through the dead
//!    band when releasing);
//! 5. **shake** ([`tremor`]): band-limited noise (4–8 Hz oscillation plus slow drift) of
//!    amplitude ∝ `tremor` is added, and the axes are clamped to [−1, 1].
//!
//! Parameters and their calibration on real joystick logs: `docs/simulated-user.md` and
//! [`calibration`]. The user knows nothing of the controller: it sees only the chair's pose
//! and velocity, as a person would; in collaborative mode it keeps steering along its own path
//! and reacts to what the chair does, not to why.

pub mod attention;
pub mod calibration;
pub mod delay;
pub mod departure;
pub mod fight;
pub mod hand;
pub mod mind;
pub mod pursuit;
pub mod stall;
pub mod tremor;

#[cfg(test)]
mod tests;

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;
use wheelchair_core::config::Limits;
use wheelchair_core::geometry::Twist;
use wheelchair_core::sensing::joystick::Joystick;
use wheelchair_schemas::UserAction;

use super::chair::ChairState;
use super::driver::DriverWorld;
use crate::scenario::SimulatedDriverSpec;
use attention::Attention;
use delay::Perception;
use departure::{Departure, Outline};
use fight::{Fight, Reaction};
use hand::Hand;
use mind::{Leg, Mind, Turn};
use pursuit::{Intent, Pursuit, stick_for};
use stall::Stall;
use tremor::Tremor;

pub use mind::TOUR_PAUSE_S;

/// The `tremor` level that reproduces the able-bodied drivers of the WHILL logs (prediction-
/// error α and high-frequency noise at 10 Hz; see `docs/simulated-user.md`).
pub const TYPICAL_TREMOR: f64 = 0.03;

/// How far the user looks for room around a chair that is stuck turning on the spot, m.
const ROOM_LOOK_M: f64 = 1.0;

/// A goal-directed user model.
#[derive(Debug, Clone)]
pub struct SimulatedUser {
    spec: SimulatedDriverSpec,
    tick_s: f64,
    limits: Limits,
    dead_band: f64,
    outline: Outline,
    mind: Mind,
    departure: Departure,
    stall: Stall,
    fight: Fight,
    perception: Perception,
    attention: Attention,
    hand: Hand,
    tremor: Tremor,
    intent: Intent,
    action: UserAction,
    is_attending: bool,
}

impl SimulatedUser {
    /// The user of a scenario's `[driver] kind = "simulated"`: builds the static costmap of
    /// the world's grid once, shared by every goal it may head for; a goal's cost-to-go field
    /// is computed when the user first heads there ([`pursuit`]). The error names a goal id
    /// that is not among the world's goals.
    pub fn new(spec: &SimulatedDriverSpec, world: &DriverWorld<'_>) -> Result<Self, String> {
        let known = || {
            world
                .goals
                .iter()
                .map(|g| format!("`{}`", g.id))
                .collect::<Vec<_>>()
                .join(", ")
        };
        // one static costmap for every goal's way (each field is computed when first needed)
        let costmap = pursuit::static_costmap(world.grid, world.config);
        let leg = |id: &str, what: &str| -> Result<Leg, String> {
            let goal = world.goals.iter().find(|g| g.id == id).ok_or_else(|| {
                format!(
                    "the simulated user's {what} `{id}` is not among the scenario's goals ({})",
                    known()
                )
            })?;
            Ok(Leg {
                id: goal.id.clone(),
                pursuit: Pursuit::on(Arc::clone(&costmap), goal.pose, world.config, spec.reverse),
            })
        };
        let goal = leg(&spec.goal, "goal")?;
        let tour = spec
            .tour
            .iter()
            .map(|id| leg(id, "tour goal"))
            .collect::<Result<Vec<_>, _>>()?;
        // only a user who may change its mind needs the other goals' ways
        let others = if spec.change_of_mind > 0.0 {
            world
                .goals
                .iter()
                .filter(|g| g.id != spec.goal)
                .map(|g| leg(&g.id, "goal"))
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let tick_s = world.config.tick_s();
        Ok(Self {
            spec: spec.clone(),
            tick_s,
            limits: world.config.robot.limits,
            dead_band: world.config.joystick_dead_band,
            outline: Outline::of(&world.config.robot.footprint),
            mind: Mind::new(goal, tour, others, spec.change_of_mind),
            departure: Departure::default(),
            stall: Stall::default(),
            fight: Fight::default(),
            perception: Perception::new(spec.delay_s),
            attention: Attention::new(spec.inattention),
            hand: Hand::new(spec.tremor),
            tremor: Tremor::new(spec.tremor, tick_s),
            intent: [0.0, 0.0],
            action: UserAction::Driving,
            is_attending: true,
        })
    }

    pub fn spec(&self) -> &SimulatedDriverSpec {
        &self.spec
    }

    /// Whether the user attended to driving on the latest tick (false: on the secondary task;
    /// the neglect rate of SPEC §14 is the share of time it is false).
    pub fn is_attending(&self) -> bool {
        self.is_attending
    }

    /// Whether the user considers the goal it is heading for reached (from what it perceived
    /// last).
    pub fn is_done(&self) -> bool {
        self.mind.leg().pursuit.is_done()
    }

    /// The goal the user is heading for now.
    pub fn goal(&self) -> &str {
        &self.mind.leg().id
    }

    /// What the user was doing on the latest tick (held while on the secondary task).
    pub fn action(&self) -> UserAction {
        self.action
    }

    /// Fights with the chair begun so far ([`fight`]).
    pub fn fights(&self) -> u64 {
        self.fight.count()
    }

    /// Stalls recovered from so far ([`stall`]).
    pub fn stalls(&self) -> u64 {
        self.stall.count()
    }

    /// What the user means to do with the stick now (before the hand and the tremor).
    pub fn intent(&self) -> Intent {
        self.intent
    }

    /// The stick at `t_s`, with `chair` as the user sees it now. Call once per control tick,
    /// with increasing times.
    pub fn axes_at(&mut self, t_s: f64, chair: &ChairState, rng: &mut ChaCha8Rng) -> Joystick {
        let perceived = self.perception.perceived_at(t_s, *chair);
        self.is_attending = self.attention.step(self.tick_s, rng);
        if let (true, Some(seen)) = (self.is_attending, perceived) {
            let (wanted, action) = self.decide(t_s, &seen, rng);
            self.action = action;
            self.intent = stick_for(wanted.v_mps, wanted.w_radps, &self.limits, self.dead_band);
        }
        let stick = self.hand.step(self.intent, self.tick_s);
        let noise = self.tremor.step(rng);
        Joystick::new(stick[0] + noise[0], stick[1] + noise[1]).sanitized()
    }

    /// Step 3 of the module docs: what the user wants the chair to do, and what it is doing.
    fn decide(&mut self, t_s: f64, seen: &ChairState, rng: &mut ChaCha8Rng) -> (Twist, UserAction) {
        match self.mind.update(t_s, &seen.pose, rng) {
            Turn::Same => {}
            turn => {
                self.stall.reset();
                self.fight.reset();
                if turn == Turn::LeftStop {
                    let costmap = self.mind.leg().pursuit.costmap();
                    self.departure
                        .begin(t_s, &seen.pose, &self.outline, costmap);
                }
            }
        }
        let (wanted, action) = if let Some(back) = self.departure.back_out(t_s, &seen.pose) {
            (back, UserAction::LeavingGoal)
        } else if let Some(twist) =
            self.stall
                .recover(t_s, seen, &self.mind.leg().pursuit, &self.limits)
        {
            let phase = self.stall.phase();
            let action = match phase {
                Some(stall::Phase::Turning) => UserAction::Turning,
                _ => UserAction::BackingOff,
            };
            (twist, action)
        } else {
            let pursuit = self.mind.pursuit_mut();
            let wanted = pursuit.wanted(&seen.pose, seen.velocity.v_mps);
            let action = if pursuit.is_done() {
                UserAction::Arrived
            } else {
                UserAction::Driving
            };
            (wanted, action)
        };
        let reaction = self
            .fight
            .react(t_s, self.tick_s, wanted, seen.velocity, &self.limits);
        let (wanted, action) = match reaction {
            Some(Reaction::PushingHarder(harder)) => (harder, UserAction::Fighting),
            Some(Reaction::LettingGo) => (Twist::ZERO, UserAction::LettingGo),
            None => (wanted, action),
        };
        // a stall seen now is recovered from from the next tick on; a user fighting the chair
        // is busy with that (a chair turning the wrong way does not follow either)
        if reaction.is_some() {
            self.stall.forget_refusal();
        } else if !self.departure.is_under_way() {
            let pursuit = &self.mind.leg().pursuit;
            let outline = &self.outline;
            let room = || stall::Room {
                ahead_m: outline.room_m(&seen.pose, pursuit.costmap(), true, ROOM_LOOK_M),
                behind_m: outline.room_m(&seen.pose, pursuit.costmap(), false, ROOM_LOOK_M),
            };
            self.stall
                .observe(t_s, self.tick_s, wanted, seen, pursuit.is_reverse(), room);
        }
        (wanted, action)
    }
}
