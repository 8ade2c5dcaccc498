//! `[search]` of `config/agent.toml`: the object detector and the search POMDP, raw then
//! validated (errors name the dotted key).

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, check, positive, within};

/// `[search]` as written. Omitted keys take the defaults below.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSearchConfig {
    /// the detector's field of view, centred on the chair's heading, rad (up to 2π)
    pub fov_rad: f64,
    /// the detector's range, m
    pub range_m: f64,
    /// probability that the detector reports the object when the object is in view
    pub p_detect: f64,
    /// probability that it reports an object when the object is not in view
    pub p_false_alarm: f64,
    /// the object is found when a detection leaves at least this belief within the view
    pub found_threshold: f64,
    /// … after this many detections in a row (one false alarm never stops the chair)
    pub confirmations: u32,
    /// detector observations per second (each one a Bayes update of the belief)
    pub rate_hz: f64,
    /// the POMDP's state lattice: one position per square of this side, m
    pub spacing_m: f64,
    /// the POMDP's headings per position
    pub orientations: u32,
    /// the belief is summed over squares of this side for the POMDP's rewards, m
    pub reward_cell_m: f64,
    /// discount of value per metre of travel cost (value iteration and the way there)
    pub discount_per_m: f64,
    /// a turn in place costs as much as this many metres per radian
    pub turn_cost_m_per_rad: f64,
    /// only states within this travel cost of the chair are valued, m
    pub horizon_m: f64,
    /// a next pose not reached within this time is given up (it loses its value), s
    pub pose_timeout_s: f64,
    /// a next pose the chair has come no nearer to by half a metre along its field for this
    /// long is given up, s (a chair boxed in by furniture tries elsewhere)
    pub progress_timeout_s: f64,
}

impl Default for RawSearchConfig {
    fn default() -> Self {
        Self {
            fov_rad: std::f64::consts::FRAC_PI_2,
            range_m: 4.0,
            p_detect: 0.9,
            p_false_alarm: 0.01,
            found_threshold: 0.95,
            confirmations: 2,
            rate_hz: 2.0,
            spacing_m: 0.5,
            orientations: 8,
            reward_cell_m: 0.25,
            discount_per_m: 0.9,
            turn_cost_m_per_rad: 1.0,
            horizon_m: 60.0,
            pose_timeout_s: 60.0,
            progress_timeout_s: 15.0,
        }
    }
}

/// Validated search settings; see [`RawSearchConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchConfig {
    pub detector: DetectorConfig,
    pub found_threshold: f64,
    pub confirmations: u32,
    pub rate_hz: f64,
    pub spacing_m: f64,
    pub orientations: usize,
    pub reward_cell_m: f64,
    pub discount_per_m: f64,
    pub turn_cost_m_per_rad: f64,
    pub horizon_m: f64,
    pub pose_timeout_s: f64,
    pub progress_timeout_s: f64,
}

/// The simulated sector detector (thesis §5.7's virtual detector).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorConfig {
    pub fov_rad: f64,
    pub range_m: f64,
    pub p_detect: f64,
    pub p_false_alarm: f64,
}

impl SearchConfig {
    pub fn from_raw(raw: &RawSearchConfig) -> Result<Self, ConfigError> {
        let detector = DetectorConfig {
            fov_rad: check(
                "search.fov_rad",
                raw.fov_rad,
                "in (0, 2π]",
                raw.fov_rad > 0.0 && raw.fov_rad <= std::f64::consts::TAU + 1e-9,
            )?,
            range_m: within("search.range_m", raw.range_m, 0.1, 50.0, "in [0.1, 50] m")?,
            p_detect: check(
                "search.p_detect",
                raw.p_detect,
                "in (0, 1]",
                raw.p_detect > 0.0 && raw.p_detect <= 1.0,
            )?,
            p_false_alarm: check(
                "search.p_false_alarm",
                raw.p_false_alarm,
                "in [0, 1) and below search.p_detect",
                (0.0..1.0).contains(&raw.p_false_alarm) && raw.p_false_alarm < raw.p_detect,
            )?,
        };
        let orientations = raw.orientations as usize;
        if !(1..=64).contains(&orientations) {
            return Err(ConfigError::OutOfRange {
                key: "search.orientations",
                value: f64::from(raw.orientations),
                rule: "in [1, 64]",
            });
        }
        Ok(Self {
            detector,
            found_threshold: check(
                "search.found_threshold",
                raw.found_threshold,
                "in (0, 1)",
                raw.found_threshold > 0.0 && raw.found_threshold < 1.0,
            )?,
            confirmations: if (1..=10).contains(&raw.confirmations) {
                raw.confirmations
            } else {
                return Err(ConfigError::OutOfRange {
                    key: "search.confirmations",
                    value: f64::from(raw.confirmations),
                    rule: "in [1, 10]",
                });
            },
            rate_hz: within(
                "search.rate_hz",
                raw.rate_hz,
                0.1,
                100.0,
                "in [0.1, 100] Hz",
            )?,
            spacing_m: within(
                "search.spacing_m",
                raw.spacing_m,
                0.01,
                5.0,
                "in [0.01, 5] m",
            )?,
            orientations,
            reward_cell_m: within(
                "search.reward_cell_m",
                raw.reward_cell_m,
                0.01,
                5.0,
                "in [0.01, 5] m",
            )?,
            discount_per_m: check(
                "search.discount_per_m",
                raw.discount_per_m,
                "in (0, 1)",
                raw.discount_per_m > 0.0 && raw.discount_per_m < 1.0,
            )?,
            turn_cost_m_per_rad: within(
                "search.turn_cost_m_per_rad",
                raw.turn_cost_m_per_rad,
                0.0,
                10.0,
                "in [0, 10] m/rad",
            )?,
            horizon_m: positive("search.horizon_m", raw.horizon_m)?,
            pose_timeout_s: positive("search.pose_timeout_s", raw.pose_timeout_s)?,
            progress_timeout_s: positive("search.progress_timeout_s", raw.progress_timeout_s)?,
        })
    }
}

impl Default for SearchConfig {
    fn default() -> Self {
        match Self::from_raw(&RawSearchConfig::default()) {
            Ok(c) => c,
            Err(e) => panic!("the built-in search defaults are invalid: {e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_key() {
        let raw = RawSearchConfig {
            p_false_alarm: 0.95,
            ..RawSearchConfig::default()
        };
        let e = SearchConfig::from_raw(&raw).unwrap_err().to_string();
        assert!(e.contains("search.p_false_alarm"), "{e}");
        let raw = RawSearchConfig {
            orientations: 0,
            ..RawSearchConfig::default()
        };
        let e = SearchConfig::from_raw(&raw).unwrap_err().to_string();
        assert!(e.contains("search.orientations"), "{e}");
        assert_eq!(SearchConfig::default().orientations, 8);
    }
}
