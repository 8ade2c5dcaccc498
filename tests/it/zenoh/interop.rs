//! Interoperability with a client nobody here wrote: the Python `eclipse-zenoh` 1.10.2 package
//! subscribes to a running agent, validates every payload against the committed JSON Schemas,
//! and sends goal requests (tests/interop/subscribe_and_request.py).

use std::process::Stdio;

use wheelchair_tests::repo_root;

use super::harness::*;

const NEEDS: &str = "pip install eclipse-zenoh==1.10.2 jsonschema";

fn python() -> String {
    std::env::var("PYTHON").unwrap_or_else(|_| "python3".into())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_client_validates_every_payload_and_sends_a_goal() {
    let check = std::process::Command::new(python())
        .args([
            "-c",
            "import importlib.metadata as m, jsonschema, zenoh; \
             v = m.version('eclipse-zenoh'); assert v == '1.10.2', v",
        ])
        .output();
    match check {
        Ok(out) if out.status.success() => {}
        Ok(out) => panic!(
            "the interop test needs the Python packages: {NEEDS}\n({})",
            String::from_utf8_lossy(&out.stderr).trim()
        ),
        Err(e) => panic!("the interop test needs python3 ({e}) and: {NEEDS}"),
    }

    let port = free_port();
    let router = plain_router(port).await;
    let agent = sim_agent("demo.toml", "chair-py", client_config(port, None)).await;
    let script = repo_root().join("tests/interop/subscribe_and_request.py");
    // the script ends itself after its own --timeout; the outer bound only guards a hang
    let command = std::process::Command::new(python())
        .arg(&script)
        .args([
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--chair",
            "chair-py",
            "--timeout",
            "30",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    let out = within(
        60.0,
        "the Python client",
        tokio::task::spawn_blocking(move || command.wait_with_output()),
    )
    .await
    .expect("join")
    .expect("python ran");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "the Python client failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        out.status
    );
    assert!(stdout.contains("\"ok\": true"), "{stdout}");

    stop_agent(agent).await;
    within(5.0, "close", router.close()).await.expect("close");
}
