//! deploy/router.json5 on loopback (on TLS with a test CA): user-password authentication and
//! access control. A chair
//! publishes only under its own prefix, the dashboard subscribes and sends requests, a known
//! user without a policy is denied everything, a wrong password cannot connect.

use wheelchair_schemas::bus::StateMsg;

use super::harness::*;

const CREDENTIALS: &str =
    "chair-1:pw-chair-1\nchair-2:pw-chair-2\ndashboard:pw-dashboard\nvisitor:pw-visitor\n";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clinic_router_authenticates_and_enforces_the_acl() {
    let dir = tempfile::tempdir().expect("tempdir");
    let credentials = dir.path().join("credentials.txt");
    std::fs::write(&credentials, CREDENTIALS).expect("write credentials");
    let port = free_port();
    let router = clinic_router(port, &credentials).await;

    // a wrong password cannot connect (a client's open fails when it cannot reach its router)
    let refused = within(
        15.0,
        "a client with a wrong password to be refused",
        ::zenoh::open(clinic_client_config(port, Some(("dashboard", "wrong")))),
    )
    .await;
    assert!(refused.is_err(), "a wrong password was let in");
    let anonymous = within(
        15.0,
        "a client without credentials to be refused",
        ::zenoh::open(clinic_client_config(port, None)),
    )
    .await;
    assert!(
        anonymous.is_err(),
        "a client without credentials was let in"
    );

    let dashboard = clinic_client(port, Some(("dashboard", "pw-dashboard"))).await;
    let all = within(
        5.0,
        "subscribe",
        dashboard.declare_subscriber("wheelchair/**"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent(
        "demo.toml",
        "chair-1",
        clinic_client_config(port, Some(("chair-1", "pw-chair-1"))),
    )
    .await;
    wait_alive(&dashboard, "chair-1").await;

    // the chair's telemetry reaches the dashboard
    loop {
        let sample = within(10.0, "chair-1's state at the dashboard", all.recv_async())
            .await
            .expect("sample");
        if sample.key_expr().as_str() == "wheelchair/chair-1/state" {
            let _: StateMsg = serde_json::from_slice(&sample.payload().to_bytes()).expect("state");
            break;
        }
    }

    // chair-2 may publish under its own prefix only: its put under chair-1's prefix is dropped
    // by the router, the one under its own prefix that follows it on the same link arrives
    let chair2 = clinic_client(port, Some(("chair-2", "pw-chair-2"))).await;
    let forged = within(
        5.0,
        "put",
        chair2.put("wheelchair/chair-1/state", b"{\"forged\": true}".to_vec()),
    )
    .await;
    forged.expect("a denied put is dropped silently, not an error");
    within(
        5.0,
        "put",
        chair2.put("wheelchair/chair-2/marker", b"{}".to_vec()),
    )
    .await
    .expect("put");
    loop {
        let sample = within(10.0, "chair-2's marker at the dashboard", all.recv_async())
            .await
            .expect("sample");
        let bytes = sample.payload().to_bytes();
        assert!(
            !String::from_utf8_lossy(&bytes).contains("forged"),
            "chair-2 published under chair-1's prefix: {}",
            sample.key_expr()
        );
        if sample.key_expr().as_str() == "wheelchair/chair-2/marker" {
            break;
        }
    }

    // a known user without a policy gets no reply from the chair, and the chair does not stop;
    // another chair cannot send requests to chair-1 either
    for (name, password) in [("visitor", "pw-visitor"), ("chair-2", "pw-chair-2")] {
        let session = if name == "chair-2" {
            chair2.clone()
        } else {
            clinic_client(port, Some((name, password))).await
        };
        let replies = query_all(&session, "wheelchair/chair-1/ctl/stop", 1.0).await;
        assert!(
            replies.is_empty(),
            "{name} got a reply from ctl/stop: {replies:?}"
        );
        let maps = query_all(&session, "wheelchair/chair-1/map", 1.0).await;
        assert!(maps.is_empty(), "{name} got the map");
    }
    assert_ne!(
        agent.status.borrow().mode,
        "stopped",
        "a denied stop request stopped the chair"
    );

    // the dashboard may send requests
    let reply = request(&dashboard, "wheelchair/chair-1/ctl/stop", b"{}").await;
    assert_eq!(
        (reply.ok, reply.mode.as_deref()),
        (true, Some("stopped")),
        "{reply:?}"
    );
    let mut status = agent.status.clone();
    within(
        5.0,
        "the chair to be stopped",
        status.wait_for(|s| s.mode == "stopped"),
    )
    .await
    .expect("status");

    // the dashboard cannot drive the chair: its joystick put is dropped. A request sent after
    // it on the same link is answered by the tick; states after that still show the simulated
    // stick (0.8 forward in demo.toml), not the dashboard's full deflection.
    within(
        5.0,
        "put",
        dashboard.put(
            "wheelchair/chair-1/input/joystick",
            br#"{"forward": 1.0, "turn": 0.0}"#.to_vec(),
        ),
    )
    .await
    .expect("put");
    let reply = request(
        &dashboard,
        "wheelchair/chair-1/ctl/mode",
        br#"{"mode": "manual"}"#,
    )
    .await;
    assert!(reply.ok, "{reply:?}");
    let after = agent.status.borrow().tick;
    loop {
        let sample = within(10.0, "a state after the request", all.recv_async())
            .await
            .expect("sample");
        if sample.key_expr().as_str() != "wheelchair/chair-1/state" {
            continue;
        }
        let state: StateMsg = serde_json::from_slice(&sample.payload().to_bytes()).expect("state");
        if state.tick > after + 2 {
            assert!(
                state.joystick[0] < 0.9,
                "the dashboard's joystick reached the chair: {state:?}"
            );
            break;
        }
    }

    stop_agent(agent).await;
    within(5.0, "close", chair2.close()).await.expect("close");
    within(5.0, "close", dashboard.close())
        .await
        .expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}
