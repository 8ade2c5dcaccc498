//! `config/dashboard.toml` (every key documented there): who may sign in, with which role, and
//! how the web side is protected. Two steps (STYLE 10): [`RawConfig`] as written, with
//! `deny_unknown_fields`, then [`Config`], whose users carry parsed Argon2 PHC hashes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use std::time::Duration;

use serde::Deserialize;

use crate::limits::LimitConfig;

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
    /// mark the session cookie `Secure` even on plain HTTP (HTTPS in front of the dashboard);
    /// always on when the dashboard serves HTTPS itself
    #[serde(default)]
    pub secure_cookies: bool,
    /// serve HTTPS with this certificate chain (PEM); with `tls_private_key`
    #[serde(default)]
    pub tls_certificate: Option<PathBuf>,
    /// the certificate's private key (PEM: PKCS#8, PKCS#1 or SEC1)
    #[serde(default)]
    pub tls_private_key: Option<PathBuf>,
    /// serve plain HTTP on an address other than loopback (behind a TLS proxy on the same
    /// host, or on a network nobody else can reach)
    #[serde(default)]
    pub allow_plain_http: bool,
    /// `Strict-Transport-Security: max-age` on HTTPS, s
    #[serde(default = "default_hsts")]
    pub hsts_max_age_s: u64,
    /// rotate the audit log before it grows past this, bytes
    #[serde(default = "default_audit_max")]
    pub audit_max_bytes: u64,
    /// rotated audit logs kept (`audit_log.1` … `.N`)
    #[serde(default = "default_audit_keep")]
    pub audit_keep: u32,
    /// failed sign-in limits
    #[serde(default)]
    pub sign_in: RawSignIn,
    /// sign out after this long without a request, s
    #[serde(default = "default_idle")]
    pub session_idle_s: u64,
    /// the audit log (JSON lines), relative to the working directory
    #[serde(default = "default_audit")]
    pub audit_log: PathBuf,
    /// how long to wait for an agent's reply to a request, s
    #[serde(default = "default_timeout")]
    pub request_timeout_s: f64,
    /// bytes asked per chunk of a recorded session's file (at most the agent's 262144)
    #[serde(default = "default_chunk")]
    pub session_chunk_bytes: u64,
}

/// `[sign_in]` as written (see `limits.rs`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSignIn {
    pub address_free_failures: u32,
    pub address_max_delay_s: f64,
    pub user_free_failures: u32,
    pub user_max_delay_s: f64,
    pub base_delay_s: f64,
    pub forget_after_s: f64,
}

impl Default for RawSignIn {
    fn default() -> Self {
        let d = LimitConfig::default();
        Self {
            address_free_failures: d.address_free_failures,
            address_max_delay_s: d.address_max_delay.as_secs_f64(),
            user_free_failures: d.user_free_failures,
            user_max_delay_s: d.user_max_delay.as_secs_f64(),
            base_delay_s: d.base_delay.as_secs_f64(),
            forget_after_s: d.forget_after.as_secs_f64(),
        }
    }
}

impl RawSignIn {
    fn validate(&self) -> Result<LimitConfig, String> {
        let seconds = |key: &str, v: f64, max: f64| -> Result<Duration, String> {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(Duration::from_secs_f64(v))
            } else {
                Err(format!(
                    "sign_in.{key}: must be > 0 and at most {max} s, got {}",
                    wheelchair_core::refusal::number(v)
                ))
            }
        };
        let day = 86_400.0;
        let c = LimitConfig {
            address_free_failures: self.address_free_failures,
            address_max_delay: seconds("address_max_delay_s", self.address_max_delay_s, day)?,
            user_free_failures: self.user_free_failures,
            user_max_delay: seconds("user_max_delay_s", self.user_max_delay_s, day)?,
            base_delay: seconds("base_delay_s", self.base_delay_s, day)?,
            forget_after: seconds("forget_after_s", self.forget_after_s, 30.0 * day)?,
        };
        if c.base_delay > c.address_max_delay || c.base_delay > c.user_max_delay {
            return Err("sign_in.base_delay_s: must not exceed the max delays".into());
        }
        Ok(c)
    }
}

fn default_idle() -> u64 {
    30 * 60
}
fn default_hsts() -> u64 {
    365 * 86_400
}
fn default_audit_max() -> u64 {
    10 << 20
}
fn default_audit_keep() -> u32 {
    10
}
fn default_audit() -> PathBuf {
    PathBuf::from("out/dashboard-audit.jsonl")
}
fn default_timeout() -> f64 {
    3.0
}
fn default_chunk() -> u64 {
    wheelchair_schemas::sessions::MAX_CHUNK_BYTES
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
    /// certificate chain and key files, when the dashboard serves HTTPS
    pub tls: Option<(PathBuf, PathBuf)>,
    pub allow_plain_http: bool,
    pub hsts_max_age_s: u64,
    pub session_idle_s: u64,
    pub audit_log: PathBuf,
    pub audit_max_bytes: u64,
    pub audit_keep: u32,
    pub sign_in: LimitConfig,
    pub request_timeout_s: f64,
    pub session_chunk_bytes: u64,
}

impl Config {
    /// Reads and validates `file`; errors name the file and the key.
    pub fn load(file: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", file.display()))?;
        Self::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| wheelchair_core::refusal::shorten(&e.to_string()))?;
        let raw: RawConfig = serde_path_to_error::deserialize(table).map_err(|e| {
            wheelchair_core::refusal::shorten(&format!(
                "`{}`: {}",
                e.path(),
                e.inner().to_string().trim_end()
            ))
        })?;
        Self::from_raw(raw).map_err(|e| wheelchair_core::refusal::shorten(&e))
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
        if raw.session_idle_s == 0 || raw.session_idle_s > 7 * 86_400 {
            return Err("session_idle_s: must be > 0 and at most 604800 (a week)".into());
        }
        let tls = match (raw.tls_certificate, raw.tls_private_key) {
            (Some(c), Some(k)) => Some((c, k)),
            (None, None) => None,
            (Some(_), None) => return Err("tls_private_key: needed with tls_certificate".into()),
            (None, Some(_)) => return Err("tls_certificate: needed with tls_private_key".into()),
        };
        if raw.audit_max_bytes < 4096 {
            return Err("audit_max_bytes: must be at least 4096".into());
        }
        let sign_in = raw.sign_in.validate()?;
        if !(raw.request_timeout_s.is_finite() && raw.request_timeout_s > 0.0) {
            return Err("request_timeout_s: must be > 0".into());
        }
        let max_chunk = wheelchair_schemas::sessions::MAX_CHUNK_BYTES;
        if !(1..=max_chunk).contains(&raw.session_chunk_bytes) {
            return Err(format!(
                "session_chunk_bytes: must be 1 to {max_chunk}, got {}",
                raw.session_chunk_bytes
            ));
        }
        Ok(Self {
            users,
            allowed_origins: raw.allowed_origins,
            secure_cookies: raw.secure_cookies,
            tls,
            allow_plain_http: raw.allow_plain_http,
            hsts_max_age_s: raw.hsts_max_age_s,
            session_idle_s: raw.session_idle_s,
            audit_log: raw.audit_log,
            audit_max_bytes: raw.audit_max_bytes,
            audit_keep: raw.audit_keep,
            sign_in,
            request_timeout_s: raw.request_timeout_s,
            session_chunk_bytes: raw.session_chunk_bytes,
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
        assert_eq!(c.session_chunk_bytes, 262_144);
        for bad in ["session_chunk_bytes = 0", "session_chunk_bytes = 262145"] {
            let e = Config::parse(bad).expect_err(bad);
            assert!(e.contains("session_chunk_bytes"), "{e}");
        }
        let small = Config::parse("session_chunk_bytes = 4096").expect("small chunks");
        assert_eq!(small.session_chunk_bytes, 4096);
    }
}
