//! SPEC §14 WST battery, reduced to 2 simulated users: the safety claims of the issue.
//! Collaborative and autonomous modes never collide; manual mode with the emergency layer
//! switched off by configuration collides where the layer, switched on, prevents it.

use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::wst::Variant;
use wheelchair_agent::wst::battery::{Options, load_tasks, run};
use wheelchair_agent::wst::users::population;
use wheelchair_tests::repo_root;

#[test]
fn spec14_wst_battery_collaborative_and_autonomous_never_collide() {
    let tasks =
        load_tasks(&repo_root().join("config/scenarios/wst")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tasks.len(), 10, "ten WST tasks");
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
        config,
        recordings: None,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        show_progress: false,
    };
    let battery = run(&tasks, &options).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(battery.results.len(), 10 * 4 * 2);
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
    let off = collisions(Variant::ManualEmergencyOff);
    assert!(
        !off.is_empty(),
        "with the emergency layer off the same users should collide"
    );
    // the summary line's metrics are the ones the battery computed (one code path)
    for r in &battery.results {
        let m = r
            .summary
            .metrics
            .as_ref()
            .expect("the summary carries the metrics");
        assert_eq!(m.collisions, r.metrics.collisions);
        // the simulator counts episodes at its physics steps, the metrics at ticks
        assert_eq!(
            m.collisions > 0,
            r.summary.collisions > 0,
            "task {} {}",
            r.task,
            r.variant.as_str()
        );
        assert_eq!(m.time_ratio, r.metrics.time_ratio);
    }
    // collaborative runs name their true goal most of the time (distractor goals in tasks 3
    // and 8; a shaky user can mislead prediction on one task, so the mean is checked)
    let accuracies: Vec<f64> = battery
        .of(Variant::Collaborative)
        .filter_map(|r| r.metrics.prediction_accuracy)
        .collect();
    let mean = accuracies.iter().sum::<f64>() / accuracies.len() as f64;
    assert!(
        mean > 0.8,
        "mean prediction accuracy {mean}: {accuracies:?}"
    );
}
