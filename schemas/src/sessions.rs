//! Recorded sessions (issue 13, SPEC §11 revision 2): a session is a stretch of driving kept on
//! the chair, with its JSONL recording (SPEC §17) and, in builds with Rerun, its `.rrd`.
//!
//! Keys under `wheelchair/<chair-id>/`: `ctl/session` (a queryable: [`SessionRequest`] →
//! [`crate::bus::ControlReply`] with [`crate::bus::ControlReply::session`]), `sessions` (a
//! queryable: [`SessionsMsg`], every session kept with its metadata and summary) and
//! `sessions/<id>` (a queryable with parameters `file=jsonl|rrd;offset=N;len=M`:
//! [`SessionChunkMsg`], one chunk of one file, base64 in JSON; `len` at most
//! [`MAX_CHUNK_BYTES`]).
//!
//! Drivers are pseudonyms, never names: see [`PSEUDONYM_RULE`].

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::recording::RunMetrics;

/// The largest chunk `sessions/<id>` returns, bytes (256 KiB).
pub const MAX_CHUNK_BYTES: u64 = 256 * 1024;

/// The rule a driver pseudonym follows, in words (the agent's error says it).
pub const PSEUDONYM_RULE: &str = "a pseudonym of 1–32 letters, digits, '-' or '_' with at least \
    one digit (such as \"P-014\"), never a name";

/// The longest session id: `YYYYMMDD-HHMMSS` and a `-n` suffix fit with room to spare.
pub const MAX_SESSION_ID: usize = 40;

/// Whether `id` can be a session id as the chair makes them (`YYYYMMDD-HHMMSS`, with `-n` after
/// a second start in the same second): 1–[`MAX_SESSION_ID`] digits or `-`. Such an id is one
/// plain key chunk and one plain folder name.
pub fn is_session_id(id: &str) -> bool {
    (1..=MAX_SESSION_ID).contains(&id.len()) && id.chars().all(|c| c.is_ascii_digit() || c == '-')
}

/// Whether `driver` is a pseudonym by [`PSEUDONYM_RULE`]: 1–32 ASCII letters, digits, `-` or
/// `_`, at least one of them a digit. A name ("Maria", "Maria Lopez", "Lopez-Garcia") has no
/// digit, or a space, so it is refused.
pub fn is_pseudonym(driver: &str) -> bool {
    (1..=32).contains(&driver.len())
        && driver
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_'))
        && driver.chars().any(|c| c.is_ascii_digit())
}

/// `ctl/session` request body, `{"op": …}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum SessionRequest {
    /// ends the current session and starts a new one
    Start {
        /// the driver's pseudonym ([`PSEUDONYM_RULE`]); none for nobody in particular
        #[serde(default)]
        driver: Option<String>,
        /// what the session is for ("WST task 3", "kitchen practice"); at most 200 characters
        #[serde(default)]
        purpose: Option<String>,
        /// free notes, at most 2000 characters (no names: the chair stores pseudonyms only)
        #[serde(default)]
        notes: Option<String>,
    },
    /// ends the current session; a new automatic one begins, so driving is always recorded
    End {},
    /// keeps a session whatever the disk budget
    Pin { id: String },
    /// lets the disk budget delete it again
    Unpin { id: String },
    /// replaces a session's notes
    Annotate { id: String, notes: String },
}

/// Where a session stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SessionState {
    /// being recorded now (the current session)
    Open,
    /// ended cleanly (a request, a new session, the agent stopping)
    Ended,
    /// found open at the agent's next start: it ended with a crash, after its last flushed line
    Crashed,
}

/// One session's metadata, as kept in its folder (`session.json`) and listed on `sessions`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionMeta {
    /// format of this file: 1
    pub version: u32,
    /// `YYYYMMDD-HHMMSS[-n]` (UTC start), one key chunk: the key is `sessions/<id>`
    pub id: String,
    pub chair: String,
    /// the driver's pseudonym, none for an automatic session
    pub driver: Option<String>,
    /// "automatic" when the agent started it
    pub purpose: String,
    pub notes: String,
    /// Unix time, ms
    pub started_unix_ms: u64,
    /// Unix time, ms: the end, or for a crashed session its last flush
    pub ended_unix_ms: Option<u64>,
    pub pinned: bool,
    pub state: SessionState,
    /// `request` (ctl/session end) | `new_session` | `agent_stopped` | `crash`
    pub end_reason: Option<String>,
    /// lines the control loop dropped because the session writer fell behind
    pub dropped_lines: u64,
    /// what happened, computed from the JSONL when the session closed (none while open and
    /// until computed)
    pub summary: Option<Box<SessionSummary>>,
}

/// What a session's JSONL says happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionSummary {
    /// from the first tick line to the last, s (controller clock)
    pub duration_s: f64,
    pub ticks: u64,
    /// path length driven by the axle centre, m
    pub distance_m: f64,
    /// s per mode name (`manual`, `collaborative`, `autonomous`, `stopped`)
    pub time_in_mode_s: BTreeMap<String, f64>,
    /// intervention episodes (`intervention` events) per reason (`none` without one)
    pub interventions_by_reason: BTreeMap<String, u64>,
    /// contact episodes (the simulator's `collision` events; 0 on a real chair, which cannot
    /// see contact)
    pub collisions: u64,
    /// episodes of the `stop` intervention
    pub hard_stops: u64,
    /// the metrics of SPEC §14 over the session's ticks (none without tick lines)
    pub metrics: Option<Box<RunMetrics>>,
    /// lines that could not be read: at most a last line cut by a crash
    pub ignored_lines: u64,
}

/// One entry of [`SessionsMsg`]: the metadata and the files' sizes now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionEntry {
    pub meta: SessionMeta,
    /// bytes of `session.jsonl` (what is flushed so far for the open one)
    pub jsonl_bytes: u64,
    /// bytes of `session.rrd`, none when the session has no Rerun recording
    pub rrd_bytes: Option<u64>,
    /// s from start to end (or to now for the open session), wall clock
    pub wall_duration_s: f64,
}

/// `sessions` queryable: the sessions kept on the chair, oldest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionsMsg {
    pub chair: String,
    /// the id of the session being recorded
    pub current: Option<String>,
    /// bytes the sessions take on disk
    pub used_bytes: u64,
    /// the disk budget, bytes: beyond it the oldest closed unpinned sessions are deleted,
    /// those with no driver first
    pub budget_bytes: u64,
    pub sessions: Vec<SessionEntry>,
}

/// Which file of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SessionFile {
    /// `session.jsonl`: the recording of SPEC §17
    Jsonl,
    /// `session.rrd`: the Rerun recording
    Rrd,
}

impl SessionFile {
    /// Its name in query parameters, paths and file names: `jsonl` or `rrd`.
    pub fn as_str(self) -> &'static str {
        match self {
            SessionFile::Jsonl => "jsonl",
            SessionFile::Rrd => "rrd",
        }
    }
}

/// `sessions/<id>?file=…;offset=…;len=…` reply: bytes `offset .. offset + len` of the file.
/// A client reads the whole file by asking again from `offset + len` until it reaches `total`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionChunkMsg {
    pub id: String,
    pub file: SessionFile,
    pub offset: u64,
    /// bytes in `data` (fewer than asked at the end of the file)
    pub len: u64,
    /// the file's size now, bytes (the open session's grows)
    pub total: u64,
    /// the bytes, base64 (standard alphabet, padded)
    pub data: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudonyms_are_codes_and_names_are_refused() {
        for ok in ["P-014", "p014", "WST_3", "7", "a1b2c3"] {
            assert!(is_pseudonym(ok), "{ok}");
        }
        let long = format!("P{}", "1".repeat(32));
        for bad in [
            "",
            "Maria",
            "Maria Lopez",
            "Lopez-Garcia",
            "P 014",
            "P-014 (Maria)",
            "José1",
            long.as_str(),
            "P/014",
        ] {
            assert!(!is_pseudonym(bad), "{bad}");
        }
    }

    #[test]
    fn requests_parse_by_op() {
        let r: SessionRequest = serde_json::from_str(
            r#"{"op": "start", "driver": "P-014", "purpose": "WST task 3", "by": "clara"}"#,
        )
        .expect("start");
        assert!(matches!(r, SessionRequest::Start { driver: Some(d), .. } if d == "P-014"));
        let r: SessionRequest = serde_json::from_str(r#"{"op": "end"}"#).expect("end");
        assert_eq!(r, SessionRequest::End {});
        assert!(serde_json::from_str::<SessionRequest>(r#"{"op": "pin"}"#).is_err());
    }
}
