//! Settings of the online mapper: the log-odds grid ([`super::log_odds`]) and the scan matcher
//! ([`super::matcher`]). Validated once ([`MappingConfig::validate`]); errors name the dotted
//! key under `mapping.`.

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, check, positive, within};

/// The mapper's settings. Defaults: OctoMap's sensor model (hit 0.7, miss 0.4, clamping
/// 0.12–0.97), a 5 cm grid, and a matcher window that covers the odometry error of one scan
/// period at `[chair] odometry_drift`'s rates several times over.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MappingConfig {
    /// cell edge of the built map, m
    pub resolution_m: f64,
    /// probability of occupancy a return gives the cell it ended in (> 0.5)
    pub hit_probability: f64,
    /// probability a beam passing through a cell gives it (< 0.5)
    pub miss_probability: f64,
    /// log-odds are clamped to these probabilities
    pub clamp_min_probability: f64,
    pub clamp_max_probability: f64,
    /// a cell at least this likely reads as occupied in the occupancy grid (≥ 0.5)
    pub occupied_probability: f64,
    /// a cell at most this likely reads as free (≤ 0.5); in between, unknown
    pub free_probability: f64,
    /// when the grid grows, it grows this much beyond what the scan needs, m
    pub growth_margin_m: f64,
    /// whether scans are matched to the map before they are inserted (off: odometry is
    /// trusted as it is)
    pub match_scans: bool,
    /// half-width of the matcher's search window in x and y, m
    pub search_xy_m: f64,
    /// half-width of the matcher's search window in heading, rad
    pub search_theta_rad: f64,
    /// the standard deviation of the Gaussian that smooths the matcher's likelihood grid, m
    pub likelihood_sigma_m: f64,
    /// a match is used only when at least this share of the scan's returns land on the map's
    /// walls (mean likelihood, 0–1); otherwise the odometry pose is kept
    pub min_match_score: f64,
    /// scans inserted from odometry alone before matching starts (the map needs walls first)
    pub warmup_scans: u32,
}

impl Default for MappingConfig {
    fn default() -> Self {
        Self {
            resolution_m: 0.05,
            hit_probability: 0.7,
            miss_probability: 0.4,
            clamp_min_probability: 0.12,
            clamp_max_probability: 0.97,
            occupied_probability: 0.65,
            free_probability: 0.35,
            growth_margin_m: 4.0,
            match_scans: true,
            search_xy_m: 0.2,
            search_theta_rad: 0.1,
            likelihood_sigma_m: 0.05,
            min_match_score: 0.3,
            warmup_scans: 3,
        }
    }
}

impl MappingConfig {
    /// Checks every value; the error names the key as `mapping.<key>`.
    pub fn validate(self) -> Result<Self, ConfigError> {
        within(
            "mapping.resolution_m",
            self.resolution_m,
            0.005,
            1.0,
            "in [0.005, 1] m",
        )?;
        let p =
            |key, v: f64, lo: f64, hi: f64, rule| check(key, v, rule, v > lo && v < hi).map(drop);
        p(
            "mapping.hit_probability",
            self.hit_probability,
            0.5,
            1.0,
            "in (0.5, 1)",
        )?;
        p(
            "mapping.miss_probability",
            self.miss_probability,
            0.0,
            0.5,
            "in (0, 0.5)",
        )?;
        p(
            "mapping.clamp_min_probability",
            self.clamp_min_probability,
            0.0,
            self.miss_probability.min(0.5),
            "in (0, miss_probability)",
        )?;
        p(
            "mapping.clamp_max_probability",
            self.clamp_max_probability,
            self.hit_probability.max(0.5),
            1.0,
            "in (hit_probability, 1)",
        )?;
        within(
            "mapping.occupied_probability",
            self.occupied_probability,
            0.5,
            self.clamp_max_probability,
            "in [0.5, clamp_max_probability]",
        )?;
        within(
            "mapping.free_probability",
            self.free_probability,
            self.clamp_min_probability,
            0.5,
            "in [clamp_min_probability, 0.5]",
        )?;
        within(
            "mapping.growth_margin_m",
            self.growth_margin_m,
            0.0,
            100.0,
            "in [0, 100] m",
        )?;
        within(
            "mapping.search_xy_m",
            self.search_xy_m,
            0.0,
            2.0,
            "in [0, 2] m",
        )?;
        within(
            "mapping.search_theta_rad",
            self.search_theta_rad,
            0.0,
            1.0,
            "in [0, 1] rad",
        )?;
        positive("mapping.likelihood_sigma_m", self.likelihood_sigma_m)?;
        within(
            "mapping.min_match_score",
            self.min_match_score,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_name_their_key() {
        assert_eq!(
            MappingConfig::default().validate(),
            Ok(MappingConfig::default())
        );
        let bad = MappingConfig {
            hit_probability: 0.4,
            ..MappingConfig::default()
        };
        let e = bad.validate().expect_err("refused").to_string();
        assert!(
            e.contains("mapping.hit_probability") && e.contains("0.4"),
            "{e}"
        );
        let bad = MappingConfig {
            resolution_m: f64::NAN,
            ..MappingConfig::default()
        };
        let e = bad.validate().expect_err("refused").to_string();
        assert!(e.contains("mapping.resolution_m"), "{e}");
        let bad = MappingConfig {
            free_probability: 0.6,
            ..MappingConfig::default()
        };
        let e = bad.validate().expect_err("refused").to_string();
        assert!(e.contains("mapping.free_probability"), "{e}");
    }
}
