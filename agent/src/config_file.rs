//! Reading `config/agent.toml` (and a scenario's `[config]` overrides) into the core's
//! [`Config`].
//!
//! Two steps (STYLE 10): the TOML text becomes a [`RawConfig`] through `serde_path_to_error`, so
//! an unknown key or a wrong type is reported with its full dotted key; then
//! [`Config::from_raw`] checks every range. Every error names the file, the key and the problem.
//!
//! Which file: `wheelchair sim --config FILE` reads that file; without `--config` the binary
//! reads `config/agent.toml` under the current directory when it exists (running from the repo
//! root), and otherwise uses the built-in defaults, which are the same values (a test checks that
//! the annotated file parses to exactly `RawConfig::default()`).

use std::path::{Path, PathBuf};

use thiserror::Error;
use wheelchair_core::config::{Config, ConfigError, RawConfig};

use crate::bus::config::{AGENT_SECTIONS, AgentConfig, RawAgentSections};
use crate::ros2::config::{Ros2Config, Ros2Overrides};

/// The configuration file read when `--config` is not given, relative to the current directory.
pub const DEFAULT_CONFIG_PATH: &str = "config/agent.toml";

/// A configuration that could not be read; always names the file.
#[derive(Debug, Error)]
pub enum ConfigFileError {
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not valid TOML: {message}", file.display())]
    Syntax { file: PathBuf, message: String },
    /// `key` is the full dotted key, e.g. `emergency.brake_decel_mps2` or
    /// `config.emergency.enabled` for a scenario's overrides.
    #[error("{}: `{key}`: {message}", file.display())]
    Invalid {
        file: PathBuf,
        key: String,
        message: String,
    },
    /// a command-line flag that overrides a key, e.g. `--ros-namespace`
    #[error("`{flag}`: {message}")]
    Flag { flag: String, message: String },
}

/// Where the base configuration came from, with its TOML table (before validation).
#[derive(Debug, Clone)]
pub struct ConfigSource {
    /// the file, or `None` for the built-in defaults
    pub file: Option<PathBuf>,
    /// the core's sections (`RawConfig`)
    pub table: toml::Table,
    /// the agent-only sections (`[telemetry]`, `[inputs]`: [`crate::bus::config`]), split off
    /// so the core's `deny_unknown_fields` never sees them
    pub agent_table: toml::Table,
}

impl ConfigSource {
    /// The built-in defaults, `RawConfig::default()`.
    pub fn built_in() -> Self {
        let table = match toml::Table::try_from(RawConfig::default()) {
            Ok(table) => table,
            // RawConfig is plain numbers, booleans and arrays: it always serialises.
            Err(e) => panic!("the default configuration does not serialise: {e}"),
        };
        Self {
            file: None,
            table,
            agent_table: toml::Table::new(),
        }
    }

    /// Reads a configuration file (syntax only; keys are checked by [`ConfigSource::config`]).
    pub fn read(file: &Path) -> Result<Self, ConfigFileError> {
        let text = std::fs::read_to_string(file).map_err(|source| ConfigFileError::Io {
            file: file.to_path_buf(),
            source,
        })?;
        Self::from_text(&text, file)
    }

    /// A configuration given as text; `file` names it in errors.
    pub fn from_text(text: &str, file: &Path) -> Result<Self, ConfigFileError> {
        let mut table = parse_table(text, file)?;
        let mut agent_table = toml::Table::new();
        for section in AGENT_SECTIONS {
            if let Some(value) = table.remove(*section) {
                agent_table.insert((*section).to_string(), value);
            }
        }
        Ok(Self {
            file: Some(file.to_path_buf()),
            table,
            agent_table,
        })
    }

    /// `--config FILE` when given, else [`DEFAULT_CONFIG_PATH`] when it exists, else the
    /// built-in defaults.
    pub fn locate(explicit: Option<&Path>) -> Result<Self, ConfigFileError> {
        match explicit {
            Some(file) => Self::read(file),
            None => {
                let default = Path::new(DEFAULT_CONFIG_PATH);
                if default.is_file() {
                    Self::read(default)
                } else {
                    Ok(Self::built_in())
                }
            }
        }
    }

    /// A human name for error messages and the run summary.
    pub fn describe(&self) -> String {
        match &self.file {
            Some(file) => file.display().to_string(),
            None => "built-in defaults".to_string(),
        }
    }

    fn file_for_errors(&self) -> PathBuf {
        self.file
            .clone()
            .unwrap_or_else(|| PathBuf::from("<built-in defaults>"))
    }

    fn raw_agent_sections(&self) -> Result<RawAgentSections, ConfigFileError> {
        serde_path_to_error::deserialize(self.agent_table.clone()).map_err(|e| {
            ConfigFileError::Invalid {
                file: self.file_for_errors(),
                key: e.path().to_string(),
                message: e.into_inner().to_string().trim_end().to_string(),
            }
        })
    }

    /// The validated `[ros2]` with the command line's overrides.
    pub fn ros2_config(&self, overrides: &Ros2Overrides) -> Result<Ros2Config, ConfigFileError> {
        let raw = self.raw_agent_sections()?;
        Ros2Config::from_raw(&raw.ros2, overrides).map_err(|(key, message)| {
            if key.starts_with("--") {
                ConfigFileError::Flag { flag: key, message }
            } else {
                ConfigFileError::Invalid {
                    file: self.file_for_errors(),
                    key,
                    message,
                }
            }
        })
    }

    /// The validated agent-only sections for a loop at `control_rate_hz`.
    pub fn agent_config(&self, control_rate_hz: f64) -> Result<AgentConfig, ConfigFileError> {
        let raw = self.raw_agent_sections()?;
        AgentConfig::from_raw(&raw, control_rate_hz).map_err(|(key, message)| {
            ConfigFileError::Invalid {
                file: self.file_for_errors(),
                key,
                message,
            }
        })
    }

    /// The validated configuration of this source alone.
    pub fn config(&self) -> Result<Config, ConfigFileError> {
        self.config_with_overrides(&toml::Table::new(), Path::new(""))
    }

    /// The validated configuration with a scenario's `[config]` table merged over this one
    /// (tables merge key by key, anything else replaces). An error in a key that the overrides
    /// set names the scenario file and `config.<key>`; any other names this source's file.
    pub fn config_with_overrides(
        &self,
        overrides: &toml::Table,
        scenario_file: &Path,
    ) -> Result<Config, ConfigFileError> {
        // Overrides alone first: an unknown key or a wrong type there is the scenario's fault.
        if !overrides.is_empty() {
            raw_from_table(overrides.clone(), scenario_file, "config.")?;
        }
        let mut merged = self.table.clone();
        merge_tables(&mut merged, overrides);
        let raw = raw_from_table(merged, &self.file_for_errors(), "")?;
        Config::from_raw(&raw).map_err(|e| {
            let key = error_key(&e);
            if table_has_key(overrides, &key) {
                ConfigFileError::Invalid {
                    file: scenario_file.to_path_buf(),
                    key: format!("config.{key}"),
                    message: error_message(&e),
                }
            } else {
                ConfigFileError::Invalid {
                    file: self.file_for_errors(),
                    key,
                    message: error_message(&e),
                }
            }
        })
    }
}

/// Reads and validates one configuration file.
pub fn load_config(file: &Path) -> Result<Config, ConfigFileError> {
    ConfigSource::read(file)?.config()
}

/// Parses TOML text into a table; the error names the file and the line.
pub fn parse_table(text: &str, file: &Path) -> Result<toml::Table, ConfigFileError> {
    text.parse::<toml::Table>()
        .map_err(|e| ConfigFileError::Syntax {
            file: file.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })
}

/// Deserialises a table into [`RawConfig`]; the error names `prefix` + the dotted key.
pub fn raw_from_table(
    table: toml::Table,
    file: &Path,
    prefix: &str,
) -> Result<RawConfig, ConfigFileError> {
    serde_path_to_error::deserialize::<_, RawConfig>(table).map_err(|e| {
        let path = e.path().to_string();
        ConfigFileError::Invalid {
            file: file.to_path_buf(),
            key: if path == "." {
                prefix.trim_end_matches('.').to_string()
            } else {
                format!("{prefix}{path}")
            },
            message: e.into_inner().to_string().trim_end().to_string(),
        }
    })
}

/// Merges `over` into `base`: nested tables key by key, any other value replaces.
pub fn merge_tables(base: &mut toml::Table, over: &toml::Table) {
    for (key, value) in over {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(over_inner)) => {
                merge_tables(inner, over_inner);
            }
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

fn table_has_key(table: &toml::Table, dotted: &str) -> bool {
    let mut current = table;
    let mut parts = dotted.split('.').peekable();
    while let Some(part) = parts.next() {
        match current.get(part) {
            Some(toml::Value::Table(inner)) if parts.peek().is_some() => current = inner,
            Some(_) => return parts.peek().is_none(),
            None => return false,
        }
    }
    false
}

fn error_key(e: &ConfigError) -> String {
    match e {
        ConfigError::OutOfRange { key, .. } => (*key).to_string(),
        ConfigError::Footprint(_) => "robot.footprint".to_string(),
    }
}

fn error_message(e: &ConfigError) -> String {
    match e {
        ConfigError::OutOfRange { value, rule, .. } => format!("{value}: must be {rule}"),
        ConfigError::Footprint(inner) => inner.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo_config() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/agent.toml")
    }

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, text).expect("write");
        path
    }

    #[test]
    fn annotated_file_is_exactly_the_defaults() {
        let source = ConfigSource::read(&repo_config()).expect("reads");
        let raw = raw_from_table(source.table.clone(), &repo_config(), "").expect("parses");
        assert_eq!(raw, RawConfig::default());
        // and every key is written out: the file's table equals the serialised defaults
        assert_eq!(source.table, ConfigSource::built_in().table);
        let config = source.config().expect("valid");
        // the agent-only sections too: every key written, and equal to the defaults
        let agent: RawAgentSections = source
            .agent_table
            .clone()
            .try_into()
            .expect("agent sections parse");
        assert_eq!(agent, RawAgentSections::default());
        let defaults = toml::Table::try_from(RawAgentSections::default()).expect("serialises");
        assert_eq!(source.agent_table, defaults);
        source
            .agent_config(config.control_rate_hz)
            .expect("valid agent sections");
        source
            .ros2_config(&Ros2Overrides::default())
            .expect("valid [ros2]");
    }

    #[test]
    fn ros2_keys_and_flags_are_named() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = write(&dir, "r.toml", "[ros2]\nscan_topics = \"scan\"\n");
        let err = ConfigSource::read(&file)
            .expect("reads")
            .ros2_config(&Ros2Overrides::default())
            .expect_err("unknown")
            .to_string();
        assert!(
            err.contains("r.toml: `ros2.scan_topics`: unknown field"),
            "{err}"
        );
        let file = write(&dir, "s.toml", "[ros2]\ncmd_vel_type = \"twisty\"\n");
        let err = ConfigSource::read(&file)
            .expect("reads")
            .ros2_config(&Ros2Overrides::default())
            .expect_err("bad variant")
            .to_string();
        assert!(
            err.contains("s.toml: `ros2.cmd_vel_type`: unknown variant `twisty`"),
            "{err}"
        );
        let file = write(&dir, "t.toml", "[ros2]\ndomain_id = -1\n");
        let err = ConfigSource::read(&file)
            .expect("reads")
            .ros2_config(&Ros2Overrides::default())
            .expect_err("negative")
            .to_string();
        assert!(err.contains("t.toml: `ros2.domain_id`"), "{err}");
        let err = ConfigSource::built_in()
            .ros2_config(&Ros2Overrides {
                domain: Some(500),
                namespace: None,
            })
            .expect_err("flag")
            .to_string();
        assert_eq!(err, "`--ros-domain`: 500: must be in [0, 232]");
    }

    #[test]
    fn unknown_key_names_file_and_dotted_key() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = write(&dir, "a.toml", "[emergency]\nbrake_decel = 0.5\n");
        let err = load_config(&file).expect_err("unknown key").to_string();
        assert!(err.contains("a.toml"), "{err}");
        assert!(err.contains("`emergency.brake_decel`"), "{err}");
        assert!(err.contains("unknown field"), "{err}");
    }

    #[test]
    fn unknown_telemetry_key_names_file_and_dotted_key() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = write(&dir, "t.toml", "[telemetry]\nstate_rate = 5.0\n");
        let source = ConfigSource::read(&file).expect("reads");
        source.config().expect("the core sections are still valid");
        let err = source.agent_config(50.0).expect_err("unknown").to_string();
        assert!(err.contains("t.toml: `telemetry.state_rate`"), "{err}");
        let file = write(&dir, "u.toml", "[telemetry]\nbelief_hz = 0.0\n");
        let err = ConfigSource::read(&file)
            .expect("reads")
            .agent_config(50.0)
            .expect_err("range")
            .to_string();
        assert!(
            err.contains("`telemetry.belief_hz`: 0: must be > 0 Hz"),
            "{err}"
        );
    }

    #[test]
    fn wrong_type_names_the_key() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = write(&dir, "b.toml", "[laser]\nbeams = \"many\"\n");
        let err = load_config(&file).expect_err("wrong type").to_string();
        assert!(err.contains("b.toml: `laser.beams`"), "{err}");
        assert!(err.contains("invalid type"), "{err}");
    }

    #[test]
    fn out_of_range_names_the_key() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = write(&dir, "c.toml", "[control]\nrate_hz = 0.0\n");
        let err = load_config(&file).expect_err("range").to_string();
        assert!(err.contains("c.toml: `control.rate_hz`"), "{err}");
        assert!(err.contains("must be in [1, 1000] Hz"), "{err}");
    }

    #[test]
    fn syntax_error_names_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = write(&dir, "d.toml", "[control\nrate_hz = 1\n");
        let err = load_config(&file).expect_err("syntax").to_string();
        assert!(
            err.starts_with(&format!("{}: not valid TOML", file.display())),
            "{err}"
        );
    }

    #[test]
    fn overrides_merge_and_blame_the_scenario() {
        let base = ConfigSource::built_in();
        let scenario = Path::new("scenarios/x.toml");
        let overrides: toml::Table = "[emergency]\nenabled = false\n".parse().expect("toml");
        let config = base
            .config_with_overrides(&overrides, scenario)
            .expect("valid");
        assert!(!config.emergency.enabled);
        assert!((config.emergency.brake_decel_mps2 - 0.5).abs() < 1e-12);

        let overrides: toml::Table = "[emergency]\nenable = false\n".parse().expect("toml");
        let err = base
            .config_with_overrides(&overrides, scenario)
            .expect_err("unknown")
            .to_string();
        assert!(
            err.contains("scenarios/x.toml: `config.emergency.enable`"),
            "{err}"
        );

        let overrides: toml::Table = "[robot]\nmax_forward_speed_mps = 9.0\n"
            .parse()
            .expect("toml");
        let err = base
            .config_with_overrides(&overrides, scenario)
            .expect_err("range")
            .to_string();
        assert!(
            err.contains(
                "scenarios/x.toml: `config.robot.max_forward_speed_mps`: 9: must be in [0, 5] m/s"
            ),
            "{err}"
        );
    }
}
