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

    /// The bytes, chunk by chunk; a chunk that cannot be fetched ends the stream with an
    /// error (the browser sees a cut download, never a short file said to be whole).
    pub fn into_stream(
        self,
    ) -> impl futures_util::Stream<Item = Result<Bytes, std::io::Error>> + Send + 'static {
        let total = self.first.total;
        let next = self.first.len;
        let first = Some(self.first_data);
        let state = (self.bus, self.chair, self.id, self.file, self.chunk_bytes);
        futures_util::stream::unfold(
            (state, first, next),
            move |((bus, chair, id, file, chunk_bytes), first, next)| async move {
                if let Some(data) = first {
                    let state = (bus, chair, id, file, chunk_bytes);
                    return Some((Ok(Bytes::from(data)), (state, None, next)));
                }
                if next >= total {
                    return None;
                }
                let len = chunk_bytes.min(total - next);
                match chunk(&bus, &chair, &id, file, next, len).await {
                    Ok((msg, _)) if msg.len == 0 => Some((
                        Err(std::io::Error::other(format!(
                            "session {id}: the file ended at {next} of {total} bytes"
                        ))),
                        ((bus, chair, id, file, chunk_bytes), None, total),
                    )),
                    Ok((_, data)) => {
                        let after = next + data.len() as u64;
                        Some((
                            Ok(Bytes::from(data)),
                            ((bus, chair, id, file, chunk_bytes), None, after),
                        ))
                    }
                    Err(DriveError(_, e)) => Some((
                        Err(std::io::Error::other(e)),
                        ((bus, chair, id, file, chunk_bytes), None, total),
                    )),
                }
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_one_plain_key_chunk() {
        for ok in ["20260101-093000", "20260101-093000-2"] {
            assert!(check_id(ok).is_ok(), "{ok}");
        }
        for bad in ["", "a/b", "*", "**", "x?file=rrd", "$*", &"1".repeat(41), "2026O101-093000"] {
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
