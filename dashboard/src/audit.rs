//! The audit log: one JSON line per sign-in, sign-out, lockout, session expiry, request that
//! would change something (accepted, refused by the agent, refused here for a missing role) and
//! export of a recorded session's file, appended to `audit_log`.
//!
//! Durable: each line is written with one `write` call on a file opened for appending and
//! `fdatasync`ed before the request's reply goes (so a reply the client saw has its line on
//! disk, whatever happens to the dashboard after). A line is never half-written: a tail left
//! without its newline by a crash mid-write (its request was never answered) is cut off at
//! start, and said so on stderr. Rotation by size: a line that would take the file past
//! `audit_max_bytes` first renames it to `.1` (`.1` to `.2`, …), keeping `audit_keep` old files.

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::Serialize;

/// One line of the audit log.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct AuditRecord {
    /// RFC 3339, UTC
    pub time: String,
    pub user: String,
    pub role: String,
    /// the chair the request was for (`null` for sign-in and sign-out)
    pub chair: Option<String>,
    /// `ctl/goals` | `ctl/mode` | `ctl/stop` | `ctl/session` | `export` (a recorded session's
    /// file downloaded) | `login` | `logout` | `lockout` | `expired`
    pub action: String,
    /// the request body as sent to the agent; for `export`, `{"id", "file", "bytes"}`
    pub request: serde_json::Value,
    /// `accepted` | `refused` (by the agent, or a wrong password) | `forbidden` (role) |
    /// `failed` (no reply, or for `export` no such session or file) | `locked` (lockout begins) | `expired` (idle session)
    pub outcome: String,
    pub error: Option<String>,
    /// the client's address (sign-ins and lockouts)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub address: Option<String>,
}

/// Where and how much.
#[derive(Debug, Clone)]
pub struct AuditOptions {
    pub path: PathBuf,
    /// rotate before the file would grow past this, bytes
    pub max_bytes: u64,
    /// rotated files kept (`.1` … `.N`)
    pub keep: u32,
}

#[derive(Debug)]
struct Open {
    file: std::fs::File,
    len: u64,
}

/// An append-only, durable JSON-lines file with rotation.
#[derive(Debug)]
pub struct AuditLog {
    options: AuditOptions,
    file: Mutex<Open>,
}

impl AuditLog {
    pub fn open(options: AuditOptions) -> anyhow::Result<Self> {
        let path = &options.path;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("audit log folder {}: {e}", dir.display()))?;
        }
        let open = open_repaired(path)?;
        Ok(Self {
            options,
            file: Mutex::new(open),
        })
    }

    pub fn path(&self) -> &Path {
        &self.options.path
    }

    /// Appends one record and syncs it to disk; returns once it is there. A write error is
    /// reported on stderr and returned (the request has already happened: its reply still goes).
    pub fn record(&self, record: &AuditRecord) -> std::io::Result<()> {
        let mut line = serde_json::to_string(record).map_err(std::io::Error::other)?;
        line.push('\n');
        let mut open = match self.file.lock() {
            Ok(f) => f,
            Err(poisoned) => poisoned.into_inner(),
        };
        let result = self.append(&mut open, line.as_bytes());
        if let Err(e) = &result {
            eprintln!("audit: cannot write {}: {e}", self.options.path.display());
        }
        result
    }

    fn append(&self, open: &mut Open, line: &[u8]) -> std::io::Result<()> {
        let len = line.len() as u64;
        if open.len > 0 && open.len + len > self.options.max_bytes {
            self.rotate()?;
            *open = open_repaired(&self.options.path).map_err(std::io::Error::other)?;
        }
        open.file.write_all(line)?;
        open.file.sync_data()?;
        open.len += len;
        Ok(())
    }

    /// `log.N-1` → `log.N`, …, `log` → `log.1`; the oldest beyond `keep` is removed.
    fn rotate(&self) -> std::io::Result<()> {
        let path = &self.options.path;
        let numbered = |n: u32| -> PathBuf {
            let mut name = path.as_os_str().to_owned();
            name.push(format!(".{n}"));
            PathBuf::from(name)
        };
        if self.options.keep == 0 {
            std::fs::remove_file(path)?;
        } else {
            let _ = std::fs::remove_file(numbered(self.options.keep));
            for n in (1..self.options.keep).rev() {
                let from = numbered(n);
                if from.exists() {
                    std::fs::rename(&from, numbered(n + 1))?;
                }
            }
            std::fs::rename(path, numbered(1))?;
        }
        sync_dir(path)
    }
}

/// Opens `path` for appending; a last line without its newline (a crash mid-write) is cut.
fn open_repaired(path: &Path) -> anyhow::Result<Open> {
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .read(true)
        .append(true)
        .open(path)
        .map_err(|e| anyhow::anyhow!("audit log {}: {e}", path.display()))?;
    let len = file
        .metadata()
        .map_err(|e| anyhow::anyhow!("audit log {}: {e}", path.display()))?
        .len();
    let mut len = len;
    if len > 0 {
        let keep = complete_prefix(&mut file, len)
            .map_err(|e| anyhow::anyhow!("audit log {}: {e}", path.display()))?;
        if keep < len {
            eprintln!(
                "audit: {}: cut {} bytes of an unfinished last line (a crash mid-write; its request was never answered)",
                path.display(),
                len - keep
            );
            file.set_len(keep)
                .and_then(|()| file.sync_all())
                .map_err(|e| anyhow::anyhow!("audit log {}: {e}", path.display()))?;
            len = keep;
        }
    }
    sync_dir(path).map_err(|e| anyhow::anyhow!("audit log {}: {e}", path.display()))?;
    Ok(Open { file, len })
}

/// The length of the file up to and including its last newline.
fn complete_prefix(file: &mut std::fs::File, len: u64) -> std::io::Result<u64> {
    const CHUNK: u64 = 4096;
    let mut end = len;
    let mut buf = vec![0u8; CHUNK as usize];
    while end > 0 {
        let start = end.saturating_sub(CHUNK);
        let n = (end - start) as usize;
        file.seek(SeekFrom::Start(start))?;
        file.read_exact(&mut buf[..n])?;
        if let Some(i) = buf[..n].iter().rposition(|&b| b == b'\n') {
            return Ok(start + i as u64 + 1);
        }
        end = start;
    }
    Ok(0)
}

/// Makes a creation or rename in `path`'s folder durable.
fn sync_dir(path: &Path) -> std::io::Result<()> {
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    };
    match std::fs::File::open(&dir) {
        Ok(d) => d.sync_all(),
        // some platforms cannot open a folder: the rename is still atomic
        Err(_) => Ok(()),
    }
}

/// Now, RFC 3339 UTC.
pub fn now_rfc3339() -> String {
    time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line of fixed length: `now_rfc3339` drops trailing zeros of the fraction of a second,
    /// so lines stamped now vary by a few bytes and the rotation test's arithmetic would not
    /// hold.
    fn record(n: usize) -> AuditRecord {
        AuditRecord {
            time: "2026-12-19T21:40:00.123456789Z".into(),
            user: format!("user-{n}"),
            role: "clinician".into(),
            chair: None,
            action: "login".into(),
            request: serde_json::Value::Null,
            outcome: "accepted".into(),
            error: None,
            address: None,
        }
    }

    fn lines(path: &Path) -> Vec<AuditRecord> {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            text.is_empty() || text.ends_with('\n'),
            "half a line in {text:?}"
        );
        text.lines()
            .map(|l| serde_json::from_str(l).expect("a whole JSON line"))
            .collect()
    }

    #[test]
    fn rotates_by_size_and_keeps_the_newest_files() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("audit.jsonl");
        let one = serde_json::to_string(&record(0)).expect("json").len() as u64 + 1;
        let log = AuditLog::open(AuditOptions {
            path: path.clone(),
            max_bytes: 3 * one + 2,
            keep: 2,
        })
        .expect("open");
        for n in 0..10 {
            log.record(&record(n)).expect("record");
        }
        // 10 lines, 3 a file: .2 = 3..5, .1 = 6..8, current = 9; 0..2 rotated away
        let current = lines(&path);
        assert_eq!(current.len(), 1);
        assert_eq!(current[0].user, "user-9");
        let first: Vec<_> = lines(&dir.path().join("audit.jsonl.1"))
            .into_iter()
            .map(|r| r.user)
            .collect();
        assert_eq!(first, ["user-6", "user-7", "user-8"]);
        assert_eq!(lines(&dir.path().join("audit.jsonl.2")).len(), 3);
        assert!(!dir.path().join("audit.jsonl.3").exists());
        for f in std::fs::read_dir(dir.path()).expect("dir") {
            let len = f.expect("entry").metadata().expect("meta").len();
            assert!(len <= 3 * one + 2, "a file grew past the limit: {len}");
        }
    }

    #[test]
    fn an_unfinished_last_line_is_cut_at_open() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("audit.jsonl");
        let whole = serde_json::to_string(&record(1)).expect("json");
        std::fs::write(&path, format!("{whole}\n{{\"time\":\"2026-")).expect("write");
        let log = AuditLog::open(AuditOptions {
            path: path.clone(),
            max_bytes: 1 << 20,
            keep: 1,
        })
        .expect("open");
        log.record(&record(2)).expect("record");
        let users: Vec<_> = lines(&path).into_iter().map(|r| r.user).collect();
        assert_eq!(users, ["user-1", "user-2"]);
    }
}
