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
    /// arbitration (`docs/arbitration.md`): for a steady user the authority is 0 up to this
    /// largest belief …
    pub authority_low_steady: f64,
    /// … and full from this one
    pub authority_high_steady: f64,
    /// the same two for a shaking user (unsteadiness 1); in between, interpolated
    pub authority_low_unsteady: f64,
    pub authority_high_unsteady: f64,
    /// RMS of the stick's 10 Hz prediction error at or below which the user is steady
    pub steady_error: f64,
    /// … and at or above which the user is fully unsteady
    pub unsteady_error: f64,
    /// how long the unsteadiness estimate averages over, s
    pub steadiness_window_s: f64,
    /// a user turning at least this share of full turn keeps the sign of the turn
    pub hard_turn: f64,
    /// added to the cost of a candidate the emergency layer would stop
    pub stop_penalty: f64,
    /// added per unit of speed share the emergency layer would take from a candidate
    pub slow_penalty: f64,
    /// at most this many candidates are checked against the emergency layer per tick
    pub feasibility_checks: u32,
    /// a user pushing while the chair cannot move for this long gets an escape manoeuvre, s
    pub escape_after_s: f64,
    /// the speed of backing off in an escape, m/s
    pub escape_speed_mps: f64,
    /// the turn rate of an escape (turning in place or while backing off), rad/s
    pub escape_turn_radps: f64,
    /// escape manoeuvres are compared by where they take the chair after this long, s
    pub escape_horizon_s: f64,
    /// an escape goes on for at least this long, s …
    pub escape_min_s: f64,
    /// … and at most this long before it is chosen again, s
    pub escape_max_s: f64,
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
            authority_low_steady: 0.7,
            authority_high_steady: 0.95,
            authority_low_unsteady: 0.4,
            authority_high_unsteady: 0.8,
            steady_error: 0.03,
            unsteady_error: 0.25,
            steadiness_window_s: 2.0,
            hard_turn: 0.5,
            stop_penalty: 1.0,
            slow_penalty: 0.05,
            feasibility_checks: 12,
            escape_after_s: 0.4,
            escape_speed_mps: 0.2,
            escape_turn_radps: 0.5,
            escape_horizon_s: 1.0,
            escape_min_s: 0.8,
            escape_max_s: 3.0,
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
    pub authority_low_steady: f64,
    pub authority_high_steady: f64,
    pub authority_low_unsteady: f64,
    pub authority_high_unsteady: f64,
    pub steady_error: f64,
    pub unsteady_error: f64,
    pub steadiness_window_s: f64,
    pub hard_turn: f64,
    pub stop_penalty: f64,
    pub slow_penalty: f64,
    pub feasibility_checks: usize,
    pub escape_after_s: f64,
    pub escape_speed_mps: f64,
    pub escape_turn_radps: f64,
    pub escape_horizon_s: f64,
    pub escape_min_s: f64,
    pub escape_max_s: f64,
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
        let unit = |key: &'static str, value: f64| within(key, value, 0.0, 1.0, "in [0, 1]");
        // a ramp's high end lies above its low end
        let above = |key: &'static str, value: f64, low: f64| {
            crate::config::check(key, value, "in (low end, 1]", value > low && value <= 1.0)
        };
        let authority_low_steady =
            unit("assistance.authority_low_steady", raw.authority_low_steady)?;
        let authority_low_unsteady = unit(
            "assistance.authority_low_unsteady",
            raw.authority_low_unsteady,
        )?;
        let steady_error = within(
            "assistance.steady_error",
            raw.steady_error,
            0.0,
            2.0,
            "in [0, 2]",
        )?;
        let escape_min_s = within(
            "assistance.escape_min_s",
            raw.escape_min_s,
            0.0,
            10.0,
            "in [0, 10] s",
        )?;
        let checks = raw.feasibility_checks;
        if !(1..=1000).contains(&checks) {
            return Err(ConfigError::OutOfRange {
                key: "assistance.feasibility_checks",
                value: f64::from(checks),
                rule: "in [1, 1000]",
            });
        }
        Ok(Self {
            authority_low_steady,
            authority_high_steady: above(
                "assistance.authority_high_steady",
                raw.authority_high_steady,
                authority_low_steady,
            )?,
            authority_low_unsteady,
            authority_high_unsteady: above(
                "assistance.authority_high_unsteady",
                raw.authority_high_unsteady,
                authority_low_unsteady,
            )?,
            steady_error,
            unsteady_error: crate::config::check(
                "assistance.unsteady_error",
                raw.unsteady_error,
                "> assistance.steady_error and ≤ 2",
                raw.unsteady_error > steady_error && raw.unsteady_error <= 2.0,
            )?,
            steadiness_window_s: within(
                "assistance.steadiness_window_s",
                raw.steadiness_window_s,
                0.1,
                60.0,
                "in [0.1, 60] s",
            )?,
            hard_turn: unit("assistance.hard_turn", raw.hard_turn)?,
            stop_penalty: within(
                "assistance.stop_penalty",
                raw.stop_penalty,
                0.0,
                1e6,
                "in [0, 1e6]",
            )?,
            slow_penalty: within(
                "assistance.slow_penalty",
                raw.slow_penalty,
                0.0,
                1e6,
                "in [0, 1e6]",
            )?,
            feasibility_checks: checks as usize,
            escape_after_s: within(
                "assistance.escape_after_s",
                raw.escape_after_s,
                0.0,
                60.0,
                "in [0, 60] s",
            )?,
            escape_speed_mps: within(
                "assistance.escape_speed_mps",
                raw.escape_speed_mps,
                0.0,
                5.0,
                "in [0, 5] m/s",
            )?,
            escape_turn_radps: within(
                "assistance.escape_turn_radps",
                raw.escape_turn_radps,
                0.0,
                10.0,
                "in [0, 10] rad/s",
            )?,
            escape_horizon_s: within(
                "assistance.escape_horizon_s",
                raw.escape_horizon_s,
                0.05,
                10.0,
                "in [0.05, 10] s",
            )?,
            escape_min_s,
            escape_max_s: crate::config::check(
                "assistance.escape_max_s",
                raw.escape_max_s,
                "≥ assistance.escape_min_s and ≤ 60 s",
                raw.escape_max_s >= escape_min_s && raw.escape_max_s <= 60.0,
            )?,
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
