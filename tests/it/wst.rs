//! SPEC §14 WST battery, reduced for CI to 2 simulated users × 1 seed, 70 runs (the full
//! battery, 5 users × 3 seeds, is `wheelchair wst`: README). What it checks:
//!
//! - the tasks are as revision 2 asks: at least three goals each, the task's own among them,
//!   and the user's goal is not always the nearest;
//! - the safety claims: collaborative and autonomous modes never collide; manual mode with the
//!   emergency layer switched off by configuration collides where the layer prevents it;
//! - the measurements, against the recordings read back and counted here by other means:
//!   hard stops (episodes of `stop` ticks), the simulated user's fights, the time ratio
//!   (optimal path / top speed / time spent);
//! - the pairing: every collaborative run has the manual run of the same task, user and
//!   scenario seed, and the report's paired score difference is the mean of the runs' own.

use std::collections::BTreeMap;
use std::path::Path;

use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::record::metrics::Recording;
use wheelchair_agent::wst::battery::{Battery, Options, load_tasks, run};
use wheelchair_agent::wst::users::population;
use wheelchair_agent::wst::{Variant, paired, report};
use wheelchair_core::geometry::Pose;
use wheelchair_schemas::{EventKind, InterventionKind, TickRecord, UserAction};
use wheelchair_tests::repo_root;

/// Revision 2: at least this many goals per task.
const MIN_GOALS_PER_TASK: usize = 3;
/// Hard-stop ticks less than this apart are one stop (`docs/wst.md`), s.
const HARD_STOP_GAP_S: f64 = 0.5;

/// Hard-stop episodes of a recording's ticks, counted here from the `intervention` field.
fn hard_stops(ticks: &[TickRecord]) -> u64 {
    let mut episodes = 0;
    let mut last_stop_s: Option<f64> = None;
    for t in ticks
        .iter()
        .filter(|t| t.intervention == InterventionKind::Stop)
    {
        if last_stop_s.is_none_or(|last| t.t - last >= HARD_STOP_GAP_S - 1e-9) {
            episodes += 1;
        }
        last_stop_s = Some(t.t);
    }
    episodes
}

/// Fights of a recording: ticks that enter `fighting` from anything but a fight.
fn fights(ticks: &[TickRecord]) -> u64 {
    let in_fight =
        |a: Option<UserAction>| matches!(a, Some(UserAction::Fighting | UserAction::LettingGo));
    ticks
        .windows(2)
        .filter(|w| !in_fight(w[0].user_action) && in_fight(w[1].user_action))
        .count() as u64
        + u64::from(ticks.first().is_some_and(|t| in_fight(t.user_action)))
}

fn ci_battery(dir: &Path) -> Battery {
    let tasks =
        load_tasks(&repo_root().join("config/scenarios/wst")).unwrap_or_else(|e| panic!("{e}"));
    let config = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let options = Options {
        variants: vec![
            Variant::Manual,
            Variant::Collaborative,
            Variant::Autonomous,
            Variant::ManualEmergencyOff,
        ],
        users: population(2, Some(&[0.02, 0.35])).unwrap_or_else(|e| panic!("{e}")),
        seeds: 1,
        config,
        recordings: Some(dir.to_path_buf()),
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        show_progress: false,
    };
    run(&tasks, &options).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn spec14_wst_tasks_have_distractor_goals_placed_as_in_a_room() {
    let tasks =
        load_tasks(&repo_root().join("config/scenarios/wst")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tasks.len(), 10, "ten WST tasks");
    let mut own_not_nearest = Vec::new();
    for task in &tasks {
        let s = &task.scenario;
        assert!(
            s.goals.len() >= MIN_GOALS_PER_TASK,
            "task {}: {} goals",
            task.wst.task,
            s.goals.len()
        );
        let own = s.success.as_ref().map(|g| g.goal.clone());
        assert!(
            own.as_ref().is_some_and(|id| s.goal(id).is_some()),
            "task {}: its own goal is among its goals",
            task.wst.task
        );
        let distance = |p: &Pose| p.distance_to(&s.chair.pose);
        let nearest = s
            .goals
            .iter()
            .min_by(|a, b| distance(&a.pose).total_cmp(&distance(&b.pose)))
            .map(|g| g.id.clone());
        if nearest != own {
            own_not_nearest.push(task.wst.task);
        }
    }
    assert!(
        own_not_nearest.len() >= 5,
        "the user's goal is the nearest in too many tasks; not nearest in {own_not_nearest:?}"
    );
}

#[test]
fn spec14_wst_battery_is_safe_and_measured_paired() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let battery = ci_battery(dir.path());
    // autonomous runs for one user only: nobody drives them
    assert_eq!(battery.results.len(), 10 * 3 * 2 + 10);
    assert!(battery.of(Variant::Autonomous).all(|r| r.user.index == 0));

    // safety
    let collisions = |v: Variant| -> Vec<String> {
        battery
            .of(v)
            .filter(|r| r.metrics.collisions > 0)
            .map(|r| {
                format!(
                    "task {} user {}: {}",
                    r.task, r.user.index, r.metrics.collisions
                )
            })
            .collect()
    };
    assert_eq!(
        collisions(Variant::Collaborative),
        Vec::<String>::new(),
        "collaborative"
    );
    assert_eq!(
        collisions(Variant::Autonomous),
        Vec::<String>::new(),
        "autonomous"
    );
    assert_eq!(
        collisions(Variant::Manual),
        Vec::<String>::new(),
        "manual, layer on"
    );
    assert!(
        !collisions(Variant::ManualEmergencyOff).is_empty(),
        "with the emergency layer off the same users should collide"
    );

    // the measurements, recounted from each recording's lines
    for r in &battery.results {
        let file = r.recording.as_ref().unwrap_or_else(|| panic!("recorded"));
        let recording = Recording::read(file).unwrap_or_else(|e| panic!("{e}"));
        let what = format!(
            "task {} {} user {}",
            r.task,
            r.variant.as_str(),
            r.user.index
        );
        let written = recording
            .summary
            .as_ref()
            .and_then(|s| s.metrics.as_ref())
            .unwrap_or_else(|| panic!("{what}: the summary line carries the metrics"));
        let counted = hard_stops(&recording.ticks);
        assert_eq!(r.metrics.hard_stops, counted, "{what}: hard stops");
        assert_eq!(written.hard_stops, counted, "{what}: hard stops written");
        let has_user = recording.ticks.iter().all(|t| t.user_action.is_some());
        let expected_fights = has_user.then(|| fights(&recording.ticks));
        assert_eq!(r.metrics.fights, expected_fights, "{what}: fights");
        assert_eq!(
            has_user,
            r.variant != Variant::Autonomous,
            "{what}: a simulated user drives every mode but autonomous"
        );
        // T_optimal / T_spent from the start event and the summary's time
        let optimal_m = recording.events.iter().find_map(|e| match &e.kind {
            EventKind::Start { optimal_path_m, .. } => *optimal_path_m,
            _ => None,
        });
        let ratio = optimal_m.map(|m| m / 1.0 / r.summary.time_s);
        match (ratio, r.metrics.time_ratio) {
            (Some(expected), Some(got)) => {
                assert!(
                    (expected - got).abs() < 1e-9,
                    "{what}: time ratio {got} vs {expected}"
                )
            }
            other => panic!("{what}: time ratio {other:?}"),
        }
        // the simulator's own collision count (physics steps) and the metric (ticks) agree
        assert_eq!(
            r.metrics.collisions > 0,
            r.summary.collisions > 0,
            "{what}: collisions"
        );
    }

    // pairing: same task, user and scenario seed in both modes
    let pairs = paired::pairs(&battery, Variant::Manual, Variant::Collaborative);
    assert_eq!(pairs.len(), 10 * 2);
    for p in &pairs {
        assert_eq!(
            (p.a.task, p.a.user.index, p.a.summary.seed),
            (p.b.task, p.b.user.index, p.b.summary.seed)
        );
    }
    let mut scores: BTreeMap<Variant, f64> = BTreeMap::new();
    for r in battery
        .of(Variant::Manual)
        .chain(battery.of(Variant::Collaborative))
    {
        *scores.entry(r.variant).or_default() += f64::from(r.score) / 20.0;
    }
    let expected = format!(
        "{:+.2}",
        scores[&Variant::Collaborative] - scores[&Variant::Manual]
    );
    let md = report::markdown(&battery, "");
    let overall = md
        .lines()
        .skip_while(|l| !l.starts_with("### all users (20 pairs)"))
        .find(|l| l.starts_with("| WST score"))
        .unwrap_or_else(|| panic!("no overall paired score row:\n{md}"));
    assert!(
        overall.contains(&format!("| {expected} [")),
        "overall score difference {expected} with its interval: {overall}"
    );
    for level in ["tremor 0.02 (10 pairs)", "tremor 0.35 (10 pairs)"] {
        assert!(md.contains(&format!("### {level}")), "no group {level}");
    }
    assert!(md.contains("## Targets (issue 10)"));
    assert!(md.contains("## Autonomous: passes per task"));

    // the manual runs' fights: a chair that does what its user tells it (the emergency layer
    // only scales the command down) is not fought
    let manual_fights: u64 = battery
        .of(Variant::Manual)
        .filter_map(|r| r.metrics.fights)
        .sum();
    assert_eq!(manual_fights, 0, "fights in manual mode");
}
