//! The agent-only sections of `config/agent.toml`: `[telemetry]` (what is published over Zenoh
//! and how often), `[inputs]` (external inputs), `[sessions]` (the session store on board) and
//! `[ros2]` (the ROS 2 side, validated by [`crate::ros2::config`]). They live here rather than in the core's
//! `RawConfig` because the core knows nothing about networks; `config_file` splits them off
//! before the core sees the table. Same two steps as the core (STYLE 10): raw serde structs
//! with `deny_unknown_fields`, then validated values.

use serde::{Deserialize, Serialize};

use crate::ros2::config::RawRos2;

/// The agent-only top-level tables.
pub const AGENT_SECTIONS: &[&str] = &["telemetry", "inputs", "sessions", "ros2"];

/// `[telemetry]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawTelemetry {
    pub state_hz: f64,
    pub commands_hz: f64,
    pub belief_hz: f64,
    pub footprints_hz: f64,
    pub footprint_poses: u32,
    pub scan_hz: f64,
    pub scan_beams: u32,
    pub costmap_hz: f64,
    pub map_hz: f64,
    pub goals_hz: f64,
    pub health_hz: f64,
    pub health_window_s: f64,
    pub path_hz: f64,
    pub path_points: u32,
    pub publish_queue: u32,
}

impl Default for RawTelemetry {
    fn default() -> Self {
        Self {
            state_hz: 50.0,
            commands_hz: 50.0,
            belief_hz: 10.0,
            footprints_hz: 5.0,
            footprint_poses: 20,
            scan_hz: 2.0,
            scan_beams: 180,
            costmap_hz: 0.5,
            map_hz: 1.0,
            goals_hz: 1.0,
            health_hz: 1.0,
            health_window_s: 10.0,
            path_hz: 10.0,
            path_points: 100,
            publish_queue: 256,
        }
    }
}

/// `[inputs]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawInputs {
    pub odometry_timeout_s: f64,
}

impl Default for RawInputs {
    fn default() -> Self {
        Self {
            odometry_timeout_s: 0.2,
        }
    }
}

/// `[sessions]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSessions {
    pub dir: String,
    pub budget_mb: u64,
    pub rrd: bool,
}

impl Default for RawSessions {
    fn default() -> Self {
        Self {
            dir: String::new(),
            budget_mb: 4096,
            rrd: true,
        }
    }
}

/// The agent-only sections as written.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAgentSections {
    pub telemetry: RawTelemetry,
    pub inputs: RawInputs,
    pub sessions: RawSessions,
    pub ros2: RawRos2,
}

/// The validated `[sessions]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionsConfig {
    /// the store's folder; `None`: no sessions are kept
    pub dir: Option<std::path::PathBuf>,
    pub budget_bytes: u64,
    /// also write each session's Rerun recording (builds with the `rerun` feature)
    pub rrd: bool,
}

/// Publish every this many ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Every(pub u64);

impl Every {
    pub fn is_due(self, tick: u64) -> bool {
        tick.is_multiple_of(self.0)
    }
}

/// The validated `[telemetry]` and `[inputs]`, with rates turned into tick counts.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    pub state: Every,
    pub commands: Every,
    pub belief: Every,
    pub footprints: Every,
    pub footprint_poses: usize,
    pub scan: Every,
    pub scan_beams: usize,
    pub costmap: Every,
    /// a map built as the chair drives is published again at most every this many ticks
    pub map: Every,
    pub goals: Every,
    pub health: Every,
    pub health_window_ticks: usize,
    pub path: Every,
    pub path_points: usize,
    pub publish_queue: usize,
    pub odometry_timeout_s: f64,
    pub sessions: SessionsConfig,
}

impl AgentConfig {
    /// Validates the sections for a loop at `control_rate_hz`; the error is `(dotted key,
    /// message)`.
    pub fn from_raw(
        raw: &RawAgentSections,
        control_rate_hz: f64,
    ) -> Result<Self, (String, String)> {
        let t = &raw.telemetry;
        let every = |key: &str, hz: f64| -> Result<Every, (String, String)> {
            if hz.is_finite() && hz > 0.0 {
                Ok(Every(((control_rate_hz / hz).round() as u64).max(1)))
            } else {
                Err((format!("telemetry.{key}"), format!("{hz}: must be > 0 Hz")))
            }
        };
        let count = |key: &str, n: u32, min: u32| -> Result<usize, (String, String)> {
            if n >= min {
                Ok(n as usize)
            } else {
                Err((format!("telemetry.{key}"), format!("{n}: must be ≥ {min}")))
            }
        };
        if !(t.health_window_s.is_finite() && t.health_window_s > 0.0) {
            return Err((
                "telemetry.health_window_s".into(),
                format!("{}: must be > 0 s", t.health_window_s),
            ));
        }
        let timeout = raw.inputs.odometry_timeout_s;
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err((
                "inputs.odometry_timeout_s".into(),
                format!("{timeout}: must be > 0 s"),
            ));
        }
        let s = &raw.sessions;
        if s.budget_mb == 0 || s.budget_mb > 16_000_000 {
            return Err((
                "sessions.budget_mb".into(),
                format!("{}: must be in [1, 16000000] MB", s.budget_mb),
            ));
        }
        Ok(Self {
            state: every("state_hz", t.state_hz)?,
            commands: every("commands_hz", t.commands_hz)?,
            belief: every("belief_hz", t.belief_hz)?,
            footprints: every("footprints_hz", t.footprints_hz)?,
            footprint_poses: count("footprint_poses", t.footprint_poses, 2)?,
            scan: every("scan_hz", t.scan_hz)?,
            scan_beams: count("scan_beams", t.scan_beams, 1)?,
            costmap: every("costmap_hz", t.costmap_hz)?,
            map: every("map_hz", t.map_hz)?,
            goals: every("goals_hz", t.goals_hz)?,
            health: every("health_hz", t.health_hz)?,
            health_window_ticks: ((t.health_window_s * control_rate_hz).round() as usize).max(1),
            path: every("path_hz", t.path_hz)?,
            path_points: count("path_points", t.path_points, 2)?,
            publish_queue: count("publish_queue", t.publish_queue, 16)?,
            odometry_timeout_s: timeout,
            sessions: SessionsConfig {
                dir: (!s.dir.is_empty()).then(|| std::path::PathBuf::from(&s.dir)),
                budget_bytes: s.budget_mb * 1_000_000,
                rrd: s.rrd,
            },
        })
    }
}
