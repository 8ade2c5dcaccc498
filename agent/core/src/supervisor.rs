//! Modes and the supervisor (SPEC §8, thesis §6.3, §6.5.5): who drives, take-over by joystick,
//! stop, and which goals are reached.
//!
//! The supervisor decides *who* drives ([`Supervisor::decide`] → [`Decision`]); the assistance
//! optimiser ([`crate::assistance`]) or autonomous driving ([`crate::autonomy`]) decides *how*,
//! and the emergency layer stays after all of them. Modes are asked for by name
//! ([`ModeName`], the one vocabulary of the core, the scenarios and the wire); [`Mode`] is the
//! supervisor's state, which also knows the autonomous goal and the stopped state.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::config::{ConfigError, within};
use std::f64::consts::FRAC_PI_2;

use crate::geometry::{Pose, Twist, angle_diff};

pub use wheelchair_schemas::bus::ModeName;

/// Who drives.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Mode {
    /// the user drives; `D(u)` passes through
    Manual,
    /// the user drives; prediction and assistance correct the command (mode 1)
    Collaborative,
    /// the chair drives to `goal` (mode 2)
    Autonomous { goal: String },
    /// the chair searches for an object, driving itself to the poses the search chooses
    /// ([`crate::search`])
    Explore,
    /// brought to rest with the braking deceleration and held until a mode is chosen again
    Stopped,
}

impl Mode {
    /// The mode's name as it appears in recordings and requests.
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Manual => "manual",
            Mode::Collaborative => "collaborative",
            Mode::Autonomous { .. } => "autonomous",
            Mode::Explore => "explore",
            Mode::Stopped => "stopped",
        }
    }
}

/// Why the mode changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeCause {
    /// asked for by a client or the scenario
    Request,
    /// the user took over from autonomous driving with the joystick
    TakeOver,
    /// a stop request
    Stop,
    /// the autonomous goal was removed or became unreachable
    GoalLost,
    /// explore mode found the object (or found nothing left to see)
    ObjectFound,
}

/// `[modes]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawModesConfig {
    /// how long the joystick must stay outside its dead band to take over from autonomous, s
    pub takeover_confirm_s: f64,
    /// the belief the autonomous goal is given at a take-over
    pub takeover_belief: f64,
}

impl Default for RawModesConfig {
    fn default() -> Self {
        Self {
            takeover_confirm_s: 0.15,
            takeover_belief: 0.8,
        }
    }
}

/// Validated mode settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModesConfig {
    pub takeover_confirm_s: f64,
    pub takeover_belief: f64,
}

impl ModesConfig {
    pub fn from_raw(raw: &RawModesConfig) -> Result<Self, ConfigError> {
        Ok(Self {
            takeover_confirm_s: within(
                "modes.takeover_confirm_s",
                raw.takeover_confirm_s,
                0.0,
                5.0,
                "in [0, 5] s",
            )?,
            takeover_belief: within(
                "modes.takeover_belief",
                raw.takeover_belief,
                0.0,
                1.0,
                "in [0, 1]",
            )?,
        })
    }
}

impl Default for ModesConfig {
    fn default() -> Self {
        match Self::from_raw(&RawModesConfig::default()) {
            Ok(c) => c,
            Err(e) => panic!("the built-in mode defaults are invalid: {e}"),
        }
    }
}

/// Why a mode request was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModeError {
    #[error("no goal with id {0:?}")]
    UnknownGoal(String),
    #[error("autonomous mode needs a goal and there is none")]
    NoGoal,
    #[error("goal {0:?} cannot be reached from where the chair is")]
    Unreachable(String),
}

/// A change of mode, for the events.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeChange {
    pub from: &'static str,
    pub to: &'static str,
    pub goal: Option<String>,
    pub cause: ModeCause,
}

/// Who drives on this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// manual: `D(u)` passes
    User,
    /// collaborative, with the stick out of its dead band: assistance corrects `D(u)`
    Assist,
    /// collaborative and the user let go: the chair slows to a stop
    Release,
    /// autonomous, toward the goal of this index
    Drive(usize),
    /// explore: toward the pose the search chose
    Explore,
    /// stopped, or the autonomous goal was lost: brake to rest
    Brake,
}

/// What the supervisor needs to know of the goals.
#[derive(Debug, Clone)]
pub struct GoalsView<'a> {
    /// the goal ids in goal-set order
    pub ids: Vec<&'a str>,
    /// whether each goal is known to be unreachable
    pub unreachable: Vec<bool>,
    /// the most probable reachable goal, if any
    pub most_probable: Option<usize>,
}

impl GoalsView<'_> {
    fn index_of(&self, id: &str) -> Option<usize> {
        self.ids.iter().position(|g| *g == id)
    }
}

/// The mode, the take-over watch and the mode changes not yet told.
#[derive(Debug, Clone)]
pub struct Supervisor {
    config: ModesConfig,
    mode: Mode,
    takeover: TakeOverDetector,
    changes: Vec<ModeChange>,
}

impl Supervisor {
    /// Starts in manual mode.
    pub fn new(config: ModesConfig) -> Self {
        Self {
            config,
            mode: Mode::Manual,
            takeover: TakeOverDetector::default(),
            changes: Vec::new(),
        }
    }

    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    pub fn config(&self) -> &ModesConfig {
        &self.config
    }

    /// The mode changes since the last call, oldest first.
    pub fn take_changes(&mut self) -> Vec<ModeChange> {
        std::mem::take(&mut self.changes)
    }

    /// A client asks for a mode by name. Autonomous needs a goal: the one named (known and not
    /// known to be unreachable), or the most probable one. `goal` is ignored for the other
    /// modes. Returns the new mode, or why it was refused (nothing changes then).
    pub fn request(
        &mut self,
        name: ModeName,
        goal: Option<&str>,
        goals: &GoalsView<'_>,
    ) -> Result<Mode, ModeError> {
        let mode = match name {
            ModeName::Manual => Mode::Manual,
            ModeName::Collaborative => Mode::Collaborative,
            ModeName::Explore => Mode::Explore,
            ModeName::Autonomous => {
                let chosen = match goal {
                    Some(id) => id.to_string(),
                    None => goals
                        .most_probable
                        .and_then(|i| goals.ids.get(i))
                        .map(|id| id.to_string())
                        .ok_or(ModeError::NoGoal)?,
                };
                let i = goals
                    .index_of(&chosen)
                    .ok_or_else(|| ModeError::UnknownGoal(chosen.clone()))?;
                if goals.unreachable.get(i) == Some(&true) {
                    return Err(ModeError::Unreachable(chosen));
                }
                Mode::Autonomous { goal: chosen }
            }
        };
        self.switch(mode.clone(), ModeCause::Request);
        Ok(mode)
    }

    /// A stop request: brake to rest and hold until a mode is chosen again.
    pub fn stop(&mut self) {
        self.switch(Mode::Stopped, ModeCause::Stop);
    }

    /// The search is over (object found, or nothing left to see): brake to rest and hold.
    pub fn search_over(&mut self) {
        if self.mode == Mode::Explore {
            self.switch(Mode::Stopped, ModeCause::ObjectFound);
        }
    }

    /// Goal `id` was removed: autonomous driving toward it stops.
    pub fn goal_removed(&mut self, id: &str) {
        if matches!(&self.mode, Mode::Autonomous { goal } if goal == id) {
            self.switch(Mode::Stopped, ModeCause::GoalLost);
        }
    }

    /// Who drives on this tick. `informative`: the stick is out of its dead band. Returns the
    /// decision and, on a take-over, the index of the autonomous goal (whose belief the caller
    /// raises to `modes.takeover_belief`).
    pub fn decide(
        &mut self,
        now_s: f64,
        informative: bool,
        goals: &GoalsView<'_>,
    ) -> (Decision, Option<usize>) {
        let mut took_over = None;
        if let Mode::Autonomous { goal } = &self.mode {
            let goal = goal.clone();
            if self
                .takeover
                .update(now_s, informative, self.config.takeover_confirm_s)
            {
                took_over = goals.index_of(&goal);
                self.switch(Mode::Collaborative, ModeCause::TakeOver);
            }
        } else if self.mode == Mode::Explore
            && self
                .takeover
                .update(now_s, informative, self.config.takeover_confirm_s)
        {
            self.switch(Mode::Collaborative, ModeCause::TakeOver);
        }
        let decision = match &self.mode {
            Mode::Manual => Decision::User,
            Mode::Collaborative if informative => Decision::Assist,
            Mode::Collaborative => Decision::Release,
            Mode::Autonomous { goal } => match goals.index_of(goal) {
                Some(i) if goals.unreachable.get(i) != Some(&true) => Decision::Drive(i),
                _ => {
                    self.switch(Mode::Stopped, ModeCause::GoalLost);
                    Decision::Brake
                }
            },
            Mode::Explore => Decision::Explore,
            Mode::Stopped => Decision::Brake,
        };
        (decision, took_over)
    }

    fn switch(&mut self, to: Mode, cause: ModeCause) {
        let goal = match &to {
            Mode::Autonomous { goal } => Some(goal.clone()),
            _ => None,
        };
        self.changes.push(ModeChange {
            from: self.mode.name(),
            to: to.name(),
            goal,
            cause,
        });
        self.takeover.reset();
        self.mode = to;
    }
}

/// One tick of braking toward rest at the emergency layer's braking decelerations
/// (`brake_decel_mps2`, `brake_decel_radps2`), from the measured `velocity`.
pub fn braking_command(
    velocity: Twist,
    brake_decel_mps2: f64,
    brake_decel_radps2: f64,
    tick_s: f64,
) -> Twist {
    let toward_zero = |x: f64, step: f64| x.signum() * (x.abs() - step).max(0.0);
    Twist::new(
        toward_zero(velocity.v_mps, brake_decel_mps2 * tick_s),
        toward_zero(velocity.w_radps, brake_decel_radps2 * tick_s),
    )
}

/// Watches the joystick in autonomous mode for a take-over.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TakeOverDetector {
    active_since_s: Option<f64>,
}

impl TakeOverDetector {
    /// Feeds one tick; true once the stick has been outside its dead band for longer than
    /// `confirm_s` without a break.
    pub fn update(&mut self, now_s: f64, stick_active: bool, confirm_s: f64) -> bool {
        if !stick_active {
            self.active_since_s = None;
            return false;
        }
        let since = *self.active_since_s.get_or_insert(now_s);
        now_s - since >= confirm_s
    }

    pub fn reset(&mut self) {
        self.active_since_s = None;
    }
}

/// When a goal counts as reached (SPEC §7): within tolerance, or at its closest approach within
/// `closest_approach_m`; a reached goal takes part again once the chair is `rearm_distance_m`
/// away from it and heading back toward it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachRule {
    pub position_m: f64,
    pub heading_rad: f64,
    pub closest_approach_m: f64,
    pub rearm_distance_m: f64,
}

/// Per-goal reach state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReachTracker {
    reached: bool,
    closest_m: Option<f64>,
}

/// How far past its closest approach the chair must be before the approach counts, m.
const CLOSEST_APPROACH_MARGIN_M: f64 = 0.02;

impl ReachTracker {
    pub fn is_reached(&self) -> bool {
        self.reached
    }

    /// Marks the goal reached (autonomous driving arrived at it); it re-arms as usual.
    pub fn set_reached(&mut self) {
        self.reached = true;
        self.closest_m = None;
    }

    /// Feeds the chair's pose; returns true on the tick the goal becomes reached.
    pub fn update(&mut self, rule: &ReachRule, chair: &Pose, goal: &Pose) -> bool {
        let d = chair.distance_to(goal);
        if self.reached {
            // Back in play once the chair is far enough away *and* heads back toward it:
            // a user who drives on past a goal is never pulled back to it (SPEC §7), even
            // when it is the only goal.
            let to_goal = goal.position() - chair.position();
            let heading_back =
                angle_diff(to_goal.y.atan2(to_goal.x), chair.theta).abs() < FRAC_PI_2;
            if d >= rule.rearm_distance_m && heading_back {
                *self = Self::default();
            }
            return false;
        }
        let aligned = angle_diff(goal.theta, chair.theta).abs() <= rule.heading_rad;
        if d <= rule.position_m && aligned {
            self.reached = true;
            return true;
        }
        if d <= rule.closest_approach_m {
            let closest = self.closest_m.map_or(d, |c| c.min(d));
            self.closest_m = Some(closest);
            if d > closest + CLOSEST_APPROACH_MARGIN_M {
                self.reached = true;
                return true;
            }
        } else {
            self.closest_m = None;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takeover_needs_a_continuous_confirm_time() {
        let mut t = TakeOverDetector::default();
        assert!(!t.update(0.0, true, 0.15));
        assert!(!t.update(0.1, true, 0.15));
        assert!(!t.update(0.12, false, 0.15));
        assert!(!t.update(0.14, true, 0.15));
        assert!(!t.update(0.28, true, 0.15));
        assert!(t.update(0.30, true, 0.15));
    }

    fn rule() -> ReachRule {
        ReachRule {
            position_m: 0.3,
            heading_rad: 0.3,
            closest_approach_m: 0.5,
            rearm_distance_m: 1.0,
        }
    }

    #[test]
    fn reached_within_tolerance_or_at_closest_approach() {
        let goal = Pose::new(5.0, 0.0, 0.0);
        let mut t = ReachTracker::default();
        assert!(!t.update(&rule(), &Pose::new(4.0, 0.0, 0.0), &goal));
        assert!(t.update(&rule(), &Pose::new(4.8, 0.0, 0.1), &goal));
        // driving past at 0.4 m to the side, heading wrong: reached once it moves away
        let mut t = ReachTracker::default();
        let mut hits = 0;
        for i in 0..40 {
            let x = 4.5 + 0.025 * i as f64;
            if t.update(&rule(), &Pose::new(x, 0.4, 1.5), &goal) {
                hits += 1;
                assert!(x > 5.0, "reached at x = {x} before the closest approach");
            }
        }
        assert_eq!(hits, 1);
        // then re-armed only 1 m away and heading back toward it
        assert!(t.is_reached());
        t.update(&rule(), &Pose::new(5.9, 0.0, 0.0), &goal);
        assert!(t.is_reached());
        t.update(&rule(), &Pose::new(6.1, 0.0, 0.0), &goal);
        assert!(t.is_reached(), "driving on, away from it");
        t.update(&rule(), &Pose::new(6.1, 0.0, 3.0), &goal);
        assert!(!t.is_reached(), "turned back toward it");
    }
}
