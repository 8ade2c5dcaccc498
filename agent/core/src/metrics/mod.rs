//! The evaluation metrics of SPEC §14 (thesis §6.5.4), computed from plain numbers: a time
//! series of tick [`Sample`]s and the [`TaskFacts`] of the run. One file per metric family:
//!
//! | file | metrics |
//! |---|---|
//! | [`resample`] | the fixed-period joystick series every joystick metric is computed on |
//! | [`smoothness`] | the second-order prediction error, α (90th percentile of its magnitude) |
//! | [`entropy`] | Nakayama's behavioural entropy H over 9 bins scaled by α |
//! | [`time_ratio`] | `T_optimal / T_spent` |
//! | [`collisions`] | contact episodes and ticks |
//! | [`episodes`] | hard stops of the emergency layer; the simulated user's fights and stalls |
//! | [`inputs`] | joystick inputs (departures from the dead band) per minute |
//! | [`attention`] | neglect rate and secondary-task rate |
//! | [`prediction_accuracy`] | share of ticks whose most probable goal is the true one, by decile of the path |
//! | [`paired`] | paired differences of two conditions with Student-t 95 % intervals (the WST report) |
//!
//! **Sampling.** The thesis and Nakayama et al. (1999) predict the stick at a fixed period; the
//! control loop runs at 50 Hz but people move a stick much more slowly, and the real joystick logs
//! of `../shared/data` are at 10 Hz. So every joystick metric (α, H, inputs) is computed on the
//! stick resampled at [`JOYSTICK_PERIOD_S`] = 0.1 s by sample-and-hold ([`resample`]), and the
//! real logs are used as they are (they already are at 10 Hz).
//!
//! This module knows nothing of recordings, JSON or files: the agent turns a recording's lines
//! into samples (`wheelchair_agent::record::metrics`), and the simulator does the same with the
//! lines it writes, so the summary line and `wheelchair metrics FILE` share one code path.

pub mod attention;
pub mod collisions;
pub mod entropy;
pub mod episodes;
pub mod inputs;
pub mod paired;
pub mod prediction_accuracy;
pub mod resample;
pub mod smoothness;
pub mod time_ratio;

/// The period every joystick metric is computed at, s (10 Hz, the real logs' rate).
pub const JOYSTICK_PERIOD_S: f64 = 0.1;

/// One control tick as the metrics need it. Axes `[forward, turn]` in [−1, 1]; commands and
/// velocities `[v, w]` in m/s and rad/s; poses `[x, y, theta]` in the map frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// time of the tick, s
    pub t_s: f64,
    pub pose: [f64; 3],
    pub velocity: [f64; 2],
    pub joystick: [f64; 2],
    pub cmd_user: [f64; 2],
    pub cmd_safe: [f64; 2],
    /// the chair touched an obstacle during the tick
    pub is_collision: bool,
    /// whether the (simulated) user attended to driving; `None` when nobody is known to drive
    pub is_attending: Option<bool>,
    /// the goal of highest belief; `None` when there are no goals or the top is tied
    pub predicted_goal: Option<String>,
    /// the emergency layer or a fail-safe replaced the command by zero (intervention `stop`)
    pub is_hard_stop: bool,
    /// the goal the (simulated) user meant on this tick, when known; else the run's true goal
    /// ([`TaskFacts::true_goal`]) counts
    pub intended_goal: Option<String>,
    /// whether the simulated user was fighting a chair that pulled the wrong way (pushing
    /// harder, or letting go of it); `None` without a simulated user
    pub is_in_fight: Option<bool>,
    /// whether the simulated user was recovering from a chair that would not move (backing
    /// off, turning); `None` without a simulated user
    pub is_in_stall: Option<bool>,
}

/// What is known of the run beyond its ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFacts {
    /// the goal the driver meant (the simulated user's goal, else the success goal)
    pub true_goal: Option<String>,
    /// length of the shortest collision-free path from the start to the goal, m
    pub optimal_path_m: Option<f64>,
    /// the speed `T_optimal` assumes, m/s
    pub max_speed_mps: f64,
    /// radial joystick dead band, normalised deflection
    pub dead_band: f64,
}

/// Where the α that scales the entropy bins came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AlphaSource {
    /// the same person's manual-mode baseline
    Baseline,
    /// the run itself
    Run,
}

impl AlphaSource {
    pub fn as_str(self) -> &'static str {
        match self {
            AlphaSource::Baseline => "baseline",
            AlphaSource::Run => "run",
        }
    }
}

/// Every metric of one run. Per-axis values are `[forward, turn]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// time from the first tick to the end of the last, s
    pub time_spent_s: f64,
    pub time_optimal_s: Option<f64>,
    /// `T_optimal / T_spent`, in [0, 1] for a feasible optimum
    pub time_ratio: Option<f64>,
    /// contact episodes (contacts less than [`collisions::EPISODE_GAP_S`] apart count once)
    pub collisions: u64,
    pub collision_ticks: u64,
    /// episodes of the `stop` intervention ([`episodes::HARD_STOP_GAP_S`] merges flicker)
    pub hard_stops: u64,
    /// episodes of the simulated user fighting the chair; `None` without a simulated user
    pub fights: Option<u64>,
    /// episodes of the simulated user recovering from a stall; `None` without one
    pub stalls: Option<u64>,
    /// departures of the stick from the dead band ([`inputs`])
    pub inputs: u64,
    pub inputs_per_min: f64,
    /// α of the run's own stick, per axis
    pub alpha_run: [f64; 2],
    /// α that scaled the entropy bins, per axis, and where it came from
    pub alpha: [f64; 2],
    pub alpha_source: AlphaSource,
    /// H per axis in [0, 1]; `None` when α is 0 or there are fewer than 4 samples
    pub entropy: [Option<f64>; 2],
    /// mean of the two axes' H, in %
    pub entropy_pct: Option<f64>,
    /// counts of the prediction errors in the 9 bins, per axis (for histograms)
    pub error_bins: [[u64; entropy::BINS]; 2],
    /// share of the time on the secondary task; `None` without attention data
    pub neglect_rate: Option<f64>,
    /// secondary-task periods begun
    pub secondary_tasks: Option<u64>,
    pub secondary_tasks_per_min: Option<f64>,
    /// share of ticks (with goals) whose most probable goal is the true one
    pub prediction_accuracy: Option<f64>,
    /// the same per tenth of the path driven
    pub prediction_accuracy_by_decile: [Option<f64>; prediction_accuracy::DECILES],
    /// joystick samples at [`JOYSTICK_PERIOD_S`]
    pub joystick_samples: usize,
}

/// Computes every metric of a run. `baseline_alpha`: α of the same person's manual-mode run,
/// which then scales the entropy bins (else the run's own α does). Samples must be in time
/// order.
pub fn compute(samples: &[Sample], task: &TaskFacts, baseline_alpha: Option<[f64; 2]>) -> Metrics {
    let time_spent_s = time_spent_s(samples);
    let axes = resample::hold(
        samples.iter().map(|s| (s.t_s, s.joystick)),
        JOYSTICK_PERIOD_S,
    );
    let forward: Vec<f64> = axes.iter().map(|a| a[0]).collect();
    let turn: Vec<f64> = axes.iter().map(|a| a[1]).collect();
    let errors = [
        smoothness::prediction_errors(&forward),
        smoothness::prediction_errors(&turn),
    ];
    let alpha_run = [smoothness::alpha(&errors[0]), smoothness::alpha(&errors[1])];
    let (alpha, alpha_source) = match baseline_alpha {
        Some(a) => (a, AlphaSource::Baseline),
        None => (alpha_run, AlphaSource::Run),
    };
    let AxesEntropy {
        entropy,
        entropy_pct,
        error_bins,
    } = entropy_of(&errors, alpha);
    let inputs = inputs::count(&axes, task.dead_band);
    let per_min = |n: u64| {
        if time_spent_s > 0.0 {
            n as f64 * 60.0 / time_spent_s
        } else {
            0.0
        }
    };
    let flags: Vec<Option<bool>> = samples.iter().map(|s| s.is_attending).collect();
    let attention = attention::measure(&flags);
    let time_optimal_s = task
        .optimal_path_m
        .and_then(|d| time_ratio::optimal_time_s(d, task.max_speed_mps));
    let collision_flags: Vec<(f64, bool)> =
        samples.iter().map(|s| (s.t_s, s.is_collision)).collect();
    let contacts = collisions::count(&collision_flags);
    let accuracy = samples.iter().any(|s| meant(s, task).is_some()).then(|| {
        prediction_accuracy::measure(samples.iter().filter_map(|s| {
            meant(s, task).map(|goal| ([s.pose[0], s.pose[1]], s.predicted_goal.as_deref(), goal))
        }))
    });
    let hard_stops = episodes::count(
        samples.iter().map(|s| (s.t_s, s.is_hard_stop)),
        episodes::HARD_STOP_GAP_S,
    );
    Metrics {
        time_spent_s,
        time_optimal_s,
        time_ratio: time_optimal_s.and_then(|t| time_ratio::ratio(t, time_spent_s)),
        collisions: contacts.episodes,
        collision_ticks: contacts.ticks,
        hard_stops,
        fights: episodes::count_known(samples.iter().map(|s| (s.t_s, s.is_in_fight))),
        stalls: episodes::count_known(samples.iter().map(|s| (s.t_s, s.is_in_stall))),
        inputs,
        inputs_per_min: per_min(inputs),
        alpha_run,
        alpha,
        alpha_source,
        entropy,
        entropy_pct,
        error_bins,
        neglect_rate: attention.map(|a| a.neglect_rate),
        secondary_tasks: attention.map(|a| a.tasks_begun),
        secondary_tasks_per_min: attention.map(|a| per_min(a.tasks_begun)),
        prediction_accuracy: accuracy.as_ref().and_then(|a| a.overall),
        prediction_accuracy_by_decile: accuracy
            .map(|a| a.by_decile)
            .unwrap_or([None; prediction_accuracy::DECILES]),
        joystick_samples: axes.len(),
    }
}

/// The goal the driver meant on a tick: the tick's own, else the run's.
fn meant<'a>(sample: &'a Sample, task: &'a TaskFacts) -> Option<&'a str> {
    sample
        .intended_goal
        .as_deref()
        .or(task.true_goal.as_deref())
}

/// The entropy of both axes' prediction errors with the bins scaled by `alpha`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxesEntropy {
    /// per axis, in [0, 1]; `None` where α is not positive
    pub entropy: [Option<f64>; 2],
    /// the mean of the axes that have one, %
    pub entropy_pct: Option<f64>,
    pub error_bins: [[u64; entropy::BINS]; 2],
}

/// H of each axis' errors with its α, and their mean in % (the number the thesis reports).
pub fn entropy_of(errors: &[Vec<f64>; 2], alpha: [f64; 2]) -> AxesEntropy {
    let histograms = [
        entropy::histogram(&errors[0], alpha[0]),
        entropy::histogram(&errors[1], alpha[1]),
    ];
    let h = [
        histograms[0].as_ref().map(entropy::entropy),
        histograms[1].as_ref().map(entropy::entropy),
    ];
    AxesEntropy {
        entropy: h,
        entropy_pct: match h {
            [Some(f), Some(t)] => Some(50.0 * (f + t)),
            [Some(one), None] | [None, Some(one)] => Some(100.0 * one),
            [None, None] => None,
        },
        error_bins: [
            histograms[0].unwrap_or_default(),
            histograms[1].unwrap_or_default(),
        ],
    }
}

/// The signed prediction errors of a run's stick at [`JOYSTICK_PERIOD_S`], per axis; pool
/// several runs' errors and take [`smoothness::alpha`] for a person's baseline α.
pub fn joystick_errors(samples: &[Sample]) -> [Vec<f64>; 2] {
    let axes = resample::hold(
        samples.iter().map(|s| (s.t_s, s.joystick)),
        JOYSTICK_PERIOD_S,
    );
    let axis = |i: usize| {
        let series: Vec<f64> = axes.iter().map(|a| a[i]).collect();
        smoothness::prediction_errors(&series)
    };
    [axis(0), axis(1)]
}

/// α of a run's stick alone, per axis (a manual baseline for [`compute`]).
pub fn baseline_alpha(samples: &[Sample]) -> [f64; 2] {
    let [forward, turn] = joystick_errors(samples);
    [smoothness::alpha(&forward), smoothness::alpha(&turn)]
}

/// From the first tick to the end of the last: `t_last − t_first` plus one mean tick period
/// (a tick at `t` stands for `[t, t + dt)`); 0 for fewer than two samples.
pub fn time_spent_s(samples: &[Sample]) -> f64 {
    match (samples.first(), samples.last()) {
        (Some(first), Some(last)) if samples.len() >= 2 => {
            let span = last.t_s - first.t_s;
            span + span / (samples.len() - 1) as f64
        }
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests;
