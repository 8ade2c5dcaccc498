//! Running the battery: every task × variant × user × seed, on all cores.
//!
//! A run is the task's scenario with its mode set by the variant, its simulated user's
//! `tremor`, `delay_s`, `inattention` and `change_of_mind` replaced by the user's, its seed
//! offset by the user's seed and by [`SEED_STRIDE`] per seed index, and for
//! [`Variant::ManualEmergencyOff`] the override `[config.emergency] enabled = false`.
//! Autonomous runs have nobody at the joystick (a simulated user's stick would take over) and
//! drive to the task's success goal; with nobody driving, nothing in such a run depends on the
//! user (the simulator's random source feeds only the driver), so they run for the first user
//! only, once per seed, and stand for every user. The same task, user and seed index give the
//! same scenario seed in every mode: the runs of two modes pair up (`super::paired`).
//!
//! Manual runs go first: the α of each user's manual runs (their prediction errors pooled over
//! the ten tasks) is that user's baseline, and scales the entropy bins of the user's
//! collaborative and emergency-off runs (and of the manual runs themselves, recomputed), as in
//! Nakayama et al. and the thesis. Autonomous runs have no stick to measure.
//!
//! Jobs are taken from a shared counter by one named thread per core
//! (`std::thread::Builder`), so a run's result does not depend on which thread ran it: every
//! run is a pure function of its scenario, configuration and user.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use thiserror::Error;
use wheelchair_core::metrics::{self, Metrics, smoothness};
use wheelchair_schemas::{EventRecord, Summary, SummaryRecord, TickRecord};

use super::Variant;
use super::score::score;
use super::users::User;
use crate::config_file::{ConfigFileError, ConfigSource};
use crate::record::{JsonlWriter, Recorder};
use crate::scenario::{DriverSpec, Mode, Scenario, ScenarioError, WstSpec};
use crate::sim::{SimError, Simulator};

/// The scenario seed of seed index `s` is offset by `s · SEED_STRIDE` (beyond the users'
/// offsets of `1000 · (i + 1)`, so no two (user, seed) share a seed).
pub const SEED_STRIDE: u64 = 100_000;

/// A battery that cannot run; names the file.
#[derive(Debug, Error)]
pub enum BatteryError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Config(#[from] ConfigFileError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

/// One WST task: its scenario file as loaded.
#[derive(Debug, Clone)]
pub struct Task {
    pub scenario: Scenario,
    pub wst: WstSpec,
}

/// The task scenarios of a folder (every `*.toml` with a `[wst]` table), by task number.
pub fn load_tasks(folder: &Path) -> Result<Vec<Task>, BatteryError> {
    let io = |source| BatteryError::Io {
        path: folder.to_path_buf(),
        source,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut tasks = Vec::new();
    for file in files {
        let scenario = Scenario::load(&file)?;
        let Some(wst) = scenario.wst.clone() else {
            continue;
        };
        if !matches!(scenario.driver, DriverSpec::Simulated(_)) {
            return Err(BatteryError::Invalid {
                path: file,
                message: "a WST task needs `[driver] kind = \"simulated\"`".into(),
            });
        }
        tasks.push(Task { scenario, wst });
    }
    if tasks.is_empty() {
        return Err(BatteryError::Invalid {
            path: folder.to_path_buf(),
            message: "no scenario with a `[wst]` table".into(),
        });
    }
    tasks.sort_by_key(|t| t.wst.task);
    Ok(tasks)
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    pub variants: Vec<Variant>,
    pub users: Vec<User>,
    /// seeds per user (each run of a user is repeated with `seeds` seeds), at least 1
    pub seeds: usize,
    /// the agent configuration the scenarios' overrides apply to
    pub config: ConfigSource,
    /// where each run's JSONL goes (`<dir>/<task>_<variant>_u<user>_s<seed>.jsonl`); `None`:
    /// not written
    pub recordings: Option<PathBuf>,
    /// worker threads (at least 1)
    pub threads: usize,
    pub show_progress: bool,
}

/// The linear velocities and beliefs of a run at 10 Hz, for the plots.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub t_s: Vec<f64>,
    /// `D(u)`'s v, m/s
    pub v_user_mps: Vec<f64>,
    /// the command sent to the motors, v, m/s
    pub v_safe_mps: Vec<f64>,
    /// per goal id, its belief (NaN when indeterminate)
    pub beliefs: BTreeMap<String, Vec<f64>>,
}

/// One run's outcome.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub task: u8,
    pub task_name: String,
    pub variant: Variant,
    pub user: User,
    /// the seed index (0-based; the scenario seed is in `summary.seed`)
    pub seed: usize,
    /// goals of the task (the prediction has something to do with two or more)
    pub goals: usize,
    /// the task has pedestrians (else it is static: the map is all there is)
    pub has_pedestrians: bool,
    pub summary: Summary,
    pub metrics: Metrics,
    pub score: u8,
    /// the stick's prediction errors at 10 Hz, per axis (for pooling and histograms)
    pub errors: [Vec<f64>; 2],
    pub trace: Trace,
    pub recording: Option<PathBuf>,
    /// wall-clock time the run took, s
    pub wall_s: f64,
}

/// Every run of a battery, and each user's baseline α.
#[derive(Debug, Clone)]
pub struct Battery {
    pub results: Vec<RunResult>,
    /// by user index: α of the user's manual runs pooled, per axis
    pub baselines: BTreeMap<usize, [f64; 2]>,
    pub wall_s: f64,
    pub threads: usize,
}

impl Battery {
    pub fn of(&self, variant: Variant) -> impl Iterator<Item = &RunResult> {
        self.results.iter().filter(move |r| r.variant == variant)
    }
}

/// The scenario of one run (module docs).
pub fn scenario_for(task: &Task, variant: Variant, user: &User, seed: usize) -> Scenario {
    let mut s = task.scenario.clone();
    s.seed = s
        .seed
        .wrapping_add(user.seed)
        .wrapping_add(SEED_STRIDE.wrapping_mul(seed as u64));
    s.mode = match variant {
        Variant::Manual | Variant::ManualEmergencyOff => Mode::Manual,
        Variant::Collaborative => Mode::Collaborative,
        Variant::Autonomous => Mode::Autonomous,
    };
    if let DriverSpec::Simulated(spec) = &mut s.driver {
        spec.tremor = user.tremor;
        spec.delay_s = user.delay_s;
        spec.inattention = user.inattention;
        spec.change_of_mind = user.change_of_mind;
    }
    if variant == Variant::Autonomous {
        s.autonomous_goal = s.success.as_ref().map(|g| g.goal.clone());
        s.driver = DriverSpec::None;
    }
    if variant == Variant::ManualEmergencyOff {
        let mut emergency = toml::Table::new();
        emergency.insert("enabled".into(), toml::Value::Boolean(false));
        let entry = s
            .config_overrides
            .entry("emergency")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(t) = entry {
            t.extend(emergency);
        }
    }
    s
}

/// Runs one task for one variant, user and seed index.
pub fn run_one(
    task: &Task,
    variant: Variant,
    user: &User,
    seed: usize,
    config: &ConfigSource,
    baseline_alpha: Option<[f64; 2]>,
    recordings: Option<&Path>,
) -> Result<RunResult, BatteryError> {
    let started = Instant::now();
    let scenario = scenario_for(task, variant, user, seed);
    let cfg = config.config_with_overrides(&scenario.config_overrides, &scenario.file)?;
    let mut sim = Simulator::new(scenario, cfg)?;
    sim.set_baseline_alpha(baseline_alpha);
    let path = recordings.map(|dir| {
        dir.join(format!(
            "{:02}_{}_u{}_s{}.jsonl",
            task.wst.task,
            variant.as_str(),
            user.index,
            seed
        ))
    });
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| BatteryError::Io { path: p, source }
    };
    let writer = match &path {
        Some(p) => Some(JsonlWriter::create(p).map_err(io(p))?),
        None => None,
    };
    let mut recorder = TraceRecorder {
        writer,
        trace: Trace::default(),
        next_s: 0.0,
    };
    let summary_record = sim
        .run(&mut recorder)
        .map_err(io(path.as_deref().unwrap_or(Path::new("(memory)"))))?;
    if let (Some(writer), Some(p)) = (recorder.writer.take(), &path) {
        writer.finish().map_err(io(p))?;
    }
    let summary = summary_record.summary;
    let metrics = sim.metrics(baseline_alpha);
    let errors = metrics::joystick_errors(sim.samples());
    Ok(RunResult {
        task: task.wst.task,
        task_name: task.scenario.name.clone(),
        variant,
        user: *user,
        seed,
        goals: task.scenario.goals.len(),
        has_pedestrians: !task.scenario.pedestrians.is_empty(),
        score: score(&task.wst, &summary, metrics.hard_stops),
        summary,
        metrics,
        errors,
        trace: recorder.trace,
        recording: path,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Writes the JSONL (when asked) and keeps a 10 Hz trace.
struct TraceRecorder {
    writer: Option<JsonlWriter<std::fs::File>>,
    trace: Trace,
    next_s: f64,
}

impl Recorder for TraceRecorder {
    fn tick(&mut self, r: &TickRecord) -> std::io::Result<()> {
        if r.t + 1e-6 >= self.next_s {
            self.next_s += metrics::JOYSTICK_PERIOD_S;
            let tr = &mut self.trace;
            let n = tr.t_s.len();
            tr.t_s.push(r.t);
            tr.v_user_mps.push(r.cmd_user[0]);
            tr.v_safe_mps.push(r.cmd_safe[0]);
            for (id, p) in &r.belief {
                let series = tr.beliefs.entry(id.clone()).or_default();
                series.resize(n, f64::NAN);
                series.push(p.unwrap_or(f64::NAN));
            }
        }
        match &mut self.writer {
            Some(w) => w.tick(r),
            None => Ok(()),
        }
    }

    fn event(&mut self, r: &EventRecord) -> std::io::Result<()> {
        match &mut self.writer {
            Some(w) => w.event(r),
            None => Ok(()),
        }
    }

    fn summary(&mut self, r: &SummaryRecord) -> std::io::Result<()> {
        match &mut self.writer {
            Some(w) => w.summary(r),
            None => Ok(()),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Job {
    task: usize,
    variant: Variant,
    user: usize,
    seed: usize,
}

/// Runs the battery (module docs).
pub fn run(tasks: &[Task], options: &Options) -> Result<Battery, BatteryError> {
    let started = Instant::now();
    if let Some(dir) = &options.recordings {
        std::fs::create_dir_all(dir).map_err(|source| BatteryError::Io {
            path: dir.clone(),
            source,
        })?;
    }
    let jobs_of = |pick: &dyn Fn(Variant) -> bool| -> Vec<Job> {
        let mut jobs = Vec::new();
        for variant in options.variants.iter().copied().filter(|v| pick(*v)) {
            // nobody drives an autonomous run: the first user's stand for all (module docs)
            let users = match variant {
                Variant::Autonomous => options.users.len().min(1),
                _ => options.users.len(),
            };
            for user in 0..users {
                for seed in 0..options.seeds.max(1) {
                    for task in 0..tasks.len() {
                        jobs.push(Job {
                            task,
                            variant,
                            user,
                            seed,
                        });
                    }
                }
            }
        }
        jobs
    };
    let first = jobs_of(&|v| v == Variant::Manual);
    let rest = jobs_of(&|v| v != Variant::Manual);
    let total = (first.len() + rest.len()) as u64;
    let bar = if options.show_progress {
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed:>4} [{bar:40}] {pos}/{len} runs  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut results = run_jobs(tasks, &first, options, &BTreeMap::new(), &bar)?;
    let mut baselines = BTreeMap::new();
    for user in &options.users {
        let mut pooled: [Vec<f64>; 2] = Default::default();
        for r in results.iter().filter(|r| r.user.index == user.index) {
            for (pool, errors) in pooled.iter_mut().zip(&r.errors) {
                pool.extend(errors);
            }
        }
        if !pooled[0].is_empty() {
            baselines.insert(
                user.index,
                [smoothness::alpha(&pooled[0]), smoothness::alpha(&pooled[1])],
            );
        }
    }
    // the manual runs' own entropy, now against the pooled baseline
    for r in &mut results {
        if let Some(alpha) = baselines.get(&r.user.index) {
            rescale_entropy(&mut r.metrics, &r.errors, *alpha);
        }
    }
    results.extend(run_jobs(tasks, &rest, options, &baselines, &bar)?);
    bar.finish_and_clear();
    results.sort_by_key(|r| (r.variant, r.user.index, r.seed, r.task));
    Ok(Battery {
        results,
        baselines,
        wall_s: started.elapsed().as_secs_f64(),
        threads: options.threads.max(1),
    })
}

/// Recomputes a run's entropy with another α (the core's own [`metrics::entropy_of`]).
fn rescale_entropy(m: &mut Metrics, errors: &[Vec<f64>; 2], alpha: [f64; 2]) {
    let e = metrics::entropy_of(errors, alpha);
    m.entropy = e.entropy;
    m.entropy_pct = e.entropy_pct;
    m.error_bins = e.error_bins;
    m.alpha = alpha;
    m.alpha_source = metrics::AlphaSource::Baseline;
}

fn run_jobs(
    tasks: &[Task],
    jobs: &[Job],
    options: &Options,
    baselines: &BTreeMap<usize, [f64; 2]>,
    bar: &ProgressBar,
) -> Result<Vec<RunResult>, BatteryError> {
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Result<RunResult, BatteryError>>> = Mutex::new(Vec::new());
    let threads = options.threads.max(1).min(jobs.len().max(1));
    std::thread::scope(|scope| -> Result<(), BatteryError> {
        let mut handles = Vec::new();
        for i in 0..threads {
            let worker = || {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let (Some(task), Some(user)) =
                        (tasks.get(job.task), options.users.get(job.user))
                    else {
                        break;
                    };
                    // autonomous runs have no stick: no baseline
                    let baseline = match job.variant {
                        Variant::Autonomous | Variant::Manual => None,
                        _ => baselines.get(&user.index).copied(),
                    };
                    let result = run_one(
                        task,
                        job.variant,
                        user,
                        job.seed,
                        &options.config,
                        baseline,
                        options.recordings.as_deref(),
                    );
                    bar.set_message(format!(
                        "task {} {} user {} seed {}",
                        task.wst.task,
                        job.variant.as_str(),
                        user.index,
                        job.seed
                    ));
                    bar.inc(1);
                    if let Ok(mut d) = done.lock() {
                        d.push(result);
                    }
                }
            };
            let handle = std::thread::Builder::new()
                .name(format!("wst-{i}"))
                .spawn_scoped(scope, worker)
                .map_err(|source| BatteryError::Io {
                    path: PathBuf::from("(worker thread)"),
                    source,
                })?;
            handles.push(handle);
        }
        for h in handles {
            if let Err(panic) = h.join() {
                std::panic::resume_unwind(panic);
            }
        }
        Ok(())
    })?;
    let done = done
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    done.into_iter().collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::wst::users::population;

    /// A run with empty metrics, for report and pairing tests: task `task` in `variant` by
    /// user `user` of the default five, seed index `seed`.
    pub(crate) fn result(task: u8, variant: Variant, user: usize, seed: usize) -> RunResult {
        let users = population(5, None).expect("five users");
        let facts = metrics::TaskFacts {
            true_goal: None,
            optimal_path_m: None,
            max_speed_mps: 1.0,
            dead_band: 0.1,
        };
        RunResult {
            task,
            task_name: format!("task-{task}"),
            variant,
            user: users.get(user).copied().unwrap_or(users[0]),
            seed,
            goals: 3,
            has_pedestrians: false,
            summary: Summary {
                scenario: format!("task-{task}"),
                seed: seed as u64,
                mode: variant.as_str().into(),
                success: true,
                outcome: "success".into(),
                time_s: 10.0,
                ticks: 500,
                collisions: 0,
                collision_ticks: 0,
                min_clearance_m: 0.3,
                interventions: Default::default(),
                distance_m: 5.0,
                final_pose: [0.0; 3],
                final_velocity: [0.0; 2],
                final_clearance_m: 0.3,
                metrics: None,
            },
            metrics: metrics::compute(&[], &facts, None),
            score: 2,
            errors: [Vec::new(), Vec::new()],
            trace: Trace::default(),
            recording: None,
            wall_s: 0.0,
        }
    }
}
