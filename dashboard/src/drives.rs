//! Recorded drives: the dashboard's side of the *sessions of driving* a chair keeps on board
//! (issue 13, `docs/sessions.md`). Not to be confused with [`crate::sessions`], which is about
//! who is signed in to the dashboard.
//!
//! The chair lists its recorded sessions on `wheelchair/<chair>/sessions` and serves a
//! session's files (`session.jsonl`, `session.rrd`) in base64 chunks on
//! `wheelchair/<chair>/sessions/<id>?file=…;offset=…;len=…`. This module asks for them (every
//! query within the bus's request timeout) and turns a file into a stream of bytes, fetched
//! one chunk at a time as the browser reads it, so a long session never sits whole in the
//! dashboard's memory. [`crate::web`] checks roles and writes the audit lines.

use axum::body::Bytes;
use axum::http::StatusCode;
use base64::Engine;
use wheelchair_schemas::bus::ControlReply;
use wheelchair_schemas::keys::{ChairId, key, suffix};
use wheelchair_schemas::sessions::{
    MAX_SESSION_ID, SessionChunkMsg, SessionFile, SessionsMsg, is_session_id,
};

use crate::bus::{Bus, QueryError};

/// A refusal of a drive request: the HTTP status and what was wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveError(pub StatusCode, pub String);

/// A session id as the chair makes them ([`is_session_id`]), checked before it goes into a key.
pub fn check_id(id: &str) -> Result<(), DriveError> {
    if is_session_id(id) {
        Ok(())
    } else {
        Err(DriveError(
            StatusCode::BAD_REQUEST,
            format!(
                "session id {}: must be 1–{MAX_SESSION_ID} digits or '-' (such as 20260101-093000)",
                wheelchair_core::refusal::quote(id)
            ),
        ))
    }
}

/// `jsonl` or `rrd`, as in the download path.
pub fn parse_file(file: &str) -> Result<SessionFile, DriveError> {
    match file {
        "jsonl" => Ok(SessionFile::Jsonl),
        "rrd" => Ok(SessionFile::Rrd),
        other => Err(DriveError(
            StatusCode::NOT_FOUND,
            format!(
                "file {}: a session has a jsonl and an rrd file",
                wheelchair_core::refusal::quote(other)
            ),
        )),
    }
}

fn query_error(chair: &ChairId, e: QueryError) -> DriveError {
    match e {
        QueryError::Send(m) => DriveError(StatusCode::BAD_GATEWAY, m),
        QueryError::Timeout(_) => DriveError(
            StatusCode::GATEWAY_TIMEOUT,
            format!("chair {chair} did not answer in time (does it keep sessions?)"),
        ),
        // the chair's refusals of a chunk: no such session, no such file, offset past the end
        QueryError::Refused(payload) => {
            let error = serde_json::from_slice::<ControlReply>(&payload)
                .ok()
                .and_then(|r| r.error)
                .unwrap_or_else(|| String::from_utf8_lossy(&payload).into_owned());
            DriveError(StatusCode::NOT_FOUND, format!("chair {chair}: {error}"))
        }
    }
}

/// The sessions `chair` keeps.
pub async fn list(bus: &Bus, chair: &ChairId) -> Result<SessionsMsg, DriveError> {
    let bytes = bus
        .query(&key(chair, suffix::SESSIONS))
        .await
        .map_err(|e| query_error(chair, e))?;
    serde_json::from_slice(&bytes).map_err(|e| {
        DriveError(
            StatusCode::BAD_GATEWAY,
            format!("chair {chair} sent a session list that is not a SessionsMsg: {e}"),
        )
    })
}

/// One chunk of a file: its header and its bytes, decoded.
pub async fn chunk(
    bus: &Bus,
    chair: &ChairId,
    id: &str,
    file: SessionFile,
    offset: u64,
    len: u64,
) -> Result<(SessionChunkMsg, Vec<u8>), DriveError> {
    let selector = format!(
        "{}/{id}?file={};offset={offset};len={len}",
        key(chair, suffix::SESSIONS),
        file.as_str()
    );
    let bytes = bus
        .query(&selector)
        .await
        .map_err(|e| query_error(chair, e))?;
    let bad = |what: String| {
        DriveError(
            StatusCode::BAD_GATEWAY,
            format!("chair {chair} sent a bad chunk of session {id}: {what}"),
        )
    };
    let msg: SessionChunkMsg = serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
    let data = base64::engine::general_purpose::STANDARD
        .decode(&msg.data)
        .map_err(|e| bad(format!("`data` is not base64: {e}")))?;
    if msg.offset != offset || data.len() as u64 != msg.len {
        return Err(bad(format!(
            "asked for offset {offset}, got offset {} with {} bytes (len says {})",
            msg.offset,
            data.len(),
            msg.len
        )));
    }
    Ok((msg, data))
}

/// A whole file, as it is when its first chunk is read: the first chunk (fetched before the
/// reply starts, so a bad id or file is a proper error status) and the rest on demand.
#[derive(Debug)]
pub struct FileStream {
    pub first: SessionChunkMsg,
    first_data: Vec<u8>,
    bus: Bus,
    chair: ChairId,
    id: String,
    file: SessionFile,
    chunk_bytes: u64,
}

impl FileStream {
    /// Fetches the first chunk.
    pub async fn open(
        bus: &Bus,
        chair: &ChairId,
        id: &str,
        file: SessionFile,
        chunk_bytes: u64,
    ) -> Result<Self, DriveError> {
        let (first, first_data) = chunk(bus, chair, id, file, 0, chunk_bytes).await?;
        Ok(Self {
            first,
            first_data,
            bus: bus.clone(),
            chair: chair.clone(),
            id: id.to_string(),
            file,
            chunk_bytes,
        })
    }

    /// The file's size when it was opened: what the stream delivers (an open session's file
    /// grows; a download is the part written so far).
    pub fn total(&self) -> u64 {
        self.first.total
    }

    /// The bytes, chunk by chunk, [`PREFETCH_CHUNKS`] chunks asked for ahead of the one being
    /// sent (a chunk's round trip to the chair, not the bytes, is what takes the time); a
    /// chunk that cannot be fetched, or comes back short, ends the stream with an error (the
    /// browser sees a cut download, never a short file said to be whole).
    pub fn into_stream(
        self,
    ) -> impl futures_util::Stream<Item = Result<Bytes, std::io::Error>> + Send + 'static {
        use futures_util::StreamExt;
        let total = self.first.total;
        let (bus, chair, id, file, chunk_bytes) = (
            self.bus,
            self.chair,
            self.id,
            self.file,
            self.chunk_bytes.max(1),
        );
        let first =
            futures_util::stream::once(std::future::ready(Ok(Bytes::from(self.first_data))));
        let offsets =
            (self.first.len..total).step_by(usize::try_from(chunk_bytes).unwrap_or(usize::MAX));
        let rest = futures_util::stream::iter(offsets)
            .map(move |offset| {
                let (bus, chair, id) = (bus.clone(), chair.clone(), id.clone());
                async move {
                    let len = chunk_bytes.min(total - offset);
                    match chunk(&bus, &chair, &id, file, offset, len).await {
                        Ok((_, data)) if data.len() as u64 == len => Ok(Bytes::from(data)),
                        Ok((_, data)) => Err(std::io::Error::other(format!(
                            "session {id}: the file ended at {} of {total} bytes",
                            offset + data.len() as u64
                        ))),
                        Err(DriveError(_, e)) => Err(std::io::Error::other(e)),
                    }
                }
            })
            .buffered(PREFETCH_CHUNKS);
        // nothing after an error
        first.chain(rest).scan(false, |failed, item| {
            let out = (!*failed).then(|| {
                *failed = item.is_err();
                item
            });
            std::future::ready(out)
        })
    }
}

/// Chunks a [`FileStream`] asks the chair for ahead of the one it sends.
pub const PREFETCH_CHUNKS: usize = 4;

/// The compact replay keeps a tick line at least this often, s (10 Hz of a 50 Hz recording).
pub const COMPACT_EVERY_S: f64 = 0.1;

/// Digits kept after a number's decimal point in a compact tick line (0.1 mm, 10⁻⁴ rad).
pub const COMPACT_DECIMALS: usize = 4;

/// The compact form of a session's JSONL, for opening a long session in the page quickly
/// (`GET …/replay?compact=1`, `docs/sessions.md`): every line that is not a tick (the events,
/// the start, a summary) as it is; of the tick lines, the first and the last, one at least every
/// [`COMPACT_EVERY_S`], and every tick whose mode, intervention or reason differs from the tick
/// before it or that touched an obstacle, so no intervention's start and no collision is
/// lost; a kept tick's numbers cut to [`COMPACT_DECIMALS`] decimals. Fed the file chunk by chunk
/// (a line may straddle chunks); a tick line's fields are found by their bytes, as the agent
/// writes them (`{"t":…,"tick":…,"mode":…}`), without parsing the line.
#[derive(Debug)]
pub struct Compact {
    every_s: f64,
    /// the bytes of a line not yet ended
    partial: Vec<u8>,
    /// the time from which the next tick is kept, s (none before the first tick)
    next_t: Option<f64>,
    /// the last tick's mode, intervention and reason, as bytes
    state: Vec<u8>,
    /// the last tick line, when it was not kept (the last tick of the file is kept)
    held: Vec<u8>,
}

impl Compact {
    pub fn new(every_s: f64) -> Self {
        Self {
            every_s,
            partial: Vec::new(),
            next_t: None,
            state: Vec::new(),
            held: Vec::new(),
        }
    }

    /// The compact lines of `data`, the next bytes of the file: the lines it ends.
    pub fn feed(&mut self, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::with_capacity(data.len() / 4);
        let mut rest = data;
        while let Some(n) = memchr::memchr(b'\n', rest) {
            if self.partial.is_empty() {
                self.line(&rest[..n], &mut out);
            } else {
                let mut line = std::mem::take(&mut self.partial);
                line.extend_from_slice(&rest[..n]);
                self.line(&line, &mut out);
            }
            rest = &rest[n + 1..];
        }
        self.partial.extend_from_slice(rest);
        out
    }

    /// The end of the file: a last line without its newline (as it is: at most a line cut by
    /// a crash, which the page skips) and the last tick if it was not kept.
    pub fn finish(&mut self) -> Vec<u8> {
        let mut out = Vec::new();
        if !self.held.is_empty() {
            shorten(&self.held, &mut out);
            self.held.clear();
        }
        if !self.partial.is_empty() {
            out.append(&mut self.partial);
            out.push(b'\n');
        }
        out
    }

    fn line(&mut self, line: &[u8], out: &mut Vec<u8>) {
        let Some(t) = tick_time(line) else {
            if !line.iter().all(u8::is_ascii_whitespace) {
                out.extend_from_slice(line);
                out.push(b'\n');
            }
            return;
        };
        let (mode, intervention) = tick_state(line);
        let n = mode.len();
        let changed = self.state.len() != n + intervention.len()
            || self.state[..n] != *mode
            || self.state[n..] != *intervention;
        if changed {
            self.state.clear();
            self.state.extend_from_slice(mode);
            self.state.extend_from_slice(intervention);
        }
        let due = self.next_t.is_none_or(|next| t >= next - 1e-6);
        let touched = memchr::memmem::find(line, b"\"collision\":true").is_some();
        if due || changed || touched {
            shorten(line, out);
            self.next_t = Some(t + self.every_s);
            self.held.clear();
        } else {
            self.held.clear();
            self.held.extend_from_slice(line);
        }
    }
}

/// A tick line's time: `{"t":<number>,"tick":…`; none for any other line.
fn tick_time(line: &[u8]) -> Option<f64> {
    let rest = line.strip_prefix(b"{\"t\":")?;
    let comma = memchr::memchr(b',', rest)?;
    if !rest[comma + 1..].starts_with(b"\"tick\":") {
        return None;
    }
    std::str::from_utf8(&rest[..comma]).ok()?.parse().ok()
}

/// The bytes of a tick line that say its mode (`"mode":…` up to the next `,`) and its
/// intervention and reason (`"intervention":…` up to `,"collision"`); empty when absent.
fn tick_state(line: &[u8]) -> (&[u8], &[u8]) {
    let field = |name: &[u8], end: &[u8]| -> &[u8] {
        let Some(a) = memchr::memmem::find(line, name) else {
            return &[];
        };
        match memchr::memmem::find(&line[a..], end) {
            Some(n) => &line[a..a + n],
            None => &[],
        }
    };
    (
        field(b"\"mode\":", b","),
        field(b"\"intervention\":", b",\"collision\""),
    )
}

/// `line` with every number's fraction cut to [`COMPACT_DECIMALS`] digits (outside strings),
/// and its newline.
fn shorten(line: &[u8], out: &mut Vec<u8>) {
    let mut in_string = false;
    let mut escaped = false;
    let mut fraction: Option<usize> = None;
    let mut prev = 0u8;
    for &b in line {
        if in_string {
            out.push(b);
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
            prev = b;
            continue;
        }
        match (b, fraction) {
            (b'"', _) => {
                in_string = true;
                fraction = None;
            }
            (b'.', _) if prev.is_ascii_digit() => fraction = Some(0),
            (b'0'..=b'9', Some(n)) => {
                if n >= COMPACT_DECIMALS {
                    prev = b;
                    continue;
                }
                fraction = Some(n + 1);
            }
            (b'0'..=b'9', None) => {}
            _ => fraction = None,
        }
        out.push(b);
        prev = b;
    }
    out.push(b'\n');
}

/// [`FileStream::into_stream`] in the compact form of [`Compact`].
pub fn compact_stream(
    inner: impl futures_util::Stream<Item = Result<Bytes, std::io::Error>> + Send + 'static,
    every_s: f64,
) -> impl futures_util::Stream<Item = Result<Bytes, std::io::Error>> + Send + 'static {
    use futures_util::StreamExt;
    let inner = Box::pin(inner);
    futures_util::stream::unfold(
        (inner, Some(Compact::new(every_s))),
        |(mut inner, compact)| async move {
            let mut compact = compact?;
            loop {
                match inner.next().await {
                    Some(Ok(data)) => {
                        let out = compact.feed(&data);
                        if !out.is_empty() {
                            return Some((Ok(Bytes::from(out)), (inner, Some(compact))));
                        }
                    }
                    Some(Err(e)) => return Some((Err(e), (inner, None))),
                    None => return Some((Ok(Bytes::from(compact.finish())), (inner, None))),
                }
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tick line as the agent writes one (fields in its order).
    fn tick(n: u64, intervention: &str, reason: Option<&str>, collision: bool) -> String {
        let t = (n - 1) as f64 * 0.02;
        let reason = reason.map_or("null".to_string(), |r| format!("{r:?}"));
        format!(
            r#"{{"t":{t},"tick":{n},"mode":"collaborative","pose":[{x},2.123456789,0.5],"cmd_safe":[0.3,0.0],"belief":{{"g1.234567":0.987654321}},"intervention":"{intervention}","reason":{reason},"collision":{collision},"clearance_m":0.3}}"#,
            x = 1.0 + n as f64 * 0.0123456789
        )
    }

    fn compact_of(file: &str, chunk: usize) -> String {
        let mut c = Compact::new(COMPACT_EVERY_S);
        let mut out = Vec::new();
        for part in file.as_bytes().chunks(chunk) {
            out.extend(c.feed(part));
        }
        out.extend(c.finish());
        String::from_utf8(out).expect("utf-8")
    }

    #[test]
    fn the_compact_replay_keeps_every_event_every_change_and_ten_ticks_a_second() {
        let mut lines = vec![r#"{"t":0.0,"event":"start","scenario":"s","seed":7,"optimal_path_m":9.586217598575288}"#.to_string()];
        for n in 1..=100u64 {
            let (iv, reason) = match n {
                23..=27 => ("slow", Some("narrow passage")),
                60 => ("stop", Some("obstacle")),
                _ => ("none", None),
            };
            lines.push(tick(n, iv, reason, n == 41));
            if n == 23 {
                lines.push(r#"{"t":0.44,"event":"intervention","intervention":"slow","message":"1.23456789"}"#.into());
            }
        }
        let file = lines.join("\n") + "\n";
        let out = compact_of(&file, 1 << 20);
        // the same whatever the chunks: lines straddle them
        for chunk in [1, 7, 100] {
            assert_eq!(compact_of(&file, chunk), out, "chunks of {chunk}");
        }
        let kept: Vec<&str> = out.lines().collect();
        // events as they are
        for l in lines.iter().filter(|l| l.contains("\"event\"")) {
            assert!(kept.contains(&l.as_str()), "{l}");
        }
        let ticks: Vec<u64> = kept
            .iter()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .filter_map(|v| v["tick"].as_u64())
            .collect();
        // the first and last, each change of intervention (23, back at 28, 60, back at 61),
        // the collision (41), and at least every 0.1 s (5 ticks)
        for n in [1, 23, 28, 41, 60, 61, 100] {
            assert!(ticks.contains(&n), "tick {n} in {ticks:?}");
        }
        assert!(!ticks.contains(&24), "{ticks:?}");
        assert!(ticks.windows(2).all(|w| w[1] - w[0] <= 5), "{ticks:?}");
        assert!(
            ticks.len() < 35,
            "{} of 100 ticks kept: {ticks:?}",
            ticks.len()
        );
        // numbers cut to four decimals; strings (a goal id, a message) as they are
        // tick 6 (0.1 s) is the first kept after tick 1
        let first = kept
            .iter()
            .find(|l| l.contains("\"tick\":6,"))
            .expect("tick 6");
        assert!(first.contains(r#""pose":[1.074"#), "{first}");
        assert!(first.contains("2.1234,0.5]"), "{first}");
        assert!(first.contains(r#"{"g1.234567":0.9876}"#), "{first}");
        assert!(out.contains(r#""optimal_path_m":9.586217598575288"#));
        // a line cut by a crash goes through as it is; a last tick not kept is kept
        let cut = compact_of(
            &format!(
                "{}\n{}\n{{\"t\":0.1",
                tick(1, "none", None, false),
                tick(2, "none", None, false)
            ),
            3,
        );
        assert_eq!(cut.lines().count(), 3, "{cut}");
        assert!(cut.ends_with("{\"t\":0.1\n"), "{cut}");
    }

    /// The compaction finds a tick's fields by their bytes, so it depends on the layout serde
    /// gives `TickRecord`: this feeds it ticks serialised the way the agent writes them (every
    /// optional field present, a reason with a comma and a quote in it), so a field moved,
    /// renamed or put between `reason` and `collision` fails here rather than losing
    /// interventions from replays.
    #[test]
    fn the_compaction_reads_ticks_as_the_agent_serialises_them() {
        use wheelchair_schemas::recording::{InterventionKind, TickRecord};
        let record = |n: u64, mode: &str, iv: InterventionKind, reason: Option<&str>| {
            let mut r: TickRecord = serde_json::from_value(serde_json::json!({
                "t": 0.0, "tick": 0, "mode": "", "pose": [1.5, 2.5, 0.1],
                "velocity": [0.2, 0.0], "joystick": [0.5, 0.0], "cmd_user": [0.3, 0.0],
                "cmd_assisted": [0.3, 0.0], "cmd_safe": [0.3, 0.0],
                "belief": { "door": 0.25, "bed": null }, "intervention": "none",
                "reason": null, "collision": false, "clearance_m": 0.4,
                "safe_pose": [1.0, 2.0, 0.0], "collision_pose": [1.1, 2.0, 0.0],
                "attending": true, "authority": 0.5, "unsteadiness": 0.1, "escaping": true,
                "user_action": "backing_off", "user_goal": "door",
            }))
            .expect("a tick record");
            r.t = (n - 1) as f64 * 0.02;
            r.tick = n;
            r.mode = mode.into();
            r.intervention = iv;
            r.reason = reason.map(str::to_string);
            r.collision = n == 43;
            serde_json::to_string(&r).expect("serialises")
        };
        let file: String = (1..=60u64)
            .map(|n| {
                let mode = if n >= 50 {
                    "autonomous"
                } else {
                    "collaborative"
                };
                let (iv, reason) = match n {
                    13..=15 => (InterventionKind::Slow, Some(r#"narrow, "door""#)),
                    16 => (InterventionKind::Slow, Some("obstacle")),
                    30 => (InterventionKind::Stop, Some("obstacle")),
                    _ => (InterventionKind::None, None),
                };
                record(n, mode, iv, reason) + "\n"
            })
            .collect();
        let ticks: Vec<u64> = compact_of(&file, 64)
            .lines()
            .map(|l| serde_json::from_str::<TickRecord>(l).expect("a kept tick parses"))
            .map(|r| r.tick)
            .collect();
        // every change of intervention (13, 17) and of reason alone (16), the stop (30, 31),
        // the collision (43), the change of mode (50), the last tick, and no more than needed
        for n in [1, 13, 16, 17, 30, 31, 43, 50, 60] {
            assert!(ticks.contains(&n), "tick {n} in {ticks:?}");
        }
        assert!(!ticks.contains(&14), "{ticks:?}");
        assert!(ticks.windows(2).all(|w| w[1] - w[0] <= 5), "{ticks:?}");
    }

    #[test]
    fn ids_are_one_plain_key_chunk() {
        for ok in ["20260101-093000", "20260101-093000-2"] {
            assert!(check_id(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "a/b",
            "*",
            "**",
            "x?file=rrd",
            "$*",
            &"1".repeat(41),
            "2026O101-093000",
        ] {
            let e = check_id(bad).expect_err(bad);
            assert_eq!(e.0, StatusCode::BAD_REQUEST);
            assert!(e.1.contains("session id"), "{}", e.1);
        }
        assert_eq!(parse_file("rrd"), Ok(SessionFile::Rrd));
        assert_eq!(parse_file("jsonl"), Ok(SessionFile::Jsonl));
        assert_eq!(
            parse_file("json").expect_err("json").0,
            StatusCode::NOT_FOUND
        );
    }
}
