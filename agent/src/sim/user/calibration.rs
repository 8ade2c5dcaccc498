//! Calibration of the simulated user against real joystick logs (docs/simulated-user.md).
//!
//! The logs are the WHILL recordings of ETH Zürich (GPL-3.0, `../shared/data`), which the
//! project may read but not copy: this module reads them at run time and keeps only summary
//! statistics. Its test prints the numbers of the doc and checks that the model at
//! [`super::TYPICAL_TREMOR`] matches them; it skips, saying so, when the data folder is absent.
//! The folder is `$WHEELCHAIR_SHARED_DATA/wheelchair_joystick_whill_ethz/csv_files`, else
//! `../../shared/data/…` from the agent crate.
//!
//! What is measured, on each axis sampled at 10 Hz (the logs' rate):
//! - the **prediction-error α** of SPEC §14: `e_t = J_t − (5/2·J_{t−1} − 2·J_{t−2} +
//!   1/2·J_{t−3})`, α the 90th percentile of `|e|`, within runs of one manoeuvre label;
//! - the **high-frequency residual**: RMS of `J_t` minus its centred 5-sample (0.5 s) mean, over
//!   the samples where the stick is deflected (`|J| > 0.1` on either axis);
//! - the **high-frequency share**: the part of that residual's power above 2 Hz (where 4–8 Hz
//!   tremor lands once sampled at 10 Hz);
//! - the **push and release times** of `mov_stop` (drive straight, brake): from the last sample
//!   inside the dead band (`forward ≤ 0.1`) to the first at 90 % of the push's plateau, and from
//!   the last sample at 90 % to the first back inside the dead band; and the deepest reverse
//!   deflection within 1 s of a release (overshoot through the dead band).

use std::path::{Path, PathBuf};

use wheelchair_core::metrics::smoothness;

/// The logs' sample period, s.
pub const LOG_PERIOD_S: f64 = 0.1;
/// Columns of a log line (COLUMNS.md): turn (left/right) 29, forward 30, label 31.
const COLUMN_TURN: usize = 29;
const COLUMN_FORWARD: usize = 30;
const COLUMN_LABEL: usize = 31;
const COLUMNS: usize = 32;
/// Stick deflection below which the stick counts as centred (the controller's dead band).
const CENTRED: f64 = 0.1;

/// One sample of a log: the axes and the manoeuvre.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub forward: f64,
    /// `> 0` left (COLUMNS.md: correlates positively with the yaw rate)
    pub turn: f64,
    pub label: String,
}

/// The folder of the CSV logs, when it exists.
pub fn data_folder() -> Option<PathBuf> {
    let from_env = std::env::var_os("WHEELCHAIR_SHARED_DATA").map(PathBuf::from);
    let from_crate = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    [from_env, Some(from_crate)]
        .into_iter()
        .flatten()
        .map(|d| d.join("wheelchair_joystick_whill_ethz/csv_files"))
        .find(|d| d.is_dir())
}

/// Reads one log; lines that do not have the 32 columns or whose axes do not parse (the
/// malformed first lines of four files) are skipped.
pub fn read_log(path: &Path) -> Result<Vec<Sample>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text
        .lines()
        .filter_map(|line| {
            let fields: Vec<&str> = line.trim().split(',').collect();
            if fields.len() != COLUMNS {
                return None;
            }
            let number = |i: usize| fields.get(i).and_then(|f| f.trim().parse::<f64>().ok());
            Some(Sample {
                turn: number(COLUMN_TURN)?,
                forward: number(COLUMN_FORWARD)?,
                label: fields.get(COLUMN_LABEL)?.trim().to_string(),
            })
        })
        .collect())
}

/// The absolute second-order prediction errors of a series sampled at a fixed rate (SPEC §14):
/// the magnitudes of [`wheelchair_core::metrics::smoothness::prediction_errors`], so that the
/// calibration and the metrics measure α the same way.
pub fn prediction_errors(series: &[f64]) -> Vec<f64> {
    smoothness::prediction_errors(series)
        .into_iter()
        .map(f64::abs)
        .collect()
}

/// The `q`-quantile by the nearest rank (the metrics' own).
pub use smoothness::quantile;

/// The residuals from a centred moving mean of `2·half + 1` samples.
pub fn high_pass(series: &[f64], half: usize) -> Vec<f64> {
    let width = 2 * half + 1;
    series
        .windows(width)
        .map(|w| w[half] - w.iter().sum::<f64>() / width as f64)
        .collect()
}

/// The share of a series' power at frequencies of at least `cutoff_hz` (periodogram over
/// 32-sample Hann windows, half overlapping, sampled every `period_s`); NaN when too short.
pub fn power_share_above(series: &[f64], cutoff_hz: f64, period_s: f64) -> f64 {
    const N: usize = 32;
    let hann: Vec<f64> = (0..N)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / N as f64).cos())
        .collect();
    let (mut above, mut total) = (0.0, 0.0);
    let mut start = 0;
    while start + N <= series.len() {
        let window = &series[start..start + N];
        let mean = window.iter().sum::<f64>() / N as f64;
        for bin in 1..=N / 2 {
            let (mut re, mut im) = (0.0, 0.0);
            for (k, (x, h)) in window.iter().zip(&hann).enumerate() {
                let phase = 2.0 * std::f64::consts::PI * (bin * k) as f64 / N as f64;
                re += (x - mean) * h * phase.cos();
                im += (x - mean) * h * phase.sin();
            }
            let power = re * re + im * im;
            total += power;
            if bin as f64 / (N as f64 * period_s) >= cutoff_hz {
                above += power;
            }
        }
        start += N / 2;
    }
    if total > 0.0 { above / total } else { f64::NAN }
}

/// A push of the stick in `mov_stop`: times in s, the deepest reverse deflection after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    pub rise_s: f64,
    pub release_s: f64,
    /// the most negative `forward` within 1 s after the release (0 when it stays ≥ 0)
    pub reverse_after: f64,
}

/// The pushes of a forward series (see the module docs), sampled every `period_s`.
pub fn pushes(forward: &[f64], period_s: f64) -> Vec<Push> {
    let mut found = Vec::new();
    let mut t = 1;
    while t < forward.len() {
        let starts = forward.get(t - 1).is_some_and(|&f| f <= CENTRED) && forward[t] > CENTRED;
        if !starts {
            t += 1;
            continue;
        }
        let end = (t..forward.len())
            .find(|&k| forward[k] <= CENTRED)
            .unwrap_or(forward.len());
        let push = &forward[t..end];
        let plateau = push.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let first_high = push.iter().position(|&f| f >= 0.9 * plateau);
        let last_high = push.iter().rposition(|&f| f >= 0.9 * plateau);
        if let (true, Some(first), Some(last)) = (push.len() >= 5, first_high, last_high) {
            let after = forward.get(end..(end + (1.0 / period_s) as usize).min(forward.len()));
            found.push(Push {
                rise_s: (first + 1) as f64 * period_s,
                release_s: (push.len() - last) as f64 * period_s,
                reverse_after: after.unwrap_or(&[]).iter().copied().fold(0.0, f64::min),
            });
        }
        t = end + 1;
    }
    found
}

/// The statistics of one log (or of a model run), per axis `[forward, turn]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub samples: usize,
    /// α: 90th percentile of the absolute prediction error
    pub alpha: [f64; 2],
    /// RMS of the high-frequency residual while deflected
    pub residual_rms: [f64; 2],
    /// share of the residual's power above 2 Hz
    pub share_above_2hz: [f64; 2],
    /// share of samples with the stick centred (both axes inside the dead band)
    pub centred_share: f64,
    pub pushes: Vec<Push>,
    /// the absolute prediction errors and residuals, kept for pooling
    errors: [Vec<f64>; 2],
    residuals: [Vec<f64>; 2],
}

/// Measures a series of samples at [`LOG_PERIOD_S`]; runs of one label are measured apart
/// (a label change is a new manoeuvre, often with a pause that the logs do not show).
pub fn measure(samples: &[Sample]) -> Stats {
    let mut errors: [Vec<f64>; 2] = Default::default();
    let mut residuals: [Vec<f64>; 2] = Default::default();
    let mut shares: [Vec<f64>; 2] = Default::default();
    let mut all_pushes = Vec::new();
    for run in samples.chunk_by(|a, b| a.label == b.label) {
        let axes = [
            run.iter().map(|s| s.forward).collect::<Vec<_>>(),
            run.iter().map(|s| s.turn).collect::<Vec<_>>(),
        ];
        let deflected: Vec<bool> = run
            .iter()
            .map(|s| s.forward.abs() > CENTRED || s.turn.abs() > CENTRED)
            .collect();
        for (axis, series) in axes.iter().enumerate() {
            errors[axis].extend(prediction_errors(series));
            let residual = high_pass(series, 2);
            // residual k is centred on sample k + 2
            let kept: Vec<f64> = residual
                .iter()
                .enumerate()
                .filter(|(k, _)| deflected.get(k + 2).copied().unwrap_or(false))
                .map(|(_, r)| *r)
                .collect();
            residuals[axis].extend(&kept);
            let share = power_share_above(&residual, 2.0, LOG_PERIOD_S);
            if share.is_finite() {
                shares[axis].push(share);
            }
        }
        if run.first().is_some_and(|s| s.label.starts_with("mov_stop")) {
            all_pushes.extend(pushes(&axes[0], LOG_PERIOD_S));
        }
    }
    let centred = samples
        .iter()
        .filter(|s| s.forward.hypot(s.turn) <= CENTRED)
        .count();
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    Stats {
        samples: samples.len(),
        alpha: [quantile(&errors[0], 0.9), quantile(&errors[1], 0.9)],
        residual_rms: [rms(&residuals[0]), rms(&residuals[1])],
        share_above_2hz: [mean(&shares[0]), mean(&shares[1])],
        centred_share: centred as f64 / samples.len().max(1) as f64,
        pushes: all_pushes,
        errors,
        residuals,
    }
}

/// The statistics of several logs pooled (α and RMS over all their samples).
pub fn pool(all: &[Stats]) -> Stats {
    let mut errors: [Vec<f64>; 2] = Default::default();
    let mut residuals: [Vec<f64>; 2] = Default::default();
    for s in all {
        for axis in 0..2 {
            errors[axis].extend(&s.errors[axis]);
            residuals[axis].extend(&s.residuals[axis]);
        }
    }
    let samples: usize = all.iter().map(|s| s.samples).sum();
    let weighted = |f: &dyn Fn(&Stats) -> f64| {
        all.iter().map(|s| f(s) * s.samples as f64).sum::<f64>() / samples.max(1) as f64
    };
    Stats {
        samples,
        alpha: [quantile(&errors[0], 0.9), quantile(&errors[1], 0.9)],
        residual_rms: [rms(&residuals[0]), rms(&residuals[1])],
        share_above_2hz: [
            weighted(&|s| s.share_above_2hz[0]),
            weighted(&|s| s.share_above_2hz[1]),
        ],
        centred_share: weighted(&|s| s.centred_share),
        pushes: all.iter().flat_map(|s| s.pushes.iter().copied()).collect(),
        errors,
        residuals,
    }
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// The median push and release times, s, and the deepest reverse overshoot.
pub fn push_summary(pushes: &[Push]) -> (f64, f64, f64) {
    let rise: Vec<f64> = pushes.iter().map(|p| p.rise_s).collect();
    let release: Vec<f64> = pushes.iter().map(|p| p.release_s).collect();
    let deepest = pushes.iter().map(|p| p.reverse_after).fold(0.0, f64::min);
    (quantile(&rise, 0.5), quantile(&release, 0.5), deepest)
}

/// The model's side: courses driven by a simulated user in manual mode, each a world, a start
/// pose and a goal; `mov_stop` is the straight drive-and-brake the logs call so.
pub const MODEL_COURSES: [(&str, &str, [f64; 3], [f64; 3]); 4] = [
    ("mov_stop", "", [2.0, 2.0, 0.0], [10.0, 2.0, 0.0]),
    ("turn", "", [2.0, 2.0, 0.0], [9.0, 6.5, 1.57]),
    ("rot", "", [3.0, 2.0, 0.0], [2.5, 6.0, 1.57]),
    (
        "around",
        "boxes = [{ center = [6.0, 4.0], size = [1.2, 1.2], yaw = 0.0 }]",
        [2.0, 4.0, 0.0],
        [10.0, 4.0, 0.0],
    ),
];

/// The stick of a simulated user of level `tremor` (no delay, no inattention) over
/// [`MODEL_COURSES`], sampled every [`LOG_PERIOD_S`] like the logs, each course from its start
/// until the chair is at rest at its goal (the logs have no long rests either). The label of
/// each sample is its course.
pub fn model_log(tremor: f64, seed: u64) -> Result<Vec<Sample>, String> {
    let mut samples = Vec::new();
    for (label, obstacles, start, goal) in &MODEL_COURSES {
        let text = format!(
            "name = \"calibration-{label}\"\nmode = \"manual\"\nduration_s = 40.0\nseed = {seed}\n\
             [world]\nsize_m = [12.0, 8.0]\nresolution_m = 0.05\n{obstacles}\n\
             [chair]\nstart = {start:?}\n\
             [[goals]]\nid = \"goal\"\npose = {goal:?}\n\
             [driver]\nkind = \"simulated\"\ngoal = \"goal\"\ntremor = {tremor}\n"
        );
        let file = PathBuf::from(format!("calibration-{label}.toml"));
        let scenario =
            crate::scenario::Scenario::from_toml(&text, &file).map_err(|e| e.to_string())?;
        let config = crate::config_file::ConfigSource::built_in()
            .config_with_overrides(&scenario.config_overrides, &file)
            .map_err(|e| e.to_string())?;
        let every = (LOG_PERIOD_S / config.tick_s()).round().max(1.0) as u64;
        let mut sim = crate::sim::Simulator::new(scenario, config).map_err(|e| e.to_string())?;
        let goal_pose = wheelchair_core::geometry::Pose::new(goal[0], goal[1], goal[2]);
        let mut k = 0u64;
        while !sim.is_finished() {
            let out = sim.step();
            let r = &out.record;
            let pose = wheelchair_core::geometry::Pose::new(r.pose[0], r.pose[1], r.pose[2]);
            if pose.distance_to(&goal_pose) < 0.3 && r.velocity[0].abs() < 0.02 {
                break;
            }
            if k.is_multiple_of(every) {
                samples.push(Sample {
                    forward: r.joystick[0],
                    turn: r.joystick[1],
                    label: (*label).to_string(),
                });
            }
            k += 1;
        }
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prediction_error_is_zero_on_a_ramp_and_measures_a_step() {
        let ramp: Vec<f64> = (0..20).map(|k| 0.3 - 0.05 * k as f64).collect();
        assert!(prediction_errors(&ramp).iter().all(|e| e.abs() < 1e-12));
        let step = [0.0, 0.0, 0.0, 1.0, 1.0];
        assert_eq!(prediction_errors(&step), vec![1.0, 1.5]);
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), 2.0);
    }

    #[test]
    fn pushes_are_timed_from_the_dead_band_to_the_plateau() {
        let forward = [0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 0.5, 0.0, -0.2, 0.0];
        let found = pushes(&forward, 0.1);
        assert_eq!(found.len(), 1);
        let p = found[0];
        assert!(
            (p.rise_s - 0.2).abs() < 1e-12 && (p.release_s - 0.2).abs() < 1e-12,
            "{p:?}"
        );
        assert_eq!(p.reverse_after, -0.2);
    }

    /// Prints the per-file and pooled statistics of the WHILL logs and of the model at a few
    /// tremor levels (the tables of docs/simulated-user.md), and checks the calibration: at
    /// [`super::super::TYPICAL_TREMOR`] the model's α on each axis is within a factor 2 of the
    /// logs' and so is its residual, its median push and release
    /// times within 0.2 s of the logs', and at full tremor α is at least 4 times the logs'.
    /// Skips when the logs are absent.
    #[test]
    fn model_at_the_typical_tremor_matches_the_whill_logs() {
        let Some(folder) = data_folder() else {
            println!(
                "skipped: no WHILL logs (set WHEELCHAIR_SHARED_DATA to the folder holding \
                 wheelchair_joystick_whill_ethz/)"
            );
            return;
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
            .expect("readable folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        files.sort();
        assert!(!files.is_empty(), "no CSV in {}", folder.display());
        let row = |name: &str, s: &Stats| {
            let (rise, release, reverse) = push_summary(&s.pushes);
            println!(
                "| {name} | {} | {:.3} | {:.3} | {:.4} | {:.4} | {:.2} | {:.2} | {:.2} | {} | {:.2} | {:.2} | {:.2} |",
                s.samples,
                s.alpha[0],
                s.alpha[1],
                s.residual_rms[0],
                s.residual_rms[1],
                s.share_above_2hz[0],
                s.share_above_2hz[1],
                s.centred_share,
                s.pushes.len(),
                rise,
                release,
                reverse
            );
        };
        println!(
            "| log | samples | α fwd | α turn | resid fwd | resid turn | >2 Hz fwd | >2 Hz turn | centred | pushes | rise s | release s | reverse |"
        );
        let per_file: Vec<Stats> = files
            .iter()
            .map(|f| {
                let stats = measure(&read_log(f).expect("readable log"));
                let name = f.file_stem().map(|n| n.to_string_lossy().into_owned());
                row(&name.unwrap_or_default(), &stats);
                stats
            })
            .collect();
        let real = pool(&per_file);
        row("all logs", &real);
        let typical = super::super::TYPICAL_TREMOR;
        let model_at = |level: f64| {
            let stats = measure(&model_log(level, 1).expect("model runs"));
            row(&format!("model tremor {level}"), &stats);
            stats
        };
        for level in [0.0, 0.02, 0.05, 0.1, 0.3] {
            model_at(level);
        }
        let model = model_at(typical);
        let full = model_at(1.0);
        for axis in 0..2 {
            let ratio = model.alpha[axis] / real.alpha[axis];
            assert!(
                (0.5..=2.0).contains(&ratio),
                "axis {axis}: model α {:.4} vs logs {:.4}",
                model.alpha[axis],
                real.alpha[axis]
            );
            let ratio = model.residual_rms[axis] / real.residual_rms[axis];
            assert!(
                (0.5..=2.0).contains(&ratio),
                "axis {axis}: model residual {:.4} vs logs {:.4}",
                model.residual_rms[axis],
                real.residual_rms[axis]
            );
            assert!(
                full.alpha[axis] > 4.0 * real.alpha[axis],
                "axis {axis}: full tremor α {:.4} vs logs {:.4}",
                full.alpha[axis],
                real.alpha[axis]
            );
        }
        let (real_rise, real_release, _) = push_summary(&real.pushes);
        let (model_rise, model_release, _) = push_summary(&model.pushes);
        assert!(
            (model_rise - real_rise).abs() <= 0.2 && (model_release - real_release).abs() <= 0.2,
            "push/release: model {model_rise}/{model_release} s, logs {real_rise}/{real_release} s"
        );
    }
}
