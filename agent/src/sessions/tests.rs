//! The session store: the budget's order with numbers, pinning, the pseudonym rule, recovery of
//! a session cut by a crash, chunks.

use std::sync::Arc;

use base64::Engine as _;
use tokio::sync::oneshot;
use wheelchair_schemas::sessions::{SessionFile, SessionState};
use wheelchair_schemas::{EventKind, EventRecord, InterventionKind, TickRecord};

use super::store::{Candidate, SessionStore, id_stem, parse_chunk_parameters, plan_eviction};
use super::summary::{summarize, summarize_lines};
use super::writer::{OwnedWorld, SessionLine, SessionStart, SessionThread};
use crate::record::TickScene;

fn candidate(
    id: &str,
    started: u64,
    mb: u64,
    closed: bool,
    pinned: bool,
    driver: bool,
) -> Candidate {
    Candidate {
        id: id.into(),
        started_unix_ms: started,
        bytes: mb * 1_000_000,
        is_closed: closed,
        is_pinned: pinned,
        has_driver: driver,
    }
}

#[test]
fn the_budget_deletes_driverless_sessions_oldest_first_then_those_with_a_driver() {
    // 100 MB in all, budget 65 MB
    let sessions = [
        candidate("a-driver-old", 1, 10, true, false, true),
        candidate("b-auto-old", 2, 10, true, false, false),
        candidate("c-pinned-auto", 3, 20, true, true, false),
        candidate("d-auto-new", 4, 15, true, false, false),
        candidate("e-driver-new", 5, 15, true, false, true),
        candidate("f-current", 6, 30, false, false, false),
    ];
    // 100 → 90 (b) → 75 (d) → 65 (a): within budget, e stays
    assert_eq!(
        plan_eviction(&sessions, 65_000_000),
        ["b-auto-old", "d-auto-new", "a-driver-old"]
    );
    // within budget: nothing
    assert!(plan_eviction(&sessions, 100_000_000).is_empty());
    // 1 MB: everything that may go, and the pinned and current sessions stay (50 MB left)
    assert_eq!(
        plan_eviction(&sessions, 1_000_000),
        ["b-auto-old", "d-auto-new", "a-driver-old", "e-driver-new"]
    );
    // just over by one byte: the oldest driverless session only
    let mut tight = sessions.to_vec();
    tight[0].bytes += 1;
    assert_eq!(plan_eviction(&tight, 100_000_000), ["b-auto-old"]);
}

#[test]
fn ids_are_utc_dates_and_one_key_chunk() {
    assert_eq!(id_stem(0), "19700101-000000");
    // 2026-12-19 19:15:07 UTC
    assert_eq!(id_stem(1_797_707_707_000), "20261219-191507");
    assert_eq!(id_stem(951_782_400_000), "20000229-000000");
}

#[test]
fn chunk_parameters_default_cap_and_refuse() {
    let none = |_: &str| None;
    assert_eq!(
        parse_chunk_parameters(none),
        Ok((SessionFile::Jsonl, 0, 262_144))
    );
    let some = |k: &str| match k {
        "file" => Some("rrd".to_string()),
        "offset" => Some("10".to_string()),
        "len" => Some("99999999".to_string()),
        _ => None,
    };
    assert_eq!(
        parse_chunk_parameters(some),
        Ok((SessionFile::Rrd, 10, 262_144))
    );
    let bad = |k: &str| (k == "file").then(|| "passwd".to_string());
    let e = parse_chunk_parameters(bad).expect_err("bad file");
    assert!(e.contains("`file`") && e.contains("jsonl or rrd"), "{e}");
    let bad = |k: &str| (k == "offset").then(|| "-1".to_string());
    assert!(
        parse_chunk_parameters(bad)
            .expect_err("bad offset")
            .contains("`offset`")
    );
}

fn tick(t: f64, n: u64, x: f64, mode: &str, stop: bool) -> TickRecord {
    TickRecord {
        t,
        tick: n,
        mode: mode.into(),
        pose: [x, 0.0, 0.0],
        velocity: [0.5, 0.0],
        joystick: [0.5, 0.0],
        cmd_user: [0.5, 0.0],
        cmd_assisted: [0.5, 0.0],
        cmd_safe: [0.5, 0.0],
        belief: Default::default(),
        intervention: if stop {
            InterventionKind::Stop
        } else {
            InterventionKind::None
        },
        reason: None,
        collision: false,
        clearance_m: 1.0,
        safe_pose: None,
        collision_pose: None,
        attending: None,
        authority: None,
        unsteadiness: None,
        escaping: false,
        user_action: None,
        user_goal: None,
    }
}

#[test]
fn a_summary_counts_distance_modes_interventions_and_skips_a_cut_last_line() {
    let mut lines: Vec<String> = Vec::new();
    for n in 0..=100 {
        let mode = if n < 50 { "manual" } else { "collaborative" };
        lines.push(
            serde_json::to_string(&tick(n as f64 * 0.02, n, n as f64 * 0.01, mode, n == 70))
                .expect("json"),
        );
    }
    let intervention = EventRecord {
        t: 1.4,
        kind: EventKind::Intervention {
            intervention: InterventionKind::Stop,
            reason: Some("obstacle_ahead".into()),
            message: "stopped".into(),
        },
    };
    lines.push(serde_json::to_string(&intervention).expect("json"));
    let whole = lines.clone();
    let full = summarize_lines(&whole);
    assert_eq!(full.ticks, 101);
    assert!((full.duration_s - 2.0).abs() < 1e-9, "{}", full.duration_s);
    assert!((full.distance_m - 1.0).abs() < 1e-9, "{}", full.distance_m);
    assert!(
        (full.time_in_mode_s["manual"] - 1.0).abs() < 1e-9,
        "{:?}",
        full.time_in_mode_s
    );
    assert!((full.time_in_mode_s["collaborative"] - 1.0).abs() < 1e-9);
    assert_eq!(full.interventions_by_reason["obstacle_ahead"], 1);
    assert_eq!(full.hard_stops, 1);
    assert_eq!(full.ignored_lines, 0);
    let metrics = full.metrics.as_ref().expect("metrics");
    assert!(
        (metrics.time_spent_s - 2.0).abs() < 0.05,
        "{}",
        metrics.time_spent_s
    );
    // a crash cut the last line in the middle
    let mut cut = lines.clone();
    let last = tick(2.02, 101, 1.01, "collaborative", false);
    let text = serde_json::to_string(&last).expect("json");
    cut.push(text[..text.len() / 2].to_string());
    let partial = summarize_lines(&cut);
    assert_eq!(partial.ignored_lines, 1);
    assert_eq!(partial.ticks, 101);
    assert_eq!(partial.distance_m, full.distance_m);
}

fn world() -> OwnedWorld {
    use wheelchair_core::geometry::Pose;
    use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OccupancyGrid};
    let geometry = GridGeometry {
        width: 20,
        height: 20,
        resolution_m: 0.1,
        origin: Pose::new(0.0, 0.0, 0.0),
    };
    OwnedWorld {
        name: "test".into(),
        grid: OccupancyGrid::filled(geometry, OCCUPANCY_FREE),
        footprint_in_chair: vec![],
        goals: vec![],
    }
}

fn start() -> SessionStart {
    SessionStart {
        first: None,
        max_speed_mps: 1.0,
        dead_band: 0.1,
        mode: "manual".into(),
    }
}

fn request(writer: &SessionThread, body: &str) -> wheelchair_schemas::bus::ControlReply {
    let (reply, answer) = oneshot::channel();
    writer.send(SessionLine::Request {
        body: body.as_bytes().to_vec(),
        t: 0.0,
        reply,
    });
    answer.blocking_recv().expect("a reply")
}

fn send_ticks(writer: &SessionThread, from: u64, n: u64) {
    for k in from..from + n {
        writer.send(SessionLine::Tick(std::sync::Arc::new((
            tick(k as f64 * 0.02, k, k as f64 * 0.01, "manual", false),
            TickScene::default(),
        ))));
    }
}

#[test]
fn requests_start_end_pin_and_refuse_names_without_writing_them_down() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (store, notes) = SessionStore::open(dir.path(), "chair-1", 1 << 40).expect("store");
    assert!(notes.is_empty(), "{notes:?}");
    let store = Arc::new(store);
    let writer = SessionThread::start(Arc::clone(&store), world(), start(), false).expect("writer");
    let automatic = store.current().expect("an automatic session at once");
    assert_eq!(store.get(&automatic).expect("meta").purpose, "automatic");
    send_ticks(&writer, 0, 10);

    // a name is refused, and never written anywhere
    let name = "Maria Lopez";
    let r = request(
        &writer,
        &format!(
            r#"{{"op": "start", "driver": "{name}", "purpose": "WST task 3", "by": "clara"}}"#
        ),
    );
    assert!(!r.ok);
    let error = r.error.expect("error");
    assert!(
        error.contains("`driver`") && error.contains("pseudonym"),
        "{error}"
    );
    assert!(!error.contains("Maria"), "{error}");
    assert_eq!(
        store.current().as_deref(),
        Some(automatic.as_str()),
        "nothing changed"
    );
    // a long body is logged as an excerpt: the name is replaced before
    let long = format!(
        r#"{{"op": "start", "driver": "{name}", "notes": "{}", "by": "clara"}}"#,
        "n".repeat(1500)
    );
    assert!(!request(&writer, &long).ok);
    for bad in [
        r#"{"op": "start", "driver": "Lopez"}"#,
        r#"{"op": "fly"}"#,
        r#"{"op": "pin", "id": "19990101-000000"}"#,
        "{not json",
    ] {
        let r = request(&writer, bad);
        assert!(!r.ok, "{bad}: {r:?}");
        assert_eq!(
            store.current().as_deref(),
            Some(automatic.as_str()),
            "{bad}"
        );
    }

    // a clinician's session: the automatic one ends
    let r = request(
        &writer,
        r#"{"op": "start", "driver": "P-014", "purpose": "WST task 3", "notes": "first try", "by": "clara"}"#,
    );
    assert!(r.ok, "{r:?}");
    let started = r.session.expect("the new session");
    assert_eq!(started.driver.as_deref(), Some("P-014"));
    assert_eq!(
        store.get(&automatic).expect("kept").state,
        SessionState::Ended
    );
    send_ticks(&writer, 10, 20);
    let r = request(
        &writer,
        &format!(r#"{{"op": "pin", "id": "{}"}}"#, started.id),
    );
    assert!(r.ok && r.session.is_some_and(|m| m.pinned));
    let r = request(
        &writer,
        &format!(
            r#"{{"op": "annotate", "id": "{}", "notes": "tired today"}}"#,
            started.id
        ),
    );
    assert!(r.ok, "{r:?}");
    let r = request(&writer, r#"{"op": "end"}"#);
    assert!(r.ok, "{r:?}");
    let ended = r.session.expect("the ended session");
    assert_eq!(ended.id, started.id);
    assert_eq!(ended.end_reason.as_deref(), Some("request"));
    assert_ne!(
        store.current(),
        Some(started.id.clone()),
        "a new automatic one"
    );
    writer.finish().expect("finish");

    // the summaries were computed; the clinician's session has its 20 ticks
    let list = store.list(super::store::now_unix_ms());
    let mine = list
        .sessions
        .iter()
        .find(|s| s.meta.id == started.id)
        .expect("listed");
    assert!(mine.meta.pinned);
    assert_eq!(mine.meta.notes, "tired today");
    assert_eq!(mine.meta.summary.as_ref().expect("summary").ticks, 20);
    // the last automatic session had no tick: not kept
    assert_eq!(list.sessions.len(), 2, "{:#?}", list.sessions);
    // nowhere on disk is the name
    for entry in walk(dir.path()) {
        let bytes = std::fs::read(&entry).expect("read");
        assert!(
            !String::from_utf8_lossy(&bytes).contains("Maria"),
            "{} holds the refused name",
            entry.display()
        );
    }
    // the events of the automatic session say it ended for a new one, and carry the audit
    // line with the name replaced
    let text =
        std::fs::read_to_string(store.file_path(&automatic, SessionFile::Jsonl)).expect("jsonl");
    assert!(
        text.contains(r#""event":"session_ended""#) && text.contains("new_session"),
        "{text}"
    );
    assert!(text.contains("<refused: not a pseudonym>"), "{text}");
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry"))
    {
        if e.file_type().expect("type").is_dir() {
            out.extend(walk(&e.path()));
        } else {
            out.push(e.path());
        }
    }
    out
}

#[test]
fn a_session_cut_by_a_crash_is_recovered_with_its_flushed_lines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id;
    {
        let (store, _) = SessionStore::open(dir.path(), "chair-1", 1 << 40).expect("store");
        let meta = store
            .begin(
                Some("P-7".into()),
                "kitchen practice".into(),
                String::new(),
                1_000,
            )
            .expect("begin");
        id = meta.id;
        // what a killed writer leaves: flushed lines, the last one cut
        let mut text = String::new();
        for k in 0..50 {
            text.push_str(
                &serde_json::to_string(&tick(k as f64 * 0.02, k, 0.0, "manual", false))
                    .expect("json"),
            );
            text.push('\n');
        }
        let last = serde_json::to_string(&tick(1.0, 50, 0.0, "manual", false)).expect("json");
        text.push_str(&last[..20]);
        std::fs::write(store.file_path(&id, SessionFile::Jsonl), text).expect("write");
        // no end: the process died
    }
    let (store, notes) = SessionStore::open(dir.path(), "chair-1", 1 << 40).expect("reopen");
    assert!(
        notes.iter().any(|n| n.contains(&id) && n.contains("crash")),
        "{notes:?}"
    );
    let meta = store.get(&id).expect("kept");
    assert_eq!(meta.state, SessionState::Crashed);
    assert_eq!(meta.end_reason.as_deref(), Some("crash"));
    assert!(meta.ended_unix_ms.is_some());
    assert_eq!(store.pending_summaries(), std::slice::from_ref(&id));
    let summary = summarize(&store.file_path(&id, SessionFile::Jsonl)).expect("readable");
    assert_eq!(summary.ticks, 50);
    assert_eq!(summary.ignored_lines, 1);
    // the chunks give the file back whole
    let total = std::fs::metadata(store.file_path(&id, SessionFile::Jsonl))
        .expect("len")
        .len();
    let mut bytes = Vec::new();
    let mut offset = 0;
    while offset < total {
        let c = store
            .chunk(&id, SessionFile::Jsonl, offset, 1000)
            .expect("chunk");
        assert_eq!(c.total, total);
        bytes.extend(
            base64::engine::general_purpose::STANDARD
                .decode(&c.data)
                .expect("base64"),
        );
        offset += c.len;
    }
    assert_eq!(
        bytes,
        std::fs::read(store.file_path(&id, SessionFile::Jsonl)).expect("read")
    );
    assert!(store.chunk(&id, SessionFile::Jsonl, total + 1, 10).is_err());
    assert!(
        store
            .chunk(&id, SessionFile::Rrd, 0, 10)
            .expect_err("no rrd")
            .contains("no rrd")
    );
    assert!(store.chunk("nope", SessionFile::Jsonl, 0, 10).is_err());
}

#[test]
fn the_store_deletes_over_budget_and_keeps_pinned_and_current() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (store, _) = SessionStore::open(dir.path(), "chair-1", 2_500).expect("store");
    let mut ids = Vec::new();
    for (i, driver) in [None, Some("P-1"), None, Some("P-2")]
        .into_iter()
        .enumerate()
    {
        let m = store
            .begin(
                driver.map(String::from),
                "x".into(),
                String::new(),
                1_000 + i as u64 * 1000,
            )
            .expect("begin");
        std::fs::write(store.file_path(&m.id, SessionFile::Jsonl), vec![b'x'; 1000]).expect("fill");
        store
            .end(&m.id, "request", 0, 2_000 + i as u64 * 1000)
            .expect("end");
        ids.push(m.id);
    }
    store.set_pinned(&ids[0], true).expect("pin");
    let current = store
        .begin(None, "automatic".into(), String::new(), 9_000)
        .expect("current");
    std::fs::write(
        store.file_path(&current.id, SessionFile::Jsonl),
        vec![b'x'; 1000],
    )
    .expect("fill");
    // five sessions of ~1000 B (+ metadata) over 2500 B: the driverless unpinned one goes
    // first, then the drivers' oldest first; the pinned and the current stay
    let (deleted, errors) = store.enforce_budget();
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(deleted, [ids[2].clone(), ids[1].clone(), ids[3].clone()]);
    let left: Vec<String> = store
        .list(10_000)
        .sessions
        .into_iter()
        .map(|s| s.meta.id)
        .collect();
    assert_eq!(left, [ids[0].clone(), current.id.clone()]);
    assert!(!store.session_dir(&ids[2]).exists());
}
