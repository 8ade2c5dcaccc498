//! End-to-end checks of [`super::compute`] on a hand-made run, and the entropy and α of the
//! real joystick logs.

use super::*;

fn sample(t_s: f64, x: f64, joystick: [f64; 2]) -> Sample {
    Sample {
        t_s,
        pose: [x, 0.0, 0.0],
        velocity: [0.0, 0.0],
        joystick,
        cmd_user: [0.0, 0.0],
        cmd_safe: [0.0, 0.0],
        is_collision: false,
        is_attending: Some(true),
        predicted_goal: Some("a".into()),
        is_hard_stop: false,
        intended_goal: None,
        is_in_fight: Some(false),
        is_in_stall: Some(false),
    }
}

/// A 2 s run at 50 Hz (100 ticks, t = 0 … 1.98): the stick is centred for the first 0.5 s,
/// then full forward; the chair drives 0.01 m per tick from tick 25; a contact on ticks
/// 60–61; the user on the task on ticks 80–89; the prediction wrong on ticks 0–24; the
/// emergency layer stops the chair on ticks 30–31 and 34 (one hard stop: 0.06 s apart) and on
/// 70 (a second, 0.72 s later); the user fights the chair on ticks 40–49 and 52–55 (two
/// fights: consecutive ticks only) and is unsticking the chair on ticks 90–99.
fn run() -> Vec<Sample> {
    (0..100)
        .map(|k| {
            let t = k as f64 / 50.0;
            let x = 0.01 * (k as f64 - 25.0).max(0.0);
            let mut s = sample(t, x, if k < 25 { [0.0, 0.0] } else { [1.0, 0.0] });
            s.is_collision = k == 60 || k == 61;
            s.is_attending = Some(!(80..90).contains(&k));
            if k < 25 {
                s.predicted_goal = Some("b".into());
            }
            s.is_hard_stop = [30, 31, 34, 70].contains(&k);
            s.is_in_fight = Some((40..50).contains(&k) || (52..56).contains(&k));
            s.is_in_stall = Some(k >= 90);
            s
        })
        .collect()
}

#[test]
fn every_metric_of_a_hand_made_run() {
    let task = TaskFacts {
        true_goal: Some("a".into()),
        optimal_path_m: Some(0.5),
        max_speed_mps: 1.0,
        dead_band: 0.1,
    };
    let m = compute(&run(), &task, None);
    // T_spent = 1.98 + 1.98/99 = 2.0 s; T_optimal = 0.5 m / 1 m/s = 0.5 s; ratio 0.25
    assert!((m.time_spent_s - 2.0).abs() < 1e-12);
    assert_eq!(m.time_optimal_s, Some(0.5));
    assert!((m.time_ratio.expect("ratio") - 0.25).abs() < 1e-12);
    // one contact episode of two ticks
    assert_eq!((m.collisions, m.collision_ticks), (1, 2));
    assert_eq!(m.hard_stops, 2);
    assert_eq!((m.fights, m.stalls), (Some(2), Some(1)));
    // 10 Hz: slots at 0, 0.1, …, 1.9 → 20 samples; forward 0 for slots 0–4 (ticks 0, 5, …,
    // 20), 1 from slot 5 (tick 25). One departure from the dead band: 1 input in 2 s = 30/min.
    assert_eq!(m.joystick_samples, 20);
    assert_eq!(m.inputs, 1);
    assert!((m.inputs_per_min - 30.0).abs() < 1e-9);
    // forward errors (17 of them, for slots 3–19): the step at slot 5 gives e = 1 (slot 5),
    // −1.5 (slot 6), 0.5 (slot 7), 0 elsewhere (14 zeros). |e| sorted: 14 × 0, 0.5, 1, 1.5;
    // rank round(0.9·16) = 14 → α = 0.5. Bins with α = 0.5: 0 → centre (14), 1 = 2α (> α,
    // ≤ 2.5α) → bin 6, −1.5 = −3α (< −2.5α, ≥ −5α) → bin 1, 0.5 = α (≤ α, > 0.5α) → bin 5.
    assert_eq!(m.alpha_run[0], 0.5);
    assert_eq!(m.alpha_source, AlphaSource::Run);
    assert_eq!(m.error_bins[0], [0, 1, 0, 0, 14, 1, 1, 0, 0]);
    // H = −(14/17·ln(14/17) + 3·1/17·ln(1/17)) / ln 9
    //   = (0.823529·0.194156 + 3·0.058824·2.833213) / 2.197225
    //   = (0.159893 + 0.499980) / 2.197225 = 0.300321
    let h = m.entropy[0].expect("α > 0");
    assert!((h - 0.300321).abs() < 1e-5, "H = {h}");
    // the turn axis never moves: α = 0, no entropy; the mean is the forward axis alone
    assert_eq!(m.alpha_run[1], 0.0);
    assert_eq!(m.entropy[1], None);
    assert!((m.entropy_pct.expect("one axis") - 100.0 * h).abs() < 1e-9);
    // on the task 10 of 100 ticks: η = 0.1; one period in 2 s = 30/min
    assert!((m.neglect_rate.expect("flags") - 0.1).abs() < 1e-12);
    assert_eq!(m.secondary_tasks, Some(1));
    assert!((m.secondary_tasks_per_min.expect("flags") - 30.0).abs() < 1e-9);
    // the chair drives 0.74 m from tick 25 on: every tick before is at 0 driven (decile 0),
    // wrong; 75 of 100 ticks right
    assert!((m.prediction_accuracy.expect("goal") - 0.75).abs() < 1e-12);
    assert!(m.prediction_accuracy_by_decile[0].expect("ticks") < 0.3);
    assert_eq!(m.prediction_accuracy_by_decile[9], Some(1.0));
}

#[test]
fn a_baseline_alpha_scales_the_bins() {
    let task = TaskFacts {
        true_goal: None,
        optimal_path_m: None,
        max_speed_mps: 1.0,
        dead_band: 0.1,
    };
    // with α = 0.1 instead of 0.5: 1 → (0.5, ∞) bin 8, −1.5 → bin 0, 0.5 → (0.25, 0.5] bin 7
    let m = compute(&run(), &task, Some([0.1, 0.1]));
    assert_eq!(m.alpha_source, AlphaSource::Baseline);
    assert_eq!(m.alpha, [0.1, 0.1]);
    assert_eq!(m.alpha_run[0], 0.5);
    assert_eq!(m.error_bins[0], [1, 0, 0, 0, 14, 0, 0, 1, 1]);
    // all-zero turn errors with α = 0.1: every one in the centre, H = 0
    assert_eq!(m.entropy[1], Some(0.0));
    assert_eq!(baseline_alpha(&run()), [0.5, 0.0]);
    assert_eq!(m.time_ratio, None);
    assert_eq!(m.prediction_accuracy, None);
    // no simulated user: no fights, no stalls
    let mut samples = run();
    for s in &mut samples {
        s.is_in_fight = None;
        s.is_in_stall = None;
    }
    let m = compute(&samples, &task, None);
    assert_eq!((m.fights, m.stalls), (None, None));
}

/// A user who meant "b" until tick 25 and "a" after: the prediction (wrong for the run's true
/// goal "a" on ticks 0–24, where it names "b") is right on every tick.
#[test]
fn the_goal_meant_on_each_tick_scores_the_prediction() {
    let task = TaskFacts {
        true_goal: Some("a".into()),
        optimal_path_m: None,
        max_speed_mps: 1.0,
        dead_band: 0.1,
    };
    let mut samples = run();
    for (k, s) in samples.iter_mut().enumerate() {
        s.intended_goal = Some(if k < 25 { "b" } else { "a" }.into());
    }
    let m = compute(&samples, &task, None);
    assert_eq!(m.prediction_accuracy, Some(1.0));
    // without a run-level goal, the ticks' own still count
    let m = compute(
        &samples,
        &TaskFacts {
            true_goal: None,
            ..task
        },
        None,
    );
    assert_eq!(m.prediction_accuracy, Some(1.0));
}

/// The folder of the WHILL CSV logs (GPL-3.0: read at run time, never copied), when present:
/// `$WHEELCHAIR_SHARED_DATA/…`, else `shared/data/…` beside the repository.
fn whill_logs() -> Option<std::path::PathBuf> {
    let from_env = std::env::var_os("WHEELCHAIR_SHARED_DATA").map(std::path::PathBuf::from);
    let beside =
        std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    [from_env, Some(beside)]
        .into_iter()
        .flatten()
        .map(|d| d.join("wheelchair_joystick_whill_ethz/csv_files"))
        .find(|d| d.is_dir())
}

/// `(forward, turn, label)` per line (columns 30, 29 and 31 of COLUMNS.md); lines without the
/// 32 fields or with axes that do not parse are skipped.
fn read_whill(path: &std::path::Path) -> Vec<(f64, f64, String)> {
    let text = std::fs::read_to_string(path).expect("readable log");
    text.lines()
        .filter_map(|line| {
            let f: Vec<&str> = line.trim().split(',').collect();
            if f.len() != 32 {
                return None;
            }
            Some((
                f.get(30)?.trim().parse().ok()?,
                f.get(29)?.trim().parse().ok()?,
                f.get(31)?.trim().to_string(),
            ))
        })
        .collect()
}

/// Prediction errors per axis, within runs of one manoeuvre label (a label change is a new
/// manoeuvre, often after a pause the log does not show). The logs are at 10 Hz already.
fn whill_errors(samples: &[(f64, f64, String)]) -> [Vec<f64>; 2] {
    let mut errors: [Vec<f64>; 2] = Default::default();
    for run in samples.chunk_by(|a, b| a.2 == b.2) {
        let forward: Vec<f64> = run.iter().map(|s| s.0).collect();
        let turn: Vec<f64> = run.iter().map(|s| s.1).collect();
        errors[0].extend(smoothness::prediction_errors(&forward));
        errors[1].extend(smoothness::prediction_errors(&turn));
    }
    errors
}

#[test]
fn entropy_and_alpha_of_the_real_joystick_logs() {
    let Some(folder) = whill_logs() else {
        println!(
            "skipped: no WHILL logs (set WHEELCHAIR_SHARED_DATA to the folder holding \
             wheelchair_joystick_whill_ethz/)"
        );
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(&folder)
        .expect("readable folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no CSV in {}", folder.display());
    println!("| log | errors | α fwd | α turn | H fwd % | H turn % | H % |");
    let mut pooled: [Vec<f64>; 2] = Default::default();
    let mut per_file_h = Vec::new();
    for file in &files {
        let errors = whill_errors(&read_whill(file));
        let alpha = [smoothness::alpha(&errors[0]), smoothness::alpha(&errors[1])];
        let h = [0, 1].map(|axis| {
            entropy::histogram(&errors[axis], alpha[axis])
                .map(|c| entropy::entropy(&c))
                .unwrap_or(f64::NAN)
        });
        per_file_h.push(50.0 * (h[0] + h[1]));
        println!(
            "| {} | {} | {:.3} | {:.3} | {:.1} | {:.1} | {:.1} |",
            file.file_stem()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default(),
            errors[0].len(),
            alpha[0],
            alpha[1],
            100.0 * h[0],
            100.0 * h[1],
            50.0 * (h[0] + h[1])
        );
        for (pool, e) in pooled.iter_mut().zip(&errors) {
            pool.extend(e);
        }
    }
    let alpha = [smoothness::alpha(&pooled[0]), smoothness::alpha(&pooled[1])];
    let h = [0, 1].map(|axis| {
        entropy::histogram(&pooled[axis], alpha[axis])
            .map(|c| entropy::entropy(&c))
            .unwrap_or(f64::NAN)
    });
    let mean_h = per_file_h.iter().sum::<f64>() / per_file_h.len() as f64;
    println!(
        "| all logs pooled | {} | {:.3} | {:.3} | {:.1} | {:.1} | {:.1} |",
        pooled[0].len(),
        alpha[0],
        alpha[1],
        100.0 * h[0],
        100.0 * h[1],
        50.0 * (h[0] + h[1])
    );
    println!("mean of the per-file H: {mean_h:.1} %");
    // the docs' calibration table (docs/simulated-user.md): α ≈ 0.04 / 0.035 pooled
    for axis in 0..2 {
        assert!(
            (0.02..=0.08).contains(&alpha[axis]),
            "axis {axis}: α = {}",
            alpha[axis]
        );
        assert!(
            (0.05..0.95).contains(&h[axis]),
            "axis {axis}: H = {}",
            h[axis]
        );
    }
}
