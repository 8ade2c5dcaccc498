//! `report.md`: the targets first, met or missed; the paired comparison of
//! collaborative against manual mode (same task, user and seed) with 95 % intervals, overall
//! and per tremor level ([`super::paired`]); per mode, a table in the shape of the thesis'
//! Table 6.2 (one column per simulated user — each an average over its runs — their mean, and
//! the thesis' own mean beside it); autonomous pass/fail per task and seed; per-task scores;
//! what the emergency layer prevents; prediction accuracy by path decile over the tasks with
//! several goals; one row per run; and the plots ([`super::plots`]). `runs.csv` holds the
//! per-run rows for other tools.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::Variant;
use super::battery::{Battery, BatteryError, RunResult};
use super::paired::{self, Comparison, Group, Measure};
use super::plots;
use super::users::User;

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
    /// mean over the runs of tasks with two goals or more (one goal is right by construction)
    pub prediction_accuracy_pct: Option<f64>,
    /// means per run
    pub hard_stops_per_run: f64,
    pub fights_per_run: Option<f64>,
    pub stalls_per_run: Option<f64>,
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
        // nobody drives an autonomous run: there is no intention to predict
        prediction_accuracy_pct: mean(
            runs.iter()
                .filter(|r| r.goals >= 2 && r.variant != Variant::Autonomous)
                .filter_map(|r| r.metrics.prediction_accuracy.map(|x| 100.0 * x)),
        ),
        hard_stops_per_run: mean(runs.iter().map(|r| r.metrics.hard_stops as f64)).unwrap_or(0.0),
        fights_per_run: mean(
            runs.iter()
                .filter_map(|r| r.metrics.fights.map(|f| f as f64)),
        ),
        stalls_per_run: mean(
            runs.iter()
                .filter_map(|r| r.metrics.stalls.map(|f| f as f64)),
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

/// The users of a battery, by index.
fn users(battery: &Battery) -> Vec<User> {
    let mut u: Vec<User> = battery.results.iter().map(|r| r.user).collect();
    u.sort_by_key(|u| u.index);
    u.dedup_by_key(|u| u.index);
    u
}

/// The tasks of a battery: number, name, and whether it has pedestrians.
fn tasks(battery: &Battery) -> Vec<(u8, String, bool)> {
    let mut t: Vec<(u8, String, bool)> = battery
        .results
        .iter()
        .map(|r| (r.task, r.task_name.clone(), r.has_pedestrians))
        .collect();
    t.sort_by_key(|(task, _, _)| *task);
    t.dedup_by_key(|(task, _, _)| *task);
    t
}

fn seeds(battery: &Battery) -> usize {
    battery
        .results
        .iter()
        .map(|r| r.seed + 1)
        .max()
        .unwrap_or(0)
}

/// A difference with its interval: `+0.12 [−0.05, +0.29]`.
fn with_interval(comparison: &Comparison) -> String {
    match comparison {
        Comparison::Difference(d) => match d.ci95 {
            Some((lo, hi)) => format!("{:+.2} [{lo:+.2}, {hi:+.2}]", d.mean_difference),
            None => format!("{:+.2} (one pair: no interval)", d.mean_difference),
        },
        Comparison::Relative { relative, .. } => match relative.ci95 {
            Some((lo, hi)) => format!(
                "{:+.1} % [{:+.1} %, {:+.1} %]",
                100.0 * relative.relative,
                100.0 * lo,
                100.0 * hi
            ),
            None => format!(
                "{:+.1} % (one pair: no interval)",
                100.0 * relative.relative
            ),
        },
    }
}

/// One issue target and whether it is met, for the list at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetLine {
    pub is_met: bool,
    pub text: String,
}

/// Every target of the issue this battery can judge: collaborative against manual per measure
/// and group, and autonomous per user.
pub fn targets(battery: &Battery) -> Vec<TargetLine> {
    let mut lines = Vec::new();
    let pairs = paired::pairs(battery, Variant::Manual, Variant::Collaborative);
    for group in paired::groups(&pairs) {
        for measure in Measure::ALL {
            let Some(comparison) = paired::compare(measure, &group.pairs) else {
                continue;
            };
            if let Some(v) = paired::verdict(measure, &comparison) {
                lines.push(TargetLine {
                    is_met: v.is_met,
                    text: format!(
                        "collaborative vs manual, {}: {} {}, target {} — {}",
                        group.label(),
                        measure.name(),
                        with_interval(&comparison),
                        paired::target_text(measure),
                        v.text
                    ),
                });
            }
        }
    }
    // autonomous runs have nobody at the stick: one set stands for every user
    let runs: Vec<&RunResult> = battery.of(Variant::Autonomous).collect();
    let users_driving = users(battery).len();
    if !runs.is_empty() {
        let failed: Vec<String> = runs
            .iter()
            .filter(|r| r.score < 2)
            .map(|r| format!("task {} seed {} (score {})", r.task, r.seed + 1, r.score))
            .collect();
        let who = format!("autonomous (every one of the {users_driving} users: nobody drives)");
        lines.push(TargetLine {
            is_met: failed.is_empty(),
            text: if failed.is_empty() {
                format!(
                    "{who}: passes every task (score 2) in all {} runs — met",
                    runs.len()
                )
            } else {
                format!(
                    "{who}: MISSED — {} of {} runs not passed: {}",
                    failed.len(),
                    runs.len(),
                    failed.join(", ")
                )
            },
        });
        let stops: Vec<String> = runs
            .iter()
            .filter(|r| !r.has_pedestrians && r.metrics.hard_stops > 0)
            .map(|r| {
                format!(
                    "task {} seed {}: {}",
                    r.task,
                    r.seed + 1,
                    r.metrics.hard_stops
                )
            })
            .collect();
        lines.push(TargetLine {
            is_met: stops.is_empty(),
            text: if stops.is_empty() {
                format!("{who}: no hard stop in the static tasks — met")
            } else {
                format!(
                    "{who}: MISSED — hard stops in static tasks: {}",
                    stops.join(", ")
                )
            },
        });
    }
    lines
}

/// The paired table of one group.
fn paired_table(md: &mut String, group: &Group<'_>) {
    let _ = writeln!(md, "### {}\n", group.label());
    let _ = writeln!(
        md,
        "| measure | manual (mean) | collaborative (mean) | difference [95 % CI] | target | verdict |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for measure in Measure::ALL {
        let Some(comparison) = paired::compare(measure, &group.pairs) else {
            let _ = writeln!(md, "| {} | n/a | n/a | n/a | | |", measure.name());
            continue;
        };
        let (a, b) = comparison.means();
        let (a, b) = if measure == Measure::TimeRatio {
            (format!("{:.1} %", 100.0 * a), format!("{:.1} %", 100.0 * b))
        } else {
            (format!("{a:.2}"), format!("{b:.2}"))
        };
        let verdict = paired::verdict(measure, &comparison).map_or("—".into(), |v| v.text);
        let _ = writeln!(
            md,
            "| {} | {a} | {b} | {} | {} | {verdict} |",
            measure.name(),
            with_interval(&comparison),
            paired::target_text(measure),
        );
    }
    let _ = writeln!(md);
}

/// The report's text.
pub fn markdown(battery: &Battery, plot_note: &str) -> String {
    let mut md = String::new();
    let users = users(battery);
    let tasks = tasks(battery);
    let seeds = seeds(battery);
    let _ = writeln!(md, "# WST battery report\n");
    let _ = writeln!(
        md,
        "{} runs ({} tasks × {} modes × {} simulated users × {} seeds) in {:.1} s on {} threads. \
         Definitions: `docs/wst.md` and `wheelchair_core::metrics`.\n",
        battery.results.len(),
        tasks.len(),
        variants(battery).len(),
        users.len(),
        seeds,
        battery.wall_s,
        battery.threads
    );

    let targets = targets(battery);
    if !targets.is_empty() {
        let missed = targets.iter().filter(|t| !t.is_met).count();
        let _ = writeln!(md, "## Targets (issue 10)\n");
        let _ = writeln!(
            md,
            "{missed} of {} targets missed. Each is judged on the point estimate; the 95 % \
             interval says how sure it is.\n",
            targets.len()
        );
        for t in &targets {
            if t.is_met {
                let _ = writeln!(md, "- {}", t.text);
            } else {
                let _ = writeln!(md, "- **{}**", t.text);
            }
        }
        let _ = writeln!(md);
    }

    let _ = writeln!(md, "## Simulated users\n");
    let _ = writeln!(
        md,
        "| user | tremor | delay (s) | inattention | change of mind | baseline α fwd | baseline α turn |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for u in &users {
        let a = battery.baselines.get(&u.index);
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.3} | {:.2} | {:.2} | {} | {} |",
            u.index + 1,
            u.tremor,
            u.delay_s,
            u.inattention,
            u.change_of_mind,
            opt(a.map(|a| a[0]), 3),
            opt(a.map(|a| a[1]), 3)
        );
    }
    let _ = writeln!(
        md,
        "\nEach user drives every task with {seeds} seeds (the same seeds in every mode). The \
         baseline α of a user is the 90th percentile of the absolute prediction error of their \
         manual runs pooled over the tasks and seeds (10 Hz); it scales the entropy bins of all \
         their runs (`alpha_source = \"baseline\"`). Autonomous runs have nobody at the \
         joystick: no entropy, inputs, neglect or fights.\n"
    );

    let pairs = paired::pairs(battery, Variant::Manual, Variant::Collaborative);
    if !pairs.is_empty() {
        let _ = writeln!(md, "## Collaborative vs manual, paired\n");
        let _ = writeln!(
            md,
            "A pair is one task driven by one user with one seed in both modes (the same tremor \
             noise, inattention and change of mind). Differences are collaborative − manual; \
             the interval is Student's t on the paired differences (mean ± t₀.₉₇₅,ₙ₋₁ · s/√n). \
             The time ratio is compared relative, on the log scale: the geometric mean of \
             collaborative/manual, minus one. Hard stops are episodes of the `stop` \
             intervention (stop ticks less than 0.5 s apart count once); fights and stalls \
             are the simulated user's (`docs/simulated-user.md`).\n"
        );
        for group in paired::groups(&pairs) {
            paired_table(&mut md, &group);
        }
    }

    for variant in variants(battery) {
        mode_table(&mut md, battery, variant, &users);
    }

    autonomous_table(&mut md, battery, &tasks);

    let _ = writeln!(
        md,
        "## Per task (mean score 0–2 / successes / collisions / hard stops per run / mean time ratio %)\n"
    );
    let vs = variants(battery);
    let mut header = String::from("| task | goals |");
    let mut rule = String::from("|---|---|");
    for v in &vs {
        let _ = write!(header, " {} |", v.as_str());
        rule.push_str("---|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    for (task, name, _) in &tasks {
        let goals = battery
            .results
            .iter()
            .find(|r| r.task == *task)
            .map_or(0, |r| r.goals);
        let _ = write!(md, "| {task} {name} | {goals} |");
        for v in &vs {
            let a = averages(battery.of(*v).filter(|r| r.task == *task));
            let _ = write!(
                md,
                " {:.1} / {}/{} / {} / {:.2} / {} |",
                a.score_mean,
                a.successes,
                a.runs,
                a.collisions,
                a.hard_stops_per_run,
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
        "## Goal-prediction accuracy by tenth of the path driven (%), tasks with two goals or more\n"
    );
    let _ = writeln!(
        md,
        "| mode | all | 0–10 | 10–20 | 20–30 | 30–40 | 40–50 | 50–60 | 60–70 | 70–80 | 80–90 | 90–100 |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for v in vs.iter().filter(|v| **v != Variant::Autonomous) {
        let multi = || battery.of(*v).filter(|r| r.goals >= 2);
        let _ = write!(
            md,
            "| {} | {} |",
            v.as_str(),
            opt(averages(multi()).prediction_accuracy_pct, 0)
        );
        for d in 0..10 {
            let m = mean(multi().filter_map(|r| {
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
    let _ = writeln!(
        md,
        "\nThe true goal of a tick is the goal the simulated user was heading for then (a user \
         who changes its mind means another goal before the change).\n"
    );
    let _ = writeln!(md, "## Wall time per task (s, sum over its runs)\n");
    let _ = writeln!(md, "| task | runs | wall s | simulated s |");
    let _ = writeln!(md, "|---|---|---|---|");
    for (task, name, _) in &tasks {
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
    runs_table(&mut md, battery);
    md
}

/// The thesis-shaped table of one mode.
fn mode_table(md: &mut String, battery: &Battery, variant: Variant, users: &[User]) {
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
    for u in users {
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
    let th =
        |f: fn(&Thesis) -> &'static str| thesis.as_ref().map_or("—".into(), |t| f(t).to_string());
    row(
        md,
        "Entropy H %",
        &|a| opt(a.entropy_pct, 2),
        th(|t| t.entropy_pct),
    );
    row(
        md,
        "Time ratio %",
        &|a| opt(a.time_ratio_pct, 2),
        th(|t| t.time_ratio_pct),
    );
    row(
        md,
        "Collisions (sum)",
        &|a| a.collisions.to_string(),
        th(|t| t.collisions),
    );
    row(
        md,
        "Hard stops per run",
        &|a| format!("{:.2}", a.hard_stops_per_run),
        "—".into(),
    );
    row(
        md,
        "Inputs per minute",
        &|a| format!("{:.2}", a.inputs_per_min),
        "—".into(),
    );
    row(
        md,
        "Fights per run",
        &|a| opt(a.fights_per_run, 2),
        "—".into(),
    );
    row(
        md,
        "Stalls per run",
        &|a| opt(a.stalls_per_run, 2),
        "—".into(),
    );
    row(
        md,
        "Secondary task per minute",
        &|a| opt(a.secondary_per_min, 2),
        th(|t| t.secondary_per_min),
    );
    row(
        md,
        "Neglect rate %",
        &|a| opt(a.neglect_pct, 2),
        th(|t| t.neglect_pct),
    );
    row(
        md,
        "WST score (mean per task, 0–2)",
        &|a| format!("{:.2}", a.score_mean),
        "— (all tasks passed)".into(),
    );
    row(
        md,
        "Successes",
        &|a| format!("{}/{}", a.successes, a.runs),
        "all".into(),
    );
    row(
        md,
        "Goal-prediction accuracy % (tasks with ≥ 2 goals)",
        &|a| opt(a.prediction_accuracy_pct, 1),
        "—".into(),
    );
    let _ = writeln!(md);
}

/// Autonomous mode: pass (score 2) per task and seed, and hard stops in the static tasks.
/// Nobody drives an autonomous run, so the runs stand for every user (`battery` module docs).
fn autonomous_table(md: &mut String, battery: &Battery, tasks: &[(u8, String, bool)]) {
    if battery.of(Variant::Autonomous).next().is_none() {
        return;
    }
    let _ = writeln!(md, "## Autonomous: passes per task\n");
    let _ = writeln!(
        md,
        "Nobody holds the stick in autonomous mode and nothing else in a run depends on the \
         user, so one run per task and seed stands for every user. Each cell: the score (2 = \
         pass) and the hard stops. The target: every run passed, and no hard stop in the static \
         tasks (those without pedestrians, marked *static*).\n"
    );
    let seeds = seeds(battery);
    let mut header = String::from("| task |");
    let mut rule = String::from("|---|");
    for s in 0..seeds {
        let _ = write!(header, " seed {} |", s + 1);
        rule.push_str("---|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    for (task, name, has_pedestrians) in tasks {
        let _ = write!(
            md,
            "| {task} {name}{} |",
            if *has_pedestrians { "" } else { " *static*" }
        );
        for s in 0..seeds {
            match battery
                .of(Variant::Autonomous)
                .find(|r| r.task == *task && r.seed == s)
            {
                Some(r) => {
                    let stops = r.metrics.hard_stops;
                    let flag = if r.score < 2 || (!has_pedestrians && stops > 0) {
                        " ✗"
                    } else {
                        ""
                    };
                    let _ = write!(md, " score {}, {stops} stops{flag} |", r.score);
                }
                None => md.push_str(" — |"),
            }
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md);
}

/// The per-run columns, shared by the report's table and `runs.csv`.
const RUN_COLUMNS: [&str; 15] = [
    "task",
    "mode",
    "user",
    "tremor",
    "seed",
    "scenario seed",
    "score",
    "success",
    "time s",
    "time ratio",
    "hard stops",
    "collisions",
    "inputs/min",
    "fights",
    "stalls",
];

fn run_row(r: &RunResult) -> [String; 15] {
    [
        r.task.to_string(),
        r.variant.as_str().to_string(),
        (r.user.index + 1).to_string(),
        format!("{:.2}", r.user.tremor),
        (r.seed + 1).to_string(),
        r.summary.seed.to_string(),
        r.score.to_string(),
        r.summary.success.to_string(),
        format!("{:.2}", r.summary.time_s),
        opt(r.metrics.time_ratio, 3),
        r.metrics.hard_stops.to_string(),
        r.metrics.collisions.to_string(),
        format!("{:.1}", r.metrics.inputs_per_min),
        r.metrics.fights.map_or("".into(), |f| f.to_string()),
        r.metrics.stalls.map_or("".into(), |f| f.to_string()),
    ]
}

/// One row per run.
fn runs_table(md: &mut String, battery: &Battery) {
    let _ = writeln!(md, "## Every run\n");
    let _ = writeln!(md, "| {} |", RUN_COLUMNS.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(RUN_COLUMNS.len()));
    for r in &battery.results {
        let _ = writeln!(md, "| {} |", run_row(r).join(" | "));
    }
    let _ = writeln!(md);
}

/// `runs.csv`: the table of every run.
pub fn csv(battery: &Battery) -> String {
    let mut text = RUN_COLUMNS.join(",");
    text.push('\n');
    for r in &battery.results {
        text.push_str(&run_row(r).join(","));
        text.push('\n');
    }
    text
}

/// Writes `report.md`, `runs.csv` and the plots into `dir`; returns the report's path.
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
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| BatteryError::Io { path, source }
    };
    let table = dir.join("runs.csv");
    std::fs::write(&table, csv(battery)).map_err(io(&table))?;
    let path = dir.join("report.md");
    std::fs::write(&path, markdown(battery, &note)).map_err(io(&path))?;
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
            .find(|r| r.task == 1 && r.user.index == 0 && r.seed == 0)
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
