//! SPEC §15, issue 14: explore mode closed loop — the search finds the object, tells it, and
//! the chair stops and stays at rest.

use wheelchair_schemas::EventKind;
use wheelchair_tests::{Run, scenario_path};

/// Two rooms joined by a 1 m door; the object in the far room's far corner: found, the
/// `object_found` event near the object, the mode `stopped`, the chair at rest after it and
/// until the end, no collision.
#[test]
fn explore_finds_the_object_and_stops() {
    let run = Run::file(&scenario_path("explore_1_find_in_rooms.toml"));
    assert_eq!(run.collision_ticks(), 0);
    let found = run.events_where(|k| matches!(k, EventKind::ObjectFound { .. }));
    assert_eq!(
        found.len(),
        1,
        "one find: {:?}",
        run.events.iter().map(|e| &e.kind).collect::<Vec<_>>()
    );
    let EventKind::ObjectFound { object, belief, .. } = &found[0].kind else {
        unreachable!()
    };
    assert!(*belief >= 0.95, "belief in view {belief}");
    assert!(
        (object[0] - 11.0).hypot(object[1] - 6.2) < 2.5,
        "estimate {object:?}"
    );
    let t_found = found[0].t;
    let stopped = run.events_where(|k| {
        matches!(k, EventKind::ModeChanged { to, cause, .. } if to == "stopped" && cause == "object_found")
    });
    assert_eq!(stopped.len(), 1);
    assert_eq!(run.summary.outcome, "found");
    // brakes to rest within 3 s and stays there
    let last = run.last();
    assert!(
        last.t - t_found < 3.0,
        "came to rest {} s after the find",
        last.t - t_found
    );
    // the outcome `found` needs the true chair at rest (below 1 mm/s); the last record holds
    // the velocity measured before the last tick's braking
    assert!(
        last.velocity[0].abs() < 0.02 && last.velocity[1].abs() < 0.02,
        "{:?}",
        last.velocity
    );
    // braking only after the find: the speed never grows again
    let after: Vec<f64> = run
        .ticks
        .iter()
        .filter(|t| t.t > t_found + 0.05)
        .map(|t| t.velocity[0].abs())
        .collect();
    assert!(after.windows(2).all(|w| w[1] <= w[0] + 1e-9), "{after:?}");
    assert_eq!(last.mode, "stopped");
    // the chair searched: it chose poses
    assert!(
        !run.events_where(|k| matches!(k, EventKind::SearchPose { .. }))
            .is_empty()
    );
}

/// The CI slice of `wheelchair search-report`: one object on aws_small_house, both strategies,
/// found and stopped within the time limit.
#[test]
fn search_report_slice_both_strategies_find_and_stop() {
    use wheelchair_agent::search_report::{ReportSpec, report, run};
    // a relative folder, as the command line's default `../shared/maps` is (tests run in
    // `tests/`): the report must place the map right whatever the folder is relative to
    let maps = std::env::var_os("WHEELCHAIR_SHARED_MAPS")
        .map_or_else(|| std::path::PathBuf::from("../../shared/maps"), Into::into);
    assert!(maps.is_dir(), "real maps not found at {}", maps.display());
    let spec = ReportSpec {
        maps: vec![maps.join("aws_small_house")],
        objects: 1,
        starts: 1,
        seed: 1,
        time_limit_s: Some(600.0),
        threads: 2,
        strategies: vec![
            wheelchair_core::search::Strategy::Pomdp,
            wheelchair_core::search::Strategy::Frontier,
        ],
        map_known: false,
        scenarios_dir: None,
    };
    let config = wheelchair_core::config::Config::default();
    let results = run(&spec, &config).unwrap_or_else(|e| panic!("{e:#}"));
    let text = report(&spec, &results);
    assert_eq!(results.len(), 2, "{text}");
    assert!(
        results.iter().all(|r| r.found && r.time_s.is_some()),
        "{text}"
    );
}
