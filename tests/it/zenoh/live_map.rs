//! Issue 14 items 1, 2 and 5 over real Zenoh: the map a chair builds as it drives is published
//! again as it grows and the `map` queryable answers the newest (`--sim` with `[map] known =
//! false`, and `--build-map` on external scans and odometry), and a real chair's object
//! detector on `input/detection` moves the search in explore mode only.

use std::time::Duration;

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::runtime::{AgentHandle, AgentOptions, SourceSpec};
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OccupancyGrid};
use wheelchair_schemas::bus::{
    DetectionMsg, HealthMsg, MapMsg, ModeName, ModeRequestMsg, OdometryMsg, ScanInputMsg,
};
use wheelchair_schemas::keys::ChairId;
use wheelchair_schemas::{EventKind, EventRecord};
use wheelchair_tests::repo_root;

use super::harness::*;

/// Cells of a map message that are known (not 255), and occupied (≥ 65, as the page draws).
fn counts(map: &MapMsg) -> (usize, usize) {
    let cells = BASE64.decode(&map.cells_base64).expect("base64 cells");
    let n = (map.geometry.width * map.geometry.height) as usize;
    assert_eq!(cells.len(), n, "{:?}", map.geometry);
    let known = cells.iter().filter(|&&v| v != 255).count();
    let occupied = cells.iter().filter(|&&v| v != 255 && v >= 65).count();
    (known, occupied)
}

/// The cell value of a map message at a point, if inside.
fn value_at(map: &MapMsg, x: f64, y: f64) -> Option<u8> {
    let g = &map.geometry;
    let cx = ((x - g.origin[0]) / g.resolution_m).floor();
    let cy = ((y - g.origin[1]) / g.resolution_m).floor();
    if cx < 0.0 || cy < 0.0 || cx >= f64::from(g.width) || cy >= f64::from(g.height) {
        return None;
    }
    let cells = BASE64.decode(&map.cells_base64).expect("base64 cells");
    cells
        .get(cy as usize * g.width as usize + cx as usize)
        .copied()
}

fn parse_map(bytes: &[u8]) -> MapMsg {
    serde_json::from_slice(bytes).unwrap_or_else(|e| {
        panic!(
            "map: not a MapMsg ({e}): {}",
            String::from_utf8_lossy(&bytes[..bytes.len().min(200)])
        )
    })
}

/// The agent on external inputs over Zenoh (`source`: a map file's grid, or `--build-map`).
async fn external_agent(chair: &str, port: u16, source: SourceSpec) -> AgentHandle {
    let config_source = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let config = config_source.config().unwrap_or_else(|e| panic!("{e}"));
    let options = AgentOptions {
        chair: ChairId::parse(chair).expect("id"),
        agent: config_source
            .agent_config(config.control_rate_hz)
            .unwrap_or_else(|e| panic!("{e}")),
        config,
        source,
        duration: None,
        zenoh: client_config(port, None),
        rerun: Default::default(),
        goals_file: None,
    };
    within(
        20.0,
        "the agent to start",
        wheelchair_agent::runtime::start(options),
    )
    .await
    .unwrap_or_else(|e| panic!("agent starts: {e:#}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sim_agent_on_an_unknown_map_publishes_it_as_it_grows_and_the_query_answers_the_newest() {
    let port = free_port();
    let router = plain_router(port).await;
    let watcher = client(port, None).await;
    let maps = within(
        5.0,
        "subscribe",
        watcher.declare_subscriber("wheelchair/chair-lm/map"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent(
        "mapping_1_unknown_office.toml",
        "chair-lm",
        client_config(port, None),
    )
    .await;

    // two successive map messages, the later newer and with more known cells
    let mut first: Option<MapMsg> = None;
    let later = within(30.0, "a second, larger map on `map`", async {
        loop {
            let sample = maps.recv_async().await.expect("sample");
            let map = parse_map(&sample.payload().to_bytes());
            match &first {
                None => first = Some(map),
                Some(f) if counts(&map).0 > counts(f).0 => break map,
                Some(_) => {}
            }
        }
    })
    .await;
    let first = first.expect("a first map");
    let (known_first, _) = counts(&first);
    let (known_later, occupied_later) = counts(&later);
    eprintln!(
        "map v{} {}×{} {known_first} known → v{} {}×{} {known_later} known, {occupied_later} occupied",
        first.version,
        first.geometry.width,
        first.geometry.height,
        later.version,
        later.geometry.width,
        later.geometry.height,
    );
    assert!(
        later.version > first.version,
        "{} then {}",
        first.version,
        later.version
    );
    assert!(occupied_later > 0, "the laser saw walls");

    // the queryable answers with the newest map: at least the later one
    let replies = query_all(&watcher, "wheelchair/chair-lm/map", 3.0).await;
    assert_eq!(replies.len(), 1, "one map reply");
    let queried = parse_map(&replies[0]);
    assert!(
        queried.version >= later.version,
        "the query answered v{}, older than the published v{}",
        queried.version,
        later.version
    );
    assert!(counts(&queried).0 >= known_later);

    stop_agent(agent).await;
    within(5.0, "close", watcher.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}

/// A hand-made scan of a square room `[0, 6] × [0, 6]` from a sensor at `sensor`: 360 beams
/// all round, each to the first wall along it.
fn room_scan(sensor: &Pose) -> ScanInputMsg {
    let n = 360;
    let increment = std::f64::consts::TAU / f64::from(n);
    let angle_min = -std::f64::consts::PI;
    let ranges = (0..n)
        .map(|i| {
            let a = sensor.theta + angle_min + f64::from(i) * increment;
            let (c, s) = (a.cos(), a.sin());
            let mut r = f64::INFINITY;
            if c > 1e-9 {
                r = r.min((6.0 - sensor.x) / c);
            } else if c < -1e-9 {
                r = r.min(-sensor.x / c);
            }
            if s > 1e-9 {
                r = r.min((6.0 - sensor.y) / s);
            } else if s < -1e-9 {
                r = r.min(-sensor.y / s);
            }
            (r <= 8.0).then_some(r)
        })
        .collect();
    ScanInputMsg {
        angle_min_rad: angle_min,
        angle_increment_rad: increment,
        range_max_m: 8.0,
        ranges_m: ranges,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn external_inputs_with_build_map_publish_a_map_with_the_walls_the_scans_saw() {
    let port = free_port();
    let router = plain_router(port).await;
    let bridge = client(port, None).await;
    let maps = within(
        5.0,
        "subscribe",
        bridge.declare_subscriber("wheelchair/chair-bm/map"),
    )
    .await
    .expect("subscriber");
    let health = within(
        5.0,
        "subscribe",
        bridge.declare_subscriber("wheelchair/chair-bm/health"),
    )
    .await
    .expect("subscriber");
    let agent = external_agent("chair-bm", port, SourceSpec::BuildMap).await;
    wait_alive(&bridge, "chair-bm").await;

    // the chair stands at (2, 2) of its odometry frame, the laser at the configured mount
    let config = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .and_then(|s| s.config())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        config.mapping.resolution_m, 0.05,
        "the test's wall tolerance"
    );
    let pose = Pose::new(2.0, 2.0, 0.3);
    let m = config.laser.mount;
    let sensor = Pose::new(
        pose.x + m.x * pose.theta.cos() - m.y * pose.theta.sin(),
        pose.y + m.x * pose.theta.sin() + m.y * pose.theta.cos(),
        pose.theta + m.theta,
    );
    let odometry = serde_json::to_vec(&OdometryMsg {
        pose: [pose.x, pose.y, pose.theta],
        velocity: [0.0, 0.0],
    })
    .expect("json");
    let scan = serde_json::to_vec(&room_scan(&sensor)).expect("json");
    let feed = async {
        loop {
            within(
                5.0,
                "put odometry",
                bridge.put("wheelchair/chair-bm/input/odometry", odometry.clone()),
            )
            .await
            .expect("put");
            within(
                5.0,
                "put scan",
                bridge.put("wheelchair/chair-bm/input/scan", scan.clone()),
            )
            .await
            .expect("put");
            // the bridge's own rate, not a synchronisation: a laser at 10 Hz
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    };
    // the walls along the beams the laser saw: every 0.5 m of each wall of the room
    let wall_points: Vec<(f64, f64)> = (1..12)
        .flat_map(|k| {
            let v = f64::from(k) * 0.5;
            [(v, 0.0), (v, 6.0), (0.0, v), (6.0, v)]
        })
        .collect();
    // inside the room, seen from the chair: free
    let inside = [(1.0, 1.0), (3.0, 3.0), (5.0, 4.5), (2.5, 5.0)];
    let occupied_near = |map: &MapMsg, (x, y): (f64, f64)| {
        let r = map.geometry.resolution_m;
        [-1.0, 0.0, 1.0].iter().any(|dx| {
            [-1.0, 0.0, 1.0].iter().any(|dy| {
                value_at(map, x + dx * r * 0.9, y + dy * r * 0.9)
                    .is_some_and(|v| v != 255 && v >= 65)
            })
        })
    };
    let built = async {
        loop {
            let sample = maps.recv_async().await.expect("sample");
            let map = parse_map(&sample.payload().to_bytes());
            let walls = wall_points
                .iter()
                .filter(|p| occupied_near(&map, **p))
                .count();
            // a cell is free once a few beams crossed it (one miss is not enough evidence)
            let inside_free = inside.iter().all(|&(x, y)| value_at(&map, x, y) == Some(0));
            if walls * 10 >= wall_points.len() * 9 && inside_free {
                break (map, walls);
            }
        }
    };
    let (map, walls) = within(30.0, "a map with the room's walls", async {
        tokio::select! {
            built = built => built,
            () = feed => unreachable!("the feed never ends"),
        }
    })
    .await;
    let (known, occupied) = counts(&map);
    eprintln!(
        "built map v{}: {}×{} at {:?}, {known} known, {occupied} occupied, {walls}/{} wall points",
        map.version,
        map.geometry.width,
        map.geometry.height,
        map.geometry.origin,
        wall_points.len()
    );
    assert!(map.version > 0);
    // and nothing occupied inside the room, away from the walls
    for k in 0..=40 {
        let (x, y) = (0.5 + 0.125 * f64::from(k), 0.5 + 0.125 * f64::from(k));
        let v = value_at(&map, x, y);
        assert!(v.is_some_and(|v| v < 65), "({x}, {y}) is {v:?}");
    }
    // the mapper's own thread reports its scans and their cost in `health`
    let h: HealthMsg = within(10.0, "health with the mapper", async {
        loop {
            let sample = health.recv_async().await.expect("sample");
            let h: HealthMsg =
                serde_json::from_slice(&sample.payload().to_bytes()).expect("health");
            if h.mapper.is_some_and(|m| m.scans > 0) {
                break h;
            }
        }
    })
    .await;
    let mapper = h.mapper.expect("mapper");
    eprintln!(
        "mapper: {} scans ({} skipped), per scan p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; tick p99 {:.2} ms",
        mapper.scans,
        mapper.skipped_scans,
        mapper.scan_time.p50_ms,
        mapper.scan_time.p99_ms,
        mapper.scan_time.max_ms,
        h.tick_time.p99_ms
    );
    assert!(mapper.scan_time.max_ms > 0.0);

    stop_agent(agent).await;
    within(5.0, "close", bridge.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn detections_on_input_detection_find_the_object_in_explore_mode_and_change_nothing_otherwise()
 {
    let port = free_port();
    let router = plain_router(port).await;
    let bridge = client(port, None).await;
    let events = within(
        5.0,
        "subscribe",
        bridge.declare_subscriber("wheelchair/chair-det/events"),
    )
    .await
    .expect("subscriber");
    let health = within(
        5.0,
        "subscribe",
        bridge.declare_subscriber("wheelchair/chair-det/health"),
    )
    .await
    .expect("subscriber");
    // an open 10 m room, as a map file would give it
    let grid = OccupancyGrid::filled(
        GridGeometry {
            width: 200,
            height: 200,
            resolution_m: 0.05,
            origin: Pose::new(0.0, 0.0, 0.0),
        },
        OCCUPANCY_FREE,
    );
    let agent = external_agent("chair-det", port, SourceSpec::External(Box::new(grid))).await;
    wait_alive(&bridge, "chair-det").await;
    let odometry = serde_json::to_vec(&OdometryMsg {
        pose: [5.0, 5.0, 0.0],
        velocity: [0.0, 0.0],
    })
    .expect("json");
    let detection = serde_json::to_vec(&DetectionMsg {
        detected: true,
        stamp_s: None,
    })
    .expect("json");
    let put = |key: &'static str, bytes: Vec<u8>| {
        let bridge = bridge.clone();
        async move {
            within(
                5.0,
                "put",
                bridge.put(format!("wheelchair/chair-det/{key}"), bytes),
            )
            .await
            .expect("put");
        }
    };
    // the detector and the odometry at their own rates (10 Hz), not a synchronisation
    let feed = || async {
        loop {
            put("input/odometry", odometry.clone()).await;
            put("input/detection", detection.clone()).await;
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    };
    let found = |e: &EventRecord| matches!(e.kind, EventKind::ObjectFound { .. });

    // outside explore mode: ignored (counted), no find; bad JSON is refused and counted
    put("input/detection", b"{\"detected\": \"yes\"}".to_vec()).await;
    let watch_health = async {
        loop {
            let sample = health.recv_async().await.expect("sample");
            let h: HealthMsg =
                serde_json::from_slice(&sample.payload().to_bytes()).expect("health");
            if h.detections.ignored >= 3 && h.invalid_inputs >= 1 {
                break h;
            }
        }
    };
    let h = within(15.0, "detections ignored outside explore mode", async {
        tokio::select! {
            h = watch_health => h,
            () = feed() => unreachable!(),
        }
    })
    .await;
    assert_eq!(h.detections.used, 0, "{:?}", h.detections);
    while let Ok(Some(sample)) = events.try_recv() {
        let e: EventRecord = serde_json::from_slice(&sample.payload().to_bytes()).expect("event");
        assert!(!found(&e), "found outside explore mode: {e:?}");
    }

    // explore mode: the detections are observations, and the object is found
    let body = serde_json::to_vec(&ModeRequestMsg {
        mode: ModeName::Explore,
        goal: None,
    })
    .expect("json");
    let reply = request(&bridge, "wheelchair/chair-det/ctl/mode", &body).await;
    assert!(reply.ok, "{reply:?}");
    let watch_events = async {
        loop {
            let sample = events.recv_async().await.expect("sample");
            let e: EventRecord =
                serde_json::from_slice(&sample.payload().to_bytes()).expect("event");
            if found(&e) {
                break e;
            }
        }
    };
    let e = within(
        15.0,
        "object_found after detections in explore mode",
        async {
            tokio::select! {
                e = watch_events => e,
                () = feed() => unreachable!(),
            }
        },
    )
    .await;
    eprintln!("{e:?}");
    if let EventKind::ObjectFound { pose, .. } = &e.kind {
        assert!(
            (pose[0] - 5.0).abs() < 1e-6 && (pose[1] - 5.0).abs() < 1e-6,
            "{pose:?}"
        );
    }

    stop_agent(agent).await;
    within(5.0, "close", bridge.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}
