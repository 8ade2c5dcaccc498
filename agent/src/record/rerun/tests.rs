//! The Rerun recording, read back by an independent reader: the `rerun` command line of the
//! `rerun-sdk` Python package at the Rust crate's version (SPEC §13; issue 6, "What must be
//! shown"). The test installs nothing: without that tool it fails and says how to get it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

use wheelchair_core::geometry::Pose;
use wheelchair_core::map::{GridGeometry, OccupancyGrid};
use wheelchair_schemas::{EventKind, RecordLine};

use super::*;
use crate::config_file::ConfigSource;
use crate::record::{Fanout, JsonlWriter};
use crate::scenario::Scenario;
use crate::sim::Simulator;

/// The version of the `rerun` crate in the workspace's Cargo.toml; the reader must match it.
const RERUN_VERSION: &str = "0.36.3";

/// `$RERUN_CLI`, or `rerun` from `PATH`.
fn rerun_cli() -> String {
    std::env::var("RERUN_CLI").unwrap_or_else(|_| "rerun".into())
}

/// Runs the reader; panics with the install command when it is missing or the wrong version.
fn run_rerun(args: &[&str]) -> (bool, String) {
    let cli = rerun_cli();
    let install = format!(
        "this test reads the .rrd back with the `rerun` command line of the Python package: \
         `pip install rerun-sdk=={RERUN_VERSION}` (or point RERUN_CLI at that `rerun`)"
    );
    let out = Command::new(&cli)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `{cli}`: {e}; {install}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    if args == ["--version"] {
        assert!(
            out.status.success() && stdout.contains(&format!(" {RERUN_VERSION} ")),
            "`{cli} --version` says {stdout:?} {stderr:?}, expected {RERUN_VERSION}; {install}"
        );
    }
    (out.status.success(), format!("{stdout}\n{stderr}"))
}

/// Per entity, per `Archetype:component` column, the rows of the chunks holding it, from
/// `rerun rrd print` lines such as
/// `Chunk(…) with 3 rows (1.0 KiB) - /cmd/user/v - data columns: [Scalars:scalars]` (columns
/// separated by spaces).
fn entities_of(print: &str) -> BTreeMap<String, BTreeMap<String, u64>> {
    let mut entities: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
    for line in print.lines().filter(|l| l.starts_with("Chunk(")) {
        let rows = line
            .split(" with ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|n| n.parse::<u64>().ok())
            .unwrap_or_else(|| panic!("no row count in {line:?}"));
        let mut parts = line.split(" - ");
        let path = parts
            .nth(1)
            .unwrap_or_else(|| panic!("no entity in {line:?}"));
        let columns = parts
            .next()
            .and_then(|c| c.strip_prefix("data columns: ["))
            .and_then(|c| c.strip_suffix(']'))
            .unwrap_or("");
        let entry = entities.entry(path.to_owned()).or_default();
        for column in columns.split_whitespace() {
            *entry.entry(column.to_owned()).or_default() += rows;
        }
    }
    entities
}

/// The timelines under `Num chunks per index` in `rerun rrd stats`.
fn timelines_of(stats: &str) -> BTreeSet<String> {
    stats
        .lines()
        .skip_while(|l| l.trim() != "Num chunks per index")
        .skip(2)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split(':').next())
        .map(|name| name.trim().to_owned())
        .collect()
}

/// The rows of `column` of the entity `path` (0 when absent).
fn rows_of(entities: &BTreeMap<String, BTreeMap<String, u64>>, path: &str, column: &str) -> u64 {
    entities
        .get(path)
        .and_then(|columns| columns.get(column))
        .copied()
        .unwrap_or(0)
}

/// What SPEC §13 asks of every recording, checked by the independent reader: it verifies; the
/// map, the chair pose and footprint, the forward-simulated footprints, goals, a belief series
/// per goal of `goals`, commands, laser points and events are there; one chair transform and
/// one `cmd/safe` sample per tick (`ticks`); the `sim_time`, `tick` and `log_time` timelines.
fn assert_spec13_entities(rrd: &str, goals: &[&str], ticks: u64) {
    let (verified, verify) = run_rerun(&["rrd", "verify", rrd]);
    assert!(verified, "`rerun rrd verify` failed:\n{verify}");

    let (printed, print) = run_rerun(&["rrd", "print", rrd]);
    assert!(printed, "`rerun rrd print` failed:\n{print}");
    let entities = entities_of(&print);
    let rows = |path: &str, column: &str| rows_of(&entities, path, column);
    let beliefs: Vec<String> = goals.iter().map(|g| format!("/belief/{g}")).collect();
    let mut expected: Vec<(&str, &str)> = vec![
        ("/world", "ViewCoordinates:xyz"),
        ("/world/map", "GridMap:data"),
        ("/world/chair", "Transform3D:translation"),
        ("/world/chair/footprint", "LineStrips3D:strips"),
        ("/world/goals", "Points3D:labels"),
        ("/world/emergency/simulated", "LineStrips3D:strips"),
        ("/world/emergency/safe_pose", "LineStrips3D:strips"),
        ("/world/emergency/collision_pose", "LineStrips3D:strips"),
        ("/world/laser", "Points3D:positions"),
        ("/world/pedestrians", "Points3D:positions"),
        ("/cmd/user/v", "Scalars:scalars"),
        ("/cmd/user/w", "Scalars:scalars"),
        ("/cmd/assisted/v", "Scalars:scalars"),
        ("/cmd/assisted/w", "Scalars:scalars"),
        ("/cmd/safe/v", "Scalars:scalars"),
        ("/cmd/safe/w", "Scalars:scalars"),
        ("/safety/clearance_m", "Scalars:scalars"),
        ("/events", "TextLog:text"),
    ];
    expected.extend(beliefs.iter().map(|b| (b.as_str(), "Scalars:scalars")));
    let missing: Vec<String> = expected
        .iter()
        .filter(|(path, column)| rows(path, column) == 0)
        .map(|(path, column)| format!("{path} [{column}]"))
        .collect();
    assert!(
        missing.is_empty(),
        "missing from the .rrd:\n  {}\nfound:\n  {}",
        missing.join("\n  "),
        entities
            .iter()
            .map(|(path, columns)| format!("{path} {columns:?}"))
            .collect::<Vec<_>>()
            .join("\n  ")
    );
    assert_eq!(
        rows("/world/chair", "Transform3D:translation"),
        ticks,
        "chair transforms vs ticks"
    );
    assert_eq!(
        rows("/cmd/safe/v", "Scalars:scalars"),
        ticks,
        "cmd_safe scalars vs ticks"
    );

    let (counted, stats) = run_rerun(&["rrd", "stats", rrd]);
    assert!(counted, "`rerun rrd stats` failed:\n{stats}");
    let timelines = timelines_of(&stats);
    for timeline in ["sim_time", "tick", "log_time"] {
        assert!(
            timelines.contains(timeline),
            "timeline {timeline} missing; the reader found {timelines:?}"
        );
    }
}

/// `wheelchair agent --rrd`: the agent's recording, drawn on its own thread while the loop runs
/// in real time, has the same entities and timelines, with one chair transform per tick the
/// loop ran, less the lines it counted as dropped (a recorder that fell behind).
#[test]
fn agent_rrd_read_back_by_the_rerun_cli_has_the_entities_and_timelines() {
    use crate::runtime::{AgentOptions, SourceSpec};
    use wheelchair_schemas::keys::ChairId;

    run_rerun(&["--version"]);
    let dir = tempfile::tempdir().expect("temp dir");
    let rrd = dir.path().join("agent.rrd");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/demo.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let source = ConfigSource::built_in();
    let config = source
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .expect("valid config");
    let agent = source
        .agent_config(config.control_rate_hz)
        .expect("agent config");
    // a peer alone on a free loopback port, finding nobody
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let mut zenoh = zenoh::Config::default();
    for (key, value) in [
        ("mode", r#""peer""#.to_string()),
        ("listen/endpoints", format!(r#"["tcp/127.0.0.1:{port}"]"#)),
        ("scouting/multicast/enabled", "false".to_string()),
    ] {
        zenoh.insert_json5(key, &value).expect("zenoh config");
    }
    let options = AgentOptions {
        chair: ChairId::parse("chair-rrd").expect("chair id"),
        config,
        agent,
        source: SourceSpec::Sim(Box::new(scenario)),
        duration: None,
        zenoh,
        rerun: RerunSinks {
            rrd: Some(rrd.clone()),
            connect_url: None,
        },
        goals_file: None,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let status = runtime.block_on(async {
        let within = std::time::Duration::from_secs(30);
        let mut handle = tokio::time::timeout(within, crate::runtime::start(options))
            .await
            .expect("the agent starts within 30 s")
            .expect("the agent starts");
        // three seconds of the demo: the chair drives, the laser scans, beliefs move
        tokio::time::timeout(within, handle.status.wait_for(|s| s.t >= 3.0))
            .await
            .expect("3 s of ticks within 30 s")
            .expect("status");
        handle.stop();
        tokio::time::timeout(within, handle.finished())
            .await
            .expect("the agent stops within 30 s")
            .expect("the agent stops")
    });
    assert!(status.tick >= 150, "{status:?}");
    let rrd = rrd.to_str().expect("utf-8 path");
    assert_spec13_entities(
        rrd,
        &["door", "window"],
        status.tick - status.dropped_recording_lines[0],
    );
}

/// Runs a scenario to a JSONL file and an .rrd file at once, as `wheelchair sim --rrd` does.
fn record(scenario: &str, dir: &Path) -> (std::path::PathBuf, Vec<RecordLine>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config/scenarios")
        .join(scenario);
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let config = ConfigSource::built_in()
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .expect("valid config");
    let rrd = dir.join("run.rrd");
    let jsonl = dir.join("run.jsonl");
    let sinks = RerunSinks {
        rrd: Some(rrd.clone()),
        connect_url: None,
    };
    let mut simulator = Simulator::new(scenario, config).expect("scenario runs");
    let mut recorders = Fanout {
        first: JsonlWriter::create(&jsonl).expect("jsonl"),
        second: RerunRecorder::create(&sinks, &simulator.scenario().name).expect("rrd"),
    };
    simulator.run(&mut recorders).expect("recorded");
    recorders.first.finish().expect("jsonl flushed");
    recorders.second.finish().expect("rrd flushed");
    let lines = std::fs::read_to_string(&jsonl)
        .expect("jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("line parses"))
        .collect();
    (rrd, lines)
}

/// SPEC §13: the map, the chair pose and footprint, the forward-simulated footprints, goals,
/// beliefs, commands, laser points and events are in the .rrd, on `sim_time`, `tick` and
/// `log_time`, as an independent reader sees them; one chair transform per JSONL tick line.
#[test]
fn spec13_rrd_read_back_by_the_rerun_cli_has_the_entities_and_timelines() {
    run_rerun(&["--version"]);
    let dir = tempfile::tempdir().expect("temp dir");
    // demo: two goals, a pedestrian, walls, a laser; the run ends on success
    let (rrd, lines) = record("demo.toml", dir.path());
    let rrd = rrd.to_str().expect("utf-8 path");
    let ticks = lines
        .iter()
        .filter(|l| matches!(l, RecordLine::Tick(_)))
        .count() as u64;
    let events = lines
        .iter()
        .filter(|l| matches!(l, RecordLine::Event(_)))
        .count() as u64;

    assert_spec13_entities(rrd, &["door", "window"], ticks);
    // every event line and the summary are text lines
    let (_, print) = run_rerun(&["rrd", "print", rrd]);
    assert_eq!(
        rows_of(&entities_of(&print), "/events", "TextLog:text"),
        events + 1,
        "text lines vs JSONL events + summary"
    );
}

#[test]
fn the_map_image_starts_with_the_grids_top_row_and_unknown_is_255() {
    // 2 × 2 grid, row 0 (bottom) = [free, occupied], row 1 (top) = [unknown, 50]
    let grid = OccupancyGrid {
        geometry: GridGeometry {
            width: 2,
            height: 2,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, 0.0),
        },
        data: vec![0, 100, -1, 50],
    };
    assert_eq!(grid_bytes_top_row_first(&grid), vec![255, 50, 0, 100]);
}

#[test]
fn laser_returns_land_in_the_map_frame() {
    // sensor at (1, 2) facing +y; beams at −90°, 0°, +90° of 1 m, no hit, 2 m
    let scan = LaserScan {
        stamp_s: 0.0,
        sensor_pose: Pose::new(1.0, 2.0, std::f64::consts::FRAC_PI_2),
        angle_min_rad: -std::f64::consts::FRAC_PI_2,
        angle_increment_rad: std::f64::consts::FRAC_PI_2,
        range_max_m: 5.0,
        ranges: vec![1.0, f64::INFINITY, 2.0],
    };
    let points = laser_points(&scan);
    // −90° of +y is +x: (2, 2); +90° of +y is −x: 2 m → (−1, 2)
    let expected = [[2.0_f32, 2.0, 0.0], [-1.0, 2.0, 0.0]];
    assert_eq!(points.len(), expected.len(), "{points:?}");
    for (p, e) in points.iter().zip(expected) {
        assert!(
            (p[0] - e[0]).abs() < 1e-6 && (p[1] - e[1]).abs() < 1e-6,
            "{points:?} vs {expected:?}"
        );
    }
}

#[test]
fn events_print_as_their_name_and_fields() {
    let event = EventRecord {
        t: 1.0,
        kind: EventKind::GoalReached { id: "door".into() },
    };
    assert_eq!(
        event_text(&event),
        ("goal_reached".to_owned(), r#"{"id":"door"}"#.to_owned())
    );
}
