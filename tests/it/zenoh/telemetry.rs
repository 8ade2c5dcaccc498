//! SPEC §11: every key of the chair's key space carries its payload type.

use std::collections::BTreeMap;

use wheelchair_schemas::bus::{
    BeliefMsg, CommandMsg, CostmapMsg, FootprintsMsg, GoalsMsg, HealthMsg, MapMsg, PathMsg,
    ScanMsg, StateMsg,
};
use wheelchair_schemas::{EventKind, EventRecord};

use super::harness::*;

/// Parses a payload as `T`, or fails showing the key and the payload.
fn parse<T: serde::de::DeserializeOwned>(key: &str, bytes: &[u8]) -> T {
    serde_json::from_slice(bytes).unwrap_or_else(|e| {
        panic!(
            "{key}: payload does not match its type ({e}):\n{}",
            String::from_utf8_lossy(bytes)
        )
    })
}

fn check_payload(suffix: &str, bytes: &[u8]) {
    match suffix {
        "state" => drop(parse::<StateMsg>(suffix, bytes)),
        "cmd/user" | "cmd/assisted" | "cmd/safe" => {
            let c: CommandMsg = parse(suffix, bytes);
            assert!(c.cmd.iter().all(|x| x.is_finite()), "{suffix}: {c:?}");
        }
        "belief" => drop(parse::<BeliefMsg>(suffix, bytes)),
        "footprints" => drop(parse::<FootprintsMsg>(suffix, bytes)),
        "goals" => drop(parse::<GoalsMsg>(suffix, bytes)),
        "scan" => {
            let s: ScanMsg = parse(suffix, bytes);
            assert!(s.beams > 0 && s.beams <= 180, "{s:?}");
        }
        "map" => drop(parse::<MapMsg>(suffix, bytes)),
        "costmap" => drop(parse::<CostmapMsg>(suffix, bytes)),
        "events" => drop(parse::<EventRecord>(suffix, bytes)),
        "path" => drop(parse::<PathMsg>(suffix, bytes)),
        "health" => {
            let h: HealthMsg = parse(suffix, bytes);
            assert_eq!(h.source, "sim");
            assert!(h.tick_time.p99_ms >= h.tick_time.p50_ms, "{h:?}");
        }
        other => panic!("unexpected key suffix {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn telemetry_arrives_on_every_key_and_map_and_goals_are_queryable() {
    let port = free_port();
    let router = plain_router(port).await;
    let watcher = client(port, None).await;
    let subscriber = within(
        5.0,
        "subscribe",
        watcher.declare_subscriber("wheelchair/chair-t/**"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent("demo.toml", "chair-t", client_config(port, None)).await;
    wait_alive(&watcher, "chair-t").await;

    let expected = [
        "state",
        "cmd/user",
        "cmd/assisted",
        "cmd/safe",
        "belief",
        "footprints",
        "goals",
        "scan",
        "costmap",
        "events",
        "health",
        "path",
    ];
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut requested_stop = false;
    let mut saw_mode_change = false;
    while !(expected.iter().all(|k| seen.contains_key(*k)) && saw_mode_change) {
        let sample = within(
            15.0,
            &format!("telemetry on every key; seen so far {seen:?}"),
            subscriber.recv_async(),
        )
        .await
        .expect("sample");
        let key = sample.key_expr().as_str().to_string();
        let suffix = key
            .strip_prefix("wheelchair/chair-t/")
            .unwrap_or_else(|| panic!("key outside the prefix: {key}"))
            .to_string();
        let bytes = sample.payload().to_bytes();
        check_payload(&suffix, &bytes);
        if suffix == "events"
            && let EventKind::ModeChanged { to, .. } = serde_json::from_slice::<EventRecord>(&bytes)
                .expect("event")
                .kind
        {
            saw_mode_change |= to == "stopped";
        }
        *seen.entry(suffix).or_default() += 1;
        // a request makes sure an event is published after the subscriber is in place
        if !requested_stop && seen.contains_key("state") {
            let reply = request(&watcher, "wheelchair/chair-t/ctl/stop", b"{}").await;
            assert!(reply.ok, "{reply:?}");
            requested_stop = true;
        }
    }

    let maps = query_all(&watcher, "wheelchair/chair-t/map", 3.0).await;
    assert_eq!(maps.len(), 1, "one map reply");
    let map: MapMsg = parse("map", &maps[0]);
    assert_eq!(
        (map.geometry.width, map.geometry.height),
        (240, 160),
        "12 m × 8 m at 5 cm"
    );
    let goals = query_all(&watcher, "wheelchair/*/goals", 3.0).await;
    assert_eq!(goals.len(), 1);
    let goals: GoalsMsg = parse("goals", &goals[0]);
    let ids: Vec<&str> = goals.goals.iter().map(|g| g.id.as_str()).collect();
    assert_eq!(ids, ["door", "window"]);

    let alive = within(
        5.0,
        "liveliness query",
        watcher.liveliness().get("wheelchair/*/alive"),
    )
    .await
    .expect("liveliness get");
    let token = within(5.0, "the chair's liveliness token", alive.recv_async())
        .await
        .expect("a token");
    assert_eq!(
        token.result().expect("token").key_expr().as_str(),
        "wheelchair/chair-t/alive"
    );

    stop_agent(agent).await;
    within(5.0, "close", watcher.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}
