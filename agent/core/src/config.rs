//! Configuration in two steps (STYLE 10): [`RawConfig`] mirrors `config/agent.toml` key for key
//! (serde, unknown keys rejected), and [`Config::from_raw`] checks every value once, so the rest
//! of the code holds only valid settings. Every key, its unit and default is documented in
//! `config/agent.toml`; the defaults here are the same values.
//!
//! This module does not read files: the binary parses TOML into [`RawConfig`] and names the file
//! in its errors.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::footprint::{Footprint, FootprintError};

/// A value that failed validation, named by its dotted key.
#[derive(Debug, Error, PartialEq)]
pub enum ConfigError {
    #[error("`{key}` = {value}: must be {rule}")]
    OutOfRange {
        key: &'static str,
        value: f64,
        rule: &'static str,
    },
    #[error("`robot.footprint`: {0}")]
    Footprint(#[from] FootprintError),
}

/// `value` when finite and `ok`, else an error naming `key` and `rule`.
pub(crate) fn check(
    key: &'static str,
    value: f64,
    rule: &'static str,
    ok: bool,
) -> Result<f64, ConfigError> {
    if value.is_finite() && ok {
        Ok(value)
    } else {
        Err(ConfigError::OutOfRange { key, value, rule })
    }
}

/// `value` when finite and > 0.
pub(crate) fn positive(key: &'static str, value: f64) -> Result<f64, ConfigError> {
    check(key, value, "finite and > 0", value > 0.0)
}

/// `value` when finite and ≥ 0.
pub(crate) fn non_negative(key: &'static str, value: f64) -> Result<f64, ConfigError> {
    check(key, value, "finite and ≥ 0", value >= 0.0)
}

/// `value` when finite and in `[lo, hi]`.
pub(crate) fn within(
    key: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    rule: &'static str,
) -> Result<f64, ConfigError> {
    check(key, value, rule, (lo..=hi).contains(&value))
}

// ---------------------------------------------------------------------------------------------
// Raw, as written in the file.

/// `config/agent.toml` as written. Every section and key is optional; omitted ones take the
/// documented defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawConfig {
    pub robot: RawRobot,
    pub control: RawControl,
    pub joystick: RawJoystick,
    pub laser: RawLaser,
    pub costmap: RawCostmap,
    pub emergency: RawEmergency,
    pub failsafe: RawFailsafe,
    pub planner: crate::planner::config::RawPlannerConfig,
    pub prediction: crate::prediction::config::RawPredictionConfig,
    pub assistance: crate::assistance::config::RawAssistanceConfig,
    pub modes: crate::supervisor::RawModesConfig,
    pub autonomy: crate::autonomy::config::RawAutonomyConfig,
    /// the online mapper (`[map] known = false`; SPEC §15 revision 2)
    pub mapping: crate::mapping::MappingConfig,
    pub search: crate::search::RawSearchConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRobot {
    pub footprint: Vec<[f64; 2]>,
    pub footprint_padding_m: f64,
    pub max_forward_speed_mps: f64,
    pub max_reverse_speed_mps: f64,
    pub max_turn_rate_radps: f64,
    pub accel_limit_mps2: f64,
    pub angular_accel_limit_radps2: f64,
}

impl Default for RawRobot {
    fn default() -> Self {
        Self {
            footprint: vec![[-0.24, -0.25], [0.48, -0.25], [0.48, 0.25], [-0.24, 0.25]],
            footprint_padding_m: 0.05,
            max_forward_speed_mps: 1.0,
            max_reverse_speed_mps: 0.5,
            max_turn_rate_radps: 0.8,
            accel_limit_mps2: 1.0,
            angular_accel_limit_radps2: 1.5,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawControl {
    pub rate_hz: f64,
}

impl Default for RawControl {
    fn default() -> Self {
        Self { rate_hz: 50.0 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawJoystick {
    pub dead_band: f64,
}

impl Default for RawJoystick {
    fn default() -> Self {
        Self { dead_band: 0.1 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawLaser {
    pub beams: u32,
    pub range_m: f64,
    pub rate_hz: f64,
    pub field_of_view_rad: f64,
    /// sensor pose in the chair frame: x, y, yaw
    pub mount: [f64; 3],
}

impl Default for RawLaser {
    fn default() -> Self {
        Self {
            beams: 720,
            range_m: 8.0,
            rate_hz: 10.0,
            field_of_view_rad: std::f64::consts::TAU,
            mount: [0.0, 0.0, 0.0],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawCostmap {
    pub unknown_is_lethal: bool,
    pub inflation_radius_m: f64,
    pub cost_scaling_factor: f64,
    pub obstacle_marking_range_m: f64,
    pub obstacle_clearing_range_m: f64,
    pub obstacle_decay_s: f64,
}

impl Default for RawCostmap {
    fn default() -> Self {
        Self {
            unknown_is_lethal: true,
            inflation_radius_m: 0.55,
            cost_scaling_factor: 3.0,
            obstacle_marking_range_m: 6.0,
            obstacle_clearing_range_m: 8.0,
            obstacle_decay_s: 1.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawEmergency {
    pub enabled: bool,
    pub brake_decel_mps2: f64,
    pub brake_decel_radps2: f64,
    pub gentle_decel_mps2: f64,
    pub gentle_decel_radps2: f64,
    pub min_horizon_s: f64,
    pub pose_spacing_m: f64,
    pub pose_spacing_rad: f64,
    pub episode_hold_s: f64,
}

impl Default for RawEmergency {
    fn default() -> Self {
        Self {
            enabled: true,
            brake_decel_mps2: 0.5,
            brake_decel_radps2: 0.25,
            gentle_decel_mps2: 0.25,
            gentle_decel_radps2: 0.125,
            min_horizon_s: 0.5,
            pose_spacing_m: 0.03,
            pose_spacing_rad: 2f64.to_radians(),
            episode_hold_s: 0.5,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawFailsafe {
    pub joystick_timeout_s: f64,
    pub laser_creep_after_s: f64,
    pub laser_stop_after_s: f64,
    pub creep_speed_mps: f64,
}

impl Default for RawFailsafe {
    fn default() -> Self {
        Self {
            joystick_timeout_s: 0.2,
            laser_creep_after_s: 0.3,
            laser_stop_after_s: 1.0,
            creep_speed_mps: 0.1,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Validated.

/// Speed and acceleration limits of the chair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub max_forward_speed_mps: f64,
    pub max_reverse_speed_mps: f64,
    pub max_turn_rate_radps: f64,
    pub accel_limit_mps2: f64,
    pub angular_accel_limit_radps2: f64,
}

#[derive(Debug, Clone)]
pub struct RobotConfig {
    /// the footprint as configured (unpadded): gaps and true collisions are measured with it
    pub footprint: Footprint,
    pub footprint_padding_m: f64,
    pub limits: Limits,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserConfig {
    pub beams: usize,
    pub range_m: f64,
    pub rate_hz: f64,
    pub field_of_view_rad: f64,
    /// sensor pose in the chair frame
    pub mount: crate::geometry::Pose,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostmapConfig {
    pub unknown_is_lethal: bool,
    pub inflation_radius_m: f64,
    pub cost_scaling_factor: f64,
    pub obstacle_marking_range_m: f64,
    pub obstacle_clearing_range_m: f64,
    pub obstacle_decay_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmergencyConfig {
    pub enabled: bool,
    pub brake_decel_mps2: f64,
    pub brake_decel_radps2: f64,
    pub gentle_decel_mps2: f64,
    pub gentle_decel_radps2: f64,
    pub min_horizon_s: f64,
    pub pose_spacing_m: f64,
    pub pose_spacing_rad: f64,
    /// interventions that end and start again within this time are one episode (events), s
    pub episode_hold_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailsafeConfig {
    pub joystick_timeout_s: f64,
    pub laser_creep_after_s: f64,
    pub laser_stop_after_s: f64,
    pub creep_speed_mps: f64,
}

/// The whole validated configuration.
#[derive(Debug, Clone)]
pub struct Config {
    pub robot: RobotConfig,
    pub control_rate_hz: f64,
    pub joystick_dead_band: f64,
    pub laser: LaserConfig,
    pub costmap: CostmapConfig,
    pub emergency: EmergencyConfig,
    pub failsafe: FailsafeConfig,
    pub planner: crate::planner::config::PlannerConfig,
    pub prediction: crate::prediction::PredictionConfig,
    pub assistance: crate::assistance::AssistanceConfig,
    pub modes: crate::supervisor::ModesConfig,
    pub autonomy: crate::autonomy::AutonomyConfig,
    pub mapping: crate::mapping::MappingConfig,
    pub search: crate::search::SearchConfig,
}

impl Default for Config {
    fn default() -> Self {
        match Config::from_raw(&RawConfig::default()) {
            Ok(config) => config,
            Err(e) => panic!("the built-in defaults are invalid: {e}"),
        }
    }
}

impl Config {
    /// Checks every value of a raw configuration; the error names the first offending key.
    pub fn from_raw(raw: &RawConfig) -> Result<Self, ConfigError> {
        let r = &raw.robot;
        let footprint = Footprint::new(&r.footprint)?;
        let limits = Limits {
            max_forward_speed_mps: within(
                "robot.max_forward_speed_mps",
                r.max_forward_speed_mps,
                0.0,
                5.0,
                "in [0, 5] m/s",
            )?,
            max_reverse_speed_mps: within(
                "robot.max_reverse_speed_mps",
                r.max_reverse_speed_mps,
                0.0,
                5.0,
                "in [0, 5] m/s",
            )?,
            max_turn_rate_radps: within(
                "robot.max_turn_rate_radps",
                r.max_turn_rate_radps,
                0.0,
                10.0,
                "in [0, 10] rad/s",
            )?,
            accel_limit_mps2: positive("robot.accel_limit_mps2", r.accel_limit_mps2)?,
            angular_accel_limit_radps2: positive(
                "robot.angular_accel_limit_radps2",
                r.angular_accel_limit_radps2,
            )?,
        };
        let robot = RobotConfig {
            footprint,
            footprint_padding_m: within(
                "robot.footprint_padding_m",
                r.footprint_padding_m,
                0.0,
                1.0,
                "in [0, 1] m",
            )?,
            limits,
        };
        // reject a padding that the footprint type itself would refuse
        let padded = robot.footprint.padded(robot.footprint_padding_m)?;
        let inscribed_radius_m = robot.footprint.inscribed_radius_m();

        let control_rate_hz = within(
            "control.rate_hz",
            raw.control.rate_hz,
            1.0,
            1000.0,
            "in [1, 1000] Hz",
        )?;
        let joystick_dead_band = check(
            "joystick.dead_band",
            raw.joystick.dead_band,
            "in [0, 1)",
            (0.0..1.0).contains(&raw.joystick.dead_band),
        )?;

        let l = &raw.laser;
        let beams = l.beams as usize;
        if !(3..=100_000).contains(&beams) {
            return Err(ConfigError::OutOfRange {
                key: "laser.beams",
                value: l.beams as f64,
                rule: "in [3, 100000]",
            });
        }
        let mount = crate::geometry::Pose::new(l.mount[0], l.mount[1], l.mount[2]);
        if !mount.is_finite() {
            return Err(ConfigError::OutOfRange {
                key: "laser.mount",
                value: f64::NAN,
                rule: "three finite numbers",
            });
        }
        let laser = LaserConfig {
            beams,
            range_m: positive("laser.range_m", l.range_m)?,
            rate_hz: within("laser.rate_hz", l.rate_hz, 0.1, 1000.0, "in [0.1, 1000] Hz")?,
            field_of_view_rad: check(
                "laser.field_of_view_rad",
                l.field_of_view_rad,
                "in (0, 2π]",
                l.field_of_view_rad > 0.0 && l.field_of_view_rad <= std::f64::consts::TAU + 1e-9,
            )?,
            mount,
        };

        let c = &raw.costmap;
        let costmap = CostmapConfig {
            unknown_is_lethal: c.unknown_is_lethal,
            inflation_radius_m: non_negative("costmap.inflation_radius_m", c.inflation_radius_m)?,
            cost_scaling_factor: non_negative(
                "costmap.cost_scaling_factor",
                c.cost_scaling_factor,
            )?,
            obstacle_marking_range_m: positive(
                "costmap.obstacle_marking_range_m",
                c.obstacle_marking_range_m,
            )?,
            obstacle_clearing_range_m: positive(
                "costmap.obstacle_clearing_range_m",
                c.obstacle_clearing_range_m,
            )?,
            obstacle_decay_s: non_negative("costmap.obstacle_decay_s", c.obstacle_decay_s)?,
        };

        let e = &raw.emergency;
        let brake_decel_mps2 = positive("emergency.brake_decel_mps2", e.brake_decel_mps2)?;
        let brake_decel_radps2 = positive("emergency.brake_decel_radps2", e.brake_decel_radps2)?;
        // The layer assumes the chair can brake at these rates; the motors must allow them.
        check(
            "emergency.brake_decel_mps2",
            brake_decel_mps2,
            "≤ robot.accel_limit_mps2",
            brake_decel_mps2 <= limits.accel_limit_mps2,
        )?;
        check(
            "emergency.brake_decel_radps2",
            brake_decel_radps2,
            "≤ robot.angular_accel_limit_radps2",
            brake_decel_radps2 <= limits.angular_accel_limit_radps2,
        )?;
        let emergency = EmergencyConfig {
            enabled: e.enabled,
            brake_decel_mps2,
            brake_decel_radps2,
            gentle_decel_mps2: check(
                "emergency.gentle_decel_mps2",
                e.gentle_decel_mps2,
                "in (0, brake_decel_mps2]",
                e.gentle_decel_mps2 > 0.0 && e.gentle_decel_mps2 <= brake_decel_mps2,
            )?,
            gentle_decel_radps2: check(
                "emergency.gentle_decel_radps2",
                e.gentle_decel_radps2,
                "in (0, brake_decel_radps2]",
                e.gentle_decel_radps2 > 0.0 && e.gentle_decel_radps2 <= brake_decel_radps2,
            )?,
            min_horizon_s: within(
                "emergency.min_horizon_s",
                e.min_horizon_s,
                0.0,
                60.0,
                "in [0, 60] s",
            )?,
            pose_spacing_m: within(
                "emergency.pose_spacing_m",
                e.pose_spacing_m,
                0.001,
                0.5,
                "in [0.001, 0.5] m",
            )?,
            pose_spacing_rad: within(
                "emergency.pose_spacing_rad",
                e.pose_spacing_rad,
                0.001,
                0.5,
                "in [0.001, 0.5] rad",
            )?,
            episode_hold_s: within(
                "emergency.episode_hold_s",
                e.episode_hold_s,
                0.0,
                60.0,
                "in [0, 60] s",
            )?,
        };

        let f = &raw.failsafe;
        let laser_creep_after_s = positive("failsafe.laser_creep_after_s", f.laser_creep_after_s)?;
        let failsafe = FailsafeConfig {
            joystick_timeout_s: positive("failsafe.joystick_timeout_s", f.joystick_timeout_s)?,
            laser_creep_after_s,
            laser_stop_after_s: check(
                "failsafe.laser_stop_after_s",
                f.laser_stop_after_s,
                "> failsafe.laser_creep_after_s",
                f.laser_stop_after_s > laser_creep_after_s,
            )?,
            creep_speed_mps: non_negative("failsafe.creep_speed_mps", f.creep_speed_mps)?,
        };

        Ok(Self {
            robot,
            control_rate_hz,
            joystick_dead_band,
            laser,
            costmap,
            emergency,
            failsafe,
            planner: crate::planner::config::PlannerConfig {
                // the costmap inflates for the unpadded footprint (`LayeredCostmap::new`'s
                // callers), the emergency layer checks the padded one
                clearance: Some(crate::planner::config::Clearance {
                    required_m: padded.inscribed_radius_m(),
                    inscribed_radius_m,
                    cost_scaling_factor: costmap.cost_scaling_factor,
                }),
                ..crate::planner::config::PlannerConfig::from_raw(&raw.planner)?
            },
            prediction: crate::prediction::PredictionConfig::from_raw(&raw.prediction)?,
            assistance: crate::assistance::AssistanceConfig::from_raw(&raw.assistance)?,
            modes: crate::supervisor::ModesConfig::from_raw(&raw.modes)?,
            autonomy: crate::autonomy::AutonomyConfig::from_raw(&raw.autonomy)?,
            mapping: raw.mapping.validate()?,
            search: crate::search::SearchConfig::from_raw(&raw.search)?,
        })
    }

    /// The control tick, seconds.
    pub fn tick_s(&self) -> f64 {
        1.0 / self.control_rate_hz
    }

    /// The footprint grown by the configured padding (what the emergency layer checks).
    pub fn padded_footprint(&self) -> Footprint {
        match self.robot.footprint.padded(self.robot.footprint_padding_m) {
            Ok(f) => f,
            // `from_raw` already built this padded footprint once.
            Err(e) => panic!("validated padding rejected: {e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_spec() {
        let c = Config::default();
        assert!((c.tick_s() - 0.02).abs() < 1e-12);
        assert!((c.emergency.brake_decel_mps2 - 0.5).abs() < 1e-12);
        assert_eq!(c.laser.beams, 720);
    }

    #[test]
    fn out_of_range_value_names_its_key() {
        let mut raw = RawConfig::default();
        raw.emergency.gentle_decel_mps2 = 0.9;
        let err = Config::from_raw(&raw).unwrap_err();
        assert!(
            err.to_string().contains("emergency.gentle_decel_mps2"),
            "{err}"
        );

        let mut raw = RawConfig::default();
        raw.robot.max_forward_speed_mps = f64::NAN;
        assert!(matches!(
            Config::from_raw(&raw),
            Err(ConfigError::OutOfRange {
                key: "robot.max_forward_speed_mps",
                ..
            })
        ));

        let mut raw = RawConfig::default();
        raw.failsafe.laser_stop_after_s = 0.2;
        assert!(matches!(
            Config::from_raw(&raw),
            Err(ConfigError::OutOfRange {
                key: "failsafe.laser_stop_after_s",
                ..
            })
        ));
    }
}
