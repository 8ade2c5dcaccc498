//! Planner settings in two steps (STYLE 10): [`RawPlannerConfig`] as written under
//! `[planner]` in `config/agent.toml`, and [`PlannerConfig::from_raw`], which checks each value
//! once and names the offending key.

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, within};

/// `[planner]` as written. Omitted keys take the defaults below.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawPlannerConfig {
    /// weight of the costmap cost in the step cost `length × (1 + w_cost · cost/252)`;
    /// default 1.0: a step through the most inflated cell (252) costs twice a free one
    pub w_cost: f64,
    /// whether unknown cells (cost 255) may be entered; default true (SPEC §5). With the
    /// costmap's default `unknown_is_lethal = true` no 255 cells reach the planner anyway.
    pub unknown_is_passable: bool,
    /// cost per metre of entering an unknown cell, as a multiple of a free cell's; default 3.0,
    /// dearer than any known passable cell with the default `w_cost` (at most 2.0)
    pub unknown_factor: f64,
    /// spacing of the targets along the path, metres; default 0.9 (the thesis' §6.4.6)
    pub target_spacing_m: f64,
    /// how far ahead along the path the prediction's look-ahead target lies, metres;
    /// default 0.9 (SPEC §6)
    pub lookahead_m: f64,
    /// whether grid paths are shortened by cost-aware line-of-sight smoothing; default true
    pub smooth_paths: bool,
    /// when only the costmap changed (people moving, a door), the fields are repaired
    /// incrementally after each scan that changed it, but at most this often, s; default 0.0:
    /// every such scan, so the fields follow the laser (the costmap changes only with a scan).
    /// Goal and config changes are planned at once.
    pub replan_period_s: f64,
}

impl Default for RawPlannerConfig {
    fn default() -> Self {
        Self {
            w_cost: 1.0,
            unknown_is_passable: true,
            unknown_factor: 3.0,
            target_spacing_m: 0.9,
            lookahead_m: 0.9,
            smooth_paths: true,
            replan_period_s: 0.0,
        }
    }
}

/// Validated planner settings; see [`RawPlannerConfig`] for the meaning and default of each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    pub w_cost: f64,
    /// cost multiplier of unknown cells, `None` when they are impassable
    pub unknown_factor: Option<f64>,
    pub target_spacing_m: f64,
    pub lookahead_m: f64,
    pub smooth_paths: bool,
    pub replan_period_s: f64,
    /// the clearance the chair's axle needs, read from the costmap's costs; `None` (only the
    /// inscribed band is impassable) unless set from the robot and costmap configuration
    /// ([`crate::config::Config`] sets it)
    pub clearance: Option<Clearance>,
}

/// How near an obstacle the planner lets the chair's axle go, where the costmap inflates for
/// the unpadded footprint but the emergency layer checks the padded one: the planner holds
/// impassable every cell within the padded footprint's inscribed radius of an obstacle, so it
/// does not route the chair through a gap the emergency layer will not let it pass. The
/// costmap keeps Nav2's meaning (253 inside the unpadded inscribed radius); the distance is
/// read back from the inflated cost, `252·exp(−k (d − r_ins))`, which falls with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// the padded footprint's inscribed radius, m
    pub required_m: f64,
    /// the costmap's inscribed radius `r_ins` (the unpadded footprint's), m
    pub inscribed_radius_m: f64,
    /// the costmap's decay `k`, 1/m
    pub cost_scaling_factor: f64,
}

impl Clearance {
    /// The highest cost the planner passes on a grid of `resolution_m`: that of a cell half a
    /// cell farther than `required_m` from the nearest lethal cell's centre. The costmap
    /// measures between cell centres, while the emergency layer holds a lethal cell solid to
    /// its edges, half a cell nearer; so in a straight gap the planner passes what the padded
    /// footprint passes. 252 (only the inscribed band impassable) when that distance is inside
    /// the inscribed radius or `k` is 0 (every inflated cell then costs 252). Costs are 0
    /// beyond the inflation radius, so a clearance beyond it (a padding near the radius) is
    /// held only out to the radius.
    pub fn max_passable_cost(&self, resolution_m: f64) -> u8 {
        let half_cell_m = if resolution_m.is_finite() && resolution_m > 0.0 {
            resolution_m / 2.0
        } else {
            0.0
        };
        let distance_m = self.required_m + half_cell_m;
        let beyond_m = distance_m - self.inscribed_radius_m;
        let decays = self.cost_scaling_factor > 0.0;
        if beyond_m.is_nan() || beyond_m <= 0.0 || !decays {
            return crate::costmap::MAX_INFLATED;
        }
        // the inflation layer's own cost at that distance
        crate::costmap::inflation::decayed_cost(
            distance_m,
            self.inscribed_radius_m,
            self.cost_scaling_factor,
        )
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        match Self::from_raw(&RawPlannerConfig::default()) {
            Ok(config) => config,
            Err(e) => panic!("the built-in planner defaults are invalid: {e}"),
        }
    }
}

impl PlannerConfig {
    /// Checks every value; the error names the first offending key (`planner.…`).
    pub fn from_raw(raw: &RawPlannerConfig) -> Result<Self, ConfigError> {
        let w_cost = within("planner.w_cost", raw.w_cost, 0.0, 100.0, "in [0, 100]")?;
        let unknown_factor = within(
            "planner.unknown_factor",
            raw.unknown_factor,
            1.0,
            1000.0,
            "in [1, 1000]",
        )?;
        Ok(Self {
            w_cost,
            unknown_factor: raw.unknown_is_passable.then_some(unknown_factor),
            target_spacing_m: within(
                "planner.target_spacing_m",
                raw.target_spacing_m,
                0.05,
                10.0,
                "in [0.05, 10] m",
            )?,
            lookahead_m: within(
                "planner.lookahead_m",
                raw.lookahead_m,
                0.05,
                10.0,
                "in [0.05, 10] m",
            )?,
            smooth_paths: raw.smooth_paths,
            replan_period_s: within(
                "planner.replan_period_s",
                raw.replan_period_s,
                0.0,
                60.0,
                "in [0, 60] s",
            )?,
            clearance: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        let c = PlannerConfig::default();
        assert!((c.w_cost - 1.0).abs() < 1e-12);
        assert_eq!(c.unknown_factor, Some(3.0));
        assert!((c.target_spacing_m - 0.9).abs() < 1e-12);
        assert_eq!(c.replan_period_s, 0.0, "the fields follow every scan");
    }

    #[test]
    fn out_of_range_value_names_its_key() {
        let raw = RawPlannerConfig {
            w_cost: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            PlannerConfig::from_raw(&raw),
            Err(ConfigError::OutOfRange {
                key: "planner.w_cost",
                ..
            })
        ));
        let raw = RawPlannerConfig {
            target_spacing_m: f64::NAN,
            ..Default::default()
        };
        let err = PlannerConfig::from_raw(&raw).err().map(|e| e.to_string());
        assert!(
            err.as_deref()
                .is_some_and(|e| e.contains("planner.target_spacing_m")),
            "{err:?}"
        );
        let raw = RawPlannerConfig {
            unknown_factor: 0.5,
            ..Default::default()
        };
        assert!(matches!(
            PlannerConfig::from_raw(&raw),
            Err(ConfigError::OutOfRange {
                key: "planner.unknown_factor",
                ..
            })
        ));
    }

    #[test]
    fn unknown_cells_can_be_made_impassable() {
        let raw = RawPlannerConfig {
            unknown_is_passable: false,
            ..Default::default()
        };
        assert_eq!(
            PlannerConfig::from_raw(&raw).map(|c| c.unknown_factor),
            Ok(None)
        );
    }
}
