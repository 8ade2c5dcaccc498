//! The Zenoh command-line flags shared by every program that opens a session (the agent, the
//! router, tools, later the dashboard: STYLE 17, after zenoh's `CommonArgs`): SPEC §11.

use std::path::PathBuf;

use anyhow::{Result, anyhow};

/// What kind of Zenoh node to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NodeMode {
    Peer,
    Client,
    Router,
}

impl NodeMode {
    fn as_str(self) -> &'static str {
        match self {
            NodeMode::Peer => "peer",
            NodeMode::Client => "client",
            NodeMode::Router => "router",
        }
    }
}

/// `-m/--mode`, `-l/--listen`, `-e/--connect`, `--no-multicast-scouting`, `--zenoh-config`.
/// Flags override the file; the file overrides zenoh's defaults.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ZenohArgs {
    /// the Zenoh node mode [default: the file's, else peer]
    #[arg(short = 'm', long = "mode", value_enum)]
    pub mode: Option<NodeMode>,
    /// an endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)
    #[arg(short = 'l', long = "listen")]
    pub listen: Vec<String>,
    /// an endpoint to connect to, e.g. tcp/10.0.0.2:7447 (repeatable)
    #[arg(short = 'e', long = "connect")]
    pub connect: Vec<String>,
    /// do not look for peers and routers by UDP multicast
    #[arg(long)]
    pub no_multicast_scouting: bool,
    /// a Zenoh configuration file (JSON5), e.g. deploy/router.json5
    #[arg(long = "zenoh-config")]
    pub zenoh_config: Option<PathBuf>,
    /// set one key of the Zenoh configuration, as zenohd's --cfg does:
    /// KEY:VALUE with VALUE in JSON5, e.g. 'transport/link/tls/listen_certificate:"/etc/router.pem"'
    /// (repeatable; applied after the file, before the other flags)
    #[arg(long = "cfg", value_name = "KEY:VALUE")]
    pub cfg: Vec<String>,
    /// allow plain (unencrypted) TCP on addresses other than loopback: only on a network that
    /// nobody else can reach (deploy/README.md puts every other link on TLS)
    #[arg(long)]
    pub insecure_plain_tcp: bool,
}

impl ZenohArgs {
    /// The Zenoh configuration these flags describe.
    pub fn config(&self) -> Result<zenoh::Config> {
        let mut config = match &self.zenoh_config {
            Some(file) => zenoh::Config::from_file(file).map_err(|e| {
                anyhow!("{}: not a usable Zenoh configuration: {e}", file.display())
            })?,
            None => zenoh::Config::default(),
        };
        for entry in &self.cfg {
            let (key, value) = entry
                .split_once(':')
                .ok_or_else(|| anyhow!("--cfg {entry}: expected KEY:VALUE"))?;
            config
                .insert_json5(key, value)
                .map_err(|e| anyhow!("--cfg {key}: {e}"))?;
        }
        let set = |config: &mut zenoh::Config, key: &str, value: serde_json::Value| {
            config
                .insert_json5(key, &value.to_string())
                .map_err(|e| anyhow!("Zenoh configuration `{key}` = {value}: {e}"))
        };
        if let Some(mode) = self.mode {
            set(&mut config, "mode", serde_json::json!(mode.as_str()))?;
        }
        if !self.listen.is_empty() {
            set(
                &mut config,
                "listen/endpoints",
                serde_json::json!(self.listen),
            )?;
        }
        if !self.connect.is_empty() {
            set(
                &mut config,
                "connect/endpoints",
                serde_json::json!(self.connect),
            )?;
        }
        if self.no_multicast_scouting {
            set(
                &mut config,
                "scouting/multicast/enabled",
                serde_json::json!(false),
            )?;
        }
        // zenoh's default listeners are plain TCP on every interface: on loopback instead
        let listen = config.get_json("listen/endpoints").unwrap_or_default();
        if listen
            == zenoh::Config::default()
                .get_json("listen/endpoints")
                .unwrap_or_default()
        {
            set(
                &mut config,
                "listen/endpoints",
                serde_json::json!({
                    "router": ["tcp/127.0.0.1:7447"],
                    "peer": ["tcp/127.0.0.1:0"],
                    "client": [],
                }),
            )?;
        }
        if !self.insecure_plain_tcp {
            check_plain_tcp(&config)?;
        }
        Ok(config)
    }
}

/// Refuses a plain-TCP (or UDP) endpoint on an address other than loopback: such links carry a
/// patient's position and the power to move their chair in the clear. Use `tls/…`.
pub fn check_plain_tcp(config: &zenoh::Config) -> Result<()> {
    for key in ["listen/endpoints", "connect/endpoints"] {
        let json = config.get_json(key).unwrap_or_default();
        let value: serde_json::Value = serde_json::from_str(&json).unwrap_or_default();
        let mut endpoints = Vec::new();
        collect_strings(&value, &mut endpoints);
        for endpoint in endpoints {
            if let Some(host) = plain_host(&endpoint)
                && !is_loopback(host)
            {
                return Err(anyhow!(
                    "{key}: {endpoint} is plain TCP on a non-loopback address; use tls/{} with \
                     the clinic's certificates (deploy/README.md), or --insecure-plain-tcp on a \
                     network nobody else can reach",
                    endpoint.split_once('/').map_or("", |(_, rest)| rest)
                ));
            }
        }
    }
    Ok(())
}

fn collect_strings(value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Array(items) => items.iter().for_each(|v| collect_strings(v, out)),
        serde_json::Value::Object(map) => map.values().for_each(|v| collect_strings(v, out)),
        _ => {}
    }
}

/// The host of a `tcp/…` or `udp/…` endpoint (`tcp/HOST:PORT?…#…`).
fn plain_host(endpoint: &str) -> Option<&str> {
    let rest = endpoint
        .strip_prefix("tcp/")
        .or_else(|| endpoint.strip_prefix("udp/"))?;
    let address = rest.split(['?', '#']).next().unwrap_or(rest);
    let host = match address.rsplit_once(':') {
        Some((host, _port)) => host,
        None => address,
    };
    Some(host.trim_start_matches('[').trim_end_matches(']'))
}

fn is_loopback(host: &str) -> bool {
    host.eq_ignore_ascii_case("localhost")
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Opens a Zenoh session.
pub async fn open(config: zenoh::Config) -> Result<zenoh::Session> {
    zenoh::open(config)
        .await
        .map_err(|e| anyhow!("cannot open the Zenoh session: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(listen: &[&str], connect: &[&str]) -> ZenohArgs {
        ZenohArgs {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn plain_tcp_is_refused_off_loopback() {
        for ok in [
            args(&["tcp/127.0.0.1:7447"], &[]),
            args(&["tcp/[::1]:0"], &["tcp/localhost:7447"]),
            args(&["tls/0.0.0.0:7447"], &["tls/router.clinic.lan:7447"]),
            args(&[], &[]),
        ] {
            ok.config().expect("allowed");
        }
        for bad in [
            args(&["tcp/0.0.0.0:7447"], &[]),
            args(&[], &["tcp/10.0.0.2:7447"]),
            args(&["tcp/[::]:0"], &[]),
            args(&[], &["tcp/router.clinic.lan:7447#iface=eth0"]),
        ] {
            let e = bad.config().expect_err("refused").to_string();
            assert!(e.contains("plain TCP") && e.contains("tls/"), "{e}");
        }
        let mut allowed = args(&["tcp/0.0.0.0:7447"], &[]);
        allowed.insecure_plain_tcp = true;
        allowed.config().expect("explicitly allowed");
        // zenoh's default (every interface) becomes loopback
        let config = args(&[], &[]).config().expect("default");
        let listen = config.get_json("listen/endpoints").expect("listen");
        assert!(
            listen.contains("127.0.0.1") && !listen.contains("[::]"),
            "{listen}"
        );
    }
}
