//! The audit log: one JSON line per request that would change something (accepted, refused by
//! the agent, or refused here for a missing role), appended to `audit_log` and flushed at once.

use std::io::Write;
use std::path::Path;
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
    /// `ctl/goals` | `ctl/mode` | `ctl/stop` | `login` | `logout`
    pub action: String,
    /// the request body as sent to the agent
    pub request: serde_json::Value,
    /// `accepted` | `refused` (by the agent) | `forbidden` (role) | `failed` (no reply)
    pub outcome: String,
    pub error: Option<String>,
}

/// An append-only JSON-lines file.
#[derive(Debug)]
pub struct AuditLog {
    file: Mutex<std::fs::File>,
}

impl AuditLog {
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("audit log folder {}: {e}", dir.display()))?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| anyhow::anyhow!("audit log {}: {e}", path.display()))?;
        Ok(Self {
            file: Mutex::new(file),
        })
    }

    /// Appends one record; a write error is reported on stderr (the request already happened).
    pub fn record(&self, record: &AuditRecord) {
        let mut line = match serde_json::to_string(record) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("audit: cannot encode a record: {e}");
                return;
            }
        };
        line.push('\n');
        let mut file = match self.file.lock() {
            Ok(f) => f,
            Err(poisoned) => poisoned.into_inner(),
        };
        if let Err(e) = file.write_all(line.as_bytes()).and_then(|()| file.flush()) {
            eprintln!("audit: cannot write: {e}");
        }
    }
}

/// Now, RFC 3339 UTC.
pub fn now_rfc3339() -> String {
    time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap_or_default()
}
