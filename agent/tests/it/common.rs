//! What the tests that kill a `wheelchair agent` process share: the process on the demo
//! scenario as a client of a loopback router, its stderr as lines, and waits with deadlines.

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port()
}

/// A Zenoh router listening on loopback `port`.
pub async fn router(port: u16) -> zenoh::Session {
    let mut config = zenoh::Config::default();
    for (k, v) in [
        ("mode", serde_json::json!("router")),
        ("scouting/multicast/enabled", serde_json::json!(false)),
        (
            "listen/endpoints",
            serde_json::json!([format!("tcp/127.0.0.1:{port}")]),
        ),
    ] {
        config
            .insert_json5(k, &v.to_string())
            .expect("zenoh config");
    }
    within(10, "the router", zenoh::open(config))
        .await
        .expect("router")
}

/// An agent process on the demo scenario as `chair-1`, a client of the router on `port`, with
/// the `extra` arguments; its stderr lines arrive on the receiver.
pub fn agent(port: u16, extra: &[&OsStr]) -> (Child, mpsc::Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wheelchair"))
        .args([
            "agent",
            "--sim",
            "config/scenarios/demo_collaborative.toml",
            "--chair-id",
            "chair-1",
            "-m",
            "client",
            "-e",
            &format!("tcp/127.0.0.1:{port}"),
            "--no-multicast-scouting",
        ])
        .args(extra)
        .current_dir(repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the agent starts");
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().expect("stderr");
    std::thread::Builder::new()
        .name("agent-stderr".to_string())
        .spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    return;
                }
            }
        })
        .expect("a thread");
    (child, rx)
}

/// The stderr lines up to the one containing `what` (fails after `secs` without a line).
pub fn wait_line(rx: &mpsc::Receiver<String>, what: &str, secs: u64) -> Vec<String> {
    let mut seen = Vec::new();
    loop {
        match rx.recv_timeout(Duration::from_secs(secs)) {
            Ok(line) => {
                let found = line.contains(what);
                seen.push(line);
                if found {
                    return seen;
                }
            }
            Err(_) => panic!("no line with {what:?} from the agent; it said: {seen:#?}"),
        }
    }
}

pub async fn within<T>(secs: u64, what: &str, fut: impl std::future::IntoFuture<Output = T>) -> T {
    tokio::time::timeout(Duration::from_secs(secs), fut.into_future())
        .await
        .unwrap_or_else(|_| panic!("timed out waiting for {what}"))
}

/// SIGKILL, and the process reaped.
pub fn kill(mut child: Child) {
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
}
