//! SPEC §11: `ctl/goals`, `ctl/mode`, `ctl/stop` over Zenoh. Bad requests get an error reply
//! naming the problem, change nothing, and are events; good ones reply with the new state.

use wheelchair_schemas::bus::GoalsMsg;
use wheelchair_schemas::{EventKind, EventRecord};

use super::harness::*;

async fn goals_now(session: &::zenoh::Session) -> GoalsMsg {
    let replies = query_all(session, "wheelchair/chair-r/goals", 3.0).await;
    assert_eq!(replies.len(), 1, "one goals reply");
    serde_json::from_slice(&replies[0]).expect("goals")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn control_requests_are_accepted_or_refused_as_specified() {
    let port = free_port();
    let router = plain_router(port).await;
    let clinician = client(port, None).await;
    let events = within(
        5.0,
        "subscribe",
        clinician.declare_subscriber("wheelchair/chair-r/events"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent("demo.toml", "chair-r", client_config(port, None)).await;
    wait_alive(&clinician, "chair-r").await;
    let goals_key = "wheelchair/chair-r/ctl/goals";
    let mode_key = "wheelchair/chair-r/ctl/mode";

    // demo.toml: 12 m × 8 m, a wall at x = 6 from y = 0 to 3, goals "door" and "window"
    let before = goals_now(&clinician).await;
    let refused: [(&str, &str, &str); 8] = [
        (
            goals_key,
            r#"{"op": "move", "id": "kitchen", "pose": [3, 2, 0]}"#,
            "no goal with id \"kitchen\"",
        ),
        (
            goals_key,
            r#"{"op": "remove", "id": "kitchen"}"#,
            "no goal with id \"kitchen\"",
        ),
        (
            goals_key,
            r#"{"op": "add", "id": "far", "pose": [30.0, 2.0, 0.0]}"#,
            "outside the map",
        ),
        (
            goals_key,
            r#"{"op": "add", "id": "wall", "pose": [6.0, 1.0, 0.0]}"#,
            "inside an obstacle",
        ),
        (
            goals_key,
            r#"{"op": "add", "id": "nan", "pose": [NaN, 2.0, 0.0]}"#,
            "NaN",
        ),
        (
            goals_key,
            r#"{"op": "teleport", "id": "door"}"#,
            "unknown variant `teleport`",
        ),
        (mode_key, r#"{"mode": "turbo"}"#, "unknown variant `turbo`"),
        (
            goals_key,
            r#"{"op": "add", "id": "x", "pose": [1, 2"#,
            "malformed JSON",
        ),
    ];
    for (key, body, expected) in refused {
        let reply = request(&clinician, key, body.as_bytes()).await;
        assert!(!reply.ok, "{body} was accepted: {reply:?}");
        let error = reply.error.unwrap_or_default();
        assert!(
            error.contains(expected),
            "{body}\n  expected an error containing: {expected}\n  actual error: {error}"
        );
        assert_eq!(
            goals_now(&clinician).await,
            before,
            "{body} changed the goals"
        );
    }
    // every refusal is an event
    let mut rejected = Vec::new();
    while rejected.len() < refused.len() {
        let sample = within(
            5.0,
            &format!("8 request_rejected events, got {rejected:?}"),
            events.recv_async(),
        )
        .await
        .expect("event");
        let event: EventRecord =
            serde_json::from_slice(&sample.payload().to_bytes()).expect("event");
        if let EventKind::RequestRejected { request, error } = event.kind {
            rejected.push(format!("{request}: {error}"));
        }
    }

    // accepted requests reply with the new state
    let reply = request(
        &clinician,
        goals_key,
        br#"{"op": "add", "id": "kitchen", "pose": [3.0, 2.0, 0.0]}"#,
    )
    .await;
    assert!(reply.ok, "{reply:?}");
    let goals = reply.goals.expect("the new goal set");
    assert!(
        goals
            .goals
            .iter()
            .any(|g| g.id == "kitchen" && g.pose == [3.0, 2.0, 0.0]),
        "{goals:?}"
    );
    let reply = request(
        &clinician,
        goals_key,
        br#"{"op": "move", "id": "kitchen", "pose": [3.0, 1.5, 1.0]}"#,
    )
    .await;
    assert!(reply.ok, "{reply:?}");
    assert_eq!(
        goals_now(&clinician)
            .await
            .goals
            .iter()
            .find(|g| g.id == "kitchen")
            .map(|g| g.pose),
        Some([3.0, 1.5, 1.0])
    );
    let reply = request(&clinician, mode_key, br#"{"mode": "collaborative"}"#).await;
    assert_eq!(
        (reply.ok, reply.mode.as_deref()),
        (true, Some("collaborative")),
        "{reply:?}"
    );
    let reply = request(&clinician, "wheelchair/chair-r/ctl/stop", b"{}").await;
    assert_eq!(
        (reply.ok, reply.mode.as_deref()),
        (true, Some("stopped")),
        "{reply:?}"
    );
    let reply = request(
        &clinician,
        goals_key,
        br#"{"op": "remove", "id": "kitchen"}"#,
    )
    .await;
    assert!(reply.ok, "{reply:?}");
    assert_eq!(goals_now(&clinician).await.goals.len(), 2);

    stop_agent(agent).await;
    within(5.0, "close", clinician.close())
        .await
        .expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}
