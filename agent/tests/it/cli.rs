//! End-to-end: the `wheelchair sim` command (SPEC §17).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn wheelchair(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wheelchair"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("the binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn sim_runs_the_demo_and_writes_a_recording() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out_path = dir.path().join("demo.jsonl");
    let out = wheelchair(&[
        "sim",
        "--scenario",
        "config/scenarios/demo.toml",
        "--record",
        out_path.to_str().expect("utf-8 path"),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", text(&out.stderr));
    for word in [
        "outcome",
        "collisions",
        "interventions",
        "clearance",
        "config/agent.toml",
    ] {
        assert!(stdout.contains(word), "no `{word}` in\n{stdout}");
    }
    let recording = std::fs::read_to_string(&out_path).expect("recording");
    let lines: Vec<serde_json::Value> = recording
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert_eq!(
        lines.first().map(|l| l["event"].clone()),
        Some("start".into())
    );
    let summary = &lines.last().expect("lines")["summary"];
    assert_eq!(summary["scenario"], "demo");
    assert!(summary["ticks"].as_u64().is_some_and(|n| n > 0));
    let first_tick = lines
        .iter()
        .find(|l| l.get("tick").is_some())
        .expect("tick");
    for key in [
        "t",
        "tick",
        "mode",
        "pose",
        "velocity",
        "joystick",
        "cmd_user",
        "cmd_assisted",
        "cmd_safe",
        "belief",
        "intervention",
        "reason",
        "collision",
        "clearance_m",
    ] {
        assert!(
            first_tick.get(key).is_some(),
            "tick line lacks `{key}`: {first_tick}"
        );
    }
}

#[test]
fn sim_with_the_same_scenario_writes_identical_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |name: &str| {
        let path = dir.path().join(name);
        let out = wheelchair(&[
            "sim",
            "--scenario",
            "config/scenarios/emergency_6_pedestrian_crossing.toml",
            "--record",
            path.to_str().expect("utf-8 path"),
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        std::fs::read(path).expect("recording")
    };
    assert!(run("a.jsonl") == run("b.jsonl"));
}

#[test]
fn a_bad_scenario_exits_non_zero_naming_file_and_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("bad.toml");
    let demo =
        std::fs::read_to_string(repo_root().join("config/scenarios/demo.toml")).expect("demo");
    std::fs::write(
        &scenario,
        demo.replace("speed_mps = 0.8", "speed_mps = 0.8\nmood = 1"),
    )
    .expect("write");
    let record = dir.path().join("out.jsonl");
    let out = wheelchair(&[
        "sim",
        "--scenario",
        scenario.to_str().expect("utf-8"),
        "--record",
        record.to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(stderr.contains("bad.toml"), "{stderr}");
    assert!(stderr.contains("`pedestrians[0].mood`"), "{stderr}");
    assert!(stderr.contains("unknown field"), "{stderr}");

    // a goal inside the desk: the controller refuses it and the error names the key
    let goal_line = demo
        .lines()
        .find(|l| l.trim_start().starts_with("pose = "))
        .expect("demo has a goal pose");
    std::fs::write(
        &scenario,
        demo.replace(goal_line, "pose = [0.02, 0.02, 0.0]"),
    )
    .expect("write");
    let out = wheelchair(&[
        "sim",
        "--scenario",
        scenario.to_str().expect("utf-8"),
        "--record",
        record.to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("`goals[0].pose`") && stderr.contains("inside an obstacle"),
        "{stderr}"
    );

    let out = wheelchair(&[
        "sim",
        "--scenario",
        "config/scenarios/nonexistent.toml",
        "--record",
        record.to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("nonexistent.toml: cannot read"));
}

#[test]
fn a_bad_config_file_is_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("agent.toml");
    std::fs::write(&config, "[robot]\nmax_forward_speed_mps = 7.0\n").expect("write");
    let record = dir.path().join("out.jsonl");
    let out = wheelchair(&[
        "sim",
        "--scenario",
        "config/scenarios/demo.toml",
        "--record",
        record.to_str().expect("utf-8"),
        "--config",
        config.to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("agent.toml: `robot.max_forward_speed_mps`"),
        "{stderr}"
    );
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    // `wheelchair sim … | head -0`: the reader is gone before the summary is printed
    let dir = tempfile::tempdir().expect("tempdir");
    let out_path = dir.path().join("demo.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wheelchair"))
        .args([
            "sim",
            "--scenario",
            "config/scenarios/demo.toml",
            "--record",
        ])
        .arg(&out_path)
        .current_dir(repo_root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("it ends");
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
}

#[test]
fn certs_makes_a_ca_and_host_certificates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let tls = dir.path().join("tls");
    let out = wheelchair(&[
        "certs",
        "--dir",
        tls.to_str().expect("utf-8 path"),
        "router=localhost,127.0.0.1",
        "chair-1",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for f in [
        "ca.pem",
        "ca-key.pem",
        "router.pem",
        "router-key.pem",
        "chair-1.pem",
        "chair-1-key.pem",
    ] {
        assert!(tls.join(f).is_file(), "{f} missing");
    }
    assert!(text(&out.stdout).contains("new CA"));
    let again = wheelchair(&[
        "certs",
        "--dir",
        tls.to_str().expect("utf-8 path"),
        "dashboard",
    ]);
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert!(
        !text(&again.stdout).contains("new CA"),
        "the CA was replaced"
    );
    let bad = wheelchair(&["certs", "--dir", tls.to_str().expect("utf-8 path"), "a/b"]);
    assert!(!bad.status.success());
    assert!(
        text(&bad.stderr).contains("host \"a/b\""),
        "{}",
        text(&bad.stderr)
    );
}

#[test]
fn plain_tcp_off_loopback_is_refused() {
    let out = wheelchair(&[
        "agent",
        "--sim",
        "config/scenarios/demo.toml",
        "-l",
        "tcp/0.0.0.0:7447",
        "--duration-s",
        "1",
    ]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("plain TCP") && stderr.contains("tls/0.0.0.0:7447"),
        "{stderr}"
    );
}

#[test]
fn build_map_is_refused_with_a_map_file_or_a_scenario() {
    let out = wheelchair(&[
        "agent",
        "--build-map",
        "--map",
        "config/maps/office.yaml",
        "--duration-s",
        "1",
    ]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("--build-map cannot be used with --map config/maps/office.yaml"),
        "{stderr}"
    );
    let out = wheelchair(&[
        "agent",
        "--build-map",
        "--sim",
        "config/scenarios/demo.toml",
        "--duration-s",
        "1",
    ]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("--build-map cannot be used with --sim")
            && stderr.contains("known = false"),
        "{stderr}"
    );
}
