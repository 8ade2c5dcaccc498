//! The closed loop over ROS 2 with two processes: `wheelchair sim-robot --ros2` (the simulated
//! chair as a ROS 2 base) and `wheelchair agent --ros2` (which takes its map from the base's
//! `/map`), both clients of a Zenoh router on loopback. What the base's recording shows must be
//! the SPEC's numbers: §9 case 1 (at rest 3.0 m from a wall, full forward for 8 s: no
//! collision, at rest with a gap in (0, 0.15] m) and §10 (the joystick stream stops: the
//! command on `/cmd_vel` is zero within 250 ms of the last sample, and driving resumes with
//! the stream).
//!
//! No sleeps to synchronise: the base starts its scenario at the agent's first `/cmd_vel`
//! (`--wait-for-cmd-vel`), and every wait is bounded.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use wheelchair_schemas::{RecordLine, Summary, TickRecord};

/// SPEC §9 case 1: the largest gap the chair may stop at, m.
const SPEC9_CASE1_MAX_GAP_M: f64 = 0.15;
/// "At rest": the largest speed the chair may end with, m/s.
const AT_REST_MPS: f64 = 0.01;
/// From the last joystick sample to a zero on `/cmd_vel` (SPEC §10's 200 ms, one tick of the
/// agent, one of the base, the network), s.
const STALE_TO_ZERO_S: f64 = 0.25;
/// How long a whole run may take before the test gives up, s.
const RUN_TIMEOUT_S: f64 = 60.0;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    listener.local_addr().expect("local addr").port()
}

/// A child process that is killed if the test ends early.
struct Running(Option<Child>, &'static str);

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(child) = &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn spawn(what: &'static str, args: &[&str]) -> Running {
    let child = Command::new(env!("CARGO_BIN_EXE_wheelchair"))
        .args(args)
        .current_dir(repo_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    Running(Some(child), what)
}

/// Waits for the process to exit (bounded) and returns its output.
fn wait(mut running: Running, timeout_s: f64) -> std::process::Output {
    let child = running.0.take().expect("running");
    let what = running.1;
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name(format!("wait-{what}"))
        .spawn(move || {
            let _ = tx.send(child.wait_with_output());
        })
        .unwrap_or_else(|e| panic!("{what}: cannot start the waiting thread: {e}"));
    match rx.recv_timeout(Duration::from_secs_f64(timeout_s)) {
        Ok(out) => out.unwrap_or_else(|e| panic!("{what}: {e}")),
        Err(_) => panic!("{what} did not finish within {timeout_s} s"),
    }
}

/// Stops the agent with SIGINT, as Ctrl-C would, and returns its output.
fn interrupt(running: Running) -> std::process::Output {
    if let Some(child) = &running.0 {
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
    }
    wait(running, 10.0)
}

struct BaseRun {
    ticks: Vec<TickRecord>,
    summary: Summary,
    stdout: String,
    agent_stderr: String,
}

/// Runs one scenario: a router, the agent, the base; returns the base's recording.
fn run(scenario: &str) -> BaseRun {
    let port = free_port();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    let router = runtime.block_on(async {
        let mut config = zenoh::Config::default();
        for (key, value) in [
            ("mode", "\"router\"".to_string()),
            ("listen/endpoints", format!("[\"tcp/127.0.0.1:{port}\"]")),
            ("scouting/multicast/enabled", "false".to_string()),
        ] {
            config.insert_json5(key, &value).expect("router config");
        }
        tokio::time::timeout(Duration::from_secs(10), zenoh::open(config))
            .await
            .expect("the router opens in time")
            .expect("the router opens")
    });
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let zenoh = ["-m", "client", "-e", &endpoint, "--no-multicast-scouting"];
    let dir = tempfile::tempdir().expect("tempdir");
    let record = dir.path().join("base.jsonl");
    let scenario_path = format!("config/scenarios/{scenario}");

    let mut agent_args = vec!["agent", "--ros2", "--chair-id", "ros2-two-processes"];
    agent_args.extend(zenoh);
    let agent = spawn("the agent", &agent_args);
    let mut base_args = vec![
        "sim-robot",
        "--ros2",
        "--scenario",
        &scenario_path,
        "--wait-for-cmd-vel",
        "--record",
        record.to_str().expect("utf-8 path"),
    ];
    base_args.extend(zenoh);
    let base = spawn("the simulated base", &base_args);

    let base_out = wait(base, RUN_TIMEOUT_S);
    let agent_out = interrupt(agent);
    let stdout = String::from_utf8_lossy(&base_out.stdout).into_owned();
    let agent_stderr = String::from_utf8_lossy(&agent_out.stderr).into_owned();
    assert!(
        base_out.status.success(),
        "the base failed: {stdout}\n{}\nagent: {agent_stderr}",
        String::from_utf8_lossy(&base_out.stderr)
    );
    assert!(
        agent_out.status.success(),
        "the agent failed: {agent_stderr}"
    );
    runtime
        .block_on(async { router.close().await })
        .expect("the router closes");

    let text = std::fs::read_to_string(&record).expect("the base's recording");
    let mut ticks = Vec::new();
    let mut summary = None;
    for line in text.lines() {
        match serde_json::from_str::<RecordLine>(line).expect("a recording line") {
            RecordLine::Tick(t) => ticks.push(*t),
            RecordLine::Summary(s) => summary = Some(s.summary),
            RecordLine::Event(_) => {}
        }
    }
    BaseRun {
        ticks,
        summary: summary.expect("a summary line"),
        stdout,
        agent_stderr,
    }
}

#[test]
fn two_processes_over_ros2_stop_before_the_wall_and_zero_a_stale_joystick() {
    // SPEC §9 case 1
    let wall = run("emergency_1_wall_ahead.toml");
    let s = &wall.summary;
    let diagnose = || format!("{}\nagent: {}", wall.stdout, wall.agent_stderr);
    assert_eq!(s.collisions, 0, "{}", diagnose());
    assert!(
        wall.ticks.iter().all(|t| !t.collision),
        "a tick in contact: {}",
        diagnose()
    );
    assert!(
        s.final_clearance_m > 0.0 && s.final_clearance_m <= SPEC9_CASE1_MAX_GAP_M,
        "gap {} m, expected in (0, {SPEC9_CASE1_MAX_GAP_M}]: {}",
        s.final_clearance_m,
        diagnose()
    );
    assert!(
        s.final_velocity[0].abs() <= AT_REST_MPS && s.final_velocity[1].abs() <= AT_REST_MPS,
        "not at rest: {:?}: {}",
        s.final_velocity,
        diagnose()
    );
    eprintln!(
        "two processes, SPEC §9 case 1: gap {:.3} m, final velocity {:?}, {} collisions",
        s.final_clearance_m, s.final_velocity, s.collisions
    );
    // the chair really drove on the agent's commands: most of the 3.0 m
    assert!(s.final_pose[0] > 4.0, "{:?}: {}", s.final_pose, diagnose());
    assert!(
        wall.stdout.contains("on a fresh /cmd_vel"),
        "{}",
        diagnose()
    );

    // SPEC §10: the joystick stream stops for t ∈ [2.0, 3.5)
    let dropout = run("failsafe_joystick_dropout.toml");
    let diagnose = || format!("{}\nagent: {}", dropout.stdout, dropout.agent_stderr);
    let fault_s = 2.0;
    let tick_s = 0.02;
    let last_sample_s = fault_s - tick_s;
    let moving = |t: &TickRecord| t.cmd_safe[0] > 0.05;
    let cruising = dropout
        .ticks
        .iter()
        .filter(|t| t.t > 1.5 && t.t < last_sample_s)
        .all(moving);
    assert!(cruising, "not cruising before the dropout: {}", diagnose());
    let zeroed = dropout
        .ticks
        .iter()
        .find(|t| t.t >= last_sample_s && t.cmd_safe == [0.0, 0.0])
        .unwrap_or_else(|| panic!("/cmd_vel never read zero: {}", diagnose()));
    assert!(
        zeroed.t - last_sample_s <= STALE_TO_ZERO_S + 1e-9,
        "zero {:.3} s after the last sample, expected ≤ {STALE_TO_ZERO_S}: {}",
        zeroed.t - last_sample_s,
        diagnose()
    );
    eprintln!(
        "two processes, SPEC §10: /cmd_vel zero {:.3} s after the last joystick sample",
        zeroed.t - last_sample_s
    );
    // not zeroed before the watchdog's 200 ms: the fail-safe, not something else, stopped it
    assert!(
        zeroed.t - last_sample_s > 0.2 - tick_s,
        "zero after only {:.3} s: {}",
        zeroed.t - last_sample_s,
        diagnose()
    );
    let resumed = dropout.ticks.iter().any(|t| t.t > 4.0 && moving(t));
    assert!(
        resumed,
        "no driving after the stream came back: {}",
        diagnose()
    );
    assert_eq!(dropout.summary.collisions, 0, "{}", diagnose());
}

#[test]
fn sim_robot_needs_ros2_and_names_bad_flags() {
    let out = Command::new(env!("CARGO_BIN_EXE_wheelchair"))
        .args(["sim-robot", "--scenario", "config/scenarios/demo.toml"])
        .current_dir(repo_root())
        .output()
        .expect("runs");
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--ros2"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new(env!("CARGO_BIN_EXE_wheelchair"))
        .args([
            "agent",
            "--ros2",
            "--ros-namespace",
            "chair2",
            "--duration-s",
            "1",
            "--no-multicast-scouting",
        ])
        .current_dir(repo_root())
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("`--ros-namespace`: \"chair2\": a namespace starts with `/`"),
        "{stderr}"
    );
}
