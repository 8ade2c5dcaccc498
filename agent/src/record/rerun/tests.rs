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
/// map (an image under the mirror that turns it north up), the chair pose and footprint, the
/// forward-simulated footprints, goals, the planned path, a belief series per goal of `goals`,
/// commands, interventions, laser points and events are there, drawn with 2D archetypes; one
/// chair transform and one `cmd/safe` sample per tick (`ticks`); the `sim_time`, `tick` and
/// `log_time` timelines.
fn assert_spec13_entities(rrd: &str, goals: &[&str], ticks: u64) {
    let (verified, verify) = run_rerun(&["rrd", "verify", rrd]);
    assert!(verified, "`rerun rrd verify` failed:\n{verify}");

    let (printed, print) = run_rerun(&["rrd", "print", rrd]);
    assert!(printed, "`rerun rrd print` failed:\n{print}");
    let entities = entities_of(&print);
    let rows = |path: &str, column: &str| rows_of(&entities, path, column);
    let beliefs: Vec<String> = goals.iter().map(|g| format!("/belief/{g}")).collect();
    let mut expected: Vec<(&str, &str)> = vec![
        ("/world", "Transform3D:scale"),
        ("/world/map", "Image:buffer"),
        ("/world/map", "Transform3D:scale"),
        ("/world/chair", "Transform3D:translation"),
        ("/world/chair/footprint", "LineStrips2D:strips"),
        ("/world/goals", "Points2D:labels"),
        ("/world/emergency/simulated", "LineStrips2D:strips"),
        ("/world/emergency/safe_pose", "LineStrips2D:strips"),
        ("/world/emergency/collision_pose", "LineStrips2D:strips"),
        ("/world/laser", "Points2D:positions"),
        ("/world/pedestrians", "Points2D:positions"),
        ("/world/path", "LineStrips2D:strips"),
        ("/world/path", "LineStrips2D:labels"),
        ("/cmd/user/v", "Scalars:scalars"),
        ("/cmd/user/w", "Scalars:scalars"),
        ("/cmd/assisted/v", "Scalars:scalars"),
        ("/cmd/assisted/w", "Scalars:scalars"),
        ("/cmd/safe/v", "Scalars:scalars"),
        ("/cmd/safe/w", "Scalars:scalars"),
        ("/safety/clearance_m", "Scalars:scalars"),
        ("/safety/intervention", "Scalars:scalars"),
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

/// One chunk of `rerun rrd print -vvv`: its entity and the rows of its table, as column name
/// → cell text.
#[derive(Debug)]
struct PrintedChunk {
    entity: String,
    rows: Vec<BTreeMap<String, String>>,
}

/// The cells of a table line of `rerun rrd print -vvv` (`│ │ a ┆ b ┆ c │ │`), or `None`.
fn table_cells(line: &str) -> Option<Vec<String>> {
    let inner = line.trim().strip_prefix("│ │")?.strip_suffix("│ │")?;
    Some(inner.split('┆').map(|c| c.trim().to_owned()).collect())
}

/// The chunks of `rerun rrd print -vvv`: after each `Chunk(…) … - /entity - …` line, the first
/// table line whose first cell is `RowId` names the columns and the lines whose first cell is
/// a row id (`row_…`) are the rows.
fn chunks_of(print: &str) -> Vec<PrintedChunk> {
    let mut chunks: Vec<PrintedChunk> = Vec::new();
    let mut columns: Option<Vec<String>> = None;
    for line in print.lines() {
        if line.starts_with("Chunk(") {
            let entity = line
                .split(" - ")
                .nth(1)
                .unwrap_or_else(|| panic!("no entity in {line:?}"));
            chunks.push(PrintedChunk {
                entity: entity.trim().to_owned(),
                rows: Vec::new(),
            });
            columns = None;
        } else if let Some(cells) = table_cells(line) {
            match (&columns, cells.first().map(String::as_str)) {
                (None, Some("RowId")) => columns = Some(cells),
                (Some(names), Some(first)) if first.starts_with("row_") => {
                    if let Some(chunk) = chunks.last_mut() {
                        chunk.rows.push(names.iter().cloned().zip(cells).collect());
                    }
                }
                _ => {}
            }
        }
    }
    chunks
}

/// A printed list cell (`[a, b]`) as its items. The reader cuts cells of more than about 100
/// characters short (`[a, b, c…`): that fails here, and the layout keeps its lists short.
fn list_items(cell: &str) -> Vec<String> {
    let inner = cell
        .strip_prefix('[')
        .and_then(|c| c.strip_suffix(']'))
        .unwrap_or_else(|| panic!("not a list: {cell:?}"));
    inner
        .split(", ")
        .filter(|i| !i.is_empty())
        .map(str::to_owned)
        .collect()
}

/// A UUID printed as its 16 bytes (`[[61, 224, …]]`) in the usual 8-4-4-4-12 hex form.
fn uuid_of_bytes(cell: &str) -> String {
    let bytes: Vec<u8> = cell
        .trim_matches(|c| c == '[' || c == ']')
        .split(", ")
        .map(|b| b.parse().unwrap_or_else(|e| panic!("{cell:?}: {e}")))
        .collect();
    assert_eq!(bytes.len(), 16, "not a UUID: {cell:?}");
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &hex[..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..]
    )
}

/// A view of the blueprint as the file holds it.
#[derive(Debug, Default, Clone)]
struct ReadView {
    class: String,
    origin: String,
    contents: Vec<String>,
}

/// The blueprint of a recording as `rerun rrd print -vvv` shows it: the views by name, the
/// views and containers the viewport's root container reaches, the timeline of the time
/// panel, and whether the blueprint is activated.
#[derive(Debug, Default)]
struct ReadBlueprint {
    views: BTreeMap<String, ReadView>,
    reached: BTreeSet<String>,
    timeline: Option<String>,
    activated: bool,
}

fn blueprint_of(print: &str) -> ReadBlueprint {
    let chunks = chunks_of(print);
    // the last value of a column of an entity
    let cell = |entity: &str, column: &str| -> Option<String> {
        chunks
            .iter()
            .filter(|c| c.entity == entity)
            .flat_map(|c| &c.rows)
            .filter_map(|row| row.get(column).cloned())
            .next_back()
    };
    let mut names: BTreeMap<String, String> = BTreeMap::new(); // view path → name
    let mut views = BTreeMap::new();
    for chunk in &chunks {
        let path = chunk.entity.trim_start_matches('/');
        if path.starts_with("view/") && !path.contains("/ViewContents") {
            let name = cell(&chunk.entity, "ViewBlueprint:display_name")
                .map(|n| list_items(&n).join(", "))
                .unwrap_or_default();
            if views.contains_key(&name) {
                continue;
            }
            let view = ReadView {
                class: cell(&chunk.entity, "ViewBlueprint:class_identifier")
                    .map(|c| list_items(&c).join(", "))
                    .unwrap_or_default(),
                origin: cell(&chunk.entity, "ViewBlueprint:space_origin")
                    .map(|o| list_items(&o).join(", "))
                    .unwrap_or_default(),
                contents: cell(
                    &format!("{}/ViewContents", chunk.entity),
                    "ViewContents:query",
                )
                .map(|q| list_items(&q))
                .unwrap_or_default(),
            };
            names.insert(path.to_owned(), name.clone());
            views.insert(name, view);
        }
    }
    // walk the containers from the viewport's root
    let mut reached = BTreeSet::new();
    let mut todo: Vec<String> = cell("/viewport", "ViewportBlueprint:root_container")
        .map(|root| vec![format!("container/{}", uuid_of_bytes(&root))])
        .unwrap_or_default();
    while let Some(path) = todo.pop() {
        if let Some(name) = names.get(&path) {
            reached.insert(name.clone());
        } else if let Some(contents) = cell(&format!("/{path}"), "ContainerBlueprint:contents") {
            // the Rust SDK writes `/view/…`, the Python one `view/…`
            todo.extend(
                list_items(&contents)
                    .iter()
                    .map(|c| c.trim_start_matches('/').to_owned()),
            );
        }
    }
    ReadBlueprint {
        views,
        reached,
        timeline: cell("/time_panel", "TimePanelBlueprint:timeline")
            .and_then(|t| list_items(&t).into_iter().next()),
        activated: print.lines().any(|l| {
            l.starts_with("BlueprintActivationCommand(StoreId(Blueprint,")
                && l.contains("make_active: true")
        }),
    }
}

/// The review layout of issue 13 (item 3), read back from the file by the independent reader:
/// an activated blueprint whose root container reaches the 2D map view of `/world/**`, one plot
/// of every belief, the user's against the sent forward and turn commands, the interventions
/// and the events log, with the time panel on `sim_time`; and every view has data of the
/// recording to show (`entities`, from `rerun rrd print`).
fn assert_review_blueprint(rrd: &str) {
    let (printed, print) = run_rerun(&["rrd", "print", "-vvv", rrd]);
    assert!(printed, "`rerun rrd print -vvv` failed:\n{print}");
    let read = blueprint_of(&print);
    assert!(
        read.activated,
        "no activated blueprint in the .rrd: {read:?}"
    );
    let (_, summary) = run_rerun(&["rrd", "print", rrd]);
    let entities = entities_of(&summary);
    // name, view class, origin, queries that must be among its contents, an entity with data
    // it shows
    let expected: [(&str, &str, &str, &[&str], &str); 6] = [
        (blueprint::MAP_VIEW, "2D", "/", &["/world/**"], "/world/map"),
        (
            blueprint::BELIEF_VIEW,
            "TimeSeries",
            "/belief",
            &["$origin/**"],
            "/belief/door",
        ),
        (
            blueprint::FORWARD_VIEW,
            "TimeSeries",
            "/cmd",
            &["/cmd/user/v", "/cmd/safe/v"],
            "/cmd/safe/v",
        ),
        (
            blueprint::TURN_VIEW,
            "TimeSeries",
            "/cmd",
            &["/cmd/user/w", "/cmd/safe/w"],
            "/cmd/safe/w",
        ),
        (
            blueprint::INTERVENTIONS_VIEW,
            "TimeSeries",
            "/safety",
            &["/safety/intervention"],
            "/safety/intervention",
        ),
        (
            blueprint::EVENTS_VIEW,
            "TextLog",
            "/events",
            &["$origin/**"],
            "/events",
        ),
    ];
    for (name, class, origin, queries, shown) in expected {
        let view = read
            .views
            .get(name)
            .unwrap_or_else(|| panic!("no view {name:?} in the blueprint: {read:?}"));
        assert_eq!(
            (view.class.as_str(), view.origin.as_str()),
            (class, origin),
            "view {name:?}: {view:?}"
        );
        for query in queries {
            assert!(
                view.contents.iter().any(|c| c == query),
                "view {name:?} does not show {query}: {view:?}"
            );
        }
        assert!(
            read.reached.contains(name),
            "view {name:?} is not in the viewport's layout: reached {:?}",
            read.reached
        );
        assert!(
            entities
                .get(shown)
                .is_some_and(|columns| !columns.is_empty()),
            "view {name:?} would show {shown}, which has no data in the recording"
        );
    }
    assert_eq!(
        read.timeline.as_deref(),
        Some(blueprint::TIMELINE),
        "time panel: {read:?}"
    );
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
    assert_review_blueprint(rrd);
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
    assert_review_blueprint(rrd);
    // every event line and the summary are text lines
    let (_, print) = run_rerun(&["rrd", "print", rrd]);
    assert_eq!(
        rows_of(&entities_of(&print), "/events", "TextLog:text"),
        events + 1,
        "text lines vs JSONL events + summary"
    );
}

/// `--rerun-connect`: a live viewer gets the same review layout. The viewer here is the
/// `rerun` tool saving what it receives over gRPC to a file (`rerun --port P --save FILE`),
/// read back once the run's last line (the summary) is in it.
#[test]
fn a_live_viewer_gets_the_review_blueprint() {
    use std::process::Stdio;
    use std::time::{Duration, Instant};

    run_rerun(&["--version"]);
    let dir = tempfile::tempdir().expect("temp dir");
    let saved = dir.path().join("live.rrd");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let viewer = Command::new(rerun_cli())
        .args(["--port", &port.to_string(), "--bind", "127.0.0.1", "--save"])
        .arg(&saved)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("`rerun --save` starts");
    // kills the viewer however the test ends
    struct Kill(std::process::Child);
    impl Drop for Kill {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut viewer = Kill(viewer);
    let deadline = Instant::now() + Duration::from_secs(30);
    let address = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    while std::net::TcpStream::connect_timeout(&address, Duration::from_secs(1)).is_err() {
        assert!(
            viewer.0.try_wait().expect("viewer status").is_none(),
            "`rerun --save` exited before listening"
        );
        assert!(
            Instant::now() < deadline,
            "no viewer on port {port} after 30 s"
        );
        std::thread::sleep(Duration::from_millis(50)); // polling interval
    }

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/demo.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let config = ConfigSource::built_in()
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .expect("valid config");
    let sinks = RerunSinks {
        rrd: None,
        connect_url: Some(format!("rerun+http://127.0.0.1:{port}/proxy")),
    };
    let mut simulator = Simulator::new(scenario, config).expect("scenario runs");
    let mut recorders = Fanout {
        first: crate::record::MemoryRecorder::default(),
        second: RerunRecorder::create(&sinks, &simulator.scenario().name).expect("viewer"),
    };
    simulator.run(&mut recorders).expect("streamed");
    recorders.second.finish().expect("stream flushed");
    let text_lines = recorders.first.events().count() as u64 + 1;

    let saved = saved.to_str().expect("utf-8 path");
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let (_, print) = run_rerun(&["rrd", "print", "--continue-on-error=true", saved]);
        if rows_of(&entities_of(&print), "/events", "TextLog:text") == text_lines {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the viewer's file did not get the whole run within 30 s:\n{print}"
        );
        std::thread::sleep(Duration::from_millis(100)); // polling interval
    }
    assert_review_blueprint(saved);
}

#[test]
fn the_map_image_starts_with_the_grids_top_row_in_the_dashboards_colours() {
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
    let expected: Vec<u8> = [MAP_UNKNOWN, MAP_FREE, MAP_FREE, MAP_OCCUPIED].concat();
    assert_eq!(grid_rgb_top_row_first(&grid), expected);
}

#[test]
fn the_map_image_hangs_from_the_grids_top_left_corner() {
    // 4 × 3 cells of 0.5 m, origin (1, 2) turned a quarter left: the grid's y axis is −x
    let g = GridGeometry {
        width: 4,
        height: 3,
        resolution_m: 0.5,
        origin: Pose::new(1.0, 2.0, std::f64::consts::FRAC_PI_2),
    };
    let corner = map_top_left(&g);
    assert!(
        (corner.x - -0.5).abs() < 1e-12 && (corner.y - 2.0).abs() < 1e-12,
        "{corner:?}"
    );
    let unturned = GridGeometry {
        origin: Pose::new(1.0, 2.0, 0.0),
        ..g
    };
    let corner = map_top_left(&unturned);
    assert!(
        (corner.x - 1.0).abs() < 1e-12 && (corner.y - 3.5).abs() < 1e-12,
        "{corner:?}"
    );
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
    let expected = [[2.0_f32, 2.0], [-1.0, 2.0]];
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

/// Issue 14 item 5: a `[map] known = false` run logs the map the chair builds on the timeline,
/// when it changed and at most once a second (`sim::BUILT_MAP_PERIOD_S`); a run on a known map
/// logs none.
#[test]
fn the_built_map_is_logged_on_the_timeline_at_most_once_a_second() {
    run_rerun(&["--version"]);
    let dir = tempfile::tempdir().expect("temp dir");
    let (rrd, lines) = record("mapping_1_unknown_office.toml", dir.path());
    let duration_s = lines
        .iter()
        .filter_map(|l| match l {
            RecordLine::Tick(t) => Some(t.t),
            _ => None,
        })
        .fold(0.0f64, f64::max);
    let (printed, print) = run_rerun(&["rrd", "print", rrd.to_str().expect("utf-8")]);
    assert!(printed, "{print}");
    let entities = entities_of(&print);
    let images = rows_of(&entities, "/world/built_map", "Image:buffer");
    let placements = rows_of(&entities, "/world/built_map", "Transform3D:scale");
    assert!(
        images >= 5 && images as f64 <= duration_s.ceil() + 1.0,
        "{images} built maps in {duration_s} s"
    );
    assert_eq!(placements, images);
    let (known, _) = record("demo.toml", dir.path());
    let (_, print) = run_rerun(&["rrd", "print", known.to_str().expect("utf-8")]);
    assert_eq!(
        rows_of(&entities_of(&print), "/world/built_map", "Image:buffer"),
        0
    );
}

/// The rows of every printed chunk of `entity` that hold `column`.
fn printed_rows<'a>(
    chunks: &'a [PrintedChunk],
    entity: &str,
    column: &str,
) -> Vec<&'a BTreeMap<String, String>> {
    chunks
        .iter()
        .filter(|c| c.entity == entity)
        .flat_map(|c| c.rows.iter())
        .filter(|r| r.get(column).is_some_and(|v| !v.is_empty() && v != "null"))
        .collect()
}

/// The `tick` of a printed row.
fn tick_of(row: &BTreeMap<String, String>) -> u64 {
    row.get("tick")
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no tick in {row:?}"))
}

/// Issue 14 item 5: an explore run draws the object belief as an image on the timeline, at
/// most once a second (`sim::SEARCH_SNAPSHOT_PERIOD_S`: 50 ticks apart at 50 Hz) and once
/// more when the search ends; the belief changes as the detector sweeps (its likeliest block
/// gains what the swept space loses), the next pose moves, and the object found is drawn. A run
/// outside explore mode draws none.
#[test]
fn the_search_belief_is_on_the_timeline_at_most_once_a_second_and_changes() {
    run_rerun(&["--version"]);
    let dir = tempfile::tempdir().expect("temp dir");
    let (rrd, lines) = record("explore_1_find_in_rooms.toml", dir.path());
    let found = lines.iter().any(
        |l| matches!(l, RecordLine::Event(e) if matches!(e.kind, EventKind::ObjectFound { .. })),
    );
    assert!(found, "the scenario finds its object");
    let (printed, print) = run_rerun(&["rrd", "print", "-vvv", rrd.to_str().expect("utf-8")]);
    assert!(printed, "{print}");
    let chunks = chunks_of(&print);
    let images = printed_rows(&chunks, "/world/search/belief", "Image:buffer");
    let placements = printed_rows(&chunks, "/world/search/belief", "Transform3D:scale");
    assert!(images.len() >= 20, "{} belief images", images.len());
    assert_eq!(placements.len(), images.len());
    let mut ticks: Vec<u64> = images.iter().map(|r| tick_of(r)).collect();
    ticks.sort_unstable();
    // every gap a second or more, but the last one (the end of the search, whenever it comes)
    for pair in ticks[..ticks.len() - 1].windows(2) {
        assert!(pair[1] - pair[0] >= 50, "belief images at ticks {pair:?}");
    }
    for row in &images {
        assert!(
            row["Image:format"].contains("width: 240, height: 140"),
            "the 12 × 7 m world's 5 cm cells, one block each: {}",
            row["Image:format"]
        );
    }
    let p_max: Vec<f64> = printed_rows(&chunks, "/search/p_max", "Scalars:scalars")
        .iter()
        .map(|r| {
            list_items(&r["Scalars:scalars"])[0]
                .parse()
                .expect("a number")
        })
        .collect();
    assert_eq!(p_max.len(), images.len());
    assert!(
        p_max[p_max.len() - 1] > 2.0 * p_max[0],
        "the likeliest block's belief went from {} to {}",
        p_max[0],
        p_max[p_max.len() - 1]
    );
    let next: BTreeSet<String> =
        printed_rows(&chunks, "/world/search/next_pose", "Arrows2D:origins")
            .iter()
            .map(|r| r["Arrows2D:origins"].clone())
            .filter(|o| o != "[]")
            .collect();
    assert!(next.len() >= 2, "next poses drawn: {next:?}");
    let objects = printed_rows(&chunks, "/world/search/object", "Points2D:positions");
    let last = objects
        .iter()
        .max_by_key(|r| tick_of(r))
        .expect("object rows");
    assert_ne!(
        last["Points2D:positions"], "[]",
        "the object found is drawn"
    );
    assert!(last["Points2D:labels"].contains("object found"));

    let (known, _) = record("demo.toml", dir.path());
    let (_, print) = run_rerun(&["rrd", "print", known.to_str().expect("utf-8")]);
    assert_eq!(
        rows_of(&entities_of(&print), "/world/search/belief", "Image:buffer"),
        0
    );
}
