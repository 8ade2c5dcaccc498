//! Paired comparisons of two modes (SPEC §14 revision 2, issue 10): a **pair** is the run of
//! one task by one user with one seed in each mode — same scenario seed, so the same tremor
//! noise, inattention periods and change of mind — and each measure is compared on the paired
//! differences, with a Student-t 95 % interval ([`wheelchair_core::metrics::paired`]).
//! Pairs are grouped overall and by tremor level.
//!
//! The targets are the issue's, for collaborative (`b`) against manual (`a`) at every tremor
//! level: WST score not lower, time ratio at least 10 % higher (relative), hard stops at most
//! a third of manual's, inputs per minute lower, no collision. A target is judged on the point
//! estimate; the interval says how sure that is.

use std::collections::BTreeMap;

use wheelchair_core::metrics::paired::{
    PairedDifference, RelativeDifference, difference, relative_difference,
};

use super::Variant;
use super::battery::{Battery, RunResult};

/// The least relative gain in time ratio the issue asks of collaborative mode.
pub const TIME_RATIO_GAIN: f64 = 0.10;
/// Collaborative hard stops per run at most this share of manual's.
pub const HARD_STOP_SHARE: f64 = 1.0 / 3.0;

/// What is compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Measure {
    Score,
    TimeRatio,
    HardStops,
    InputsPerMin,
    Collisions,
    Fights,
    Stalls,
}

impl Measure {
    pub const ALL: [Measure; 7] = [
        Measure::Score,
        Measure::TimeRatio,
        Measure::HardStops,
        Measure::InputsPerMin,
        Measure::Collisions,
        Measure::Fights,
        Measure::Stalls,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Measure::Score => "WST score (0–2)",
            Measure::TimeRatio => "time ratio",
            Measure::HardStops => "hard stops per run",
            Measure::InputsPerMin => "inputs per minute",
            Measure::Collisions => "collisions per run",
            Measure::Fights => "fights per run",
            Measure::Stalls => "stalls per run",
        }
    }

    /// The run's value; `None` where the run has none (a time ratio without an optimum).
    pub fn of(self, r: &RunResult) -> Option<f64> {
        let m = &r.metrics;
        Some(match self {
            Measure::Score => f64::from(r.score),
            Measure::TimeRatio => m.time_ratio?,
            Measure::HardStops => m.hard_stops as f64,
            Measure::InputsPerMin => m.inputs_per_min,
            Measure::Collisions => m.collisions as f64,
            Measure::Fights => m.fights.unwrap_or(0) as f64,
            Measure::Stalls => m.stalls.unwrap_or(0) as f64,
        })
    }

    /// Compared as a relative difference (ratios of positive values) rather than a difference.
    pub fn is_relative(self) -> bool {
        self == Measure::TimeRatio
    }
}

/// The same task, user and seed in two modes.
#[derive(Debug, Clone, Copy)]
pub struct Pair<'a> {
    pub a: &'a RunResult,
    pub b: &'a RunResult,
}

/// Every pair of `b` runs with their `a` runs, in (user, seed, task) order.
pub fn pairs(battery: &Battery, a: Variant, b: Variant) -> Vec<Pair<'_>> {
    let key = |r: &RunResult| (r.user.index, r.seed, r.task);
    let by_key: BTreeMap<_, &RunResult> = battery.of(a).map(|r| (key(r), r)).collect();
    let mut found: Vec<Pair<'_>> = battery
        .of(b)
        .filter_map(|rb| by_key.get(&key(rb)).map(|ra| Pair { a: ra, b: rb }))
        .collect();
    found.sort_by_key(|p| key(p.b));
    found
}

/// Pairs grouped: overall first, then one group per tremor level (rising).
#[derive(Debug, Clone)]
pub struct Group<'a> {
    /// `None`: all pairs
    pub tremor: Option<f64>,
    pub pairs: Vec<Pair<'a>>,
}

impl Group<'_> {
    pub fn label(&self) -> String {
        match self.tremor {
            None => format!("all users ({} pairs)", self.pairs.len()),
            Some(t) => format!("tremor {t:.2} ({} pairs)", self.pairs.len()),
        }
    }
}

pub fn groups<'a>(pairs: &[Pair<'a>]) -> Vec<Group<'a>> {
    let mut levels: Vec<f64> = pairs.iter().map(|p| p.b.user.tremor).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    std::iter::once(Group {
        tremor: None,
        pairs: pairs.to_vec(),
    })
    .chain(levels.into_iter().map(|level| {
        Group {
            tremor: Some(level),
            pairs: pairs
                .iter()
                .filter(|p| p.b.user.tremor == level)
                .copied()
                .collect(),
        }
    }))
    .collect()
}

/// A measure compared over a group's pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Comparison {
    Difference(PairedDifference),
    Relative {
        relative: RelativeDifference,
        mean_a: f64,
        mean_b: f64,
    },
}

impl Comparison {
    pub fn means(&self) -> (f64, f64) {
        match self {
            Comparison::Difference(d) => (d.mean_a, d.mean_b),
            Comparison::Relative { mean_a, mean_b, .. } => (*mean_a, *mean_b),
        }
    }
}

/// `b` against `a` on `measure` over the pairs where both runs have a value.
pub fn compare(measure: Measure, pairs: &[Pair<'_>]) -> Option<Comparison> {
    let (a, b): (Vec<f64>, Vec<f64>) = pairs
        .iter()
        .filter_map(|p| Some((measure.of(p.a)?, measure.of(p.b)?)))
        .unzip();
    if measure.is_relative() {
        let relative = relative_difference(&a, &b)?;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        Some(Comparison::Relative {
            relative,
            mean_a: mean(&a),
            mean_b: mean(&b),
        })
    } else {
        difference(&a, &b).map(Comparison::Difference)
    }
}

/// Whether a target is met, and the plain sentence that says so.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    pub is_met: bool,
    pub text: String,
}

/// The target for `measure` (collaborative `b` against manual `a`), judged on the point
/// estimate of `comparison`; `None` for measures without a target.
pub fn verdict(measure: Measure, comparison: &Comparison) -> Option<Verdict> {
    let (mean_a, mean_b) = comparison.means();
    let (is_met, text) = match (measure, comparison) {
        (Measure::Score, Comparison::Difference(d)) => {
            let gap = d.mean_difference;
            (
                gap >= -1e-12,
                if gap >= -1e-12 {
                    "met: not lower".to_string()
                } else {
                    format!("MISSED: {:.2} points per task lower", -gap)
                },
            )
        }
        (Measure::TimeRatio, Comparison::Relative { relative, .. }) => {
            let gain = relative.relative;
            (
                gain >= TIME_RATIO_GAIN - 1e-12,
                if gain >= TIME_RATIO_GAIN - 1e-12 {
                    format!("met: {:+.1} % ≥ +10 %", 100.0 * gain)
                } else {
                    format!(
                        "MISSED: {:+.1} %, {:.1} points short of +10 %",
                        100.0 * gain,
                        100.0 * (TIME_RATIO_GAIN - gain)
                    )
                },
            )
        }
        (Measure::HardStops, _) => {
            let limit = HARD_STOP_SHARE * mean_a;
            (
                mean_b <= limit + 1e-12,
                if mean_b <= limit + 1e-12 {
                    format!("met: {mean_b:.2} ≤ ⅓ × {mean_a:.2}")
                } else {
                    format!(
                        "MISSED: {mean_b:.2} per run, {:.2} over ⅓ of manual's {mean_a:.2}",
                        mean_b - limit
                    )
                },
            )
        }
        (Measure::InputsPerMin, _) => (
            mean_b < mean_a,
            if mean_b < mean_a {
                format!("met: {:.1} fewer", mean_a - mean_b)
            } else {
                format!("MISSED: {:.1} more per minute", mean_b - mean_a)
            },
        ),
        (Measure::Collisions, _) => (
            mean_b <= 0.0,
            if mean_b <= 0.0 {
                "met: none".to_string()
            } else {
                format!("MISSED: {mean_b:.2} per run")
            },
        ),
        _ => return None,
    };
    Some(Verdict { is_met, text })
}

/// The target of a measure in words (for the table's column).
pub fn target_text(measure: Measure) -> &'static str {
    match measure {
        Measure::Score => "not lower",
        Measure::TimeRatio => "≥ +10 % (relative)",
        Measure::HardStops => "≤ ⅓ of manual",
        Measure::InputsPerMin => "lower",
        Measure::Collisions => "0",
        Measure::Fights | Measure::Stalls => "—",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wst::battery::tests::result;

    fn battery(manual: &[(u8, f64, u64)], collaborative: &[(u8, f64, u64)]) -> Battery {
        // (score, time ratio, hard stops) per task, user 0, seed 0
        let mut results = Vec::new();
        for (variant, runs) in [
            (Variant::Manual, manual),
            (Variant::Collaborative, collaborative),
        ] {
            for (task, &(score, time_ratio, stops)) in runs.iter().enumerate() {
                let mut r = result(task as u8 + 1, variant, 0, 0);
                r.score = score;
                r.metrics.time_ratio = Some(time_ratio);
                r.metrics.hard_stops = stops;
                results.push(r);
            }
        }
        Battery {
            results,
            baselines: BTreeMap::new(),
            wall_s: 0.0,
            threads: 1,
        }
    }

    #[test]
    fn runs_pair_by_task_user_and_seed_and_targets_are_judged() {
        let b = battery(
            &[(2, 0.4, 3), (1, 0.3, 3), (2, 0.5, 0)],
            &[(2, 0.44, 1), (2, 0.36, 0), (2, 0.55, 0)],
        );
        let pairs = pairs(&b, Variant::Manual, Variant::Collaborative);
        assert_eq!(pairs.len(), 3);
        assert!(pairs.iter().all(|p| p.a.task == p.b.task));
        let groups = groups(&pairs);
        assert_eq!(groups.len(), 2, "overall and one tremor level");
        let score = compare(Measure::Score, &pairs).expect("pairs");
        let Comparison::Difference(d) = score else {
            panic!("{score:?}")
        };
        assert!((d.mean_difference - 1.0 / 3.0).abs() < 1e-12);
        assert!(verdict(Measure::Score, &score).expect("target").is_met);
        // time ratio: +10 %, +20 %, +10 % → geometric mean ≈ +13.3 %
        let tr = compare(Measure::TimeRatio, &pairs).expect("pairs");
        let Comparison::Relative { relative, .. } = tr else {
            panic!("{tr:?}")
        };
        let expected = (1.1_f64 * 1.2 * 1.1).powf(1.0 / 3.0) - 1.0;
        assert!((relative.relative - expected).abs() < 1e-12);
        assert!(verdict(Measure::TimeRatio, &tr).expect("target").is_met);
        // hard stops: manual 2 per run, collaborative 1/3: met (≤ 2/3)
        let hs = compare(Measure::HardStops, &pairs).expect("pairs");
        assert!(verdict(Measure::HardStops, &hs).expect("target").is_met);
        assert_eq!(verdict(Measure::Fights, &hs), None);
        // a collaborative mode that scores lower and is only 5 % faster misses, and says so
        let worse = battery(&[(2, 0.4, 1), (2, 0.4, 1)], &[(1, 0.42, 1), (2, 0.42, 1)]);
        let pairs = super::pairs(&worse, Variant::Manual, Variant::Collaborative);
        let v = verdict(
            Measure::Score,
            &compare(Measure::Score, &pairs).expect("pairs"),
        )
        .expect("target");
        assert!(!v.is_met && v.text.starts_with("MISSED: 0.50"), "{v:?}");
        let v = verdict(
            Measure::TimeRatio,
            &compare(Measure::TimeRatio, &pairs).expect("pairs"),
        )
        .expect("target");
        assert!(!v.is_met && v.text.contains("5.0 points short"), "{v:?}");
        let v = verdict(
            Measure::HardStops,
            &compare(Measure::HardStops, &pairs).expect("pairs"),
        )
        .expect("target");
        assert!(!v.is_met, "{v:?}");
    }
}
