//! `config/dashboard.toml` (every key documented there): who may sign in, with which role, and
//! how the web side is protected. Two steps (STYLE 10): [`RawConfig`] as written, with
//! `deny_unknown_fields`, then [`Config`], whose users carry parsed Argon2 PHC hashes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// What a signed-in person may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// watch only
    Viewer,
    /// also place, move and remove goals, switch modes and stop
    Clinician,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Clinician => "clinician",
        }
    }

    pub fn may_control(self) -> bool {
        self == Role::Clinician
    }
}

/// One `[[users]]` entry as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawUser {
    pub name: String,
    pub role: Role,
    /// Argon2 PHC string (`wheelchair-dashboard hash-password`)
    pub password_hash: String,
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    #[serde(default)]
    pub users: Vec<RawUser>,
    /// origins (scheme://host:port) allowed for state changes and WebSocket upgrades, beside
    /// the dashboard's own loopback address
    #[serde(default)]
    pub allowed_origins: Vec<String>,
    /// mark the session cookie `Secure` (needs HTTPS in front of the dashboard)
    #[serde(default)]
    pub secure_cookies: bool,
    /// sign out after this long without a request, s
    #[serde(default = "default_idle")]
    pub session_idle_s: u64,
    /// the audit log (JSON lines), relative to the working directory
    #[serde(default = "default_audit")]
    pub audit_log: PathBuf,
    /// how long to wait for an agent's reply to a request, s
    #[serde(default = "default_timeout")]
    pub request_timeout_s: f64,
}

fn default_idle() -> u64 {
    8 * 3600
}
fn default_audit() -> PathBuf {
    PathBuf::from("out/dashboard-audit.jsonl")
}
fn default_timeout() -> f64 {
    3.0
}

/// A user who may sign in.
#[derive(Debug, Clone)]
pub struct User {
    pub name: String,
    pub role: Role,
    /// a valid Argon2 PHC string (checked at load)
    pub password_hash: String,
}

/// The validated configuration.
#[derive(Debug, Clone)]
pub struct Config {
    pub users: BTreeMap<String, User>,
    pub allowed_origins: Vec<String>,
    pub secure_cookies: bool,
    pub session_idle_s: u64,
    pub audit_log: PathBuf,
    pub request_timeout_s: f64,
}

impl Config {
    /// Reads and validates `file`; errors name the file and the key.
    pub fn load(file: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", file.display()))?;
        Self::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| e.to_string())?;
        let raw: RawConfig = serde_path_to_error::deserialize(table)
            .map_err(|e| format!("`{}`: {}", e.path(), e.inner().to_string().trim_end()))?;
        Self::from_raw(raw)
    }

    pub fn from_raw(raw: RawConfig) -> Result<Self, String> {
        let mut users = BTreeMap::new();
        for (i, u) in raw.users.into_iter().enumerate() {
            if u.name.trim().is_empty() || u.name.len() > 64 {
                return Err(format!("users[{i}].name: must be 1–64 characters"));
            }
            if let Err(e) = argon2::PasswordHash::new(&u.password_hash) {
                return Err(format!(
                    "users[{i}].password_hash ({}): not an Argon2 PHC string: {e} (make one with `wheelchair-dashboard hash-password`)",
                    u.name
                ));
            }
            if users.contains_key(&u.name) {
                return Err(format!("users[{i}].name: {:?} appears twice", u.name));
            }
            users.insert(
                u.name.clone(),
                User {
                    name: u.name,
                    role: u.role,
                    password_hash: u.password_hash,
                },
            );
        }
        for (i, o) in raw.allowed_origins.iter().enumerate() {
            if !(o.starts_with("http://") || o.starts_with("https://")) || o.ends_with('/') {
                return Err(format!(
                    "allowed_origins[{i}]: {o:?} is not an origin like https://host:port"
                ));
            }
        }
        if raw.session_idle_s == 0 {
            return Err("session_idle_s: must be > 0".into());
        }
        if !(raw.request_timeout_s.is_finite() && raw.request_timeout_s > 0.0) {
            return Err("request_timeout_s: must be > 0".into());
        }
        Ok(Self {
            users,
            allowed_origins: raw.allowed_origins,
            secure_cookies: raw.secure_cookies,
            session_idle_s: raw.session_idle_s,
            audit_log: raw.audit_log,
            request_timeout_s: raw.request_timeout_s,
        })
    }
}

/// An Argon2id PHC hash of `password` with a fresh random salt.
pub fn hash_password(password: &str) -> anyhow::Result<String> {
    use argon2::password_hash::rand_core::OsRng;
    use argon2::password_hash::{PasswordHasher, SaltString};
    let salt = SaltString::generate(&mut OsRng);
    argon2::Argon2::default()
        .hash_password(password.as_bytes(), &salt)
        .map(|h| h.to_string())
        .map_err(|e| anyhow::anyhow!("cannot hash the password: {e}"))
}

/// Whether `password` matches the PHC `hash`.
pub fn verify_password(password: &str, hash: &str) -> bool {
    use argon2::password_hash::PasswordVerifier;
    match argon2::PasswordHash::new(hash) {
        Ok(parsed) => argon2::Argon2::default()
            .verify_password(password.as_bytes(), &parsed)
            .is_ok(),
        Err(_) => false,
    }
}

/// `n` random bytes from the operating system, as URL-safe base64 (tokens, demo passwords).
pub fn random_token(n: usize) -> String {
    use argon2::password_hash::rand_core::{OsRng, RngCore};
    use base64::Engine;
    let mut bytes = vec![0u8; n];
    OsRng.fill_bytes(&mut bytes);
    base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashes_verify_and_bad_configs_name_the_key() {
        let h = hash_password("s3cret").expect("hash");
        assert!(verify_password("s3cret", &h));
        assert!(!verify_password("s3creT", &h));
        let ok =
            format!("[[users]]\nname = \"ana\"\nrole = \"clinician\"\npassword_hash = \"{h}\"\n");
        let c = Config::parse(&ok).expect("valid");
        assert_eq!(c.users["ana"].role, Role::Clinician);
        let plain =
            "[[users]]\nname = \"ana\"\nrole = \"clinician\"\npassword_hash = \"hunter2\"\n";
        let e = Config::parse(plain).expect_err("plain password");
        assert!(e.contains("users[0].password_hash"), "{e}");
        let role = ok.replace("clinician", "admin");
        let e = Config::parse(&role).expect_err("bad role");
        assert!(e.contains("users[0].role"), "{e}");
        let e = Config::parse("colour = 1").expect_err("unknown key");
        assert!(e.contains("colour"), "{e}");
        let e = Config::parse("allowed_origins = [\"example.org\"]").expect_err("origin");
        assert!(e.contains("allowed_origins[0]"), "{e}");
    }
}
