//! A fake ROS 2 base nobody here wrote the protocol of: `tests/interop/ros2_fake_base.py`
//! (eclipse-zenoh 1.10.2 for Zenoh and zenoh-ext, rosbags 0.11.9 for CDR) publishes `/map` and
//! `/tf_static` latched before the agent exists, then odometry, TF, scans and the joystick
//! with rmw_zenoh's attachments, and drives a simulated chair with the agent's `/cmd_vel`.
//!
//! Shown: the agent finds the base on the graph; its liveliness tokens are exactly the strings
//! rmw_zenoh declares (checked by the script against its own rendering of rmw_zenoh's rules);
//! its `/cmd_vel` samples carry rmw_zenoh's attachment; in closed loop it stops the base
//! before the wall (SPEC §9 case 1) and zeroes `/cmd_vel` within 250 ms of the joystick's
//! last sample (SPEC §10).

use std::process::Stdio;
use std::str::FromStr;

use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::ros2::config::Ros2Overrides;
use wheelchair_agent::runtime::{AgentOptions, SourceSpec};
use wheelchair_ros2::rmw_zenoh::EntityKind;
use wheelchair_schemas::keys::ChairId;
use wheelchair_tests::repo_root;

use super::{python, require_python_packages};
use crate::zenoh::harness::{client_config, free_port, plain_router, within};

/// SPEC §9 case 1: the largest gap the chair may stop at, m.
const SPEC9_CASE1_MAX_GAP_M: f64 = 0.15;
/// "At rest", m/s.
const AT_REST_MPS: f64 = 0.01;
/// From the joystick's last sample to a zero on `/cmd_vel`, s.
const STALE_TO_ZERO_S: f64 = 0.25;
/// The agent's Zenoh id, so the script can render the tokens rmw_zenoh would declare.
const AGENT_ZID: &str = "a91ce0d4f00d5eed";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_python_ros2_base_is_driven_to_rest_before_the_wall_and_stopped_when_its_joystick_goes_stale()
 {
    require_python_packages();
    let port = free_port();
    let router = plain_router(port).await;

    // the base first: its map and laser mounting are latched before the agent asks
    let script = repo_root().join("tests/interop/ros2_fake_base.py");
    let zid = ::zenoh::session::ZenohId::from_str(AGENT_ZID)
        .expect("a Zenoh id")
        .to_string();
    let base = std::process::Command::new(python())
        .arg(&script)
        .args([
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--agent-zid",
            &zid,
            "--timeout",
            "45",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    let base_pid = base.id();
    let base = tokio::task::spawn_blocking(move || base.wait_with_output());

    let source = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let config = source.config().unwrap_or_else(|e| panic!("{e}"));
    let agent_config = source
        .agent_config(config.control_rate_hz)
        .unwrap_or_else(|e| panic!("{e}"));
    let ros2 = source
        .ros2_config(&Ros2Overrides::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut zenoh = client_config(port, None);
    zenoh
        .insert_json5("id", &format!("\"{AGENT_ZID}\""))
        .expect("zenoh id");
    let options = AgentOptions {
        chair: ChairId::parse("chair-ros2").expect("chair id"),
        config,
        agent: agent_config,
        source: SourceSpec::MapFromRos2,
        duration: None,
        zenoh,
        rerun: Default::default(),
        goals_file: None,
    };
    let started = within(
        40.0,
        "the agent to start (it waits for /map)",
        wheelchair_agent::runtime::start_with_ros2(options, Some(ros2)),
    )
    .await;
    let agent = match started {
        Ok(agent) => agent,
        Err(e) => {
            let _ = std::process::Command::new("kill")
                .arg(base_pid.to_string())
                .status();
            panic!("the agent did not start: {e:#}")
        }
    };

    // the agent discovers the base: its publishers and its subscriber, by node
    let graph = agent.ros2_graph().expect("a ROS 2 agent has a graph");
    let mut changes = graph.changes();
    within(20.0, "the agent to see the base on the graph", async {
        loop {
            let by_base = |kind, topic| {
                graph
                    .endpoints(kind, topic)
                    .iter()
                    .any(|t| t.node_fqn() == "/fake_base")
            };
            if ["/scan", "/odom", "/joy", "/tf", "/tf_static", "/map"]
                .iter()
                .all(|t| by_base(EntityKind::Publisher, t))
                && by_base(EntityKind::Subscription, "/cmd_vel")
            {
                break;
            }
            changes.changed().await.expect("the graph is watched");
        }
    })
    .await;
    assert!(graph.nodes().contains(&"/fake_base".to_string()));

    let out = within(60.0, "the fake base", base)
        .await
        .expect("join")
        .expect("python ran");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let status = agent.status.borrow().clone();
    crate::zenoh::harness::stop_agent(agent).await;
    within(5.0, "close", router.close()).await.expect("close");
    assert!(
        out.status.success(),
        "the fake base failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        out.status
    );

    let report: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    eprintln!("the Python base's report: {report}");
    let number = |key: &str| {
        report[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} in {report}"))
    };
    assert_eq!(report["collision"], false, "{report}");
    let gap = number("gap_m");
    assert!(
        gap > 0.0 && gap <= SPEC9_CASE1_MAX_GAP_M,
        "gap {gap} m, expected in (0, {SPEC9_CASE1_MAX_GAP_M}]: {report}"
    );
    assert!(number("speed_at_8s_mps").abs() <= AT_REST_MPS, "{report}");
    assert!(number("reverse_cmd_mps") < -0.1, "backing away: {report}");
    let stale = number("stale_to_zero_s");
    assert!(
        stale <= STALE_TO_ZERO_S,
        "/cmd_vel zero {stale} s after the last joystick sample, expected ≤ {STALE_TO_ZERO_S}: {report}"
    );
    assert!(
        stale > 0.15,
        "zeroed before the joystick's timeout: {report}"
    );
    assert_eq!(report["zero_tail"], true, "{report}");
    assert!(
        number("cmd_vel_rate_hz") > 40.0,
        "a command every tick: {report}"
    );
    assert_eq!(report["agent_tokens"], 8, "{report}");
    assert_eq!(status.collisions, 0);
}
