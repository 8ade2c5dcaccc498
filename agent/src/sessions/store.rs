//! The session store on disk: one folder per session under the store's folder, holding
//! `session.json` (its [`SessionMeta`], written atomically), `session.jsonl` (SPEC §17 lines)
//! and, with Rerun, `session.rrd`. The index of every session is kept in memory behind a mutex,
//! shared by the session writer, the metrics worker and the Zenoh queryables; every change to a
//! session's metadata goes through here and is on disk before it is visible.
//!
//! Opening the store recovers it: a session still marked open was cut short by a crash; it is
//! marked [`SessionState::Crashed`], ended at its file's last write (its last flush).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use std::time::{SystemTime, UNIX_EPOCH};

use base64::Engine as _;
use wheelchair_core::refusal;
use wheelchair_schemas::sessions::{
    MAX_CHUNK_BYTES, SessionChunkMsg, SessionEntry, SessionFile, SessionMeta, SessionState,
    SessionSummary, SessionsMsg, is_session_id,
};

/// The metadata file of a session folder.
pub const META_FILE: &str = "session.json";
/// The JSONL recording of a session folder.
pub const JSONL_FILE: &str = "session.jsonl";
/// The Rerun recording of a session folder.
pub const RRD_FILE: &str = "session.rrd";

/// Now, Unix time in ms.
pub fn now_unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

/// `YYYYMMDD-HHMMSS` of a Unix time in ms, UTC.
pub fn id_stem(unix_ms: u64) -> String {
    let secs = unix_ms / 1000;
    let days = i64::try_from(secs / 86_400).unwrap_or(0);
    let rem = secs % 86_400;
    // civil from days (Howard Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// What the budget needs to know of one session.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub id: String,
    pub started_unix_ms: u64,
    pub bytes: u64,
    /// ended or crashed (the current session never is a candidate)
    pub is_closed: bool,
    pub is_pinned: bool,
    pub has_driver: bool,
}

/// Which sessions to delete to come under `budget_bytes`: closed, unpinned ones, those with no
/// driver oldest first, then those with a driver oldest first, until the rest fits. Pinned and
/// open sessions are never deleted, even when the rest still does not fit.
pub fn plan_eviction(sessions: &[Candidate], budget_bytes: u64) -> Vec<String> {
    let mut used: u64 = sessions.iter().map(|s| s.bytes).sum();
    let mut order: Vec<&Candidate> = sessions
        .iter()
        .filter(|s| s.is_closed && !s.is_pinned)
        .collect();
    order.sort_by(|a, b| {
        (a.has_driver, a.started_unix_ms, &a.id).cmp(&(b.has_driver, b.started_unix_ms, &b.id))
    });
    let mut out = Vec::new();
    for s in order {
        if used <= budget_bytes {
            break;
        }
        used = used.saturating_sub(s.bytes);
        out.push(s.id.clone());
    }
    out
}

#[derive(Debug, Default)]
struct Index {
    sessions: BTreeMap<String, SessionMeta>,
    current: Option<String>,
}

/// The store (see the module docs).
#[derive(Debug)]
pub struct SessionStore {
    dir: PathBuf,
    chair: String,
    budget_bytes: u64,
    index: Mutex<Index>,
}

/// Writes `bytes` to `path` atomically: a temporary file, fsync, rename.
fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = path.with_extension("json.tmp");
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

fn file_len(path: &Path) -> Option<u64> {
    std::fs::metadata(path).ok().map(|m| m.len())
}

fn mtime_unix_ms(path: &Path) -> Option<u64> {
    let t = std::fs::metadata(path).ok()?.modified().ok()?;
    t.duration_since(UNIX_EPOCH)
        .ok()
        .map(|d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

impl SessionStore {
    /// Opens (creating) the store in `dir` and recovers it; returns what it found worth a line
    /// on stderr (sessions ended by a crash, folders it cannot read).
    pub fn open(dir: &Path, chair: &str, budget_bytes: u64) -> io::Result<(Self, Vec<String>)> {
        std::fs::create_dir_all(dir).map_err(|e| {
            io::Error::new(e.kind(), format!("{}: cannot create: {e}", dir.display()))
        })?;
        let mut index = Index::default();
        let mut notes = Vec::new();
        let entries = std::fs::read_dir(dir).map_err(|e| {
            io::Error::new(e.kind(), format!("{}: cannot read: {e}", dir.display()))
        })?;
        for entry in entries {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if !entry.file_type()?.is_dir() || !is_session_id(&name) {
                continue;
            }
            let meta_path = entry.path().join(META_FILE);
            let meta: SessionMeta = match std::fs::read(&meta_path)
                .map_err(|e| e.to_string())
                .and_then(|b| serde_json::from_slice(&b).map_err(|e| e.to_string()))
            {
                Ok(m) => m,
                Err(e) => {
                    notes.push(format!(
                        "warning: session {}: cannot be read ({e}); left as it is",
                        meta_path.display()
                    ));
                    continue;
                }
            };
            if meta.id != name {
                notes.push(format!(
                    "warning: session {}: its id is {:?}; left as it is",
                    meta_path.display(),
                    meta.id
                ));
                continue;
            }
            let mut meta = meta;
            if meta.state == SessionState::Open {
                let jsonl = entry.path().join(JSONL_FILE);
                meta.state = SessionState::Crashed;
                meta.end_reason = Some("crash".into());
                meta.ended_unix_ms = Some(mtime_unix_ms(&jsonl).unwrap_or(meta.started_unix_ms));
                meta.summary = None;
                write_atomically(&meta_path, &serde_json::to_vec_pretty(&meta)?)?;
                notes.push(format!(
                    "session {}: ended by a crash; kept up to its last flushed line",
                    meta.id
                ));
            }
            index.sessions.insert(name, meta);
        }
        Ok((
            Self {
                dir: dir.to_path_buf(),
                chair: chair.to_string(),
                budget_bytes,
                index: Mutex::new(index),
            },
            notes,
        ))
    }

    fn lock(&self) -> MutexGuard<'_, Index> {
        // a panic while holding the lock leaves plain data behind: carry on with it
        self.index.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn budget_bytes(&self) -> u64 {
        self.budget_bytes
    }

    pub fn session_dir(&self, id: &str) -> PathBuf {
        self.dir.join(id)
    }

    pub fn file_path(&self, id: &str, file: SessionFile) -> PathBuf {
        self.session_dir(id).join(match file {
            SessionFile::Jsonl => JSONL_FILE,
            SessionFile::Rrd => RRD_FILE,
        })
    }

    fn write_meta(&self, meta: &SessionMeta) -> io::Result<()> {
        let path = self.session_dir(&meta.id).join(META_FILE);
        write_atomically(&path, &serde_json::to_vec_pretty(meta)?)
    }

    /// The metadata of one session.
    pub fn get(&self, id: &str) -> Option<SessionMeta> {
        self.lock().sessions.get(id).cloned()
    }

    /// The current session's id.
    pub fn current(&self) -> Option<String> {
        self.lock().current.clone()
    }

    /// Closed sessions whose summary is still to be computed (oldest first).
    pub fn pending_summaries(&self) -> Vec<String> {
        self.lock()
            .sessions
            .values()
            .filter(|m| m.state != SessionState::Open && m.summary.is_none())
            .map(|m| m.id.clone())
            .collect()
    }

    /// Starts a session now: its folder and metadata on disk, then it is the current one.
    pub fn begin(
        &self,
        driver: Option<String>,
        purpose: String,
        notes: String,
        now_ms: u64,
    ) -> io::Result<SessionMeta> {
        let mut index = self.lock();
        let stem = id_stem(now_ms);
        let mut id = stem.clone();
        let mut n = 2;
        while index.sessions.contains_key(&id) || self.session_dir(&id).exists() {
            id = format!("{stem}-{n}");
            n += 1;
        }
        std::fs::create_dir_all(self.session_dir(&id))?;
        let meta = SessionMeta {
            version: 1,
            id: id.clone(),
            chair: self.chair.clone(),
            driver,
            purpose,
            notes,
            started_unix_ms: now_ms,
            ended_unix_ms: None,
            pinned: false,
            state: SessionState::Open,
            end_reason: None,
            dropped_lines: 0,
            summary: None,
        };
        self.write_meta(&meta)?;
        index.sessions.insert(id.clone(), meta.clone());
        index.current = Some(id);
        Ok(meta)
    }

    /// Ends the session `id` (the current one) for `reason`.
    pub fn end(
        &self,
        id: &str,
        reason: &str,
        dropped_lines: u64,
        now_ms: u64,
    ) -> io::Result<SessionMeta> {
        let mut index = self.lock();
        let Some(meta) = index.sessions.get(id) else {
            return Err(io::Error::other(format!("no session {id}")));
        };
        let mut meta = meta.clone();
        meta.state = SessionState::Ended;
        meta.end_reason = Some(reason.to_string());
        meta.ended_unix_ms = Some(now_ms);
        meta.dropped_lines = dropped_lines;
        self.write_meta(&meta)?;
        index.sessions.insert(id.to_string(), meta.clone());
        if index.current.as_deref() == Some(id) {
            index.current = None;
        }
        Ok(meta)
    }

    /// Changes one session's metadata with `change`; the error says what was refused, quoting
    /// at most a short excerpt of the id.
    fn update(
        &self,
        id: &str,
        change: impl FnOnce(&mut SessionMeta),
    ) -> Result<SessionMeta, String> {
        let mut index = self.lock();
        let Some(meta) = index.sessions.get(id) else {
            return Err(format!("`id`: no session with id {}", refusal::quote(id)));
        };
        let mut meta = meta.clone();
        change(&mut meta);
        self.write_meta(&meta)
            .map_err(|e| format!("session {id}: cannot write its metadata: {e}"))?;
        index.sessions.insert(id.to_string(), meta.clone());
        Ok(meta)
    }

    pub fn set_pinned(&self, id: &str, pinned: bool) -> Result<SessionMeta, String> {
        self.update(id, |m| m.pinned = pinned)
    }

    pub fn annotate(&self, id: &str, notes: String) -> Result<SessionMeta, String> {
        self.update(id, |m| m.notes = notes)
    }

    /// Keeps a closed session's computed summary.
    pub fn set_summary(&self, id: &str, summary: SessionSummary) -> Result<SessionMeta, String> {
        self.update(id, |m| m.summary = Some(Box::new(summary)))
    }

    /// Deletes a session's folder (not the current one).
    pub fn delete(&self, id: &str) -> io::Result<()> {
        let mut index = self.lock();
        if index.current.as_deref() == Some(id) {
            return Err(io::Error::other("the current session is never deleted"));
        }
        std::fs::remove_dir_all(self.session_dir(id))?;
        index.sessions.remove(id);
        Ok(())
    }

    fn bytes_of(&self, id: &str) -> u64 {
        let Ok(entries) = std::fs::read_dir(self.session_dir(id)) else {
            return 0;
        };
        entries
            .filter_map(Result::ok)
            .filter_map(|e| e.metadata().ok())
            .map(|m| m.len())
            .sum()
    }

    /// Deletes what the budget says must go ([`plan_eviction`]); returns the ids deleted and
    /// a line per folder it could not delete.
    pub fn enforce_budget(&self) -> (Vec<String>, Vec<String>) {
        let candidates: Vec<Candidate> = {
            let index = self.lock();
            index
                .sessions
                .values()
                .map(|m| Candidate {
                    id: m.id.clone(),
                    started_unix_ms: m.started_unix_ms,
                    bytes: self.bytes_of(&m.id),
                    is_closed: m.state != SessionState::Open
                        && index.current.as_deref() != Some(m.id.as_str()),
                    is_pinned: m.pinned,
                    has_driver: m.driver.is_some(),
                })
                .collect()
        };
        let mut deleted = Vec::new();
        let mut errors = Vec::new();
        for id in plan_eviction(&candidates, self.budget_bytes) {
            match self.delete(&id) {
                Ok(()) => deleted.push(id),
                Err(e) => errors.push(format!("session {id}: cannot delete: {e}")),
            }
        }
        (deleted, errors)
    }

    /// The `sessions` reply: every session, oldest first, with its files' sizes now.
    pub fn list(&self, now_ms: u64) -> SessionsMsg {
        let index = self.lock();
        let mut sessions: Vec<SessionEntry> = index
            .sessions
            .values()
            .map(|m| {
                let end = m.ended_unix_ms.unwrap_or(now_ms);
                SessionEntry {
                    meta: m.clone(),
                    jsonl_bytes: file_len(&self.file_path(&m.id, SessionFile::Jsonl)).unwrap_or(0),
                    rrd_bytes: file_len(&self.file_path(&m.id, SessionFile::Rrd)),
                    wall_duration_s: end.saturating_sub(m.started_unix_ms) as f64 / 1000.0,
                }
            })
            .collect();
        sessions.sort_by(|a, b| {
            (a.meta.started_unix_ms, &a.meta.id).cmp(&(b.meta.started_unix_ms, &b.meta.id))
        });
        let used_bytes = index.sessions.keys().map(|id| self.bytes_of(id)).sum();
        SessionsMsg {
            chair: self.chair.clone(),
            current: index.current.clone(),
            used_bytes,
            budget_bytes: self.budget_bytes,
            sessions,
        }
    }

    /// Bytes `offset .. offset + len` of one session's file (`len` capped at
    /// [`MAX_CHUNK_BYTES`]); the error names the problem.
    pub fn chunk(
        &self,
        id: &str,
        file: SessionFile,
        offset: u64,
        len: u64,
    ) -> Result<SessionChunkMsg, String> {
        if !self.lock().sessions.contains_key(id) {
            return Err(format!("no session with id {}", refusal::quote(id)));
        }
        let path = self.file_path(id, file);
        let mut f = File::open(&path).map_err(|e| match e.kind() {
            io::ErrorKind::NotFound => format!("session {id} has no {} file", file.as_str()),
            _ => format!("session {id}: cannot read its {} file: {e}", file.as_str()),
        })?;
        let total = f.metadata().map_err(|e| e.to_string())?.len();
        if offset > total {
            return Err(format!(
                "`offset`: {offset} is beyond the end of the file ({total} bytes)"
            ));
        }
        let len = len.min(MAX_CHUNK_BYTES).min(total - offset);
        f.seek(SeekFrom::Start(offset)).map_err(|e| e.to_string())?;
        let mut data = vec![0; usize::try_from(len).unwrap_or(0)];
        f.read_exact(&mut data).map_err(|e| e.to_string())?;
        Ok(SessionChunkMsg {
            id: id.to_string(),
            file,
            offset,
            len,
            total,
            data: base64::engine::general_purpose::STANDARD.encode(&data),
        })
    }
}

/// A `sessions/<id>` query's parameters: `file=jsonl|rrd` (default `jsonl`), `offset=N`
/// (default 0), `len=M` (default and at most [`MAX_CHUNK_BYTES`]).
pub fn parse_chunk_parameters(
    get: impl Fn(&str) -> Option<String>,
) -> Result<(SessionFile, u64, u64), String> {
    let file = match get("file").as_deref() {
        None | Some("jsonl") => SessionFile::Jsonl,
        Some("rrd") => SessionFile::Rrd,
        Some(other) => {
            return Err(format!(
                "`file`: {}: must be jsonl or rrd",
                refusal::quote(other)
            ));
        }
    };
    let number = |key: &str, default: u64| -> Result<u64, String> {
        match get(key) {
            None => Ok(default),
            Some(v) => v.parse::<u64>().map_err(|_| {
                format!(
                    "`{key}`: {}: must be a whole number of bytes",
                    refusal::quote(&v)
                )
            }),
        }
    };
    let offset = number("offset", 0)?;
    let len = number("len", MAX_CHUNK_BYTES)?;
    if len == 0 {
        return Err("`len`: must be at least 1".into());
    }
    Ok((file, offset, len.min(MAX_CHUNK_BYTES)))
}
