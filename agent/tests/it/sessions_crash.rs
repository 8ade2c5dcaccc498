//! A session survives a crash up to its last flushed second (issue 13): the `wheelchair agent`
//! process, with `--sessions DIR`, starts a clinician's session over Zenoh, drives (the demo's
//! simulated user), and is killed with SIGKILL in the middle of it. Started again, it says it
//! found the session ended by a crash, lists it as `crashed` with its summary, and serves its
//! JSONL: every complete line a recording line, up to within a second of the last tick seen
//! before the kill. Loopback only; every wait has a deadline.

use std::time::Duration;

use crate::common::{agent, free_port, kill, router, wait_line, within};

use base64::Engine as _;
use wheelchair_schemas::RecordLine;
use wheelchair_schemas::bus::{ControlReply, StateMsg};
use wheelchair_schemas::sessions::{SessionChunkMsg, SessionState, SessionsMsg};

/// The one reply to a query of `selector` (asked again until the agent has declared its
/// queryable, for 30 s), as bytes, or the error reply's bytes.
async fn query(
    session: &zenoh::Session,
    selector: &str,
    body: Option<&str>,
) -> Result<Vec<u8>, Vec<u8>> {
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    loop {
        let mut get = session.get(selector).timeout(Duration::from_secs(5));
        if let Some(body) = body {
            get = get.payload(body.as_bytes().to_vec());
        }
        let replies = within(5, "get", get).await.expect("get");
        if let Ok(reply) = within(10, "a reply", replies.recv_async()).await {
            return match reply.result() {
                Ok(sample) => Ok(sample.payload().to_bytes().to_vec()),
                Err(e) => Err(e.payload().to_bytes().to_vec()),
            };
        }
        assert!(
            std::time::Instant::now() < deadline,
            "{selector}: never answered"
        );
        tokio::time::sleep(Duration::from_millis(100)).await; // polling, with a deadline
    }
}

async fn list(session: &zenoh::Session) -> SessionsMsg {
    let bytes = query(session, "wheelchair/chair-1/sessions", None)
        .await
        .expect("a list");
    serde_json::from_slice(&bytes).expect("SessionsMsg")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_cut_by_sigkill_is_kept_up_to_its_last_flushed_second() {
    let dir = tempfile::tempdir().expect("tempdir");
    let store = dir.path().join("sessions");
    let port = free_port();
    let session = router(port).await;
    let states = within(
        5,
        "subscribe",
        session.declare_subscriber("wheelchair/chair-1/state"),
    )
    .await
    .expect("subscriber");

    let (child, rx) = agent(port, &["--sessions".as_ref(), store.as_ref()]);
    wait_line(&rx, "running", 60);
    let reply = query(
        &session,
        "wheelchair/chair-1/ctl/session",
        Some(r#"{"op": "start", "driver": "P-3", "purpose": "kitchen practice"}"#),
    )
    .await
    .expect("a reply");
    let reply: ControlReply = serde_json::from_slice(&reply).expect("reply");
    assert!(reply.ok, "{reply:?}");
    let id = reply.session.expect("session").id;
    // three seconds of driving into the session, then SIGKILL at once
    let mut seen = 0;
    let mut first = None;
    while first.is_none_or(|f| seen < f + 150) {
        let sample = within(10, "state", states.recv_async())
            .await
            .expect("state");
        let msg: StateMsg = serde_json::from_slice(&sample.payload().to_bytes()).expect("state");
        seen = msg.tick;
        first.get_or_insert(seen);
    }
    kill(child);

    // started again: the old session was found open, and is listed as crashed
    let (child, rx) = agent(port, &["--sessions".as_ref(), store.as_ref()]);
    let said = wait_line(&rx, "running", 60);
    assert!(
        said.iter()
            .any(|l| l.contains(&id) && l.contains("ended by a crash")),
        "{said:#?}"
    );
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    let entry = loop {
        let all = list(&session).await;
        let entry = all
            .sessions
            .iter()
            .find(|e| e.meta.id == id)
            .unwrap_or_else(|| panic!("{id} not listed: {all:#?}"))
            .clone();
        assert_ne!(all.current.as_deref(), Some(id.as_str()));
        if entry.meta.summary.is_some() {
            break entry;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no summary: {entry:#?}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await; // polling, with a deadline
    };
    assert_eq!(entry.meta.state, SessionState::Crashed);
    assert_eq!(entry.meta.end_reason.as_deref(), Some("crash"));
    assert_eq!(entry.meta.driver.as_deref(), Some("P-3"));
    let summary = entry.meta.summary.as_ref().expect("summary");
    assert!(summary.ignored_lines <= 1, "{summary:#?}");

    // its JSONL, fetched whole: complete lines parse, and reach within a second of the kill
    let mut bytes = Vec::new();
    loop {
        let reply = query(
            &session,
            &format!(
                "wheelchair/chair-1/sessions/{id}?file=jsonl;offset={}",
                bytes.len()
            ),
            None,
        )
        .await
        .expect("a chunk");
        let chunk: SessionChunkMsg = serde_json::from_slice(&reply).expect("chunk");
        bytes.extend(
            base64::engine::general_purpose::STANDARD
                .decode(&chunk.data)
                .expect("base64"),
        );
        if bytes.len() as u64 >= chunk.total {
            break;
        }
    }
    let text = String::from_utf8_lossy(&bytes);
    let complete = match text.rfind('\n') {
        Some(end) => &text[..end],
        None => "",
    };
    let mut last_tick = 0;
    let mut ticks = 0;
    for line in complete.lines() {
        let parsed: RecordLine =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        if let RecordLine::Tick(t) = parsed {
            last_tick = t.tick;
            ticks += 1;
        }
    }
    assert_eq!(ticks, summary.ticks, "the summary counts the flushed ticks");
    // 50 Hz: the last second is at most 50 ticks
    assert!(
        last_tick + 50 >= seen,
        "the file ends at tick {last_tick}, the chair was seen at {seen} before the kill"
    );
    eprintln!(
        "killed at tick ≥ {seen}; the session kept up to tick {last_tick} ({} ticks lost)",
        seen.saturating_sub(last_tick)
    );
    kill(child);
    within(5, "close", session.close()).await.expect("close");
}
