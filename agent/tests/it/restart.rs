//! Goals survive a restart (issue 12): the `wheelchair agent` process, with `--goals-file`, is
//! given goals over Zenoh, killed with SIGKILL, and started again: its goals queryable answers
//! with the clinician's goals, and it says it restored them. A corrupt goals file is reported,
//! kept aside, and the agent starts with the scenario's goals. Loopback only; every wait has a
//! deadline.

use std::time::Duration;

use crate::common::{agent, free_port, kill, router, wait_line, within};

use wheelchair_schemas::bus::{ControlReply, GoalsMsg};

/// The agent's goals, from its queryable (asked again until it has declared it, for 30 s).
async fn goals(session: &zenoh::Session) -> Vec<String> {
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    loop {
        let replies = within(5, "get", session.get("wheelchair/chair-1/goals"))
            .await
            .expect("get");
        if let Ok(reply) = within(15, "the goals reply", replies.recv_async()).await {
            let bytes = reply.result().expect("ok").payload().to_bytes().to_vec();
            let msg: GoalsMsg = serde_json::from_slice(&bytes).expect("goals");
            return msg.goals.into_iter().map(|g| g.id).collect();
        }
        assert!(
            std::time::Instant::now() < deadline,
            "the agent's goals queryable never answered"
        );
        tokio::time::sleep(Duration::from_millis(100)).await; // polling, with a deadline
    }
}

async fn request(session: &zenoh::Session, body: &str) -> ControlReply {
    let replies = within(
        5,
        "get",
        session
            .get("wheelchair/chair-1/ctl/goals")
            .payload(body.as_bytes().to_vec())
            .timeout(Duration::from_secs(3)),
    )
    .await
    .expect("get");
    let reply = within(5, "a reply", replies.recv_async())
        .await
        .expect("reply");
    serde_json::from_slice(&reply.result().expect("ok").payload().to_bytes()).expect("reply")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn goals_come_back_after_a_kill_and_a_corrupt_file_is_set_aside() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("goals-chair-1.json");
    let port = free_port();
    let session = router(port).await;

    // first run: no file, the scenario's goals; a clinician adds one and moves another
    let (child, rx) = agent(port, &["--goals-file".as_ref(), file.as_ref()]);
    wait_line(&rx, "running", 30);
    let configured = goals(&session).await;
    assert!(!configured.is_empty());
    let reply = request(
        &session,
        r#"{"op": "add", "id": "kitchen", "pose": [2.5, 2.0, 1.0]}"#,
    )
    .await;
    assert!(reply.ok, "{reply:?}");
    let moved = &configured[0];
    let reply = request(&session, &format!(r#"{{"op": "remove", "id": "{moved}"}}"#)).await;
    assert!(reply.ok, "{reply:?}");
    // the reply came after the change was on disk: kill at once
    kill(child);
    let mut expected: Vec<String> = configured[1..].to_vec();
    expected.push("kitchen".into());

    // second run: the same goals, and the agent says so
    let (child, rx) = agent(port, &["--goals-file".as_ref(), file.as_ref()]);
    let said = wait_line(&rx, "running", 30);
    assert!(
        said.iter()
            .any(|l| l.contains(&format!("goals: {} restored", expected.len()))),
        "{said:#?}"
    );
    assert_eq!(goals(&session).await, expected);
    kill(child);

    // a corrupt file: reported, kept aside, the scenario's goals
    std::fs::write(
        &file,
        b"{\"version\": 1, \"chair\": \"chair-1\", \"goals\": [{\"id\"",
    )
    .expect("write");
    let (child, rx) = agent(port, &["--goals-file".as_ref(), file.as_ref()]);
    let said = wait_line(&rx, "running", 30);
    assert!(
        said.iter()
            .any(|l| l.contains("cannot be used") && l.contains("kept as")),
        "{said:#?}"
    );
    assert_eq!(goals(&session).await, configured);
    let kept: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("goals-chair-1.json.corrupt-"))
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    kill(child);
    within(5, "close", session.close()).await.expect("close");
}
