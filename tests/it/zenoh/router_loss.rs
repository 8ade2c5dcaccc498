//! SPEC §10: losing the router never changes what the chair does. The agent drives
//! emergency_1_wall_ahead.toml (full forward at a wall 3 m ahead for 8 s) while the router is
//! closed mid-run: the loop keeps ticking at its rate, the emergency layer still brakes, no
//! collision; when a router comes back on the same port, telemetry resumes. The agent is
//! configured as deployed (`deploy/agent.json5`: a peer of the router that also listens on
//! loopback), and the chair's robot bridge, connected to the agent directly, keeps receiving
//! `cmd/safe` at the tick rate while the router is gone.

use wheelchair_schemas::bus::{CommandMsg, StateMsg};

use super::harness::*;

async fn next_state(
    sub: &::zenoh::pubsub::Subscriber<
        ::zenoh::handlers::FifoChannelHandler<::zenoh::sample::Sample>,
    >,
    what: &str,
) -> StateMsg {
    loop {
        let sample = within(20.0, what, sub.recv_async()).await.expect("sample");
        if sample.key_expr().as_str().ends_with("/state") {
            return serde_json::from_slice(&sample.payload().to_bytes()).expect("state");
        }
    }
}

async fn next_command(
    sub: &::zenoh::pubsub::Subscriber<
        ::zenoh::handlers::FifoChannelHandler<::zenoh::sample::Sample>,
    >,
    what: &str,
) -> CommandMsg {
    let sample = within(5.0, what, sub.recv_async()).await.expect("sample");
    serde_json::from_slice(&sample.payload().to_bytes()).expect("cmd/safe")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn agent_drives_safely_without_the_router_and_telemetry_resumes() {
    let port = free_port();
    let router = plain_router(port).await;
    let watcher = client(port, None).await;
    let sub = within(
        5.0,
        "subscribe",
        watcher.declare_subscriber("wheelchair/chair-l/**"),
    )
    .await
    .expect("subscriber");
    let local_port = free_port();
    let agent = sim_agent(
        "emergency_1_wall_ahead.toml",
        "chair-l",
        chair_peer_config(port, local_port),
    )
    .await;
    wait_alive(&watcher, "chair-l").await;
    // the chair's robot bridge: a client of the agent itself, not of the router
    let bridge = within(
        10.0,
        "the bridge to connect to the agent",
        ::zenoh::open(client_config(local_port, None)),
    )
    .await
    .expect("bridge opens");
    let motor = within(
        5.0,
        "subscribe to cmd/safe",
        bridge.declare_subscriber("wheelchair/chair-l/cmd/safe"),
    )
    .await
    .expect("subscriber");
    next_command(&motor, "the bridge's first cmd/safe").await;
    let mut status = agent.status.clone();

    let first = next_state(&sub, "the first state").await;
    assert!(
        first.t < 1.0,
        "the router should go before the chair nears the wall: {first:?}"
    );

    // the router goes away
    within(10.0, "the router to close", router.close())
        .await
        .expect("close");
    let lost_at = status.borrow().clone();
    // the bridge still gets every command: 50 in a row, tick after tick (the agent's
    // publisher never batches cmd/safe, so consecutive ticks arrive as consecutive samples)
    let mut previous = next_command(&motor, "cmd/safe without the router").await;
    for _ in 0..50 {
        let cmd = next_command(&motor, "cmd/safe without the router").await;
        assert!(
            cmd.tick > previous.tick,
            "cmd/safe out of order: {previous:?} then {cmd:?}"
        );
        assert!(
            cmd.tick - previous.tick <= 5,
            "the bridge missed commands without the router: {previous:?} then {cmd:?}"
        );
        previous = cmd;
    }
    // the chair drives on and brakes for the wall with no network: wait (bounded) for the
    // simulated time by which the run has ended at rest in front of the wall
    let braked = within(
        20.0,
        "the loop to run 6 s of simulated time without the router",
        status.wait_for(|s| s.t >= 6.0),
    )
    .await
    .expect("status")
    .clone();
    assert!(
        braked.tick >= lost_at.tick + 250,
        "{lost_at:?} → {braked:?}"
    );
    assert!(
        braked.intervention_ticks > lost_at.intervention_ticks,
        "the emergency layer never acted: {braked:?}"
    );
    assert_eq!(braked.collisions, 0, "{braked:?}");
    assert_eq!(braked.contact_ticks, 0, "{braked:?}");
    assert!(braked.min_clearance_m > 0.0, "{braked:?}");
    assert!(
        braked.cmd_safe[0].abs() < 0.05,
        "the chair should be at rest by the wall: {braked:?}"
    );
    // skipped ticks are possible on a loaded machine, but the loop never piles them up
    assert!(braked.missed_ticks < 25, "{braked:?}");

    // a router comes back on the same port; the agent and the watcher reconnect by themselves
    let router = plain_router(port).await;
    let back = status.borrow().tick;
    loop {
        let state = next_state(&sub, "telemetry to resume after the router came back").await;
        if state.tick > back {
            break;
        }
    }
    let end = status.borrow().clone();
    assert_eq!(end.collisions, 0, "{end:?}");

    // not `bridge.close()`: in zenoh 1.10 closing a client whose runtime has a connector
    // task under way can block (eclipse-zenoh/zenoh#2675, #2733); dropping it closes it
    drop(motor);
    drop(bridge);
    stop_agent(agent).await;
    within(5.0, "the watcher to close", watcher.close())
        .await
        .expect("close");
    within(5.0, "the second router to close", router.close())
        .await
        .expect("close");
}
