//! The Zenoh key space of one chair (SPEC §11): everything under `wheelchair/<chair-id>/`.

use std::fmt;
use std::time::Duration;

/// The first chunk of every key.
pub const ROOT: &str = "wheelchair";

/// A chair id that is one key-expression chunk: 1–64 letters, digits, `-`, `_` or `.`
/// (no `/`, no wildcards), so `wheelchair/<id>/**` names exactly one chair.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ChairId(String);

impl ChairId {
    pub fn parse(id: &str) -> Result<Self, String> {
        let valid = !id.is_empty()
            && id.len() <= 64
            && id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
        if valid {
            Ok(Self(id.to_string()))
        } else {
            Err(format!(
                "chair id must be 1–64 characters of letters, digits, '-', '_' or '.', got {id:?}"
            ))
        }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for ChairId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The keys after the chair's prefix, with the payload type of each (in [`crate::bus`]).
pub mod suffix {
    /// [`crate::bus::StateMsg`]
    pub const STATE: &str = "state";
    /// [`crate::bus::JoystickMsg`] (→ agent)
    pub const INPUT_JOYSTICK: &str = "input/joystick";
    /// [`crate::bus::ScanInputMsg`] (→ agent, external inputs)
    pub const INPUT_SCAN: &str = "input/scan";
    /// [`crate::bus::OdometryMsg`] (→ agent, external inputs)
    pub const INPUT_ODOMETRY: &str = "input/odometry";
    /// [`crate::bus::DetectionMsg`] (→ agent: a real chair's object detector, explore mode)
    pub const INPUT_DETECTION: &str = "input/detection";
    /// [`crate::bus::CommandMsg`]
    pub const CMD_USER: &str = "cmd/user";
    /// [`crate::bus::CommandMsg`]
    pub const CMD_ASSISTED: &str = "cmd/assisted";
    /// [`crate::bus::CommandMsg`]: the motor command
    pub const CMD_SAFE: &str = "cmd/safe";
    /// [`crate::bus::BeliefMsg`]
    pub const BELIEF: &str = "belief";
    /// [`crate::bus::FootprintsMsg`]
    pub const FOOTPRINTS: &str = "footprints";
    /// [`crate::bus::GoalsMsg`]; also a queryable
    pub const GOALS: &str = "goals";
    /// [`crate::bus::ScanMsg`]
    pub const SCAN: &str = "scan";
    /// [`crate::bus::MapMsg`]; a queryable (and published at start, and again when a map
    /// built as the chair drives changed)
    pub const MAP: &str = "map";
    /// [`crate::bus::CostmapMsg`]
    pub const COSTMAP: &str = "costmap";
    /// [`crate::EventRecord`]
    pub const EVENTS: &str = "events";
    /// [`crate::bus::HealthMsg`]
    pub const HEALTH: &str = "health";
    /// [`crate::bus::PathMsg`] (revision 2)
    pub const PATH: &str = "path";
    /// [`crate::bus::SearchMsg`] (explore mode, issue 14)
    pub const SEARCH: &str = "search";
    /// liveliness token, no payload
    pub const ALIVE: &str = "alive";
    /// queryable: [`crate::bus::GoalRequest`] → [`crate::bus::ControlReply`]
    pub const CTL_GOALS: &str = "ctl/goals";
    /// queryable: [`crate::bus::ModeRequestMsg`] → [`crate::bus::ControlReply`]
    pub const CTL_MODE: &str = "ctl/mode";
    /// queryable: [`crate::bus::StopRequest`] → [`crate::bus::ControlReply`]
    pub const CTL_STOP: &str = "ctl/stop";
    /// queryable: [`crate::sessions::SessionRequest`] → [`crate::bus::ControlReply`]
    /// (revision 2)
    pub const CTL_SESSION: &str = "ctl/session";
    /// queryable: [`crate::sessions::SessionsMsg`] (revision 2); `sessions/<id>` with
    /// `file=jsonl|rrd;offset=N;len=M`: [`crate::sessions::SessionChunkMsg`]
    pub const SESSIONS: &str = "sessions";
}

/// How long the chair takes at most to answer a request on the `ctl/*` queryable `ctl`: the tick
/// answers within 1 s; `ctl/session` within 5 s, as closing a session flushes and closes its
/// files (and its Rerun recording) and opening one draws the map into a new `.rrd`. A client
/// waits at least this long, plus its transport's margin.
pub fn ctl_answer_within(ctl: &str) -> Duration {
    if ctl == suffix::CTL_SESSION {
        Duration::from_secs(5)
    } else {
        Duration::from_secs(1)
    }
}

/// The full key of `suffix` for `chair`: `wheelchair/<chair>/<suffix>`.
pub fn key(chair: &ChairId, suffix: &str) -> String {
    format!("{ROOT}/{chair}/{suffix}")
}

/// Every chair's liveliness token: `wheelchair/*/alive`.
pub fn all_alive() -> String {
    format!("{ROOT}/*/{}", suffix::ALIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chair_ids_are_one_chunk() {
        assert!(ChairId::parse("chair-1").is_ok());
        for bad in ["", "a/b", "*", "a**", "x$", "a b"] {
            assert!(ChairId::parse(bad).is_err(), "{bad:?}");
        }
        let id = ChairId::parse("c1").expect("valid");
        assert_eq!(key(&id, suffix::CMD_SAFE), "wheelchair/c1/cmd/safe");
    }
}
