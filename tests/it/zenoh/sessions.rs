//! Recorded sessions over Zenoh (issue 13): a clinician starts a session on `ctl/session`, the
//! simulated user drives, the clinician ends it; `sessions` lists it with its metrics, and its
//! JSONL comes back whole in chunks from `sessions/<id>`, every line a recording line, the same
//! ticks the summary counted. Refused requests change nothing. Also (ignored, run by hand) the
//! measurement of the tick time with and without the store, and of the bytes per hour.

use std::time::Duration;

use base64::Engine as _;
use wheelchair_schemas::bus::{ControlReply, HealthMsg, StateMsg};
use wheelchair_schemas::sessions::{SessionChunkMsg, SessionEntry, SessionsMsg};
use wheelchair_schemas::{EventKind, RecordLine};

use super::harness::*;

const CHAIR: &str = "chair-s";

/// The list, once.
async fn list(session: &::zenoh::Session) -> SessionsMsg {
    let replies = query_all(session, &format!("wheelchair/{CHAIR}/sessions"), 5.0).await;
    assert_eq!(replies.len(), 1, "one sessions reply");
    serde_json::from_slice(&replies[0]).expect("a SessionsMsg")
}

/// The entry of `id` once its summary is computed (for at most 30 s).
async fn summarised(session: &::zenoh::Session, id: &str) -> SessionEntry {
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    loop {
        let all = list(session).await;
        if let Some(e) = all.sessions.iter().find(|e| e.meta.id == id)
            && e.meta.summary.is_some()
        {
            return e.clone();
        }
        assert!(
            std::time::Instant::now() < deadline,
            "session {id} never got its summary: {all:#?}"
        );
        // polling the list (the summary is computed off the writer), with a deadline
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// One chunk reply, or the error reply's text.
async fn chunk(session: &::zenoh::Session, selector: &str) -> Result<SessionChunkMsg, String> {
    let replies = within(
        5.0,
        "the chunk query",
        session.get(selector).timeout(Duration::from_secs(5)),
    )
    .await
    .expect("get");
    let reply = within(10.0, "a chunk reply", replies.recv_async())
        .await
        .expect("a reply");
    match reply.result() {
        Ok(sample) => Ok(serde_json::from_slice(&sample.payload().to_bytes()).expect("a chunk")),
        Err(e) => {
            let refused: ControlReply =
                serde_json::from_slice(&e.payload().to_bytes()).expect("a refusal");
            assert!(!refused.ok);
            Err(refused.error.unwrap_or_default())
        }
    }
}

/// The whole file, in chunks of `len`.
async fn fetch(session: &::zenoh::Session, id: &str, file: &str, len: u64) -> (Vec<u8>, usize) {
    let mut bytes = Vec::new();
    let mut chunks = 0;
    loop {
        let offset = bytes.len();
        let c = chunk(
            session,
            &format!("wheelchair/{CHAIR}/sessions/{id}?file={file};offset={offset};len={len}"),
        )
        .await
        .unwrap_or_else(|e| panic!("chunk at {offset}: {e}"));
        assert_eq!(c.offset, offset as u64);
        assert!(c.len <= len);
        bytes.extend(
            base64::engine::general_purpose::STANDARD
                .decode(&c.data)
                .expect("base64"),
        );
        chunks += 1;
        if bytes.len() as u64 >= c.total {
            assert_eq!(bytes.len() as u64, c.total);
            return (bytes, chunks);
        }
    }
}

async fn wait_ticks(
    states: &::zenoh::pubsub::Subscriber<
        ::zenoh::handlers::FifoChannelHandler<::zenoh::sample::Sample>,
    >,
    until: u64,
) -> u64 {
    loop {
        let sample = within(10.0, "a state message", states.recv_async())
            .await
            .expect("state");
        let msg: StateMsg = serde_json::from_slice(&sample.payload().to_bytes()).expect("state");
        if msg.tick >= until {
            return msg.tick;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_is_started_driven_ended_listed_and_fetched_in_chunks() {
    let dir = tempfile::tempdir().expect("tempdir");
    let port = free_port();
    let router = plain_router(port).await;
    let clinician = client(port, None).await;
    let states = within(
        5.0,
        "subscribe",
        clinician.declare_subscriber(format!("wheelchair/{CHAIR}/state")),
    )
    .await
    .expect("subscriber");
    let store = dir.path().to_path_buf();
    let agent = sim_agent_with(
        "demo_collaborative.toml",
        CHAIR,
        client_config(port, None),
        move |a| a.sessions.dir = Some(store),
    )
    .await;
    wait_alive(&clinician, CHAIR).await;
    let ctl = format!("wheelchair/{CHAIR}/ctl/session");

    // the automatic session is there from the start
    let before = list(&clinician).await;
    let automatic = before.current.clone().expect("an automatic session");
    assert_eq!(before.sessions.len(), 1, "{before:#?}");
    assert_eq!(before.sessions[0].meta.purpose, "automatic");
    assert!(before.sessions[0].meta.driver.is_none());

    // refused: a name, an unknown op, a pin of nothing; nothing changes
    for bad in [
        r#"{"op": "start", "driver": "Ana Silva", "purpose": "WST task 3"}"#,
        r#"{"op": "restart"}"#,
        r#"{"op": "pin", "id": "20000101-000000"}"#,
    ] {
        let r = request(&clinician, &ctl, bad.as_bytes()).await;
        assert!(!r.ok, "{bad}: {r:?}");
        assert!(!r.error.unwrap_or_default().contains("Ana"));
    }
    assert_eq!(
        list(&clinician).await.current.as_deref(),
        Some(automatic.as_str())
    );

    let r = request(
        &clinician,
        &ctl,
        br#"{"op": "start", "driver": "P-014", "purpose": "WST task 3", "notes": "after lunch", "by": "clara"}"#,
    )
    .await;
    assert!(r.ok, "{r:?}");
    let meta = r.session.expect("the session");
    assert_eq!(meta.driver.as_deref(), Some("P-014"));
    let started_at = wait_ticks(&states, 0).await;
    // five seconds of the simulated user driving
    wait_ticks(&states, started_at + 250).await;
    let r = request(&clinician, &ctl, br#"{"op": "end", "by": "clara"}"#).await;
    assert!(r.ok, "{r:?}");
    assert_eq!(r.session.expect("ended").id, meta.id);

    let entry = summarised(&clinician, &meta.id).await;
    assert_eq!(entry.meta.end_reason.as_deref(), Some("request"));
    assert_eq!(entry.meta.purpose, "WST task 3");
    assert_eq!(entry.meta.notes, "after lunch");
    let summary = entry.meta.summary.as_ref().expect("summary");
    assert!(summary.ticks >= 240, "{summary:#?}");
    assert!(summary.distance_m > 0.1, "the user drove: {summary:#?}");
    let in_modes: f64 = summary.time_in_mode_s.values().sum();
    assert!((in_modes - summary.duration_s).abs() < 0.05, "{summary:#?}");
    let metrics = summary.metrics.as_ref().expect("metrics");
    assert!(metrics.inputs_per_min > 0.0, "{metrics:#?}");
    let all = list(&clinician).await;
    assert_ne!(
        all.current.as_deref(),
        Some(meta.id.as_str()),
        "a new automatic one"
    );
    assert!(all.used_bytes > 0 && all.budget_bytes > all.used_bytes);

    // the JSONL, whole, in 64 KiB chunks: every line a recording line, the summary's ticks
    let (bytes, chunks) = fetch(&clinician, &meta.id, "jsonl", 65_536).await;
    assert_eq!(bytes.len() as u64, entry.jsonl_bytes);
    assert!(chunks >= 2, "{} bytes in {chunks} chunk(s)", bytes.len());
    let on_disk = std::fs::read(dir.path().join(&meta.id).join("session.jsonl")).expect("file");
    assert_eq!(bytes, on_disk);
    let text = String::from_utf8(bytes).expect("utf-8");
    let lines: Vec<RecordLine> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    let ticks = lines
        .iter()
        .filter(|l| matches!(l, RecordLine::Tick(_)))
        .count();
    assert_eq!(ticks as u64, summary.ticks);
    let events: Vec<&EventKind> = lines
        .iter()
        .filter_map(|l| match l {
            RecordLine::Event(e) => Some(&e.kind),
            _ => None,
        })
        .collect();
    assert!(
        matches!(events.first(), Some(EventKind::Start { .. })),
        "{events:?}"
    );
    assert!(events.iter().any(|e| matches!(e,
        EventKind::SessionStarted { id, driver: Some(d), .. } if *id == meta.id && d == "P-014")));
    assert!(matches!(events.last(),
        Some(EventKind::SessionEnded { id, reason }) if *id == meta.id && reason == "request"));
    assert!(
        !text.contains("Ana"),
        "a refused name is never written down"
    );

    // the Rerun recording (the `rerun` feature is on by default), whole, in 256 KiB chunks:
    // the `rerun` CLI reads it back, with the chair, the commands and the planned path in it
    let rrd_bytes = entry.rrd_bytes.expect("a session .rrd");
    let (rrd, _) = fetch(&clinician, &meta.id, "rrd", 262_144).await;
    assert_eq!(rrd.len() as u64, rrd_bytes);
    let saved = dir.path().join("fetched.rrd");
    std::fs::write(&saved, &rrd).expect("write");
    let cli = std::env::var("RERUN_CLI").unwrap_or_else(|_| "rerun".into());
    let out = std::process::Command::new(&cli)
        .args(["rrd", "print"])
        .arg(&saved)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run `{cli}` (pip install rerun-sdk==0.36.3, or set RERUN_CLI): {e}")
        });
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for entity in [
        "/world/chair ",
        "/cmd/user/v ",
        "/cmd/safe/v ",
        "/world/path ",
    ] {
        assert!(
            printed.contains(entity),
            "no {entity} in the session's .rrd:\n{printed}"
        );
    }
    for (selector, expected) in [
        (format!("{}?file=passwd", meta.id), "`file`"),
        (format!("{}?offset=99999999999", meta.id), "`offset`"),
        ("20000101-000000".to_string(), "no session"),
    ] {
        let e = chunk(
            &clinician,
            &format!("wheelchair/{CHAIR}/sessions/{selector}"),
        )
        .await
        .expect_err("refused");
        assert!(e.contains(expected), "{selector}: {e}");
    }
    let per_hour = entry.jsonl_bytes as f64 / summary.duration_s * 3600.0;
    eprintln!(
        "session {}: {:.1} s, {} JSONL bytes ({:.0} MB/h), rrd {:?} bytes ({:.0} MB/h)",
        meta.id,
        summary.duration_s,
        entry.jsonl_bytes,
        per_hour / 1e6,
        entry.rrd_bytes,
        entry.rrd_bytes.unwrap_or(0) as f64 / summary.duration_s * 3600.0 / 1e6,
    );
    stop_agent(agent).await;
    within(5.0, "close", clinician.close())
        .await
        .expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}

/// The tick time (`health`'s p99 over its 10 s window) with and without the session store, on
/// the demo office; prints, asserts nothing about time. `cargo test -p wheelchair-tests --test
/// it -- --ignored --nocapture tick_time_with_and_without`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a measurement, run by hand"]
async fn tick_time_with_and_without_the_session_store() {
    let seconds: u64 = std::env::var("MEASURE_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    for with_store in [false, true, false, true] {
        let dir = tempfile::tempdir().expect("tempdir");
        let port = free_port();
        let router = plain_router(port).await;
        let observer = client(port, None).await;
        let health = within(
            5.0,
            "subscribe",
            observer.declare_subscriber(format!("wheelchair/{CHAIR}/health")),
        )
        .await
        .expect("subscriber");
        let store = dir.path().to_path_buf();
        let agent = sim_agent_with(
            "demo_collaborative.toml",
            CHAIR,
            client_config(port, None),
            move |a| a.sessions.dir = with_store.then_some(store),
        )
        .await;
        let mut p99 = Vec::new();
        let last = loop {
            let sample = within(10.0, "health", health.recv_async())
                .await
                .expect("health");
            let msg: HealthMsg =
                serde_json::from_slice(&sample.payload().to_bytes()).expect("health");
            // every tenth message (tick a multiple of 500): disjoint 10 s windows, the first
            // (the start) left out
            if msg.tick >= 1000 && msg.tick.is_multiple_of(500) {
                p99.push(msg.tick_time.p99_ms);
            }
            if msg.uptime_s >= seconds as f64 && !p99.is_empty() {
                break msg;
            }
        };
        let status = agent.status.borrow().clone();
        stop_agent(agent).await;
        p99.sort_by(f64::total_cmp);
        let bytes: u64 = walk_bytes(dir.path());
        eprintln!(
            "store {with_store}: {} s, health p99 per 10 s window (ms) median {:.3} max {:.3}, \
             overruns {}, dropped session lines {}, store bytes {bytes} ({:.0} MB/h)",
            last.uptime_s.round(),
            p99[p99.len() / 2],
            p99[p99.len() - 1],
            last.overruns,
            status.dropped_session_lines,
            bytes as f64 / last.uptime_s * 3600.0 / 1e6
        );
        within(5.0, "close", observer.close()).await.expect("close");
        within(5.0, "close", router.close()).await.expect("close");
    }
}

fn walk_bytes(dir: &std::path::Path) -> u64 {
    let mut n = 0;
    for e in std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry"))
    {
        let meta = e.metadata().expect("meta");
        n += if meta.is_dir() {
            walk_bytes(&e.path())
        } else {
            meta.len()
        };
    }
    n
}
