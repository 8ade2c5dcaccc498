//! The soak of the whole system on TLS (issue 12), run on demand by `scripts/soak` (not by
//! `scripts/test-all`): the clinic router of `deploy/router.json5` (mutual TLS, user-password
//! authentication, access control), two simulated chairs and the dashboard serving HTTPS, all
//! processes of this build on loopback with a fresh test CA; 20 signed-in sessions over HTTPS,
//! each with a live WebSocket watching a chair, the clinicians among them sending a request
//! every few seconds. For `SOAK_S` seconds (default 1800) it samples every process's resident
//! memory and then reports: memory at the start and the end of the run and its trend after the
//! first tenth; the motor commands seen on the WebSockets and the gaps in their tick numbers;
//! the agents' dropped publishes; requests sent and answered. It fails when a request goes
//! unanswered, a command is dropped or memory grows by more than 20 % over the run.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

const SESSIONS: usize = 20;
const CLINICIANS: usize = 4;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port()
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

struct Procs(Vec<(String, Child)>);

impl Drop for Procs {
    fn drop(&mut self) {
        for (_, c) in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Starts a process and waits for a line matching `ready` on stdout or stderr.
fn spawn(procs: &mut Procs, name: &str, bin: &Path, args: &[String], ready: &str) -> String {
    let mut child = Command::new(bin)
        .args(args)
        .current_dir(repo_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    for stream in [
        Box::new(child.stdout.take().expect("stdout")) as Box<dyn std::io::Read + Send>,
        Box::new(child.stderr.take().expect("stderr")),
    ] {
        let tx = tx.clone();
        let name = name.to_string();
        std::thread::Builder::new()
            .name(format!("{name}-output").to_string())
            .spawn(move || {
                for line in BufReader::new(stream).lines().map_while(Result::ok) {
                    if line.contains("warning") || line.contains("error") {
                        eprintln!("[{name}] {line}");
                    }
                    let _ = tx.send(line);
                }
            })
            .expect("a thread");
    }
    procs.0.push((name.to_string(), child));
    loop {
        let line = rx
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("{name} did not start"));
        if line.contains(ready) {
            return line;
        }
    }
}

fn json5(dir: &Path, name: &str, value: serde_json::Value) -> String {
    let file = dir.join(format!("{name}.json5"));
    std::fs::write(&file, value.to_string()).expect("zenoh config");
    file.display().to_string()
}

fn tls_link(dir: &Path, host: &str, listen: bool) -> serde_json::Value {
    let f = |n: &str| dir.join(n).display().to_string();
    if listen {
        serde_json::json!({"root_ca_certificate": f("ca.pem"), "listen_certificate": f(&format!("{host}.pem")), "listen_private_key": f(&format!("{host}-key.pem")), "enable_mtls": true})
    } else {
        serde_json::json!({"root_ca_certificate": f("ca.pem"), "connect_certificate": f(&format!("{host}.pem")), "connect_private_key": f(&format!("{host}-key.pem")), "enable_mtls": true})
    }
}

type Tls = tokio_rustls::client::TlsStream<tokio::net::TcpStream>;

async fn connect(addr: &str, tls: &tokio_rustls::TlsConnector) -> std::io::Result<Tls> {
    let tcp = tokio::net::TcpStream::connect(addr).await?;
    let name = rustls_pki_types::ServerName::try_from("localhost").expect("name");
    tls.connect(name, tcp).await
}

/// One HTTPS request; the status and the reply (headers and body).
async fn https(
    addr: &str,
    tls: &tokio_rustls::TlsConnector,
    path: &str,
    cookie: &str,
    csrf: &str,
    body: &str,
) -> Option<(u16, String)> {
    let fut = async {
        let mut s = connect(addr, tls).await.ok()?;
        let req = format!(
            "POST {path} HTTP/1.1\r\nHost: localhost\r\nOrigin: https://{addr}\r\nCookie: {cookie}\r\nX-CSRF-Token: {csrf}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        );
        s.write_all(req.as_bytes()).await.ok()?;
        let mut reply = Vec::new();
        let _ = s.read_to_end(&mut reply).await;
        let reply = String::from_utf8_lossy(&reply).into_owned();
        let status = reply.get(9..12)?.parse().ok()?;
        Some((status, reply))
    };
    tokio::time::timeout(Duration::from_secs(10), fut)
        .await
        .ok()
        .flatten()
}

#[derive(Default)]
struct Counters {
    sent: AtomicU64,
    answered: AtomicU64,
    unanswered: AtomicU64,
    commands: AtomicU64,
    gaps: AtomicU64,
    missing_ticks: AtomicU64,
    ws_closed: AtomicU64,
}

#[test]
#[ignore = "a 30-minute soak: run it with scripts/soak"]
fn soak_on_tls() {
    let seconds: u64 = std::env::var("SOAK_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1800);
    let dashboard_bin = PathBuf::from(env!("CARGO_BIN_EXE_wheelchair-dashboard"));
    let wheelchair = dashboard_bin.with_file_name("wheelchair");
    assert!(
        wheelchair.is_file(),
        "{} is not built",
        wheelchair.display()
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let tls = dir.path().join("tls");
    let made = wheelchair_link::tls::make_certificates(
        &tls,
        "Soak CA",
        &[
            "router=localhost,127.0.0.1".into(),
            "dashboard=localhost,127.0.0.1".into(),
            "chair-1".into(),
            "chair-2".into(),
        ],
        90,
    )
    .expect("certificates");
    assert!(made.ca_created);
    let credentials = dir.path().join("credentials.txt");
    std::fs::write(
        &credentials,
        "chair-1:pw-1\nchair-2:pw-2\ndashboard:pw-dashboard\n",
    )
    .expect("credentials");

    let mut procs = Procs(Vec::new());
    let port = free_port();
    // deploy/router.json5 with this run's port, certificates and credentials
    let f = |n: &str| serde_json::json!(tls.join(n).display().to_string()).to_string();
    let mut args: Vec<String> = vec![
        "router".into(),
        "--zenoh-config".into(),
        repo_root()
            .join("deploy/router.json5")
            .display()
            .to_string(),
        "-l".into(),
        format!("tls/127.0.0.1:{port}"),
    ];
    for (k, v) in [
        (
            "transport/auth/usrpwd/dictionary_file",
            serde_json::json!(credentials.display().to_string()).to_string(),
        ),
        ("transport/link/tls/root_ca_certificate", f("ca.pem")),
        ("transport/link/tls/listen_certificate", f("router.pem")),
        ("transport/link/tls/listen_private_key", f("router-key.pem")),
    ] {
        args.push("--cfg".into());
        args.push(format!("{k}:{v}"));
    }
    spawn(&mut procs, "router", &wheelchair, &args, "running");
    for (chair, pw) in [("chair-1", "pw-1"), ("chair-2", "pw-2")] {
        let config = json5(
            dir.path(),
            chair,
            serde_json::json!({
                "mode": "client",
                "connect": {"endpoints": [format!("tls/localhost:{port}")]},
                "scouting": {"multicast": {"enabled": false}},
                "transport": {"link": {"tls": tls_link(&tls, chair, false)}, "auth": {"usrpwd": {"user": chair, "password": pw}}},
            }),
        );
        spawn(
            &mut procs,
            chair,
            &wheelchair,
            &[
                "agent".into(),
                "--sim".into(),
                "config/scenarios/demo_collaborative.toml".into(),
                "--chair-id".into(),
                chair.into(),
                "--zenoh-config".into(),
                config,
                "--goals-file".into(),
                dir.path()
                    .join(format!("goals-{chair}.json"))
                    .display()
                    .to_string(),
            ],
            "running",
        );
    }
    let dash_zenoh = json5(
        dir.path(),
        "dashboard",
        serde_json::json!({
            "mode": "client",
            "connect": {"endpoints": [format!("tls/localhost:{port}")]},
            "scouting": {"multicast": {"enabled": false}},
            "transport": {"link": {"tls": tls_link(&tls, "dashboard", false)}, "auth": {"usrpwd": {"user": "dashboard", "password": "pw-dashboard"}}},
        }),
    );
    let mut users = String::new();
    for i in 0..SESSIONS {
        let role = if i < CLINICIANS {
            "clinician"
        } else {
            "viewer"
        };
        let hash = wheelchair_dashboard::config::hash_password(&format!("pw-{i}")).expect("hash");
        users.push_str(&format!(
            "[[users]]\nname = \"user-{i}\"\nrole = \"{role}\"\npassword_hash = \"{hash}\"\n"
        ));
    }
    let dash_toml = dir.path().join("dashboard.toml");
    std::fs::write(
        &dash_toml,
        format!(
            "audit_log = {:?}\ntls_certificate = {:?}\ntls_private_key = {:?}\n{users}",
            dir.path().join("audit.jsonl"),
            tls.join("dashboard.pem"),
            tls.join("dashboard-key.pem")
        ),
    )
    .expect("dashboard config");
    let line = spawn(
        &mut procs,
        "dashboard",
        &dashboard_bin,
        &[
            "--bind".into(),
            "127.0.0.1:0".into(),
            "--config".into(),
            dash_toml.display().to_string(),
            "--zenoh-config".into(),
            dash_zenoh,
        ],
        "dashboard listening on",
    );
    let addr = line
        .rsplit("https://")
        .next()
        .expect("an https address")
        .to_string();

    let mut roots = rustls::RootCertStore::empty();
    for der in rustls_pki_types::pem::PemObject::pem_file_iter(tls.join("ca.pem")).expect("ca.pem")
    {
        let der: rustls_pki_types::CertificateDer<'static> = der.expect("certificate");
        roots.add(der).expect("root");
    }
    let provider = Arc::new(wheelchair_dashboard::tls::ring_provider());
    let client = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .expect("versions")
        .with_root_certificates(roots)
        .with_no_client_auth();
    let connector = tokio_rustls::TlsConnector::from(Arc::new(client));

    let pids: Vec<(String, u32)> = procs.0.iter().map(|(n, c)| (n.clone(), c.id())).collect();
    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    let counters = Arc::new(Counters::default());
    let started = Instant::now();
    let end = started + Duration::from_secs(seconds);
    let mut memory: Vec<(f64, Vec<u64>)> = Vec::new();
    runtime.block_on(async {
        let mut tasks = Vec::new();
        for i in 0..SESSIONS {
            let (addr, connector, counters) =
                (addr.clone(), connector.clone(), Arc::clone(&counters));
            tasks.push(tokio::spawn(async move {
                session(i, &addr, &connector, &counters, end).await;
            }));
        }
        let mut every = tokio::time::interval(Duration::from_secs(10));
        while Instant::now() < end {
            every.tick().await;
            let t = started.elapsed().as_secs_f64();
            memory.push((t, pids.iter().map(|(_, p)| rss_kib(*p)).collect()));
        }
        for t in tasks {
            let _ = tokio::time::timeout(Duration::from_secs(20), t).await;
        }
    });

    // the agents' own count of dropped publishes, from their health on the dashboard's bus
    let health = runtime.block_on(dropped_publishes(&addr, &connector));
    let c = &counters;
    println!(
        "soak on TLS: {seconds} s, {SESSIONS} sessions ({CLINICIANS} clinicians), router + 2 chairs + dashboard"
    );
    println!(
        "requests: {} sent, {} answered, {} unanswered",
        c.sent.load(Ordering::Relaxed),
        c.answered.load(Ordering::Relaxed),
        c.unanswered.load(Ordering::Relaxed)
    );
    println!(
        "motor commands on the WebSockets: {} (gaps in the tick numbers: {}, {} ticks missing); WebSockets closed early: {}",
        c.commands.load(Ordering::Relaxed),
        c.gaps.load(Ordering::Relaxed),
        c.missing_ticks.load(Ordering::Relaxed),
        c.ws_closed.load(Ordering::Relaxed)
    );
    println!("agents' dropped publishes (health): {health:?}");
    let tenth = memory.len() / 10;
    let mut grew = Vec::new();
    println!("resident memory, MiB: process, after warm-up, end, max, trend after warm-up (MiB/h)");
    for (k, (name, _)) in pids.iter().enumerate() {
        let series: Vec<(f64, f64)> = memory[tenth..]
            .iter()
            .map(|(t, v)| (*t, v[k] as f64 / 1024.0))
            .collect();
        let first = series.first().map_or(0.0, |s| s.1);
        let last = series.last().map_or(0.0, |s| s.1);
        let max = series.iter().map(|s| s.1).fold(0.0, f64::max);
        let slope = slope_per_hour(&series);
        println!("  {name:<10} {first:>7.1} {last:>7.1} {max:>7.1} {slope:>+7.2}");
        if last > first * 1.2 {
            grew.push(name.clone());
        }
    }
    assert_eq!(
        c.unanswered.load(Ordering::Relaxed),
        0,
        "unanswered requests"
    );
    assert!(
        c.answered.load(Ordering::Relaxed) > 0,
        "no request was sent"
    );
    assert_eq!(c.gaps.load(Ordering::Relaxed), 0, "commands were dropped");
    assert!(
        health.iter().all(|&d| d == 0),
        "an agent dropped publishes: {health:?}"
    );
    assert!(
        grew.is_empty(),
        "resident memory grew by more than 20 %: {grew:?}"
    );
}

/// Least-squares slope of (s, MiB), in MiB per hour.
fn slope_per_hour(series: &[(f64, f64)]) -> f64 {
    let n = series.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let mt = series.iter().map(|s| s.0).sum::<f64>() / n;
    let mv = series.iter().map(|s| s.1).sum::<f64>() / n;
    let cov: f64 = series.iter().map(|s| (s.0 - mt) * (s.1 - mv)).sum();
    let var: f64 = series.iter().map(|s| (s.0 - mt).powi(2)).sum();
    if var == 0.0 { 0.0 } else { cov / var * 3600.0 }
}

async fn sign_in(addr: &str, tls: &tokio_rustls::TlsConnector, i: usize) -> (String, String) {
    let body = format!(r#"{{"user":"user-{i}","password":"pw-{i}"}}"#);
    // twenty sign-ins at once from one address meet the sign-in limit (an attempt counts as
    // a failure until it succeeds): wait as told, as a person would
    let reply = loop {
        let (status, reply) = https(addr, tls, "/api/login", "", "", &body)
            .await
            .expect("a sign-in reply");
        if status == 429 {
            tokio::time::sleep(Duration::from_secs(1)).await;
            continue;
        }
        assert_eq!(status, 200, "{reply}");
        break reply;
    };
    let cookie = reply
        .lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .and_then(|c| c.split(';').next())
        .expect("a session cookie")
        .to_string();
    let body = reply.split("\r\n\r\n").nth(1).unwrap_or("");
    let json: serde_json::Value = serde_json::from_str(body.trim()).expect("JSON");
    (cookie, json["csrf"].as_str().expect("csrf").to_string())
}

/// One browser: signed in, a WebSocket watching a chair (its cmd/safe ticks checked for
/// gaps), and for a clinician a request every 5 s (mode changes and goal moves).
async fn session(
    i: usize,
    addr: &str,
    tls: &tokio_rustls::TlsConnector,
    c: &Counters,
    end: Instant,
) {
    let (cookie, csrf) = sign_in(addr, tls, i).await;
    let chair = if i.is_multiple_of(2) {
        "chair-1"
    } else {
        "chair-2"
    };
    let stream = connect(addr, tls).await.expect("TLS");
    let mut req = format!("wss://{addr}/api/ws")
        .into_client_request()
        .expect("request");
    req.headers_mut()
        .insert("origin", format!("https://{addr}").parse().expect("origin"));
    req.headers_mut()
        .insert("cookie", cookie.parse().expect("cookie"));
    let (ws, _) = tokio_tungstenite::client_async(req, stream)
        .await
        .expect("WebSocket");
    let (mut tx, mut rx) = ws.split();
    tx.send(Message::Text(format!(r#"{{"watch":"{chair}"}}"#).into()))
        .await
        .expect("watch");
    let mut last_tick: Option<u64> = None;
    let mut requests = tokio::time::interval(Duration::from_secs(5));
    let mut n = 0u64;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        tokio::select! {
            _ = tokio::time::sleep(left) => return,
            msg = rx.next() => {
                let Some(Ok(Message::Text(text))) = msg else {
                    c.ws_closed.fetch_add(1, Ordering::Relaxed);
                    return;
                };
                let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { continue };
                if v["topic"] == "cmd/safe" && v["chair"] == chair {
                    let tick = v["msg"]["tick"].as_u64().unwrap_or(0);
                    c.commands.fetch_add(1, Ordering::Relaxed);
                    if let Some(last) = last_tick && tick > last + 1 {
                        c.gaps.fetch_add(1, Ordering::Relaxed);
                        c.missing_ticks.fetch_add(tick - last - 1, Ordering::Relaxed);
                    }
                    last_tick = Some(tick);
                }
            }
            _ = requests.tick(), if i < CLINICIANS => {
                n += 1;
                let (path, body) = match n % 3 {
                    0 => ("mode", r#"{"mode":"manual"}"#.to_string()),
                    1 => ("mode", r#"{"mode":"collaborative"}"#.to_string()),
                    _ => ("goals", format!(r#"{{"op":"move","id":"desk","pose":[3.0,{:.2},1.57]}}"#, 5.4 + 0.01 * (n % 10) as f64)),
                };
                c.sent.fetch_add(1, Ordering::Relaxed);
                match https(addr, tls, &format!("/api/chairs/{chair}/{path}"), &cookie, &csrf, &body).await {
                    Some((200 | 422, _)) => { c.answered.fetch_add(1, Ordering::Relaxed); }
                    Some((status, reply)) => {
                        eprintln!("session {i}: {status}: {}", reply.lines().last().unwrap_or(""));
                        c.unanswered.fetch_add(1, Ordering::Relaxed);
                    }
                    None => { c.unanswered.fetch_add(1, Ordering::Relaxed); }
                }
            }
        }
    }
}

/// The newest `dropped_publishes` of each chair's health, read over a fresh WebSocket.
async fn dropped_publishes(addr: &str, tls: &tokio_rustls::TlsConnector) -> Vec<u64> {
    let mut out = Vec::new();
    let (cookie, _) = sign_in(addr, tls, SESSIONS - 1).await;
    for chair in ["chair-1", "chair-2"] {
        let stream = connect(addr, tls).await.expect("TLS");
        let mut req = format!("wss://{addr}/api/ws")
            .into_client_request()
            .expect("request");
        req.headers_mut()
            .insert("origin", format!("https://{addr}").parse().expect("origin"));
        req.headers_mut()
            .insert("cookie", cookie.parse().expect("cookie"));
        let (mut ws, _) = tokio_tungstenite::client_async(req, stream)
            .await
            .expect("WebSocket");
        ws.send(Message::Text(format!(r#"{{"watch":"{chair}"}}"#).into()))
            .await
            .expect("watch");
        let found = tokio::time::timeout(Duration::from_secs(10), async {
            while let Some(Ok(Message::Text(text))) = ws.next().await {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
                if v["topic"] == "health" && v["chair"] == chair {
                    return v["msg"]["dropped_publishes"].as_u64();
                }
            }
            None
        })
        .await
        .ok()
        .flatten();
        out.push(found.unwrap_or(u64::MAX));
    }
    out
}
