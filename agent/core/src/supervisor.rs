//! Modes and the supervisor (SPEC §8, thesis §6.3, §6.5.5): who drives, take-over by joystick,
//! stop, and which goals are reached.
//!
//! The supervisor decides *who* drives; the assistance optimiser decides *how*, and the
//! emergency layer stays after all of them.

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, within};
use std::f64::consts::FRAC_PI_2;

use crate::geometry::{Pose, angle_diff};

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
}

/// `[modes]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawModesConfig {
    /// how long the joystick must stay outside its dead band to take over from autonomous, s
    pub takeover_confirm_s: f64,
    /// the belief the autonomous goal starts with after a take-over
    pub takeover_prior: f64,
}

impl Default for RawModesConfig {
    fn default() -> Self {
        Self {
            takeover_confirm_s: 0.15,
            takeover_prior: 0.8,
        }
    }
}

/// Validated mode settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModesConfig {
    pub takeover_confirm_s: f64,
    pub takeover_prior: f64,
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
            takeover_prior: within(
                "modes.takeover_prior",
                raw.takeover_prior,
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
