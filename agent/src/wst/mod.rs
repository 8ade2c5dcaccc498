//! The Wheelchair Skills Test battery (SPEC §14, thesis §6.5 and Annex B): the ten task
//! scenarios of `config/scenarios/wst/` × modes × simulated users, each run recorded, scored
//! and measured, then a report in the shape of the thesis' Table 6.2 with plots.
//!
//! - [`users`]: the simulated user population, at rising tremor levels;
//! - [`score`]: pass (2) / pass with difficulty (1) / fail (0) from a run and its `[wst]` table;
//! - [`battery`]: the jobs, run on all cores, manual runs first (their α is each user's
//!   baseline for the entropy of the other modes);
//! - [`paired`]: the paired comparisons of two modes (same task, user and seed) and the
//!   issue's targets;
//! - [`report`]: `report.md` and `runs.csv`; [`plots`]: the PNG figures.
//!
//! `docs/wst.md` describes the tasks, the scoring and how to read the report.

pub mod battery;
pub mod paired;
pub mod plots;
pub mod report;
pub mod score;
pub mod users;

/// What a run of the battery is: a mode, and for manual mode whether the emergency layer ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Variant {
    Manual,
    Collaborative,
    Autonomous,
    /// manual mode with `[config.emergency] enabled = false`: what the layer prevents
    ManualEmergencyOff,
}

impl Variant {
    pub fn as_str(self) -> &'static str {
        match self {
            Variant::Manual => "manual",
            Variant::Collaborative => "collaborative",
            Variant::Autonomous => "autonomous",
            Variant::ManualEmergencyOff => "manual_emergency_off",
        }
    }

    /// A mode named on the command line (`manual`, `collaborative`, `autonomous`,
    /// `manual_emergency_off`).
    pub fn parse(name: &str) -> Result<Self, String> {
        match name.trim() {
            "manual" => Ok(Variant::Manual),
            "collaborative" => Ok(Variant::Collaborative),
            "autonomous" => Ok(Variant::Autonomous),
            "manual_emergency_off" => Ok(Variant::ManualEmergencyOff),
            other => Err(format!(
                "unknown mode `{other}` (manual, collaborative, autonomous, manual_emergency_off)"
            )),
        }
    }
}
