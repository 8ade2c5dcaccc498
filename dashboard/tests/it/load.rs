//! Load measurement (run on demand: `cargo test -p wheelchair-dashboard --test it -- --ignored
//! --nocapture load::`): the `wheelchair-dashboard` binary with 20 signed-in WebSocket sessions
//! watching one chair, fed by a stand-in agent that publishes at the real agent's rates (state
//! and the three commands at 50 Hz, belief 10 Hz, footprints 5 Hz) with its send time in each
//! `state` message. Reports the latency from the publish to the WebSocket message reaching
//! the client (an upper bound of publish → send), and the dashboard process's CPU.

use std::io::{BufRead, BufReader, Read, Write};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures_util::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

const SESSIONS: usize = 20;
const WINDOW: Duration = Duration::from_secs(10);

fn now_ns() -> u128 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0)
}

fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc stat");
    let after = stat.rsplit_once(')').expect("comm").1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    // fields after the command: state(0) ... utime(11) stime(12)
    fields[11].parse::<u64>().expect("utime") + fields[12].parse::<u64>().expect("stime")
}

/// A sign-in over plain HTTP/1.1; returns the `name=value` of the session cookie.
fn sign_in(addr: &str, origin: &str) -> String {
    let body = r#"{"user":"load","password":"load-pw"}"#;
    let mut s = std::net::TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    write!(
        s,
        "POST /api/login HTTP/1.1\r\nHost: {addr}\r\nOrigin: {origin}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .expect("write");
    let mut reply = String::new();
    s.read_to_string(&mut reply).expect("read");
    assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
    reply
        .lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .and_then(|c| c.split(';').next())
        .expect("a session cookie")
        .to_string()
}

#[test]
#[ignore = "a measurement, not a check: run it with --ignored --nocapture"]
fn twenty_sessions_latency_and_cpu() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("dashboard.toml");
    let hash = wheelchair_dashboard::config::hash_password("load-pw").expect("hash");
    std::fs::write(
        &config,
        format!(
            "audit_log = {:?}\n[[users]]\nname = \"load\"\nrole = \"viewer\"\npassword_hash = \"{hash}\"\n",
            dir.path().join("audit.jsonl")
        ),
    )
    .expect("config");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port();
    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    let mut zc = zenoh::Config::default();
    for (k, v) in [
        ("mode", serde_json::json!("peer")),
        ("scouting/multicast/enabled", serde_json::json!(false)),
        (
            "listen/endpoints",
            serde_json::json!([format!("tcp/127.0.0.1:{port}")]),
        ),
    ] {
        zc.insert_json5(k, &v.to_string()).expect("zenoh config");
    }
    let session = runtime
        .block_on(async { tokio::time::timeout(Duration::from_secs(10), zenoh::open(zc)).await })
        .expect("in time")
        .expect("zenoh");
    let _token = runtime
        .block_on(async {
            session
                .liveliness()
                .declare_token("wheelchair/load-1/alive")
                .await
        })
        .expect("token");

    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wheelchair-dashboard"))
        .args(["--bind", "127.0.0.1:0", "--config"])
        .arg(&config)
        .args([
            "-m",
            "peer",
            "-e",
            &format!("tcp/127.0.0.1:{port}"),
            "--no-multicast-scouting",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("dashboard starts");
    let pid = child.id();
    let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
    let url = loop {
        let line = lines.next().expect("a line").expect("utf-8");
        if let Some(url) = line.strip_prefix("dashboard listening on ") {
            break url.to_string();
        }
    };
    let addr = url.trim_start_matches("http://").to_string();
    let cookie = sign_in(&addr, &url);

    let result = runtime.block_on(async {
        let mut clients = Vec::new();
        for _ in 0..SESSIONS {
            let mut req = format!("ws://{addr}/api/ws").into_client_request().expect("req");
            req.headers_mut().insert("origin", url.parse().expect("h"));
            req.headers_mut().insert("cookie", cookie.parse().expect("h"));
            let (mut ws, _) = tokio::time::timeout(Duration::from_secs(10), tokio_tungstenite::connect_async(req))
                .await
                .expect("in time")
                .expect("ws");
            ws.send(Message::text(r#"{"watch":"load-1"}"#)).await.expect("watch");
            clients.push(tokio::spawn(async move {
                let mut latencies_us = Vec::new();
                let end = Instant::now() + WINDOW + Duration::from_secs(2);
                while let Ok(Some(Ok(msg))) = tokio::time::timeout_at(end.into(), ws.next()).await {
                    let Message::Text(text) = msg else { continue };
                    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
                    if let Some(sent) = v["msg"]["sent_ns"].as_u64() {
                        latencies_us.push(((now_ns() - u128::from(sent)) / 1000) as u64);
                    }
                }
                latencies_us
            }));
        }
        // let the dashboard see the chair before publishing
        tokio::time::sleep(Duration::from_secs(2)).await;
        let ticks0 = cpu_ticks(pid);
        let t0 = Instant::now();
        let mut tick = 0u64;
        let mut next = tokio::time::Instant::now();
        let mut published = 0u64;
        let footprint: Vec<[f64; 2]> = vec![[0.6, 0.35], [-0.4, 0.35], [-0.4, -0.35], [0.6, -0.35]];
        while t0.elapsed() < WINDOW {
            tick += 1;
            let t = tick as f64 * 0.02;
            let state = serde_json::json!({"t": t, "tick": tick, "pose": [1.0 + 0.01 * t, 2.0, 0.1], "velocity": [0.5, 0.1],
                "mode": "collaborative", "goal": null, "intervention": "none", "reason": null, "joystick": [0.5, 0.0], "sent_ns": now_ns() as u64});
            session.put("wheelchair/load-1/state", state.to_string()).await.expect("put");
            published += 1;
            for k in ["cmd/user", "cmd/assisted", "cmd/safe"] {
                let cmd = serde_json::json!({"t": t, "tick": tick, "cmd": [0.5, 0.1]});
                session.put(format!("wheelchair/load-1/{k}"), cmd.to_string()).await.expect("put");
            }
            if tick.is_multiple_of(5) {
                let belief = serde_json::json!({"t": t, "tick": tick, "predicted_goal": "a", "goals": [
                    {"id": "a", "probability": 0.6, "indeterminate": false, "reached": false},
                    {"id": "b", "probability": 0.4, "indeterminate": false, "reached": false}]});
                session.put("wheelchair/load-1/belief", belief.to_string()).await.expect("put");
            }
            if tick.is_multiple_of(10) {
                let sim: Vec<[f64; 3]> = (0..20).map(|i| [1.0 + 0.05 * f64::from(i), 2.0, 0.1]).collect();
                let fp = serde_json::json!({"t": t, "tick": tick, "footprint": footprint, "simulated": sim,
                    "safe_pose": null, "collision_pose": null, "pose_after_1s": [1.5, 2.0, 0.1], "intervention": "none"});
                session.put("wheelchair/load-1/footprints", fp.to_string()).await.expect("put");
            }
            next += Duration::from_millis(20);
            tokio::time::sleep_until(next).await; // the publisher's 50 Hz clock
        }
        let cpu_s = (cpu_ticks(pid) - ticks0) as f64 / 100.0;
        let wall_s = t0.elapsed().as_secs_f64();
        let mut all = Vec::new();
        let mut per_client = Vec::new();
        for c in clients {
            let l = c.await.expect("client");
            per_client.push(l.len());
            all.extend(l);
        }
        (published, all, per_client, cpu_s, wall_s)
    });
    let _ = child.kill();
    let _ = child.wait();
    let (published, mut all, per_client, cpu_s, wall_s) = result;
    all.sort_unstable();
    let pct = |p: f64| {
        all.get(((all.len() as f64 - 1.0) * p) as usize)
            .copied()
            .unwrap_or(0)
    };
    println!(
        "# {SESSIONS} sessions, {published} state messages published at 50 Hz (+ 150 commands/s, belief 10 Hz, footprints 5 Hz) over {wall_s:.1} s"
    );
    println!(
        "# publish → WebSocket receive latency over {} samples: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        all.len(),
        pct(0.5) as f64 / 1000.0,
        pct(0.99) as f64 / 1000.0,
        all.last().copied().unwrap_or(0) as f64 / 1000.0
    );
    println!(
        "# dashboard CPU: {:.1} % of one core ({cpu_s:.2} s over {wall_s:.1} s); state messages per client: min {} max {}",
        100.0 * cpu_s / wall_s,
        per_client.iter().min().copied().unwrap_or(0),
        per_client.iter().max().copied().unwrap_or(0)
    );
    let min = per_client.iter().min().copied().unwrap_or(0) as u64;
    assert!(
        min * 10 >= published * 9,
        "a client got only {min} of {published} state messages"
    );
    assert!(pct(0.99) < 250_000, "p99 {} µs", pct(0.99));
}
