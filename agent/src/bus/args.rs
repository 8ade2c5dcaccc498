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
        let mut set = |key: &str, value: serde_json::Value| -> Result<()> {
            config
                .insert_json5(key, &value.to_string())
                .map_err(|e| anyhow!("Zenoh configuration `{key}` = {value}: {e}"))
        };
        if let Some(mode) = self.mode {
            set("mode", serde_json::json!(mode.as_str()))?;
        }
        if !self.listen.is_empty() {
            set("listen/endpoints", serde_json::json!(self.listen))?;
        }
        if !self.connect.is_empty() {
            set("connect/endpoints", serde_json::json!(self.connect))?;
        }
        if self.no_multicast_scouting {
            set("scouting/multicast/enabled", serde_json::json!(false))?;
        }
        Ok(config)
    }
}

/// Opens a Zenoh session.
pub async fn open(config: zenoh::Config) -> Result<zenoh::Session> {
    zenoh::open(config)
        .await
        .map_err(|e| anyhow!("cannot open the Zenoh session: {e}"))
}
