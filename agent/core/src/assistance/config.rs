//! Assistance settings (`[assistance]` in `config/agent.toml`), raw then validated.

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, within};

/// `[assistance]` as written. Omitted keys take the defaults below.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAssistanceConfig {
    /// weight `λ_v` of `(v_user − v)²` in the robot cost, s²/m²: how firmly the chair keeps the
    /// user's speed
    pub lambda_v: f64,
    /// weight `λ_ω` of `(ω_user − ω)²`, s²/rad²: how firmly the chair keeps the user's turn rate
    pub lambda_w: f64,
    /// weight `μ` of the clearance term `footprint_cost(T(x, a, t_c))/252`
    pub clearance_weight: f64,
    /// `t_c`: how far ahead the clearance term looks, s
    pub clearance_horizon_s: f64,
    /// the clearance weight is multiplied by `1 + this` on the tick after the emergency layer
    /// intervened, so assistance steers away instead of stalling in front of the obstacle
    pub intervention_boost: f64,
    /// candidates per axis of the dynamic window (at least 11, odd)
    pub candidates_per_axis: u32,
    /// how close the chair must come to a goal to count as reached, m
    pub reached_position_m: f64,
    /// and how well aligned, rad
    pub reached_heading_rad: f64,
    /// a closest approach within this distance also counts as reached, m
    pub closest_approach_m: f64,
    /// a reached goal takes part again once the chair is this far from it, m
    pub rearm_distance_m: f64,
}

impl Default for RawAssistanceConfig {
    fn default() -> Self {
        Self {
            lambda_v: 0.5,
            lambda_w: 0.01,
            clearance_weight: 0.05,
            clearance_horizon_s: 1.0,
            intervention_boost: 2.0,
            candidates_per_axis: 11,
            reached_position_m: 0.3,
            reached_heading_rad: 0.3,
            closest_approach_m: 0.5,
            rearm_distance_m: 1.0,
        }
    }
}

/// Validated assistance settings; see [`RawAssistanceConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssistanceConfig {
    pub lambda_v: f64,
    pub lambda_w: f64,
    pub clearance_weight: f64,
    pub clearance_horizon_s: f64,
    pub intervention_boost: f64,
    pub candidates_per_axis: usize,
    pub reached_position_m: f64,
    pub reached_heading_rad: f64,
    pub closest_approach_m: f64,
    pub rearm_distance_m: f64,
}

impl Default for AssistanceConfig {
    fn default() -> Self {
        match Self::from_raw(&RawAssistanceConfig::default()) {
            Ok(c) => c,
            Err(e) => panic!("the built-in assistance defaults are invalid: {e}"),
        }
    }
}

impl AssistanceConfig {
    /// Checks every value; the error names the first offending key.
    pub fn from_raw(raw: &RawAssistanceConfig) -> Result<Self, ConfigError> {
        let n = raw.candidates_per_axis;
        if !(11..=101).contains(&n) || n.is_multiple_of(2) {
            return Err(ConfigError::OutOfRange {
                key: "assistance.candidates_per_axis",
                value: f64::from(n),
                rule: "odd and in [11, 101]",
            });
        }
        let closest_approach_m = within(
            "assistance.closest_approach_m",
            raw.closest_approach_m,
            0.0,
            10.0,
            "in [0, 10] m",
        )?;
        Ok(Self {
            lambda_v: within("assistance.lambda_v", raw.lambda_v, 0.0, 1e6, "in [0, 1e6]")?,
            lambda_w: within("assistance.lambda_w", raw.lambda_w, 0.0, 1e6, "in [0, 1e6]")?,
            clearance_weight: within(
                "assistance.clearance_weight",
                raw.clearance_weight,
                0.0,
                1e6,
                "in [0, 1e6]",
            )?,
            clearance_horizon_s: within(
                "assistance.clearance_horizon_s",
                raw.clearance_horizon_s,
                0.0,
                10.0,
                "in [0, 10] s",
            )?,
            intervention_boost: within(
                "assistance.intervention_boost",
                raw.intervention_boost,
                0.0,
                1e3,
                "in [0, 1000]",
            )?,
            candidates_per_axis: n as usize,
            reached_position_m: within(
                "assistance.reached_position_m",
                raw.reached_position_m,
                0.01,
                10.0,
                "in [0.01, 10] m",
            )?,
            reached_heading_rad: within(
                "assistance.reached_heading_rad",
                raw.reached_heading_rad,
                0.01,
                std::f64::consts::PI,
                "in [0.01, π] rad",
            )?,
            closest_approach_m,
            rearm_distance_m: crate::config::check(
                "assistance.rearm_distance_m",
                raw.rearm_distance_m,
                "≥ assistance.closest_approach_m",
                raw.rearm_distance_m >= closest_approach_m,
            )?,
        })
    }
}
