//! Autonomous driving settings (`[autonomy]` in `config/agent.toml`), raw then validated.

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, check, within};

/// `[autonomy]` as written. Omitted keys take the defaults below.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAutonomyConfig {
    /// top speed of autonomous driving, m/s (never above the robot's forward limit)
    pub max_speed_mps: f64,
    /// the look-ahead distance is the speed times this, s …
    pub lookahead_time_s: f64,
    /// … but at least this, m …
    pub min_lookahead_m: f64,
    /// … and at most this, m
    pub max_lookahead_m: f64,
    /// a look-ahead point more than this off the nose is first turned to in place, rad
    pub rotate_to_heading_rad: f64,
    /// turning in place at most this fast, rad/s
    pub rotate_speed_radps: f64,
    /// on arcs tighter than this radius the speed falls in proportion, m
    pub min_turning_radius_m: f64,
    /// with the padded footprint's edge closer than this to an obstacle (a lethal cell,
    /// [`crate::costmap::footprint_cost::footprint_clearance_m`]) the speed falls in
    /// proportion, m
    pub slow_near_obstacle_m: f64,
    /// curvature and obstacles never slow the chair below this, m/s
    pub min_regulated_speed_mps: f64,
    /// within this distance of the goal the speed falls in proportion to the distance, m …
    pub approach_distance_m: f64,
    /// … down to this, m/s
    pub min_approach_speed_mps: f64,
    /// within this distance the chair drives straight at the goal's position, m
    pub final_approach_m: f64,
    /// the goal is reached within this distance …, m
    pub arrival_position_m: f64,
    /// … and this heading error, rad
    pub arrival_heading_rad: f64,
    /// whether the chair may drive a leg in reverse when the goal lies behind
    pub allow_reverse: bool,
    /// a leg longer than this is never driven in reverse, m
    pub max_reverse_m: f64,
    /// docking: a goal whose padded footprint is closer to an obstacle than the inflation
    /// radius is approached straight along its heading over this distance, m …
    pub docking_distance_m: f64,
    /// … at most this fast, m/s
    pub docking_speed_mps: f64,
    /// … and counts as docked when the footprint's padding touches the obstacle this close to
    /// the goal, m
    pub docking_contact_m: f64,
}

impl Default for RawAutonomyConfig {
    fn default() -> Self {
        Self {
            max_speed_mps: 0.9,
            lookahead_time_s: 1.5,
            min_lookahead_m: 0.4,
            max_lookahead_m: 1.0,
            rotate_to_heading_rad: std::f64::consts::FRAC_PI_4,
            rotate_speed_radps: 0.6,
            min_turning_radius_m: 0.9,
            slow_near_obstacle_m: 0.3,
            min_regulated_speed_mps: 0.25,
            approach_distance_m: 1.0,
            min_approach_speed_mps: 0.05,
            final_approach_m: 0.5,
            arrival_position_m: 0.1,
            arrival_heading_rad: 0.1,
            allow_reverse: true,
            max_reverse_m: 10.0,
            docking_distance_m: 1.0,
            docking_speed_mps: 0.15,
            docking_contact_m: 0.15,
        }
    }
}

/// Validated autonomous driving settings; see [`RawAutonomyConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutonomyConfig {
    pub max_speed_mps: f64,
    pub lookahead_time_s: f64,
    pub min_lookahead_m: f64,
    pub max_lookahead_m: f64,
    pub rotate_to_heading_rad: f64,
    pub rotate_speed_radps: f64,
    pub min_turning_radius_m: f64,
    pub slow_near_obstacle_m: f64,
    pub min_regulated_speed_mps: f64,
    pub approach_distance_m: f64,
    pub min_approach_speed_mps: f64,
    pub final_approach_m: f64,
    pub arrival_position_m: f64,
    pub arrival_heading_rad: f64,
    pub allow_reverse: bool,
    pub max_reverse_m: f64,
    pub docking_distance_m: f64,
    pub docking_speed_mps: f64,
    pub docking_contact_m: f64,
}

impl Default for AutonomyConfig {
    fn default() -> Self {
        match Self::from_raw(&RawAutonomyConfig::default()) {
            Ok(c) => c,
            Err(e) => panic!("the built-in autonomy defaults are invalid: {e}"),
        }
    }
}

impl AutonomyConfig {
    /// Checks every value; the error names the first offending key.
    pub fn from_raw(raw: &RawAutonomyConfig) -> Result<Self, ConfigError> {
        let speed = |key, v| within(key, v, 0.0, 5.0, "in [0, 5] m/s");
        let metres = |key, v| within(key, v, 0.0, 100.0, "in [0, 100] m");
        let min_lookahead_m = within(
            "autonomy.min_lookahead_m",
            raw.min_lookahead_m,
            0.05,
            10.0,
            "in [0.05, 10] m",
        )?;
        Ok(Self {
            max_speed_mps: speed("autonomy.max_speed_mps", raw.max_speed_mps)?,
            lookahead_time_s: within(
                "autonomy.lookahead_time_s",
                raw.lookahead_time_s,
                0.0,
                10.0,
                "in [0, 10] s",
            )?,
            min_lookahead_m,
            max_lookahead_m: check(
                "autonomy.max_lookahead_m",
                raw.max_lookahead_m,
                "≥ autonomy.min_lookahead_m and ≤ 10 m",
                raw.max_lookahead_m >= min_lookahead_m && raw.max_lookahead_m <= 10.0,
            )?,
            rotate_to_heading_rad: within(
                "autonomy.rotate_to_heading_rad",
                raw.rotate_to_heading_rad,
                0.05,
                std::f64::consts::PI,
                "in [0.05, π] rad",
            )?,
            rotate_speed_radps: within(
                "autonomy.rotate_speed_radps",
                raw.rotate_speed_radps,
                0.05,
                10.0,
                "in [0.05, 10] rad/s",
            )?,
            min_turning_radius_m: metres(
                "autonomy.min_turning_radius_m",
                raw.min_turning_radius_m,
            )?,
            slow_near_obstacle_m: metres(
                "autonomy.slow_near_obstacle_m",
                raw.slow_near_obstacle_m,
            )?,
            min_regulated_speed_mps: speed(
                "autonomy.min_regulated_speed_mps",
                raw.min_regulated_speed_mps,
            )?,
            approach_distance_m: metres("autonomy.approach_distance_m", raw.approach_distance_m)?,
            min_approach_speed_mps: within(
                "autonomy.min_approach_speed_mps",
                raw.min_approach_speed_mps,
                0.01,
                5.0,
                "in [0.01, 5] m/s",
            )?,
            final_approach_m: within(
                "autonomy.final_approach_m",
                raw.final_approach_m,
                0.05,
                10.0,
                "in [0.05, 10] m",
            )?,
            arrival_position_m: within(
                "autonomy.arrival_position_m",
                raw.arrival_position_m,
                0.01,
                2.0,
                "in [0.01, 2] m",
            )?,
            arrival_heading_rad: within(
                "autonomy.arrival_heading_rad",
                raw.arrival_heading_rad,
                0.01,
                std::f64::consts::PI,
                "in [0.01, π] rad",
            )?,
            allow_reverse: raw.allow_reverse,
            max_reverse_m: metres("autonomy.max_reverse_m", raw.max_reverse_m)?,
            docking_distance_m: metres("autonomy.docking_distance_m", raw.docking_distance_m)?,
            docking_speed_mps: within(
                "autonomy.docking_speed_mps",
                raw.docking_speed_mps,
                0.01,
                1.0,
                "in [0.01, 1] m/s",
            )?,
            docking_contact_m: metres("autonomy.docking_contact_m", raw.docking_contact_m)?,
        })
    }
}
