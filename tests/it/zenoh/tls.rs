//! deploy/router.json5 on TLS, on loopback (issue 12): mutual authentication with the clinic's
//! CA, then user-password authentication and the access control, with each user bound to its
//! host's certificate. A client without a certificate, with one from another CA or with an
//! expired one cannot connect (so it reads nothing of `wheelchair/**`); a client with a valid
//! certificate but the wrong user, or a user with another host's certificate, gets no reply
//! from `ctl/*` and changes nothing; the dashboard's stop goes through. The agent reports its
//! certificates' expiry in `health`.

use std::path::{Path, PathBuf};

use ::zenoh::Config;
use wheelchair_link::tls::{Authority, Validity};
use wheelchair_schemas::bus::HealthMsg;
use wheelchair_tests::repo_root;

use super::harness::*;

const CREDENTIALS: &str =
    "chair-1:pw-chair-1\nchair-2:pw-chair-2\ndashboard:pw-dashboard\nvisitor:pw-visitor\n";

fn set(config: &mut Config, key: &str, value: serde_json::Value) {
    config
        .insert_json5(key, &value.to_string())
        .unwrap_or_else(|e| panic!("zenoh config {key} = {value}: {e}"));
}

/// The CA and host certificates of one test, in a folder.
struct Pki {
    dir: tempfile::TempDir,
}

impl Pki {
    fn new() -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let ca = Authority::create("Test clinic CA", Validity::days_from_now(60)).expect("CA");
        std::fs::write(dir.path().join("ca.pem"), &ca.cert_pem).expect("ca.pem");
        let issue = |name: &str, sans: &[&str], validity: Validity, ca: &Authority| {
            let sans: Vec<String> = sans.iter().map(|s| s.to_string()).collect();
            let c = ca.issue(name, &sans, validity).expect("certificate");
            std::fs::write(dir.path().join(format!("{name}.pem")), &c.cert_pem).expect("cert");
            std::fs::write(dir.path().join(format!("{name}-key.pem")), &c.key_pem).expect("key");
        };
        let valid = Validity::days_from_now(10);
        issue("router", &["localhost", "127.0.0.1"], valid, &ca);
        for host in ["chair-1", "chair-2", "dashboard", "visitor"] {
            issue(host, &[], valid, &ca);
        }
        // expired yesterday
        let now = time::OffsetDateTime::now_utc();
        let expired = Validity {
            not_before: now - time::Duration::days(30),
            not_after: now - time::Duration::days(1),
        };
        let expired_name = |name: &str| {
            let c = ca
                .issue("dashboard", &[], expired)
                .expect("expired certificate");
            std::fs::write(dir.path().join(format!("{name}.pem")), &c.cert_pem).expect("cert");
            std::fs::write(dir.path().join(format!("{name}-key.pem")), &c.key_pem).expect("key");
        };
        expired_name("expired");
        // a certificate named `dashboard` from a CA the clinic does not know
        let rogue = Authority::create("Rogue CA", Validity::days_from_now(30)).expect("rogue CA");
        let c = rogue
            .issue("dashboard", &[], valid)
            .expect("rogue certificate");
        std::fs::write(dir.path().join("rogue.pem"), &c.cert_pem).expect("cert");
        std::fs::write(dir.path().join("rogue-key.pem"), &c.key_pem).expect("key");
        Self { dir }
    }

    fn path(&self, file: &str) -> PathBuf {
        self.dir.path().join(file)
    }

    fn s(&self, file: &str) -> serde_json::Value {
        serde_json::json!(self.path(file).display().to_string())
    }
}

/// deploy/router.json5 as shipped, with this test's certificates, credentials and port.
async fn tls_router(pki: &Pki, port: u16, credentials: &Path) -> ::zenoh::Session {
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
        pki.s("ca.pem"),
    );
    set(
        &mut config,
        "transport/link/tls/listen_certificate",
        pki.s("router.pem"),
    );
    set(
        &mut config,
        "transport/link/tls/listen_private_key",
        pki.s("router-key.pem"),
    );
    within(10.0, "the TLS router to open", ::zenoh::open(config))
        .await
        .expect("TLS router opens")
}

/// A client of the router on `port` over TLS, presenting `cert` (none: `None`), as `user`.
fn tls_client(pki: &Pki, port: u16, cert: Option<&str>, user: (&str, &str)) -> Config {
    let mut config = Config::default();
    set(&mut config, "mode", serde_json::json!("client"));
    set(
        &mut config,
        "connect/endpoints",
        serde_json::json!([format!("tls/localhost:{port}")]),
    );
    set(
        &mut config,
        "scouting/multicast/enabled",
        serde_json::json!(false),
    );
    set(
        &mut config,
        "transport/link/tls/root_ca_certificate",
        pki.s("ca.pem"),
    );
    if let Some(cert) = cert {
        set(
            &mut config,
            "transport/link/tls/enable_mtls",
            serde_json::json!(true),
        );
        set(
            &mut config,
            "transport/link/tls/connect_certificate",
            pki.s(&format!("{cert}.pem")),
        );
        set(
            &mut config,
            "transport/link/tls/connect_private_key",
            pki.s(&format!("{cert}-key.pem")),
        );
    }
    set(
        &mut config,
        "transport/auth/usrpwd/user",
        serde_json::json!(user.0),
    );
    set(
        &mut config,
        "transport/auth/usrpwd/password",
        serde_json::json!(user.1),
    );
    config
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_clinic_router_on_tls_lets_in_only_the_clinics_certificates_and_users() {
    let pki = Pki::new();
    let credentials = pki.path("credentials.txt");
    std::fs::write(&credentials, CREDENTIALS).expect("credentials");
    let port = free_port();
    let _router = tls_router(&pki, port, &credentials).await;

    // no certificate, a certificate of another CA, an expired certificate: no session at all
    // (a client's open fails when it cannot reach its router), so nothing of wheelchair/**
    for (cert, what) in [
        (None, "without a certificate"),
        (Some("rogue"), "with a certificate of another CA"),
        (Some("expired"), "with an expired certificate"),
    ] {
        let refused = within(
            20.0,
            &format!("a client {what} to be refused"),
            ::zenoh::open(tls_client(&pki, port, cert, ("dashboard", "pw-dashboard"))),
        )
        .await;
        assert!(refused.is_err(), "a client {what} was let in");
    }
    // nor plain TCP on the TLS port
    let plain = within(
        20.0,
        "a plain TCP client to be refused",
        ::zenoh::open(client_config(port, Some(("dashboard", "pw-dashboard")))),
    )
    .await;
    assert!(plain.is_err(), "a plain TCP client was let in");

    // the chair, on TLS with its own certificate and user
    let agent = sim_agent(
        "demo.toml",
        "chair-1",
        tls_client(&pki, port, Some("chair-1"), ("chair-1", "pw-chair-1")),
    )
    .await;
    let dashboard = within(
        20.0,
        "the dashboard to connect",
        ::zenoh::open(tls_client(
            &pki,
            port,
            Some("dashboard"),
            ("dashboard", "pw-dashboard"),
        )),
    )
    .await
    .expect("the dashboard connects over TLS");
    wait_alive(&dashboard, "chair-1").await;

    // health reports the chair's certificates (the CA and its own), 10 days left: expiring
    let health = within(
        5.0,
        "subscribe",
        dashboard.declare_subscriber("wheelchair/chair-1/health"),
    )
    .await
    .expect("subscriber");
    let sample = within(10.0, "chair-1's health", health.recv_async())
        .await
        .expect("health");
    let msg: HealthMsg = serde_json::from_slice(&sample.payload().to_bytes()).expect("health");
    let own = msg
        .certificates
        .iter()
        .find(|c| c.subject == "chair-1")
        .unwrap_or_else(|| panic!("no chair-1 certificate in health: {:?}", msg.certificates));
    assert_eq!(own.status, "expiring");
    assert!((9.8..=10.0).contains(&own.days_left), "{own:?}");
    assert!(
        msg.certificates
            .iter()
            .any(|c| c.subject == "Test clinic CA" && c.status == "ok")
    );

    // a valid certificate but the wrong user (visitor: no policy), a chair's user on another
    // chair's prefix, and the dashboard's user with chair-2's certificate: no reply from
    // ctl/stop, and the chair keeps driving
    let wrong = [
        (Some("visitor"), ("visitor", "pw-visitor")),
        (Some("chair-2"), ("chair-2", "pw-chair-2")),
        (Some("chair-2"), ("dashboard", "pw-dashboard")),
    ];
    for (cert, user) in wrong {
        let session = within(
            20.0,
            "a client with a valid certificate to connect",
            ::zenoh::open(tls_client(&pki, port, cert, user)),
        )
        .await
        .unwrap_or_else(|e| panic!("{user:?} with {cert:?}: {e}"));
        let replies = query_all(&session, "wheelchair/chair-1/ctl/stop", 1.5).await;
        assert!(
            replies.is_empty(),
            "{} with {}'s certificate got a reply from chair-1's ctl/stop",
            user.0,
            cert.unwrap_or("no")
        );
        within(5.0, "close", session.close()).await.expect("close");
    }
    assert_ne!(
        agent.status.borrow().mode,
        "stopped",
        "a denied stop was applied"
    );

    // the dashboard, with its own certificate and user, stops the chair
    let reply = request(&dashboard, "wheelchair/chair-1/ctl/stop", b"{}").await;
    assert!(reply.ok, "{reply:?}");
    let mut status = agent.status.clone();
    within(
        5.0,
        "the chair to stop",
        status.wait_for(|s| s.mode == "stopped"),
    )
    .await
    .expect("status");
    stop_agent(agent).await;
}
