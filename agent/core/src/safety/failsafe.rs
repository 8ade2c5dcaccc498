//! Fail-safes (SPEC §10): stale inputs and invalid commands.
//!
//! Each rule proposes a [`SpeedLimit`]; [`SpeedLimit::most_restrictive`] keeps the tightest, so
//! adding a rule can only make the chair slower. A stale or missing input means stop.

use serde::{Deserialize, Serialize};

use crate::config::{FailsafeConfig, Limits};
use crate::geometry::Twist;
use crate::safety::emergency::{Intervention, InterventionReason};

/// Freshness of the newest laser scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaserHealth {
    Fresh,
    /// older than `laser_creep_after_s`: creep speed only
    Stale,
    /// older than `laser_stop_after_s`, or no scan yet: stop
    Lost,
}

/// Freshness of the newest joystick reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JoystickHealth {
    Fresh,
    /// older than `joystick_timeout_s`, or no reading yet: the input reads as centred
    Stale,
}

/// The state of the watchdogs on one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Watchdogs {
    pub joystick: JoystickHealth,
    pub laser: LaserHealth,
}

impl Watchdogs {
    /// Judges the ages of the newest inputs at `now_s`. A stamp from the future (clock trouble)
    /// counts as fresh only up to the same timeouts measured the other way.
    pub fn assess(
        config: &FailsafeConfig,
        now_s: f64,
        joystick_stamp_s: Option<f64>,
        laser_stamp_s: Option<f64>,
    ) -> Self {
        let age = |stamp: Option<f64>| stamp.map(|s| (now_s - s).abs()).filter(|a| a.is_finite());
        let joystick = match age(joystick_stamp_s) {
            Some(a) if a <= config.joystick_timeout_s => JoystickHealth::Fresh,
            _ => JoystickHealth::Stale,
        };
        let laser = match age(laser_stamp_s) {
            Some(a) if a <= config.laser_creep_after_s => LaserHealth::Fresh,
            Some(a) if a <= config.laser_stop_after_s => LaserHealth::Stale,
            _ => LaserHealth::Lost,
        };
        Self { joystick, laser }
    }

    /// The speed limit these watchdogs impose.
    pub fn speed_limit(&self, config: &FailsafeConfig) -> SpeedLimit {
        match self.laser {
            LaserHealth::Fresh => SpeedLimit::NONE,
            LaserHealth::Stale => SpeedLimit {
                max_speed_mps: config.creep_speed_mps,
                reason: Some(InterventionReason::LaserStale),
            },
            LaserHealth::Lost => SpeedLimit {
                max_speed_mps: 0.0,
                reason: Some(InterventionReason::LaserLost),
            },
        }
    }
}

/// A limit on the linear speed proposed by one rule, with its reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimit {
    pub max_speed_mps: f64,
    pub reason: Option<InterventionReason>,
}

impl SpeedLimit {
    pub const NONE: SpeedLimit = SpeedLimit {
        max_speed_mps: f64::INFINITY,
        reason: None,
    };

    /// The tighter of two limits.
    pub fn most_restrictive(self, other: SpeedLimit) -> SpeedLimit {
        if other.max_speed_mps < self.max_speed_mps {
            other
        } else {
            self
        }
    }

    /// Applies the limit, scaling both components so the arc is kept. A zero limit stops the
    /// rotation too. Returns the command and how it was changed.
    pub fn apply(&self, cmd: Twist) -> (Twist, Intervention) {
        if self.max_speed_mps <= 0.0 {
            let changed = !cmd.is_zero();
            return (
                Twist::ZERO,
                if changed {
                    Intervention::Stop
                } else {
                    Intervention::None
                },
            );
        }
        let speed = cmd.v_mps.abs();
        if speed > self.max_speed_mps {
            (cmd.scaled(self.max_speed_mps / speed), Intervention::Slow)
        } else {
            (cmd, Intervention::None)
        }
    }
}

/// The last guard before the motors: any non-finite component becomes zero and each component
/// is clamped to the configured speed limits. Returns whether anything had to change.
pub fn sanitize_command(cmd: Twist, limits: &Limits) -> (Twist, bool) {
    let v = if cmd.v_mps.is_finite() {
        cmd.v_mps
            .clamp(-limits.max_reverse_speed_mps, limits.max_forward_speed_mps)
    } else {
        0.0
    };
    let w = if cmd.w_radps.is_finite() {
        cmd.w_radps
            .clamp(-limits.max_turn_rate_radps, limits.max_turn_rate_radps)
    } else {
        0.0
    };
    let out = Twist::new(v, w);
    // a non-finite component always differs from its replacement
    let changed = !(out.v_mps == cmd.v_mps && out.w_radps == cmd.w_radps);
    (out, changed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use proptest::prelude::*;

    #[test]
    fn laser_ages_map_to_spec10_thresholds() {
        let f = Config::default().failsafe;
        let at = |age: f64| Watchdogs::assess(&f, 10.0, Some(10.0), Some(10.0 - age)).laser;
        assert_eq!(at(0.1), LaserHealth::Fresh);
        assert_eq!(at(0.299), LaserHealth::Fresh);
        assert_eq!(at(0.31), LaserHealth::Stale);
        assert_eq!(at(1.0), LaserHealth::Stale);
        assert_eq!(at(1.01), LaserHealth::Lost);
        assert_eq!(
            Watchdogs::assess(&f, 10.0, None, None).laser,
            LaserHealth::Lost
        );
        assert_eq!(
            Watchdogs::assess(&f, 10.0, None, None).joystick,
            JoystickHealth::Stale
        );
        assert_eq!(
            Watchdogs::assess(&f, 10.0, Some(9.79), None).joystick,
            JoystickHealth::Stale
        );
        assert_eq!(
            Watchdogs::assess(&f, 10.0, Some(9.81), None).joystick,
            JoystickHealth::Fresh
        );
        assert_eq!(
            Watchdogs::assess(&f, 10.0, Some(f64::NAN), None).joystick,
            JoystickHealth::Stale
        );
    }

    #[test]
    fn stale_laser_creeps_and_lost_laser_stops() {
        let f = Config::default().failsafe;
        let stale = Watchdogs {
            joystick: JoystickHealth::Fresh,
            laser: LaserHealth::Stale,
        };
        let (cmd, how) = stale.speed_limit(&f).apply(Twist::new(1.0, 0.5));
        assert!((cmd.v_mps - 0.1).abs() < 1e-12 && (cmd.w_radps - 0.05).abs() < 1e-12);
        assert_eq!(how, Intervention::Slow);
        let lost = Watchdogs {
            joystick: JoystickHealth::Fresh,
            laser: LaserHealth::Lost,
        };
        assert_eq!(
            lost.speed_limit(&f).apply(Twist::new(0.3, 0.5)),
            (Twist::ZERO, Intervention::Stop)
        );
    }

    #[test]
    fn most_restrictive_limit_wins() {
        let a = SpeedLimit {
            max_speed_mps: 0.5,
            reason: Some(InterventionReason::LaserStale),
        };
        let b = SpeedLimit {
            max_speed_mps: 0.0,
            reason: Some(InterventionReason::LaserLost),
        };
        assert_eq!(a.most_restrictive(b), b);
        assert_eq!(b.most_restrictive(a), b);
        assert_eq!(SpeedLimit::NONE.most_restrictive(a), a);
    }

    proptest! {
        /// SPEC §10: every command out is finite and within the limits, whatever came in.
        #[test]
        fn sanitized_commands_are_finite_and_within_limits(
            v in prop_oneof![any::<f64>(), Just(f64::NAN), Just(f64::INFINITY), -3.0..3.0f64],
            w in prop_oneof![any::<f64>(), Just(f64::NAN), Just(f64::NEG_INFINITY), -3.0..3.0f64],
        ) {
            let limits = Config::default().robot.limits;
            let (out, _) = sanitize_command(Twist::new(v, w), &limits);
            prop_assert!(out.is_finite());
            prop_assert!(out.v_mps <= limits.max_forward_speed_mps && out.v_mps >= -limits.max_reverse_speed_mps);
            prop_assert!(out.w_radps.abs() <= limits.max_turn_rate_radps);
        }
    }
}
