//! The audit log survives a crash (issue 12): the `wheelchair-dashboard` binary under a load of
//! goal requests from four clients is killed with SIGKILL mid-load; every request that was
//! answered `200` has its complete line in the log, every line is whole JSON, and a restarted
//! dashboard appends to the same log. The chair is a stand-in on Zenoh that accepts every
//! request. Everything binds loopback; every read has a timeout.

use std::io::{BufRead, BufReader, Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use wheelchair_dashboard::audit::AuditRecord;

/// One HTTP/1.1 exchange; `None` when the connection fails (the dashboard is gone).
fn post(addr: &str, path: &str, cookie: &str, csrf: &str, body: &str) -> Option<(u16, String)> {
    let mut s = std::net::TcpStream::connect(addr).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(10))).ok()?;
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://{addr}\r\nCookie: {cookie}\r\nX-CSRF-Token: {csrf}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .ok()?;
    let mut reply = String::new();
    s.read_to_string(&mut reply).ok()?;
    let status = reply.get(9..12)?.parse().ok()?;
    Some((status, reply))
}

fn sign_in(addr: &str) -> (String, String) {
    let (status, reply) = post(
        addr,
        "/api/login",
        "",
        "",
        r#"{"user":"clara","password":"clara-pw"}"#,
    )
    .expect("the dashboard answers");
    assert_eq!(status, 200, "{reply}");
    let cookie = reply
        .lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .and_then(|c| c.split(';').next())
        .expect("a session cookie")
        .to_string();
    let body = reply.split("\r\n\r\n").nth(1).expect("a body");
    let json: serde_json::Value = serde_json::from_str(body.trim()).expect("JSON");
    (cookie, json["csrf"].as_str().expect("csrf").to_string())
}

fn start(config: &std::path::Path, zenoh_port: u16) -> (std::process::Child, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wheelchair-dashboard"))
        .args(["--bind", "127.0.0.1:0", "--config"])
        .arg(config)
        .args([
            "-m",
            "client",
            "-e",
            &format!("tcp/127.0.0.1:{zenoh_port}"),
            "--no-multicast-scouting",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("dashboard starts");
    let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
    let url = loop {
        let line = lines
            .next()
            .expect("the dashboard prints its address")
            .expect("utf-8");
        if let Some(url) = line.strip_prefix("dashboard listening on ") {
            break url.to_string();
        }
    };
    (child, url.trim_start_matches("http://").to_string())
}

fn audit_lines(path: &std::path::Path) -> Vec<AuditRecord> {
    let text = std::fs::read_to_string(path).expect("audit log");
    assert!(text.ends_with('\n'), "the log ends in half a line");
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .unwrap_or_else(|e| panic!("line {} is not a whole record ({e}): {l}", i + 1))
        })
        .collect()
}

/// Waits until the dashboard sees the stand-in chair (a request is not refused with 404).
fn wait_for_chair(addr: &str, cookie: &str, csrf: &str) {
    for _ in 0..200 {
        let body = r#"{"op":"add","id":"probe","pose":[1.0,1.0,0.0]}"#;
        if let Some((200, _)) = post(addr, "/api/chairs/chair-1/goals", cookie, csrf, body) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50)); // polling, with a deadline
    }
    panic!("the dashboard never saw chair-1");
}

#[test]
fn every_answered_request_has_its_complete_line_after_a_kill() {
    let dir = tempfile::tempdir().expect("tempdir");
    let audit = dir.path().join("audit.jsonl");
    let config = dir.path().join("dashboard.toml");
    let hash = wheelchair_dashboard::config::hash_password("clara-pw").expect("hash");
    std::fs::write(
        &config,
        format!(
            "audit_log = {audit:?}\n[[users]]\nname = \"clara\"\nrole = \"clinician\"\npassword_hash = \"{hash}\"\n"
        ),
    )
    .expect("config");

    // the stand-in chair: a liveliness token and a queryable that accepts everything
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
    let (_session, _token, _queryable) = runtime.block_on(async {
        let session = tokio::time::timeout(Duration::from_secs(10), zenoh::open(zc))
            .await
            .expect("in time")
            .expect("zenoh");
        let token = session
            .liveliness()
            .declare_token("wheelchair/chair-1/alive")
            .await
            .expect("token");
        let queryable = session
            .declare_queryable("wheelchair/chair-1/ctl/**")
            .callback(|query| {
                use zenoh::Wait;
                let key = query.key_expr().clone();
                let _ = query.reply(key, br#"{"ok": true}"#.to_vec()).wait();
            })
            .await
            .expect("queryable");
        (session, token, queryable)
    });

    let (mut child, addr) = start(&config, port);
    let (cookie, csrf) = sign_in(&addr);
    wait_for_chair(&addr, &cookie, &csrf);

    // four clients, each request a unique goal id; killed after 150 answers
    let answered = Arc::new(AtomicUsize::new(0));
    let mut clients = Vec::new();
    for c in 0..4 {
        let (addr, cookie, csrf) = (addr.clone(), cookie.clone(), csrf.clone());
        let answered = Arc::clone(&answered);
        clients.push(
            std::thread::Builder::new()
                .name(format!("client-{c}").to_string())
                .spawn(move || {
                    let mut ok = Vec::new();
                    for n in 0.. {
                        let id = format!("c{c}-{n}");
                        let body = format!(r#"{{"op":"add","id":"{id}","pose":[1.0,1.0,0.0]}}"#);
                        match post(&addr, "/api/chairs/chair-1/goals", &cookie, &csrf, &body) {
                            Some((200, _)) => {
                                ok.push(id);
                                answered.fetch_add(1, Ordering::Relaxed);
                            }
                            Some((status, reply)) => panic!("{status}: {reply}"),
                            None => return ok,
                        }
                        if n > 5000 {
                            return ok;
                        }
                    }
                    ok
                })
                .expect("a thread"),
        );
    }
    while answered.load(Ordering::Relaxed) < 150 {
        std::thread::sleep(Duration::from_millis(5)); // polling the count, not synchronising
    }
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let accepted: Vec<String> = clients
        .into_iter()
        .flat_map(|c| c.join().expect("client"))
        .collect();
    assert!(accepted.len() >= 150, "{}", accepted.len());

    let lines = audit_lines(&audit);
    let logged: std::collections::HashSet<String> = lines
        .iter()
        .filter(|r| r.action == "ctl/goals" && r.outcome == "accepted")
        .filter_map(|r| r.request["id"].as_str().map(str::to_string))
        .collect();
    let missing: Vec<&String> = accepted.iter().filter(|id| !logged.contains(*id)).collect();
    assert!(
        missing.is_empty(),
        "{} of {} answered requests have no audit line: {:?}",
        missing.len(),
        accepted.len(),
        &missing[..missing.len().min(5)]
    );
    println!(
        "killed after {} answered requests: {} audit lines, all whole, none missing",
        accepted.len(),
        lines.len()
    );

    // a restarted dashboard appends to the same log
    let (mut child, addr) = start(&config, port);
    let (cookie, csrf) = sign_in(&addr);
    wait_for_chair(&addr, &cookie, &csrf);
    let after = audit_lines(&audit);
    assert!(after.len() > lines.len());
    assert_eq!(&after[..lines.len()], &lines[..]);
    child.kill().expect("kill");
    child.wait().expect("reaped");
}
