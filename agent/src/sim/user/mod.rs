//! The simulated wheelchair user (SPEC §14): a goal-directed driver with tremor, reaction
//! delay, dead-band overshoot and inattention, deterministic from the run's random source.
//!
//! One call of [`SimulatedUser::axes_at`] per control tick, in this order:
//!
//! 1. **perceive** ([`delay`]): the chair state is recorded; the user acts on the one seen
//!    `delay_s` ago (until `delay_s` has passed, it has not reacted yet: the stick stays
//!    centred);
//! 2. **attend** ([`attention`]): the secondary-task process advances; on the task, the user
//!    keeps the *intention* they last had (the hand holds the stick where it was, tremor
//!    and all) — the neglect the assistance and the emergency layer have to cover;
//! 3. **intend** ([`pursuit`]): when attending, pure pursuit along the goal's cost-to-go path
//!    from the perceived pose gives the axes the user means. The user re-decides every tick (intermittent
//!    decisions every 0.3 s were tried and doubled α against the logs; see the doc);
//! 4. **move the hand** ([`hand`]): the stick follows the intention through a second-order
//!    hand, which ramps like the logged users and, with tremor, overshoots (through the dead
//!    band when releasing);
//! 5. **shake** ([`tremor`]): band-limited noise (4–8 Hz oscillation plus slow drift) of
//!    amplitude ∝ `tremor` is added, and the axes are clamped to [−1, 1].
//!
//! Parameters and their calibration on real joystick logs: `docs/simulated-user.md` and
//! [`calibration`]. The user knows nothing of the controller: in collaborative mode it keeps
//! steering along its own path and lets the assistance do what it does.

pub mod attention;
pub mod calibration;
pub mod delay;
pub mod hand;
pub mod pursuit;
pub mod tremor;

#[cfg(test)]
mod tests;

use rand_chacha::ChaCha8Rng;
use wheelchair_core::sensing::joystick::Joystick;

use super::chair::ChairState;
use super::driver::DriverWorld;
use crate::scenario::SimulatedDriverSpec;
use attention::Attention;
use delay::Perception;
use hand::Hand;
use pursuit::{Intent, Pursuit};
use tremor::Tremor;

/// The `tremor` level that reproduces the able-bodied drivers of the WHILL logs (prediction-
/// error α and high-frequency noise at 10 Hz; see `docs/simulated-user.md`).
pub const TYPICAL_TREMOR: f64 = 0.02;

/// How long a touring user waits at each stop, s.
pub const TOUR_PAUSE_S: f64 = 3.0;

/// A goal-directed user model.
#[derive(Debug, Clone)]
pub struct SimulatedUser {
    spec: SimulatedDriverSpec,
    tick_s: f64,
    pursuit: Pursuit,
    /// the tour after the goal (`[driver] tour`), and the next stop's index in it
    tour: Vec<Pursuit>,
    next_stop: usize,
    /// when the user set off to the next stop after reaching one
    leave_at_s: Option<f64>,
    perception: Perception,
    attention: Attention,
    hand: Hand,
    tremor: Tremor,
    intent: Intent,
    is_attending: bool,
}

impl SimulatedUser {
    /// The user of a scenario's `[driver] kind = "simulated"`: builds the static costmap of
    /// the world's grid and the cost-to-go field of the user's goal. The error names a goal id
    /// that is not among the world's goals.
    pub fn new(spec: &SimulatedDriverSpec, world: &DriverWorld<'_>) -> Result<Self, String> {
        let goal = world
            .goals
            .iter()
            .find(|g| g.id == spec.goal)
            .ok_or_else(|| {
                format!(
                    "the simulated user's goal `{}` is not among the scenario's goals ({})",
                    spec.goal,
                    world
                        .goals
                        .iter()
                        .map(|g| format!("`{}`", g.id))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
        let tick_s = world.config.tick_s();
        let mut tour = Vec::with_capacity(spec.tour.len() + 1);
        for id in &spec.tour {
            let stop = world.goals.iter().find(|g| &g.id == id).ok_or_else(|| {
                format!("the simulated user's tour goal `{id}` is not among the scenario's goals")
            })?;
            tour.push(Pursuit::driving(
                world.grid,
                stop.pose,
                world.config,
                spec.reverse,
            ));
        }
        let pursuit = Pursuit::driving(world.grid, goal.pose, world.config, spec.reverse);
        if !tour.is_empty() {
            tour.push(pursuit.clone());
        }
        Ok(Self {
            spec: spec.clone(),
            tick_s,
            pursuit,
            tour,
            next_stop: 0,
            leave_at_s: None,
            perception: Perception::new(spec.delay_s),
            attention: Attention::new(spec.inattention),
            hand: Hand::new(spec.tremor),
            tremor: Tremor::new(spec.tremor, tick_s),
            intent: [0.0, 0.0],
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

    /// Whether the user considers its goal reached (from what it perceived last).
    pub fn is_done(&self) -> bool {
        self.pursuit.is_done()
    }

    /// On a tour, a user who has reached a stop waits [`TOUR_PAUSE_S`] and sets off to the next.
    fn follow_tour(&mut self, t_s: f64) {
        if self.tour.is_empty() || !self.pursuit.is_done() {
            return;
        }
        match self.leave_at_s {
            None => self.leave_at_s = Some(t_s + TOUR_PAUSE_S),
            Some(leave) if t_s >= leave => {
                if let Some(next) = self.tour.get(self.next_stop) {
                    self.pursuit = next.clone();
                }
                self.next_stop = (self.next_stop + 1) % self.tour.len();
                self.leave_at_s = None;
            }
            Some(_) => {}
        }
    }

    /// What the user means to do with the stick now (before the hand and the tremor).
    pub fn intent(&self) -> Intent {
        self.intent
    }

    /// The stick at `t_s`, with `chair` as the user sees it now. Call once per control tick,
    /// with increasing times.
    pub fn axes_at(&mut self, t_s: f64, chair: &ChairState, rng: &mut ChaCha8Rng) -> Joystick {
        self.follow_tour(t_s);
        let perceived = self.perception.perceived_at(t_s, *chair);
        self.is_attending = self.attention.step(self.tick_s, rng);
        if let (true, Some(perceived)) = (self.is_attending, perceived) {
            self.intent = self
                .pursuit
                .intent(&perceived.pose, perceived.velocity.v_mps);
        }
        let stick = self.hand.step(self.intent, self.tick_s);
        let noise = self.tremor.step(rng);
        Joystick::new(stick[0] + noise[0], stick[1] + noise[1]).sanitized()
    }
}
