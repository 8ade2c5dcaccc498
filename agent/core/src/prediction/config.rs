//! Prediction settings (`[prediction]` in `config/agent.toml`), raw then validated.

use serde::{Deserialize, Serialize};

use super::huber::Huber;
use crate::config::{ConfigError, within};

/// One Huber term as written: `c`, `delta` and `k`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHuber {
    pub c: f64,
    pub delta: f64,
    pub k: f64,
}

/// `[prediction]` as written. Omitted keys take the SPEC §6 defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawPredictionConfig {
    /// translation term: cost rate `c` (1/s), bowl width `delta` (m), constant rate `k` (1/s)
    pub translation: RawHuber,
    /// rotation term: cost rate `c`, bowl width `delta` (rad), constant rate `k`
    pub rotation: RawHuber,
    /// weight `ν_rot` of the rotation term (translation has weight 1)
    pub rotation_weight: f64,
    /// prediction step `Δt`, s: how far ahead `T(x, D(u), Δt)` looks
    pub step_s: f64,
    /// half-life of the forgetting that pulls the log-belief back to the prior, s
    pub forgetting_half_life_s: f64,
    /// no reachable goal rises above this probability (when there are two or more)
    pub max_belief: f64,
    /// no reachable goal falls below this probability
    pub min_belief: f64,
}

impl Default for RawPredictionConfig {
    fn default() -> Self {
        Self {
            translation: RawHuber {
                c: 1.0,
                delta: 1.0,
                k: 0.2,
            },
            rotation: RawHuber {
                c: 0.5,
                delta: std::f64::consts::PI / 8.0,
                k: 0.05,
            },
            rotation_weight: 0.3,
            step_s: 0.1,
            forgetting_half_life_s: 5.0,
            max_belief: 0.99,
            min_belief: 1e-3,
        }
    }
}

/// Validated prediction settings; see [`RawPredictionConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionConfig {
    pub translation: Huber,
    pub rotation: Huber,
    pub rotation_weight: f64,
    pub step_s: f64,
    pub forgetting_half_life_s: f64,
    pub max_belief: f64,
    pub min_belief: f64,
}

impl Default for PredictionConfig {
    fn default() -> Self {
        match Self::from_raw(&RawPredictionConfig::default()) {
            Ok(c) => c,
            Err(e) => panic!("the built-in prediction defaults are invalid: {e}"),
        }
    }
}

impl PredictionConfig {
    /// Checks every value; the error names the first offending key.
    pub fn from_raw(raw: &RawPredictionConfig) -> Result<Self, ConfigError> {
        let huber = |h: &RawHuber, keys: [&'static str; 3]| -> Result<Huber, ConfigError> {
            Ok(Huber {
                c: within(keys[0], h.c, 0.0, 1e3, "in [0, 1000]")?,
                delta: within(keys[1], h.delta, 1e-6, 1e3, "in (0, 1000]")?,
                k: within(keys[2], h.k, 0.0, 1e3, "in [0, 1000]")?,
            })
        };
        let min_belief = within(
            "prediction.min_belief",
            raw.min_belief,
            0.0,
            0.1,
            "in [0, 0.1]",
        )?;
        Ok(Self {
            translation: huber(
                &raw.translation,
                [
                    "prediction.translation.c",
                    "prediction.translation.delta",
                    "prediction.translation.k",
                ],
            )?,
            rotation: huber(
                &raw.rotation,
                [
                    "prediction.rotation.c",
                    "prediction.rotation.delta",
                    "prediction.rotation.k",
                ],
            )?,
            rotation_weight: within(
                "prediction.rotation_weight",
                raw.rotation_weight,
                0.0,
                100.0,
                "in [0, 100]",
            )?,
            step_s: within(
                "prediction.step_s",
                raw.step_s,
                0.001,
                5.0,
                "in [0.001, 5] s",
            )?,
            forgetting_half_life_s: within(
                "prediction.forgetting_half_life_s",
                raw.forgetting_half_life_s,
                0.01,
                f64::MAX,
                "> 0.01 s",
            )?,
            max_belief: within(
                "prediction.max_belief",
                raw.max_belief,
                0.5,
                1.0,
                "in [0.5, 1]",
            )?,
            min_belief,
        })
    }
}
