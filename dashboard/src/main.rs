//! `wheelchair-dashboard --bind ADDR:PORT --config config/dashboard.toml [Zenoh flags]` serves
//! the clinician dashboard (SPEC §12) and joins the Zenoh network with the flags of SPEC §11.
//! `wheelchair-dashboard hash-password` reads a password on standard input and prints its
//! Argon2 PHC hash for `config/dashboard.toml`.

use std::io::BufRead;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Result, anyhow};
use clap::{Parser, Subcommand};
use wheelchair_dashboard::bus::Bus;
use wheelchair_dashboard::config::{Config, hash_password};
use wheelchair_dashboard::{tls, web};
use wheelchair_link::args::ZenohArgs;

#[derive(Debug, Parser)]
#[command(
    name = "wheelchair-dashboard",
    version,
    about = "The clinician dashboard",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// where to serve the page (ADDR:PORT; port 0 picks a free one, printed at start)
    #[arg(long, default_value = "127.0.0.1:8080")]
    bind: SocketAddr,
    /// users, roles, origins (see the comments in config/dashboard.toml)
    #[arg(long, default_value = "config/dashboard.toml")]
    config: PathBuf,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Read a password from standard input (one line) and print its Argon2 PHC hash.
    HashPassword,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    if let Some(Command::HashPassword) = cli.command {
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line)?;
        let password = line.trim_end_matches(['\r', '\n']);
        if password.is_empty() {
            return Err(anyhow!(
                "hash-password: the password on standard input is empty"
            ));
        }
        println!("{}", hash_password(password)?);
        return Ok(());
    }
    let config = Config::load(&cli.config)?;
    if config.users.is_empty() {
        eprintln!(
            "warning: {} lists no users: nobody can sign in",
            cli.config.display()
        );
    }
    let zenoh = cli.zenoh.config()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("dashboard")
        .build()?;
    // HTTPS, or plain HTTP on loopback only (unless the configuration allows it)
    let tls = match &config.tls {
        Some((cert, key)) => Some(tls::server_config(cert, key)?),
        None if cli.bind.ip().is_loopback() || config.allow_plain_http => None,
        None => {
            return Err(anyhow!(
                "--bind {}: plain HTTP on an address other than loopback would carry passwords \
                 and session cookies in the clear; set tls_certificate and tls_private_key in {} \
                 (or allow_plain_http = true behind a TLS proxy on this host)",
                cli.bind,
                cli.config.display()
            ));
        }
    };
    let mut certificate_files = wheelchair_link::tls::zenoh_certificate_files(&zenoh);
    if let Some((cert, _)) = &config.tls
        && !certificate_files.contains(cert)
    {
        certificate_files.push(cert.clone());
    }
    let certificates = wheelchair_link::tls::expiries(&certificate_files)?;
    runtime.block_on(async move {
        tokio::spawn(warn_of_expiry(certificates));
        let session = wheelchair_link::args::open(zenoh).await?;
        let timeout = Duration::from_secs_f64(config.request_timeout_s);
        let bus = Bus::start(session, timeout).await?;
        let listener = tokio::net::TcpListener::bind(cli.bind)
            .await
            .map_err(|e| anyhow!("--bind {}: {e}", cli.bind))?;
        let addr = listener.local_addr()?;
        let scheme = if tls.is_some() { "https" } else { "http" };
        let state = web::AppState::new(config, bus, web::own_origins_of(scheme, addr))?;
        let app = web::router(state);
        let shutdown = async {
            let _ = tokio::signal::ctrl_c().await;
        };
        println!("dashboard listening on {scheme}://{addr}");
        match tls {
            Some(tls) => {
                let listener = tls::TlsListener::new(listener, tls)?;
                axum::serve(
                    listener,
                    app.into_make_service_with_connect_info::<tls::ClientAddr>(),
                )
                .with_graceful_shutdown(shutdown)
                .await
            }
            None => {
                axum::serve(
                    listener,
                    app.into_make_service_with_connect_info::<tls::ClientAddr>(),
                )
                .with_graceful_shutdown(shutdown)
                .await
            }
        }
        .map_err(|e| anyhow!("server: {e}"))
    })
}

/// Warns on stderr, at start and then daily, of every certificate within 30 days of expiry.
async fn warn_of_expiry(certificates: Vec<wheelchair_link::tls::Expiry>) {
    let mut daily = tokio::time::interval(Duration::from_secs(86_400));
    loop {
        daily.tick().await;
        let now = wheelchair_link::tls::now_unix();
        for w in wheelchair_link::tls::warnings(&certificates, now) {
            eprintln!("warning: {w}");
        }
    }
}
