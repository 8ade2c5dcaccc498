//! Routers, agents and clients on loopback for the Zenoh tests.

use std::future::IntoFuture;
use std::path::Path;
use std::time::Duration;

use ::zenoh::{Config, Session};
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::runtime::{AgentHandle, AgentOptions, SourceSpec};
use wheelchair_agent::scenario::Scenario;
use wheelchair_schemas::bus::ControlReply;
use wheelchair_schemas::keys::ChairId;
use wheelchair_tests::{repo_root, scenario_path};

/// Awaits `fut` for at most `secs` seconds; panics naming `what` on timeout.
pub async fn within<T>(secs: f64, what: &str, fut: impl IntoFuture<Output = T>) -> T {
    match tokio::time::timeout(Duration::from_secs_f64(secs), fut.into_future()).await {
        Ok(v) => v,
        Err(_) => panic!("timed out after {secs} s waiting for {what}"),
    }
}

/// A free TCP port on 127.0.0.1 (bound, read back, released).
pub fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    listener.local_addr().expect("local addr").port()
}

fn set(config: &mut Config, key: &str, value: serde_json::Value) {
    config
        .insert_json5(key, &value.to_string())
        .unwrap_or_else(|e| panic!("zenoh config {key} = {value}: {e}"));
}

/// A plain router (no access control) listening on `port`.
pub async fn plain_router(port: u16) -> Session {
    let mut config = Config::default();
    set(&mut config, "mode", serde_json::json!("router"));
    set(
        &mut config,
        "listen/endpoints",
        serde_json::json!([format!("tcp/127.0.0.1:{port}")]),
    );
    set(
        &mut config,
        "scouting/multicast/enabled",
        serde_json::json!(false),
    );
    within(10.0, "the router to open", ::zenoh::open(config))
        .await
        .expect("router opens")
}

/// A test CA and certificates for `router` (localhost, 127.0.0.1), `chair-1`, `chair-2`,
/// `dashboard` and `visitor`, made once per test process (the folder lives as long as it).
pub fn clinic_pki() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tempdir");
        let hosts: Vec<String> = [
            "router=localhost,127.0.0.1",
            "chair-1",
            "chair-2",
            "dashboard",
            "visitor",
        ]
        .iter()
        .map(|h| h.to_string())
        .collect();
        wheelchair_link::tls::make_certificates(dir.path(), "Test clinic CA", &hosts, 10)
            .expect("certificates");
        dir
    })
    .path()
}

fn pki_file(name: &str) -> serde_json::Value {
    serde_json::json!(clinic_pki().join(name).display().to_string())
}

/// The clinic router of `deploy/router.json5` (TLS with mutual authentication, usrpwd, access
/// control), listening on `port` with the test CA and the credentials file `credentials`.
pub async fn clinic_router(port: u16, credentials: &Path) -> Session {
    let file = repo_root().join("deploy/router.json5");
    let mut config = Config::from_file(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    set(
        &mut config,
        "listen/endpoints",
        serde_json::json!([format!("tls/127.0.0.1:{port}")]),
    );
    set(
        &mut config,
        "transport/auth/usrpwd/dictionary_file",
        serde_json::json!(credentials.display().to_string()),
    );
    set(
        &mut config,
        "transport/link/tls/root_ca_certificate",
        pki_file("ca.pem"),
    );
    set(
        &mut config,
        "transport/link/tls/listen_certificate",
        pki_file("router.pem"),
    );
    set(
        &mut config,
        "transport/link/tls/listen_private_key",
        pki_file("router-key.pem"),
    );
    within(10.0, "the clinic router to open", ::zenoh::open(config))
        .await
        .expect("clinic router opens")
}

/// A client of the clinic router on `port` over TLS, as `user` when given, presenting the
/// certificate named after the user (`dashboard`'s without a user).
pub fn clinic_client_config(port: u16, user: Option<(&str, &str)>) -> Config {
    let mut config = client_config(port, user);
    set(
        &mut config,
        "connect/endpoints",
        serde_json::json!([format!("tls/localhost:{port}")]),
    );
    let cert = user.map_or("dashboard", |(name, _)| name);
    set(
        &mut config,
        "transport/link/tls/root_ca_certificate",
        pki_file("ca.pem"),
    );
    set(
        &mut config,
        "transport/link/tls/enable_mtls",
        serde_json::json!(true),
    );
    set(
        &mut config,
        "transport/link/tls/connect_certificate",
        pki_file(&format!("{cert}.pem")),
    );
    set(
        &mut config,
        "transport/link/tls/connect_private_key",
        pki_file(&format!("{cert}-key.pem")),
    );
    config
}

/// A client session of the clinic router.
pub async fn clinic_client(port: u16, user: Option<(&str, &str)>) -> Session {
    within(
        10.0,
        "a client session to open",
        ::zenoh::open(clinic_client_config(port, user)),
    )
    .await
    .expect("client opens")
}

/// A client configuration connecting to the router on `port`, as `user` when given.
pub fn client_config(port: u16, user: Option<(&str, &str)>) -> Config {
    let mut config = Config::default();
    set(&mut config, "mode", serde_json::json!("client"));
    set(
        &mut config,
        "connect/endpoints",
        serde_json::json!([format!("tcp/127.0.0.1:{port}")]),
    );
    set(
        &mut config,
        "scouting/multicast/enabled",
        serde_json::json!(false),
    );
    if let Some((name, password)) = user {
        set(
            &mut config,
            "transport/auth/usrpwd/user",
            serde_json::json!(name),
        );
        set(
            &mut config,
            "transport/auth/usrpwd/password",
            serde_json::json!(password),
        );
    }
    config
}

/// The deployed chair's configuration (`deploy/agent.json5`): a peer that connects to the router
/// on `router_port` and listens on 127.0.0.1:`local_port` for the chair's own robot bridge, so
/// the bridge talks to the agent directly, whatever happens to the router.
pub fn chair_peer_config(router_port: u16, local_port: u16) -> Config {
    let mut config = client_config(router_port, None);
    set(&mut config, "mode", serde_json::json!("peer"));
    set(
        &mut config,
        "listen/endpoints",
        serde_json::json!([format!("tcp/127.0.0.1:{local_port}")]),
    );
    config
}

/// A client session.
pub async fn client(port: u16, user: Option<(&str, &str)>) -> Session {
    within(
        10.0,
        "a client session to open",
        ::zenoh::open(client_config(port, user)),
    )
    .await
    .expect("client opens")
}

/// Starts an agent on the simulator with a scenario of `config/scenarios/`.
pub async fn sim_agent(scenario: &str, chair: &str, zenoh: Config) -> AgentHandle {
    sim_agent_with(scenario, chair, zenoh, |_| {}).await
}

/// As [`sim_agent`], with the agent-only configuration changed by `tweak` (the session store's
/// folder, …).
pub async fn sim_agent_with(
    scenario: &str,
    chair: &str,
    zenoh: Config,
    tweak: impl FnOnce(&mut wheelchair_agent::bus::config::AgentConfig),
) -> AgentHandle {
    let scenario = Scenario::load(&scenario_path(scenario)).unwrap_or_else(|e| panic!("{e}"));
    let source = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let config = source
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut agent = source
        .agent_config(config.control_rate_hz)
        .unwrap_or_else(|e| panic!("{e}"));
    tweak(&mut agent);
    let options = AgentOptions {
        chair: ChairId::parse(chair).expect("chair id"),
        config,
        agent,
        source: SourceSpec::Sim(Box::new(scenario)),
        duration: None,
        zenoh,
        rerun: Default::default(),
        goals_file: None,
    };
    within(
        10.0,
        "the agent to start",
        wheelchair_agent::runtime::start(options),
    )
    .await
    .unwrap_or_else(|e| panic!("agent starts: {e:#}"))
}

/// Waits until `observer` sees the chair's liveliness token. The agent declares it after its
/// queryables, so once it is visible the router knows where to send requests.
pub async fn wait_alive(observer: &Session, chair: &str) {
    let key = format!("wheelchair/{chair}/alive");
    let tokens = within(
        5.0,
        "a liveliness subscriber",
        observer.liveliness().declare_subscriber(&key).history(true),
    )
    .await
    .expect("liveliness subscriber");
    within(10.0, &format!("{key} to appear"), tokens.recv_async())
        .await
        .expect("token");
}

/// Stops an agent and waits for it.
pub async fn stop_agent(agent: AgentHandle) {
    agent.stop();
    within(10.0, "the agent to stop", agent.finished())
        .await
        .expect("agent stops cleanly");
}

/// Sends a request body to `key` and returns the one reply, parsed.
pub async fn request(session: &Session, key: &str, body: &[u8]) -> ControlReply {
    let replies = within(
        5.0,
        "the query to be sent",
        session
            .get(key)
            .payload(body.to_vec())
            .timeout(Duration::from_secs(3)),
    )
    .await
    .expect("get");
    let reply = within(5.0, &format!("a reply on {key}"), replies.recv_async())
        .await
        .unwrap_or_else(|_| panic!("no reply on {key} to {}", String::from_utf8_lossy(body)));
    let sample = reply
        .result()
        .unwrap_or_else(|e| panic!("error reply on {key}: {e:?}"));
    let bytes = sample.payload().to_bytes();
    serde_json::from_slice(&bytes).unwrap_or_else(|e| {
        panic!(
            "{key}: reply is not a ControlReply ({e}): {}",
            String::from_utf8_lossy(&bytes)
        )
    })
}

/// Queries `key` and returns every reply payload (waits for the query to finish).
pub async fn query_all(session: &Session, key: &str, timeout_s: f64) -> Vec<Vec<u8>> {
    let replies = within(
        5.0,
        "the query to be sent",
        session.get(key).timeout(Duration::from_secs_f64(timeout_s)),
    )
    .await
    .expect("get");
    let mut out = Vec::new();
    while let Ok(reply) = within(timeout_s + 5.0, "the query to finish", replies.recv_async()).await
    {
        match reply.result() {
            Ok(sample) => out.push(sample.payload().to_bytes().to_vec()),
            Err(e) => eprintln!(
                "{key}: error reply: {}",
                e.payload().try_to_string().unwrap_or_default()
            ),
        }
    }
    out
}
