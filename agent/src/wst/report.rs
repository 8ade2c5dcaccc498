//! `report.md`: per mode, a table in the shape of the thesis' Table 6.2 (one column per
//! simulated user — each an average over the ten tasks — their mean, and the thesis' own mean
//! beside it), then per-task scores, what the emergency layer prevents, prediction accuracy by
//! path decile, and the plots ([`super::plots`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::Variant;
use super::battery::{Battery, BatteryError, RunResult};
use super::plots;

/// The thesis' Table 6.2 means (8 participants × 10 WST tasks): manual, collaborative. Inputs
/// per minute are only drawn (fig. 6.11), not tabulated.
pub const THESIS_MANUAL: Thesis = Thesis {
    entropy_pct: "52.46",
    time_ratio_pct: "41.09",
    collisions: "> 0",
    secondary_per_min: "12.71",
    neglect_pct: "87.84",
};
pub const THESIS_COLLABORATIVE: Thesis = Thesis {
    entropy_pct: "48.25",
    time_ratio_pct: "36.8",
    collisions: "0",
    secondary_per_min: "14.82",
    neglect_pct: "94.64",
};

/// One column of the thesis' table, as printed there.
#[derive(Debug, Clone, Copy)]
pub struct Thesis {
    pub entropy_pct: &'static str,
    pub time_ratio_pct: &'static str,
    pub collisions: &'static str,
    pub secondary_per_min: &'static str,
    pub neglect_pct: &'static str,
}

/// The averages of a set of runs (one user's, or a whole mode's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Averages {
    pub runs: usize,
    pub successes: usize,
    /// mean over the runs that have one
    pub entropy_pct: Option<f64>,
    pub time_ratio_pct: Option<f64>,
    /// sum over the runs
    pub collisions: u64,
    pub inputs_per_min: f64,
    pub secondary_per_min: Option<f64>,
    pub neglect_pct: Option<f64>,
    /// mean WST score per task, 0–2
    pub score_mean: f64,
    pub prediction_accuracy_pct: Option<f64>,
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Averages of runs.
pub fn averages<'a>(runs: impl IntoIterator<Item = &'a RunResult>) -> Averages {
    let runs: Vec<&RunResult> = runs.into_iter().collect();
    let count = runs.len();
    Averages {
        runs: count,
        successes: runs.iter().filter(|r| r.summary.success).count(),
        entropy_pct: mean(runs.iter().filter_map(|r| r.metrics.entropy_pct)),
        time_ratio_pct: mean(
            runs.iter()
                .filter_map(|r| r.metrics.time_ratio.map(|x| 100.0 * x)),
        ),
        collisions: runs.iter().map(|r| r.metrics.collisions).sum(),
        inputs_per_min: mean(runs.iter().map(|r| r.metrics.inputs_per_min)).unwrap_or(0.0),
        secondary_per_min: mean(
            runs.iter()
                .filter_map(|r| r.metrics.secondary_tasks_per_min),
        ),
        neglect_pct: mean(
            runs.iter()
                .filter_map(|r| r.metrics.neglect_rate.map(|x| 100.0 * x)),
        ),
        score_mean: mean(runs.iter().map(|r| f64::from(r.score))).unwrap_or(0.0),
        prediction_accuracy_pct: mean(
            runs.iter()
                .filter_map(|r| r.metrics.prediction_accuracy.map(|x| 100.0 * x)),
        ),
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.digits$}"))
}

/// The variants of a battery, in order.
pub fn variants(battery: &Battery) -> Vec<Variant> {
    let mut v: Vec<Variant> = battery.results.iter().map(|r| r.variant).collect();
    v.sort();
    v.dedup();
    v
}

/// The report's text.
pub fn markdown(battery: &Battery, plot_note: &str) -> String {
    let mut md = String::new();
    let users: Vec<_> = {
        let mut u: Vec<_> = battery.results.iter().map(|r| r.user).collect();
        u.sort_by_key(|u| u.index);
        u.dedup_by_key(|u| u.index);
        u
    };
    let tasks: Vec<(u8, String)> = {
        let mut t: Vec<(u8, String)> = battery
            .results
            .iter()
            .map(|r| (r.task, r.task_name.clone()))
            .collect();
        t.sort();
        t.dedup();
        t
    };
    let _ = writeln!(md, "# WST battery report\n");
    let _ = writeln!(
        md,
        "{} runs ({} tasks × {} modes × {} simulated users) in {:.1} s on {} threads. \
         Definitions: `docs/wst.md` and `wheelchair_core::metrics`.\n",
        battery.results.len(),
        tasks.len(),
        variants(battery).len(),
        users.len(),
        battery.wall_s,
        battery.threads
    );
    let _ = writeln!(md, "## Simulated users\n");
    let _ = writeln!(
        md,
        "| user | tremor | delay (s) | inattention | baseline α fwd | baseline α turn |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for u in &users {
        let a = battery.baselines.get(&u.index);
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.3} | {:.2} | {} | {} |",
            u.index + 1,
            u.tremor,
            u.delay_s,
            u.inattention,
            opt(a.map(|a| a[0]), 3),
            opt(a.map(|a| a[1]), 3)
        );
    }
    let _ = writeln!(
        md,
        "\nThe baseline α of a user is the 90th percentile of the absolute prediction error of \
         their manual runs pooled over the tasks (10 Hz); it scales the entropy bins of all their \
         runs (`alpha_source = \"baseline\"`). Autonomous runs have nobody at the joystick: no \
         entropy, inputs or neglect.\n"
    );
    for variant in variants(battery) {
        let runs = || battery.of(variant);
        let per_user: Vec<Averages> = users
            .iter()
            .map(|u| averages(runs().filter(|r| r.user.index == u.index)))
            .collect();
        let all = averages(runs());
        let thesis = match variant {
            Variant::Manual => Some(THESIS_MANUAL),
            Variant::Collaborative => Some(THESIS_COLLABORATIVE),
            _ => None,
        };
        let _ = writeln!(md, "## Mode: {}\n", variant.as_str());
        let mut header = String::from("| criterion |");
        let mut rule = String::from("|---|");
        for u in &users {
            let _ = write!(header, " user {} |", u.index + 1);
            rule.push_str("---|");
        }
        header.push_str(" mean | thesis mean |");
        rule.push_str("---|---|");
        let _ = writeln!(md, "{header}\n{rule}");
        let row = |md: &mut String, name: &str, f: &dyn Fn(&Averages) -> String, t: String| {
            let _ = write!(md, "| {name} |");
            for a in &per_user {
                let _ = write!(md, " {} |", f(a));
            }
            let _ = writeln!(md, " {} | {} |", f(&all), t);
        };
        let th = |f: fn(&Thesis) -> &'static str| {
            thesis.as_ref().map_or("—".into(), |t| f(t).to_string())
        };
        row(
            &mut md,
            "Entropy H %",
            &|a| opt(a.entropy_pct, 2),
            th(|t| t.entropy_pct),
        );
        row(
            &mut md,
            "Time ratio %",
            &|a| opt(a.time_ratio_pct, 2),
            th(|t| t.time_ratio_pct),
        );
        row(
            &mut md,
            "Collisions (sum)",
            &|a| a.collisions.to_string(),
            th(|t| t.collisions),
        );
        row(
            &mut md,
            "Inputs per minute",
            &|a| format!("{:.2}", a.inputs_per_min),
            "—".into(),
        );
        row(
            &mut md,
            "Secondary task per minute",
            &|a| opt(a.secondary_per_min, 2),
            th(|t| t.secondary_per_min),
        );
        row(
            &mut md,
            "Neglect rate %",
            &|a| opt(a.neglect_pct, 2),
            th(|t| t.neglect_pct),
        );
        row(
            &mut md,
            "WST score (mean per task, 0–2)",
            &|a| format!("{:.2}", a.score_mean),
            "— (all tasks passed)".into(),
        );
        row(
            &mut md,
            "Successes",
            &|a| format!("{}/{}", a.successes, a.runs),
            "all".into(),
        );
        row(
            &mut md,
            "Goal-prediction accuracy %",
            &|a| opt(a.prediction_accuracy_pct, 1),
            "—".into(),
        );
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "## Per task (mean score 0–2 / successes / collisions / mean time ratio %)\n"
    );
    let vs = variants(battery);
    let mut header = String::from("| task |");
    let mut rule = String::from("|---|");
    for v in &vs {
        let _ = write!(header, " {} |", v.as_str());
        rule.push_str("---|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    for (task, name) in &tasks {
        let _ = write!(md, "| {task} {name} |");
        for v in &vs {
            let a = averages(battery.of(*v).filter(|r| r.task == *task));
            let _ = write!(
                md,
                " {:.1} / {}/{} / {} / {} |",
                a.score_mean,
                a.successes,
                a.runs,
                a.collisions,
                opt(a.time_ratio_pct, 0)
            );
        }
        let _ = writeln!(md);
    }
    let on: u64 = battery
        .of(Variant::Manual)
        .map(|r| r.metrics.collisions)
        .sum();
    let off: u64 = battery
        .of(Variant::ManualEmergencyOff)
        .map(|r| r.metrics.collisions)
        .sum();
    if vs.contains(&Variant::ManualEmergencyOff) {
        let _ = writeln!(
            md,
            "\n## What the emergency layer prevents\n\nManual mode, same users and seeds: {on} \
             collisions with the emergency layer, {off} with `[config.emergency] enabled = false`.\n"
        );
    }
    let _ = writeln!(
        md,
        "## Goal-prediction accuracy by tenth of the path driven (%)\n"
    );
    let _ = writeln!(
        md,
        "| mode | 0–10 | 10–20 | 20–30 | 30–40 | 40–50 | 50–60 | 60–70 | 70–80 | 80–90 | 90–100 |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for v in &vs {
        let _ = write!(md, "| {} |", v.as_str());
        for d in 0..10 {
            let m = mean(battery.of(*v).filter_map(|r| {
                r.metrics
                    .prediction_accuracy_by_decile
                    .get(d)
                    .copied()
                    .flatten()
            }));
            let _ = write!(md, " {} |", opt(m.map(|x| 100.0 * x), 0));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "\n## Wall time per task (s, sum over its runs)\n");
    let _ = writeln!(md, "| task | runs | wall s | simulated s |");
    let _ = writeln!(md, "|---|---|---|---|");
    for (task, name) in &tasks {
        let runs: Vec<&RunResult> = battery.results.iter().filter(|r| r.task == *task).collect();
        let _ = writeln!(
            md,
            "| {task} {name} | {} | {:.1} | {:.0} |",
            runs.len(),
            runs.iter().map(|r| r.wall_s).sum::<f64>(),
            runs.iter().map(|r| r.summary.time_s).sum::<f64>()
        );
    }
    let _ = writeln!(md, "\n## Figures\n\n{plot_note}\n");
    md
}

/// Writes `report.md` and the plots into `dir`; returns the report's path.
pub fn write(battery: &Battery, dir: &Path) -> Result<PathBuf, BatteryError> {
    std::fs::create_dir_all(dir).map_err(|source| BatteryError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let note = match draw(battery, dir) {
        Ok(drawn) => drawn
            .iter()
            .map(|(file, what)| format!("![{what}]({file})\n\n{what}"))
            .collect::<Vec<_>>()
            .join("\n\n"),
        Err(e) => format!("Plots skipped: {e}"),
    };
    let path = dir.join("report.md");
    std::fs::write(&path, markdown(battery, &note)).map_err(|source| BatteryError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Draws the figures; returns `(file name, caption)` of each.
fn draw(battery: &Battery, dir: &Path) -> Result<Vec<(String, String)>, String> {
    plots::ensure_font()?;
    let mut drawn = Vec::new();
    // the belief plot: the collaborative run with the most goals (then the first)
    let with_goals = battery.of(Variant::Collaborative).max_by_key(|r| {
        (
            r.trace.beliefs.len(),
            std::cmp::Reverse((r.user.index, r.task)),
        )
    });
    if let Some(run) = with_goals {
        plots::belief(run, &dir.join("belief.png"))?;
        drawn.push((
            "belief.png".into(),
            format!(
                "Belief of each goal over time, task {} in collaborative mode, user {}.",
                run.task,
                run.user.index + 1
            ),
        ));
    }
    // fig. 6.9: same task and user, manual and collaborative
    let pick = |v: Variant| {
        battery
            .of(v)
            .find(|r| r.task == 1 && r.user.index == 0)
            .or_else(|| battery.of(v).next())
    };
    let pair: Vec<&RunResult> = [pick(Variant::Manual), pick(Variant::Collaborative)]
        .into_iter()
        .flatten()
        .collect();
    if !pair.is_empty() {
        plots::velocity(&pair, &dir.join("velocity.png"))?;
        drawn.push((
            "velocity.png".into(),
            "User (joystick, D(u)) and sent linear velocity, as in the thesis' fig. 6.9.".into(),
        ));
    }
    // fig. 6.10: user 1's forward errors, manual vs collaborative, against their baseline α
    let mut panels = Vec::new();
    for v in [Variant::Manual, Variant::Collaborative] {
        let errors: Vec<f64> = battery
            .of(v)
            .filter(|r| r.user.index == 0)
            .flat_map(|r| r.errors[0].iter().copied())
            .collect();
        if errors.is_empty() {
            continue;
        }
        let alpha = battery.baselines.get(&0).map_or(0.0, |a| a[0]);
        panels.push((
            format!("Prediction errors of user 1, {} (all tasks)", v.as_str()),
            errors,
            alpha,
        ));
    }
    if !panels.is_empty() {
        plots::error_histograms(&panels, &dir.join("entropy_errors.png"))?;
        drawn.push((
            "entropy_errors.png".into(),
            "Forward-axis prediction-error histograms with the entropy bin edges (±0.5α, ±α, \
             ±2.5α, ±5α), as in the thesis' fig. 6.10."
                .into(),
        ));
    }
    Ok(drawn)
}
