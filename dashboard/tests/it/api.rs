//! API tests of the dashboard: sessions, roles, CSRF and origin checks, the WebSocket's
//! checks, and the audit log; the last test sends requests through to a simulated agent.
//! Every await has a timeout; waits poll with a deadline; everything binds loopback.

use std::future::IntoFuture;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use tower::ServiceExt;
use wheelchair_dashboard::audit::AuditRecord;
use wheelchair_dashboard::bus::Bus;
use wheelchair_dashboard::config::{Config, hash_password};
use wheelchair_dashboard::web::{self, AppState};

const ORIGIN: &str = "http://127.0.0.1:9";

async fn within<T>(secs: f64, what: &str, fut: impl IntoFuture<Output = T>) -> T {
    match tokio::time::timeout(Duration::from_secs_f64(secs), fut.into_future()).await {
        Ok(v) => v,
        Err(_) => panic!("timed out after {secs} s waiting for {what}"),
    }
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

fn config_text(audit: &Path, extra: &str) -> String {
    format!(
        "audit_log = {audit:?}\n{extra}\n[[users]]\nname = \"clara\"\nrole = \"clinician\"\npassword_hash = \"{}\"\n[[users]]\nname = \"victor\"\nrole = \"viewer\"\npassword_hash = \"{}\"\n",
        hash_password("clara-pw").expect("hash"),
        hash_password("victor-pw").expect("hash"),
    )
}

fn zenoh_config(listen: Option<u16>, connect: Option<u16>) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    let mut set = |k: &str, v: serde_json::Value| {
        c.insert_json5(k, &v.to_string())
            .unwrap_or_else(|e| panic!("{k}: {e}"))
    };
    set("mode", serde_json::json!("peer"));
    set("scouting/multicast/enabled", serde_json::json!(false));
    set(
        "listen/endpoints",
        serde_json::json!(match listen {
            Some(p) => vec![format!("tcp/127.0.0.1:{p}")],
            None => Vec::new(),
        }),
    );
    if let Some(p) = connect {
        set(
            "connect/endpoints",
            serde_json::json!([format!("tcp/127.0.0.1:{p}")]),
        );
    }
    c
}

fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr").port()
}

struct App {
    router: Router,
    bus: Bus,
    audit: PathBuf,
    _dir: tempfile::TempDir,
}

async fn app(extra: &str, zenoh: zenoh::Config) -> App {
    let dir = tempfile::tempdir().expect("tempdir");
    let audit = dir.path().join("audit.jsonl");
    let config = Config::parse(&config_text(&audit, extra)).expect("config");
    let session = within(10.0, "zenoh to open", zenoh::open(zenoh))
        .await
        .expect("zenoh");
    let bus = within(10.0, "the bus", Bus::start(session, Duration::from_secs(3)))
        .await
        .expect("bus");
    let state = AppState::new(config, bus.clone(), vec![ORIGIN.to_string()]).expect("state");
    App {
        bus,
        router: web::router(state),
        audit,
        _dir: dir,
    }
}

struct Reply {
    status: StatusCode,
    cookie: Option<String>,
    set_cookie: Option<String>,
    body: serde_json::Value,
}

async fn call(
    app: &Router,
    method: &str,
    uri: &str,
    origin: Option<&str>,
    cookie: Option<&str>,
    csrf: Option<&str>,
    body: &str,
) -> Reply {
    let mut req = Request::builder().method(method).uri(uri);
    if let Some(o) = origin {
        req = req.header(header::ORIGIN, o);
    }
    if let Some(c) = cookie {
        req = req.header(header::COOKIE, c);
    }
    if let Some(t) = csrf {
        req = req.header(web::CSRF_HEADER, t);
    }
    let req = req
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body.to_string()))
        .expect("request");
    let res = within(15.0, uri, app.clone().oneshot(req))
        .await
        .expect("infallible");
    let status = res.status();
    let set_cookie = res
        .headers()
        .get(header::SET_COOKIE)
        .map(|v| v.to_str().expect("ascii").to_string());
    let cookie = set_cookie
        .as_ref()
        .and_then(|c| c.split(';').next().map(String::from));
    let bytes = within(
        5.0,
        "the body",
        axum::body::to_bytes(res.into_body(), 1 << 20),
    )
    .await
    .expect("body");
    let body = serde_json::from_slice(&bytes).unwrap_or(serde_json::Value::Null);
    Reply {
        status,
        cookie,
        set_cookie,
        body,
    }
}

/// Signs in; returns (cookie, csrf token).
async fn sign_in(app: &Router, user: &str, password: &str) -> (String, String) {
    let body = serde_json::json!({"user": user, "password": password}).to_string();
    let r = call(app, "POST", "/api/login", Some(ORIGIN), None, None, &body).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    let csrf = r.body["csrf"].as_str().expect("csrf").to_string();
    (r.cookie.expect("session cookie"), csrf)
}

fn audit_lines(path: &Path) -> Vec<AuditRecord> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("audit line {l:?}: {e}")))
        .collect()
}

fn error_of(r: &Reply) -> String {
    r.body["error"].as_str().unwrap_or_default().to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sign_in_sets_a_strict_http_only_cookie_and_refuses_bad_credentials() {
    let app = app("", zenoh_config(None, None)).await;
    let r = call(&app.router, "GET", "/api/me", None, None, None, "").await;
    assert_eq!(r.status, StatusCode::UNAUTHORIZED);
    let good = r#"{"user": "clara", "password": "clara-pw"}"#;
    for (origin, expected) in [
        (None, "missing Origin"),
        (Some("http://evil.example"), "not allowed"),
    ] {
        let r = call(&app.router, "POST", "/api/login", origin, None, None, good).await;
        assert_eq!(r.status, StatusCode::FORBIDDEN, "{origin:?}");
        assert!(error_of(&r).contains(expected), "{origin:?}: {}", r.body);
    }
    for body in [
        r#"{"user": "clara", "password": "wrong"}"#,
        r#"{"user": "nobody", "password": "clara-pw"}"#,
    ] {
        let r = call(
            &app.router,
            "POST",
            "/api/login",
            Some(ORIGIN),
            None,
            None,
            body,
        )
        .await;
        assert_eq!(r.status, StatusCode::UNAUTHORIZED, "{body}");
        assert_eq!(error_of(&r), "wrong user name or password");
        assert!(r.set_cookie.is_none(), "a refused sign-in sets no cookie");
    }
    let r = call(
        &app.router,
        "POST",
        "/api/login",
        Some(ORIGIN),
        None,
        None,
        r#"{"user": 1}"#,
    )
    .await;
    assert_eq!(r.status, StatusCode::BAD_REQUEST);
    assert!(error_of(&r).contains("user"), "{}", r.body);

    let r = call(
        &app.router,
        "POST",
        "/api/login",
        Some(ORIGIN),
        None,
        None,
        good,
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    let set_cookie = r.set_cookie.clone().expect("cookie");
    assert!(
        set_cookie.starts_with("wheelchair_session="),
        "{set_cookie}"
    );
    assert!(set_cookie.contains("HttpOnly"), "{set_cookie}");
    assert!(set_cookie.contains("SameSite=Strict"), "{set_cookie}");
    assert!(!set_cookie.contains("Secure"), "{set_cookie}");
    let cookie = r.cookie.expect("cookie");
    let me = call(&app.router, "GET", "/api/me", None, Some(&cookie), None, "").await;
    assert_eq!(me.status, StatusCode::OK);
    assert_eq!(me.body["user"], "clara");
    assert_eq!(me.body["role"], "clinician");
    assert_eq!(me.body["csrf"], r.body["csrf"]);

    // sign-out needs the token too, and ends the session
    let csrf = r.body["csrf"].as_str().expect("csrf");
    let out = call(
        &app.router,
        "POST",
        "/api/logout",
        Some(ORIGIN),
        Some(&cookie),
        None,
        "",
    )
    .await;
    assert_eq!(out.status, StatusCode::FORBIDDEN);
    let out = call(
        &app.router,
        "POST",
        "/api/logout",
        Some(ORIGIN),
        Some(&cookie),
        Some(csrf),
        "",
    )
    .await;
    assert_eq!(out.status, StatusCode::OK, "{}", out.body);
    let me = call(&app.router, "GET", "/api/me", None, Some(&cookie), None, "").await;
    assert_eq!(me.status, StatusCode::UNAUTHORIZED);

    let audit = audit_lines(&app.audit);
    let logins: Vec<_> = audit
        .iter()
        .filter(|a| a.action == "login")
        .map(|a| (a.user.as_str(), a.outcome.as_str()))
        .collect();
    assert_eq!(
        logins,
        [
            ("clara", "refused"),
            ("nobody", "refused"),
            ("clara", "accepted")
        ]
    );
    assert!(
        audit
            .iter()
            .any(|a| a.action == "logout" && a.user == "clara")
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn secure_cookies_when_configured() {
    let app = app("secure_cookies = true", zenoh_config(None, None)).await;
    let r = call(
        &app.router,
        "POST",
        "/api/login",
        Some(ORIGIN),
        None,
        None,
        r#"{"user": "victor", "password": "victor-pw"}"#,
    )
    .await;
    assert_eq!(r.status, StatusCode::OK);
    assert!(r.set_cookie.expect("cookie").contains("Secure"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn state_changes_need_origin_session_csrf_and_the_clinician_role() {
    let app = app("", zenoh_config(None, None)).await;
    let goal = r#"{"op": "add", "id": "bench", "pose": [1, 1, 0]}"#;
    let uri = "/api/chairs/chair-1/goals";
    let r = call(
        &app.router,
        "POST",
        uri,
        Some(ORIGIN),
        None,
        Some("x"),
        goal,
    )
    .await;
    assert_eq!(r.status, StatusCode::UNAUTHORIZED, "{}", r.body);

    let (viewer, viewer_csrf) = sign_in(&app.router, "victor", "victor-pw").await;
    let (clin, clin_csrf) = sign_in(&app.router, "clara", "clara-pw").await;
    assert_ne!(viewer_csrf, clin_csrf);
    /// origin, cookie, CSRF token, expected status, expected words in the error
    type Case<'a> = (
        Option<&'a str>,
        &'a str,
        Option<&'a str>,
        StatusCode,
        &'a str,
    );
    let cases: [Case; 6] = [
        (
            Some(ORIGIN),
            &clin,
            None,
            StatusCode::FORBIDDEN,
            "missing x-csrf-token",
        ),
        (
            Some(ORIGIN),
            &clin,
            Some(&viewer_csrf),
            StatusCode::FORBIDDEN,
            "does not match",
        ),
        (
            Some("http://evil.example"),
            &clin,
            Some(&clin_csrf),
            StatusCode::FORBIDDEN,
            "origin \"http://evil.example\" is not allowed",
        ),
        (
            None,
            &clin,
            Some(&clin_csrf),
            StatusCode::FORBIDDEN,
            "missing Origin",
        ),
        (
            Some(ORIGIN),
            &viewer,
            Some(&viewer_csrf),
            StatusCode::FORBIDDEN,
            "signed in as a viewer",
        ),
        // everything right, but no chair of that id is live
        (
            Some(ORIGIN),
            &clin,
            Some(&clin_csrf),
            StatusCode::NOT_FOUND,
            "no live chair",
        ),
    ];
    for (origin, cookie, csrf, status, expected) in cases {
        let r = call(&app.router, "POST", uri, origin, Some(cookie), csrf, goal).await;
        assert_eq!(r.status, status, "{origin:?} {csrf:?}: {}", r.body);
        assert!(
            error_of(&r).contains(expected),
            "expected {expected:?} in {}",
            r.body
        );
    }
    for (path, body, expected) in [
        (
            "goals",
            r#"{"op": "teleport", "id": "x"}"#,
            "`op`: unknown variant `teleport`",
        ),
        (
            "mode",
            r#"{"mode": "turbo"}"#,
            "`mode`: unknown variant `turbo`",
        ),
        ("goals", "{not json", "invalid request body"),
    ] {
        let r = call(
            &app.router,
            "POST",
            &format!("/api/chairs/chair-1/{path}"),
            Some(ORIGIN),
            Some(&clin),
            Some(&clin_csrf),
            body,
        )
        .await;
        assert_eq!(r.status, StatusCode::BAD_REQUEST, "{body}: {}", r.body);
        assert!(
            error_of(&r).contains(expected),
            "expected {expected:?} in {}",
            r.body
        );
    }
    // the viewer's attempt is in the audit log, with who and what
    let audit = audit_lines(&app.audit);
    let forbidden: Vec<_> = audit.iter().filter(|a| a.outcome == "forbidden").collect();
    assert_eq!(forbidden.len(), 1, "{audit:?}");
    assert_eq!(forbidden[0].user, "victor");
    assert_eq!(forbidden[0].chair.as_deref(), Some("chair-1"));
    assert_eq!(forbidden[0].action, "ctl/goals");
    assert_eq!(forbidden[0].request["id"], "bench");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn websocket_upgrades_check_the_origin_and_the_session() {
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    let app = app("", zenoh_config(None, None)).await;
    let (cookie, _) = sign_in(&app.router, "victor", "victor-pw").await;
    let listener = within(5.0, "bind", tokio::net::TcpListener::bind("127.0.0.1:0"))
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let router = app.router.clone();
    let server = tokio::spawn(async move { axum::serve(listener, router).await });
    let url = format!("ws://{addr}/api/ws");
    let attempt = |origin: Option<&'static str>, cookie: Option<String>| {
        let mut req = url.clone().into_client_request().expect("request");
        if let Some(o) = origin {
            req.headers_mut()
                .insert("origin", o.parse().expect("header"));
        }
        if let Some(c) = cookie {
            req.headers_mut()
                .insert("cookie", c.parse().expect("header"));
        }
        tokio_tungstenite::connect_async(req)
    };
    for (origin, with_cookie, status) in [
        (Some("http://evil.example"), true, 403),
        (None, true, 403),
        (Some(ORIGIN), false, 401),
    ] {
        let r = within(
            10.0,
            "a refused upgrade",
            attempt(origin, with_cookie.then(|| cookie.clone())),
        )
        .await;
        match r {
            Err(tokio_tungstenite::tungstenite::Error::Http(res)) => {
                assert_eq!(res.status().as_u16(), status, "{origin:?} {with_cookie}")
            }
            other => panic!(
                "{origin:?} {with_cookie}: expected HTTP {status}, got {:?}",
                other.map(|_| "a connection")
            ),
        }
    }
    let (mut ws, _) = within(10.0, "the upgrade", attempt(Some(ORIGIN), Some(cookie)))
        .await
        .expect("an allowed origin with a session connects");
    use futures_util::StreamExt;
    let hello = within(10.0, "hello", ws.next())
        .await
        .expect("a frame")
        .expect("ok");
    let hello: serde_json::Value =
        serde_json::from_str(hello.to_text().expect("text")).expect("json");
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["role"], "viewer");
    server.abort();
}

async fn sim_agent(chair: &str, zenoh: zenoh::Config) -> wheelchair_agent::runtime::AgentHandle {
    use wheelchair_agent::config_file::ConfigSource;
    use wheelchair_agent::runtime::{AgentOptions, SourceSpec};
    use wheelchair_agent::scenario::Scenario;
    let root = repo_root();
    let scenario =
        Scenario::load(&root.join("config/scenarios/demo_collaborative.toml")).expect("scenario");
    let source = ConfigSource::read(&root.join("config/agent.toml")).expect("agent.toml");
    let config = source
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .expect("config");
    let agent = source
        .agent_config(config.control_rate_hz)
        .expect("agent config");
    let options = AgentOptions {
        chair: wheelchair_schemas::keys::ChairId::parse(chair).expect("id"),
        config,
        agent,
        source: SourceSpec::Sim(Box::new(scenario)),
        duration: None,
        zenoh,
        rerun: Default::default(),
        goals_file: None,
    };
    within(
        20.0,
        "the agent to start",
        wheelchair_agent::runtime::start(options),
    )
    .await
    .expect("agent starts")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn requests_reach_the_agent_its_reply_comes_back_and_everything_is_audited() {
    let port = free_port();
    let app = app("", zenoh_config(Some(port), None)).await;
    let agent = sim_agent("chair-7", zenoh_config(None, Some(port))).await;
    let (cookie, csrf) = sign_in(&app.router, "clara", "clara-pw").await;
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let r = call(
            &app.router,
            "GET",
            "/api/chairs",
            None,
            Some(&cookie),
            None,
            "",
        )
        .await;
        let live = r.body["chairs"]
            .as_array()
            .is_some_and(|c| c.iter().any(|c| c["id"] == "chair-7"));
        if live {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "chair-7 never appeared in /api/chairs: {}",
            r.body
        );
        tokio::time::sleep(Duration::from_millis(100)).await; // polling interval
    }
    let post = |path: &'static str, body: &'static str| {
        let (router, cookie, csrf) = (app.router.clone(), cookie.clone(), csrf.clone());
        async move {
            call(
                &router,
                "POST",
                &format!("/api/chairs/chair-7/{path}"),
                Some(ORIGIN),
                Some(&cookie),
                Some(&csrf),
                body,
            )
            .await
        }
    };
    let ok = post(
        "goals",
        r#"{"op": "add", "id": "bench", "pose": [4.5, 1.2, 1.57]}"#,
    )
    .await;
    assert_eq!(ok.status, StatusCode::OK, "{}", ok.body);
    assert_eq!(ok.body["ok"], true);
    assert!(
        ok.body["goals"]["goals"]
            .as_array()
            .expect("goals")
            .iter()
            .any(|g| g["id"] == "bench")
    );
    let wall = post(
        "goals",
        r#"{"op": "add", "id": "in-wall", "pose": [6.0, 1.5, 0]}"#,
    )
    .await;
    assert_eq!(
        wall.status,
        StatusCode::UNPROCESSABLE_ENTITY,
        "{}",
        wall.body
    );
    assert!(
        error_of(&wall).contains("obstacle"),
        "the agent's reason: {}",
        wall.body
    );
    let unknown = post("goals", r#"{"op": "remove", "id": "nope"}"#).await;
    assert!(
        error_of(&unknown).contains("no goal with id \"nope\""),
        "{}",
        unknown.body
    );
    let auto = post("mode", r#"{"mode": "autonomous", "goal": "bench"}"#).await;
    assert_eq!(auto.body["mode"], "autonomous", "{}", auto.body);
    let stop = post("stop", "").await;
    assert_eq!(stop.body["mode"], "stopped", "{}", stop.body);

    let audit = audit_lines(&app.audit);
    let ctl: Vec<_> = audit
        .iter()
        .filter(|a| a.action.starts_with("ctl/"))
        .map(|a| {
            (
                a.action.as_str(),
                a.outcome.as_str(),
                a.user.as_str(),
                a.chair.as_deref(),
            )
        })
        .collect();
    assert_eq!(
        ctl,
        [
            ("ctl/goals", "accepted", "clara", Some("chair-7")),
            ("ctl/goals", "refused", "clara", Some("chair-7")),
            ("ctl/goals", "refused", "clara", Some("chair-7")),
            ("ctl/mode", "accepted", "clara", Some("chair-7")),
            ("ctl/stop", "accepted", "clara", Some("chair-7")),
        ]
    );
    let refused = audit
        .iter()
        .find(|a| a.request["id"] == "in-wall")
        .expect("in-wall audited");
    assert!(
        refused
            .error
            .as_deref()
            .is_some_and(|e| e.contains("obstacle"))
    );
    assert_eq!(refused.request["by"], "clara");
    assert!(
        refused.time.ends_with('Z') && refused.time.len() >= 20,
        "{}",
        refused.time
    );
    // the agent's own events name who asked, for accepted and refused requests alike
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let events: Vec<serde_json::Value> = app
            .bus
            .snapshot("chair-7")
            .iter()
            .filter_map(|f| serde_json::from_str::<serde_json::Value>(f).ok())
            .filter(|f| f["topic"] == "events" && f["msg"]["event"] == "control_request")
            .map(|f| f["msg"].clone())
            .collect();
        if events.len() >= 5 {
            assert!(events.iter().all(|e| e["by"] == "clara"), "{events:?}");
            let wall = events
                .iter()
                .find(|e| e["body"]["id"] == "in-wall")
                .expect("in-wall event");
            assert_eq!(wall["ok"], false);
            assert!(
                wall["error"]
                    .as_str()
                    .is_some_and(|e| e.contains("obstacle")),
                "{wall}"
            );
            break;
        }
        assert!(
            Instant::now() < deadline,
            "control_request events from the agent: {events:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await; // polling interval
    }
    agent.stop();
    within(10.0, "the agent to stop", agent.finished())
        .await
        .expect("stops");
}

/// A sign-in from `addr` (as the listener would report it).
async fn sign_in_from(app: &Router, addr: &str, user: &str, password: &str) -> Reply {
    use axum::extract::ConnectInfo;
    use wheelchair_dashboard::tls::ClientAddr;
    let body = format!(r#"{{"user": "{user}", "password": "{password}"}}"#);
    let mut req = Request::builder()
        .method("POST")
        .uri("/api/login")
        .header(header::ORIGIN, ORIGIN)
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body))
        .expect("request");
    let socket: std::net::SocketAddr = format!("{addr}:40000").parse().expect("address");
    req.extensions_mut().insert(ConnectInfo(ClientAddr(socket)));
    let res = within(10.0, "a sign-in reply", app.clone().oneshot(req))
        .await
        .expect("infallible");
    let status = res.status();
    let retry = res
        .headers()
        .get(header::RETRY_AFTER)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let bytes = axum::body::to_bytes(res.into_body(), 1 << 20)
        .await
        .expect("body");
    Reply {
        status,
        cookie: None,
        set_cookie: retry,
        body: serde_json::from_slice(&bytes).unwrap_or_default(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn failed_sign_ins_back_off_per_address_and_per_user_and_lockouts_are_audited() {
    let limits = "[sign_in]\naddress_free_failures = 2\naddress_max_delay_s = 600.0\nuser_free_failures = 4\nuser_max_delay_s = 30.0\nbase_delay_s = 30.0";
    let app = app(limits, zenoh_config(None, None)).await;
    // one address: 2 free failures, then it waits (the right password is not even checked)
    for _ in 0..2 {
        let r = sign_in_from(&app.router, "10.0.0.1", "clara", "wrong").await;
        assert_eq!(r.status, StatusCode::UNAUTHORIZED);
    }
    let r = sign_in_from(&app.router, "10.0.0.1", "clara", "clara-pw").await;
    assert_eq!(r.status, StatusCode::TOO_MANY_REQUESTS, "{}", r.body);
    assert_eq!(r.set_cookie.as_deref(), Some("30"), "Retry-After");
    assert!(error_of(&r).contains("from this address"), "{}", r.body);
    // another user from another address is not slowed
    let r = sign_in_from(&app.router, "10.0.0.2", "victor", "victor-pw").await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    // guesses at clara from new addresses: 4 failures in all, then every address waits for
    // this user, at most user_max_delay_s (the clinician from their own address too)
    for a in ["10.0.0.3", "10.0.0.4"] {
        let r = sign_in_from(&app.router, a, "clara", "wrong").await;
        assert_eq!(r.status, StatusCode::UNAUTHORIZED);
    }
    let r = sign_in_from(&app.router, "10.0.0.9", "clara", "clara-pw").await;
    assert_eq!(r.status, StatusCode::TOO_MANY_REQUESTS, "{}", r.body);
    assert!(error_of(&r).contains("for this user"), "{}", r.body);
    let wait: u64 = r
        .set_cookie
        .as_deref()
        .expect("Retry-After")
        .parse()
        .expect("s");
    assert!((1..=30).contains(&wait), "{wait}");
    let audit = audit_lines(&app.audit);
    let lockouts: Vec<_> = audit
        .iter()
        .filter(|a| a.action == "lockout")
        .map(|a| {
            (
                a.user.as_str(),
                a.address.as_deref().unwrap_or(""),
                a.error.clone().unwrap_or_default(),
            )
        })
        .collect();
    assert_eq!(lockouts.len(), 1, "{lockouts:?}");
    assert_eq!(lockouts[0].0, "clara");
    assert_eq!(lockouts[0].1, "10.0.0.4");
    assert!(
        lockouts[0].2.contains("user (every address)"),
        "{lockouts:?}"
    );
    // the refused attempts while waiting are not sign-in attempts in the log
    let clara: Vec<_> = audit
        .iter()
        .filter(|a| a.action == "login" && a.user == "clara")
        .map(|a| (a.outcome.as_str(), a.address.as_deref().unwrap_or("")))
        .collect();
    assert_eq!(
        clara,
        [
            ("refused", "10.0.0.1"),
            ("refused", "10.0.0.1"),
            ("refused", "10.0.0.3"),
            ("refused", "10.0.0.4")
        ]
    );
}

/// Serves `router` on loopback; the WebSocket of a signed-in `cookie`.
async fn live_socket(
    router: &Router,
    cookie: &str,
) -> (
    tokio::task::JoinHandle<()>,
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>,
) {
    use futures_util::StreamExt;
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    let listener = within(5.0, "bind", tokio::net::TcpListener::bind("127.0.0.1:0"))
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let router = router.clone();
    let server = tokio::spawn(async move {
        let _ = axum::serve(listener, router).await;
    });
    let mut req = format!("ws://{addr}/api/ws")
        .into_client_request()
        .expect("request");
    req.headers_mut()
        .insert("origin", ORIGIN.parse().expect("header"));
    req.headers_mut()
        .insert("cookie", cookie.parse().expect("header"));
    let (mut ws, _) = within(10.0, "the upgrade", tokio_tungstenite::connect_async(req))
        .await
        .expect("connects");
    let hello = within(10.0, "hello", ws.next())
        .await
        .expect("a frame")
        .expect("ok");
    assert!(hello.to_text().expect("text").contains("hello"));
    (server, ws)
}

/// Reads frames until the close frame; returns its code and reason.
async fn close_of(
    ws: &mut tokio_tungstenite::WebSocketStream<
        tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>,
    >,
    secs: f64,
) -> (u16, String) {
    use futures_util::StreamExt;
    use tokio_tungstenite::tungstenite::Message;
    let deadline = Instant::now() + Duration::from_secs_f64(secs);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match within(left.as_secs_f64().max(0.01), "the close frame", ws.next()).await {
            Some(Ok(Message::Close(Some(frame)))) => {
                return (u16::from(frame.code), frame.reason.to_string());
            }
            Some(Ok(_)) => continue,
            other => panic!("the socket ended without a close frame: {other:?}"),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn signing_out_closes_that_sessions_websockets_at_once() {
    let app = app("", zenoh_config(None, None)).await;
    let (cookie, csrf) = sign_in(&app.router, "clara", "clara-pw").await;
    let (other_cookie, _) = sign_in(&app.router, "victor", "victor-pw").await;
    let (server, mut ws) = live_socket(&app.router, &cookie).await;
    let (_server2, mut other) = live_socket(&app.router, &other_cookie).await;
    let out = call(
        &app.router,
        "POST",
        "/api/logout",
        Some(ORIGIN),
        Some(&cookie),
        Some(&csrf),
        "",
    )
    .await;
    assert_eq!(out.status, StatusCode::OK);
    let (code, reason) = close_of(&mut ws, 2.0).await;
    assert_eq!(code, wheelchair_dashboard::sessions::CLOSE_SIGNED_OUT);
    assert_eq!(reason, "signed out");
    // the other session's socket stays open
    use futures_util::StreamExt;
    let next = within(5.0, "the other socket's next frame", other.next()).await;
    assert!(matches!(next, Some(Ok(ref m)) if m.is_text()), "{next:?}");
    server.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_session_expires_its_websockets_close_and_an_audit_line_says_so() {
    let app = app("session_idle_s = 1", zenoh_config(None, None)).await;
    let (cookie, _) = sign_in(&app.router, "victor", "victor-pw").await;
    let started = Instant::now();
    let (server, mut ws) = live_socket(&app.router, &cookie).await;
    // nothing from the page: the telemetry it receives is not activity
    let (code, reason) = close_of(&mut ws, 5.0).await;
    assert_eq!(code, wheelchair_dashboard::sessions::CLOSE_SIGNED_OUT);
    assert!(reason.contains("expired"), "{reason}");
    assert!(started.elapsed() >= Duration::from_secs(1));
    let me = call(&app.router, "GET", "/api/me", None, Some(&cookie), None, "").await;
    assert_eq!(me.status, StatusCode::UNAUTHORIZED);
    let audit = audit_lines(&app.audit);
    assert!(
        audit
            .iter()
            .any(|a| a.action == "expired" && a.user == "victor"),
        "{audit:?}"
    );
    server.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_https_replies_carry_hsts_and_the_cookie_is_secure() {
    let dir = tempfile::tempdir().expect("tempdir");
    wheelchair_link::tls::make_certificates(
        dir.path(),
        "Test CA",
        &["dashboard=localhost,127.0.0.1".into()],
        2,
    )
    .expect("certificates");
    let extra = format!(
        "tls_certificate = {:?}\ntls_private_key = {:?}\nhsts_max_age_s = 600",
        dir.path().join("dashboard.pem"),
        dir.path().join("dashboard-key.pem")
    );
    let app = app(&extra, zenoh_config(None, None)).await;
    let r = call(&app.router, "GET", "/", None, None, None, "").await;
    assert_eq!(r.status, StatusCode::OK);
    let r = call(
        &app.router,
        "POST",
        "/api/login",
        Some(ORIGIN),
        None,
        None,
        r#"{"user": "clara", "password": "clara-pw"}"#,
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    let set_cookie = r.set_cookie.expect("cookie");
    assert!(set_cookie.contains("Secure"), "{set_cookie}");
    // the header, on a real TLS connection with the test CA
    let config = wheelchair_dashboard::tls::server_config(
        &dir.path().join("dashboard.pem"),
        &dir.path().join("dashboard-key.pem"),
    )
    .expect("server config");
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let listener = wheelchair_dashboard::tls::TlsListener::new(listener, config).expect("tls");
    let router = app.router.clone();
    let server = tokio::spawn(async move {
        let _ = axum::serve(listener, router).await;
    });
    let mut roots = rustls::RootCertStore::empty();
    use rustls_pki_types::pem::PemObject;
    for der in
        rustls_pki_types::CertificateDer::pem_file_iter(dir.path().join("ca.pem")).expect("ca")
    {
        roots.add(der.expect("der")).expect("root");
    }
    let client = rustls::ClientConfig::builder_with_provider(std::sync::Arc::new(
        wheelchair_dashboard::tls::ring_provider(),
    ))
    .with_safe_default_protocol_versions()
    .expect("versions")
    .with_root_certificates(roots)
    .with_no_client_auth();
    let connector = tokio_rustls::TlsConnector::from(std::sync::Arc::new(client));
    let tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let name = rustls_pki_types::ServerName::try_from("localhost").expect("name");
    let mut tls = within(10.0, "the handshake", connector.connect(name, tcp))
        .await
        .expect("a certificate of the test CA for localhost");
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    tls.write_all(b"GET / HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        .await
        .expect("write");
    let mut reply = Vec::new();
    let _ = within(10.0, "the reply", tls.read_to_end(&mut reply)).await;
    let reply = String::from_utf8_lossy(&reply).to_lowercase();
    assert!(reply.starts_with("http/1.1 200"), "{reply}");
    assert!(
        reply.contains("strict-transport-security: max-age=600; includesubdomains"),
        "{reply}"
    );
    server.abort();
}

// ---------------------------------------------------------------- recorded sessions of driving

async fn sim_agent_keeping_sessions(
    chair: &str,
    zenoh: zenoh::Config,
    dir: &Path,
) -> wheelchair_agent::runtime::AgentHandle {
    use wheelchair_agent::config_file::ConfigSource;
    use wheelchair_agent::runtime::{AgentOptions, SourceSpec};
    use wheelchair_agent::scenario::Scenario;
    let root = repo_root();
    let scenario =
        Scenario::load(&root.join("config/scenarios/demo_collaborative.toml")).expect("scenario");
    let source = ConfigSource::read(&root.join("config/agent.toml")).expect("agent.toml");
    let config = source
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .expect("config");
    let mut agent = source
        .agent_config(config.control_rate_hz)
        .expect("agent config");
    agent.sessions.dir = Some(dir.to_path_buf());
    let options = AgentOptions {
        chair: wheelchair_schemas::keys::ChairId::parse(chair).expect("id"),
        config,
        agent,
        source: SourceSpec::Sim(Box::new(scenario)),
        duration: None,
        zenoh,
        rerun: Default::default(),
        goals_file: None,
    };
    within(
        20.0,
        "the agent to start",
        wheelchair_agent::runtime::start(options),
    )
    .await
    .expect("agent starts")
}

struct RawReply {
    status: StatusCode,
    headers: axum::http::HeaderMap,
    bytes: Vec<u8>,
}

async fn get_raw(app: &Router, uri: &str, cookie: &str) -> RawReply {
    let req = Request::builder()
        .method("GET")
        .uri(uri)
        .header(header::COOKIE, cookie)
        .body(Body::empty())
        .expect("request");
    let res = within(30.0, uri, app.clone().oneshot(req))
        .await
        .expect("infallible");
    let status = res.status();
    let headers = res.headers().clone();
    let bytes = within(
        30.0,
        "the body",
        axum::body::to_bytes(res.into_body(), 64 << 20),
    )
    .await
    .expect("the whole body");
    RawReply {
        status,
        headers,
        bytes: bytes.to_vec(),
    }
}

async fn wait_live(app: &Router, cookie: &str, chair: &str) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let r = call(app, "GET", "/api/chairs", None, Some(cookie), None, "").await;
        if r.body["chairs"]
            .as_array()
            .is_some_and(|c| c.iter().any(|c| c["id"] == chair))
        {
            return;
        }
        assert!(Instant::now() < deadline, "{chair} never appeared");
        tokio::time::sleep(Duration::from_millis(100)).await; // polling interval
    }
}

/// The list as the dashboard serves it.
async fn session_list(app: &Router, cookie: &str, chair: &str) -> serde_json::Value {
    let r = call(
        app,
        "GET",
        &format!("/api/chairs/{chair}/sessions"),
        None,
        Some(cookie),
        None,
        "",
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    assert_eq!(r.body["ok"], true);
    r.body["list"].clone()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recorded_sessions_are_started_listed_replayed_and_exported_by_role_with_audit_lines() {
    let port = free_port();
    // small chunks, so every file takes several
    let app = app("session_chunk_bytes = 4096", zenoh_config(Some(port), None)).await;
    let store = tempfile::tempdir().expect("tempdir");
    let agent =
        sim_agent_keeping_sessions("chair-8", zenoh_config(None, Some(port)), store.path()).await;
    let (clara, csrf) = sign_in(&app.router, "clara", "clara-pw").await;
    let (victor, victor_csrf) = sign_in(&app.router, "victor", "victor-pw").await;
    wait_live(&app.router, &clara, "chair-8").await;
    let post = |cookie: &str, csrf: &str, body: &str| {
        let (router, cookie, csrf, body) = (
            app.router.clone(),
            cookie.to_string(),
            csrf.to_string(),
            body.to_string(),
        );
        async move {
            call(
                &router,
                "POST",
                "/api/chairs/chair-8/session",
                Some(ORIGIN),
                Some(&cookie),
                Some(&csrf),
                &body,
            )
            .await
        }
    };
    let start = r#"{"op": "start", "driver": "P-014", "purpose": "WST task 3", "notes": "first"}"#;

    // a viewer may not start one: 403, an audit line, nothing changed
    let r = post(&victor, &victor_csrf, start).await;
    assert_eq!(r.status, StatusCode::FORBIDDEN, "{}", r.body);
    assert!(error_of(&r).contains("viewer"), "{}", r.body);
    let before = session_list(&app.router, &victor, "chair-8").await;
    let automatic = before["current"]
        .as_str()
        .expect("a current session")
        .to_string();

    // a name is refused here, never sent on, never written down
    let r = post(
        &clara,
        &csrf,
        r#"{"op": "start", "driver": "Maria", "purpose": "x"}"#,
    )
    .await;
    assert_eq!(r.status, StatusCode::BAD_REQUEST, "{}", r.body);
    assert!(error_of(&r).contains("pseudonym"), "{}", r.body);
    assert!(!error_of(&r).contains("Maria"), "{}", r.body);
    for bad in [
        r#"{"op": "pin", "id": "../x"}"#,
        r#"{"op": "pin"}"#,
        r#"{"op": "launch"}"#,
    ] {
        let r = post(&clara, &csrf, bad).await;
        assert_eq!(r.status, StatusCode::BAD_REQUEST, "{bad}: {}", r.body);
        assert!(!error_of(&r).is_empty(), "{bad}");
    }
    let audit_text = std::fs::read_to_string(&app.audit).expect("audit");
    assert!(!audit_text.contains("Maria"), "{audit_text}");
    let after = session_list(&app.router, &victor, "chair-8").await;
    assert_eq!(after["current"].as_str(), Some(automatic.as_str()));

    // a clinician starts one
    let r = post(&clara, &csrf, start).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    let id = r.body["session"]["id"].as_str().expect("id").to_string();
    assert_eq!(r.body["session"]["driver"], "P-014");
    assert_ne!(id, automatic);
    let audit = audit_lines(&app.audit);
    assert!(
        audit
            .iter()
            .any(|a| a.action == "ctl/session" && a.user == "victor" && a.outcome == "forbidden"),
        "{audit:?}"
    );
    assert!(
        audit.iter().any(|a| a.action == "ctl/session"
            && a.outcome == "accepted"
            && a.request["by"] == "clara"
            && a.request["driver"] == "P-014"),
        "{audit:?}"
    );

    // drive until its JSONL takes several chunks, then end it
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let list = session_list(&app.router, &clara, "chair-8").await;
        let bytes = list["sessions"]
            .as_array()
            .and_then(|s| s.iter().find(|e| e["meta"]["id"] == id.as_str()))
            .and_then(|e| e["jsonl_bytes"].as_u64())
            .unwrap_or(0);
        if bytes > 5 * 4096 {
            break;
        }
        assert!(Instant::now() < deadline, "the session never grew: {list}");
        tokio::time::sleep(Duration::from_millis(200)).await; // polling interval
    }
    let r = post(&clara, &csrf, r#"{"op": "end"}"#).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    let r = post(&clara, &csrf, &format!(r#"{{"op": "pin", "id": "{id}"}}"#)).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.body);
    assert_eq!(r.body["session"]["pinned"], true);

    // everyone signed in sees the list and replays
    let list = session_list(&app.router, &victor, "chair-8").await;
    let entry = list["sessions"]
        .as_array()
        .and_then(|s| s.iter().find(|e| e["meta"]["id"] == id.as_str()))
        .expect("the session is listed")
        .clone();
    assert_eq!(entry["meta"]["state"], "ended", "{entry}");
    assert_eq!(entry["meta"]["purpose"], "WST task 3");
    let on_disk = std::fs::read(store.path().join(&id).join("session.jsonl")).expect("jsonl");
    assert!(on_disk.len() > 5 * 4096);
    let replay = get_raw(
        &app.router,
        &format!("/api/chairs/chair-8/sessions/{id}/replay"),
        &victor,
    )
    .await;
    assert_eq!(replay.status, StatusCode::OK);
    assert_eq!(replay.bytes, on_disk, "the replay is the whole JSONL");
    // the compact form, for a long session: the file through drives::Compact, much smaller
    let compact = get_raw(
        &app.router,
        &format!("/api/chairs/chair-8/sessions/{id}/replay?compact=1"),
        &victor,
    )
    .await;
    assert_eq!(compact.status, StatusCode::OK);
    assert_eq!(
        compact.headers["x-session-bytes"].to_str().expect("ascii"),
        on_disk.len().to_string()
    );
    let mut expected = wheelchair_dashboard::drives::Compact::new(0.1);
    let mut want = expected.feed(&on_disk);
    want.extend(expected.finish());
    assert_eq!(
        String::from_utf8_lossy(&compact.bytes),
        String::from_utf8_lossy(&want),
        "the compact replay"
    );
    assert!(
        compact.bytes.len() * 3 < on_disk.len(),
        "compact {} bytes of {}",
        compact.bytes.len(),
        on_disk.len()
    );
    let replays: Vec<_> = audit_lines(&app.audit)
        .into_iter()
        .filter(|a| a.action == "export")
        .collect();
    assert!(replays.is_empty(), "a replay is not an export: {replays:?}");

    // a viewer cannot export: 403, no data, an audit line
    for file in ["rrd", "jsonl"] {
        let r = get_raw(
            &app.router,
            &format!("/api/chairs/chair-8/sessions/{id}/download/{file}"),
            &victor,
        )
        .await;
        assert_eq!(r.status, StatusCode::FORBIDDEN);
        assert!(r.headers.get(header::CONTENT_DISPOSITION).is_none());
        let body: serde_json::Value = serde_json::from_slice(&r.bytes).expect("a JSON refusal");
        assert_eq!(body["ok"], false);
        assert!(r.bytes.len() < 200, "{body}");
    }
    // a clinician exports, chunk by chunk, each export an audit line
    for (file, name) in [("jsonl", "session.jsonl"), ("rrd", "session.rrd")] {
        let r = get_raw(
            &app.router,
            &format!("/api/chairs/chair-8/sessions/{id}/download/{file}"),
            &clara,
        )
        .await;
        assert_eq!(r.status, StatusCode::OK, "{file}");
        let disposition = r.headers[header::CONTENT_DISPOSITION]
            .to_str()
            .expect("ascii");
        assert_eq!(
            disposition,
            format!("attachment; filename=\"chair-8-{id}.{file}\"")
        );
        let disk = std::fs::read(store.path().join(&id).join(name)).expect("file");
        assert!(r.bytes.len() > 4096, "{file}: {} bytes", r.bytes.len());
        assert_eq!(r.bytes, disk[..r.bytes.len()], "{file}");
        if file == "jsonl" {
            assert_eq!(r.bytes.len(), disk.len());
        }
    }
    let exports: Vec<_> = audit_lines(&app.audit)
        .into_iter()
        .filter(|a| a.action == "export")
        .collect();
    let forbidden = exports
        .iter()
        .filter(|a| a.user == "victor" && a.outcome == "forbidden")
        .count();
    assert_eq!(forbidden, 2, "{exports:?}");
    for file in ["jsonl", "rrd"] {
        assert!(
            exports.iter().any(|a| a.user == "clara"
                && a.outcome == "accepted"
                && a.chair.as_deref() == Some("chair-8")
                && a.request["id"] == id.as_str()
                && a.request["file"] == file
                && a.request["bytes"].as_u64().is_some_and(|b| b > 4096)),
            "{file}: {exports:?}"
        );
    }

    // bad requests: clear 4xx errors
    for (uri, status, words) in [
        (
            format!("/api/chairs/chair-8/sessions/{id}/download/txt"),
            StatusCode::NOT_FOUND,
            "jsonl and an rrd",
        ),
        (
            "/api/chairs/chair-8/sessions/20000101-000000/download/rrd".into(),
            StatusCode::NOT_FOUND,
            "no session",
        ),
        (
            "/api/chairs/chair-8/sessions/20000101-000000/replay".into(),
            StatusCode::NOT_FOUND,
            "no session",
        ),
        (
            "/api/chairs/chair-8/sessions/a*b/replay".into(),
            StatusCode::BAD_REQUEST,
            "session id",
        ),
        (
            format!("/api/chairs/chair-8/sessions/{id}/replay?compact=yes"),
            StatusCode::BAD_REQUEST,
            "replay parameter \"compact=yes\"",
        ),
        (
            "/api/chairs/chair-9/sessions".into(),
            StatusCode::NOT_FOUND,
            "no live chair",
        ),
    ] {
        let r = get_raw(&app.router, &uri, &clara).await;
        assert_eq!(r.status, status, "{uri}");
        let body: serde_json::Value = serde_json::from_slice(&r.bytes).expect("JSON");
        let error = body["error"].as_str().unwrap_or_default();
        assert!(error.contains(words), "{uri}: {error}");
    }
    let failed = audit_lines(&app.audit)
        .into_iter()
        .filter(|a| a.action == "export" && a.outcome == "failed")
        .count();
    assert_eq!(failed, 2, "the two refused exports are audit lines too");
    let r = get_raw(&app.router, "/api/chairs/chair-8/sessions", "").await;
    assert_eq!(r.status, StatusCode::UNAUTHORIZED);
    let r = get_raw(
        &app.router,
        &format!("/api/chairs/chair-8/sessions/{id}/replay?compact=1"),
        "",
    )
    .await;
    assert_eq!(r.status, StatusCode::UNAUTHORIZED);
    agent.stop();
}
