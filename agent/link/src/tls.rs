//! Certificates for the clinic's TLS links (`deploy/README.md`): a pilot certificate authority
//! and per-host certificates made with rcgen (`wheelchair certs`), and the expiry of the
//! certificates a Zenoh configuration uses, for `health` and for warnings at start.
//!
//! Every host's certificate carries its Zenoh user name as its common name (`chair-1`,
//! `dashboard`, `router`): `deploy/router.json5` binds each ACL subject to the pair (user name,
//! certificate common name), so a chair's password is useless with another host's certificate.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose,
};
use serde::Serialize;
use time::OffsetDateTime;

/// The CA's files in a certificate folder.
pub const CA_CERT: &str = "ca.pem";
pub const CA_KEY: &str = "ca-key.pem";

/// Days before expiry from which a certificate is reported as `expiring`.
pub const EXPIRY_WARNING_DAYS: f64 = 30.0;

/// A certificate authority that can sign host certificates.
#[derive(Debug)]
pub struct Authority {
    /// PEM of the CA certificate
    pub cert_pem: String,
    issuer: Issuer<'static, KeyPair>,
}

/// A host's certificate and private key (PEM).
#[derive(Debug, Clone)]
pub struct HostCertificate {
    pub cert_pem: String,
    pub key_pem: String,
}

/// A validity period.
#[derive(Debug, Clone, Copy)]
pub struct Validity {
    pub not_before: OffsetDateTime,
    pub not_after: OffsetDateTime,
}

impl Validity {
    /// From now (less a minute of clock skew) for `days` days.
    pub fn days_from_now(days: u32) -> Self {
        let now = OffsetDateTime::now_utc();
        Self {
            not_before: now - time::Duration::minutes(1),
            not_after: now + time::Duration::days(i64::from(days)),
        }
    }
}

impl Authority {
    /// A new self-signed CA named `name`.
    pub fn create(name: &str, validity: Validity) -> Result<Self> {
        let key = KeyPair::generate().context("cannot generate the CA's key")?;
        let mut params = CertificateParams::default();
        params.distinguished_name = distinguished_name(name);
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![
            KeyUsagePurpose::KeyCertSign,
            KeyUsagePurpose::CrlSign,
            KeyUsagePurpose::DigitalSignature,
        ];
        params.not_before = validity.not_before;
        params.not_after = validity.not_after;
        let cert = params
            .self_signed(&key)
            .context("cannot sign the CA's certificate")?;
        Ok(Self {
            cert_pem: cert.pem(),
            issuer: Issuer::new(params, key),
        })
    }

    /// The CA of a certificate folder (`ca.pem`, `ca-key.pem`).
    pub fn load(dir: &Path) -> Result<Self> {
        let cert_file = dir.join(CA_CERT);
        let key_file = dir.join(CA_KEY);
        let cert_pem = std::fs::read_to_string(&cert_file)
            .with_context(|| format!("{}: cannot read", cert_file.display()))?;
        let key_pem = std::fs::read_to_string(&key_file)
            .with_context(|| format!("{}: cannot read", key_file.display()))?;
        let key = KeyPair::from_pem(&key_pem)
            .map_err(|e| anyhow!("{}: not a private key: {e}", key_file.display()))?;
        let issuer = Issuer::from_ca_cert_pem(&cert_pem, key)
            .map_err(|e| anyhow!("{}: not a CA certificate: {e}", cert_file.display()))?;
        Ok(Self { cert_pem, issuer })
    }

    /// The private key of the CA, PEM (keep it off the hosts).
    pub fn key_pem(&self) -> String {
        self.issuer.key().serialize_pem()
    }

    /// A certificate for the host `name` (its common name, and its Zenoh user name), valid for
    /// `names` (DNS names or IP addresses; `name` itself is always one), for TLS servers and
    /// clients alike.
    pub fn issue(
        &self,
        name: &str,
        names: &[String],
        validity: Validity,
    ) -> Result<HostCertificate> {
        let mut sans = vec![name.to_string()];
        sans.extend(names.iter().filter(|n| n.as_str() != name).cloned());
        let mut params = CertificateParams::new(sans)
            .map_err(|e| anyhow!("{name}: not a valid host name or address: {e}"))?;
        params.distinguished_name = distinguished_name(name);
        params.is_ca = IsCa::ExplicitNoCa;
        params.key_usages = vec![
            KeyUsagePurpose::DigitalSignature,
            KeyUsagePurpose::KeyEncipherment,
        ];
        params.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        params.use_authority_key_identifier_extension = true;
        params.not_before = validity.not_before;
        params.not_after = validity.not_after;
        let key = KeyPair::generate().context("cannot generate a key")?;
        let cert = params
            .signed_by(&key, &self.issuer)
            .with_context(|| format!("cannot sign {name}'s certificate"))?;
        Ok(HostCertificate {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}

fn distinguished_name(common_name: &str) -> DistinguishedName {
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, common_name);
    dn
}

/// Writes `text` to `path`, readable by its owner only when `private`.
pub fn write_pem(path: &Path, text: &str, private: bool) -> Result<()> {
    use std::io::Write;
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.mode(if private { 0o600 } else { 0o644 });
    }
    let mut file = options
        .open(path)
        .with_context(|| format!("{}: cannot create", path.display()))?;
    file.write_all(text.as_bytes())
        .and_then(|()| file.sync_all())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// What `wheelchair certs` made.
#[derive(Debug, Clone)]
pub struct Made {
    pub ca_created: bool,
    pub files: Vec<PathBuf>,
}

/// `wheelchair certs`: the CA of `dir` (created when `ca.pem` is absent) and one certificate
/// per `host` (`NAME` or `NAME=SAN,SAN,…`), `NAME.pem` and `NAME-key.pem`.
pub fn make_certificates(dir: &Path, ca_name: &str, hosts: &[String], days: u32) -> Result<Made> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let mut files = Vec::new();
    let ca_created = !dir.join(CA_CERT).exists();
    let ca = if ca_created {
        let ca = Authority::create(ca_name, Validity::days_from_now(days.saturating_mul(5)))?;
        write_pem(&dir.join(CA_CERT), &ca.cert_pem, false)?;
        write_pem(&dir.join(CA_KEY), &ca.key_pem(), true)?;
        files.push(dir.join(CA_CERT));
        files.push(dir.join(CA_KEY));
        ca
    } else {
        Authority::load(dir)?
    };
    for host in hosts {
        let (name, sans) = match host.split_once('=') {
            Some((name, sans)) => (
                name,
                sans.split(',')
                    .filter(|s| !s.is_empty())
                    .map(str::to_string)
                    .collect(),
            ),
            None => (host.as_str(), Vec::new()),
        };
        let valid_name = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '.' || c == '_');
        if !valid_name {
            return Err(anyhow!(
                "host {:?}: a name is 1–64 letters, digits, '-', '.' or '_'",
                excerpt(name, 40)
            ));
        }
        let cert = ca.issue(name, &sans, Validity::days_from_now(days))?;
        let cert_file = dir.join(format!("{name}.pem"));
        let key_file = dir.join(format!("{name}-key.pem"));
        write_pem(&cert_file, &cert.cert_pem, false)?;
        write_pem(&key_file, &cert.key_pem, true)?;
        files.push(cert_file);
        files.push(key_file);
    }
    Ok(Made { ca_created, files })
}

/// At most `max` characters of `text`, with `…` when cut: what a refusal quotes.
pub fn excerpt(text: &str, max: usize) -> String {
    let mut out: String = text.chars().take(max).collect();
    if text.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

/// One certificate's expiry, as `health` reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Expiry {
    /// the file it was read from
    pub file: String,
    /// its subject's common name
    pub subject: String,
    /// end of validity, Unix time, s
    pub not_after_unix: i64,
}

impl Expiry {
    /// Days left at `now_unix` (negative once expired).
    pub fn days_left(&self, now_unix: i64) -> f64 {
        (self.not_after_unix - now_unix) as f64 / 86_400.0
    }

    /// `ok`, `expiring` (under [`EXPIRY_WARNING_DAYS`]) or `expired`.
    pub fn status(&self, now_unix: i64) -> &'static str {
        let left = self.days_left(now_unix);
        if left <= 0.0 {
            "expired"
        } else if left < EXPIRY_WARNING_DAYS {
            "expiring"
        } else {
            "ok"
        }
    }
}

/// The expiry of every certificate in a PEM file (the first of a chain comes first).
pub fn read_expiry(file: &Path) -> Result<Vec<Expiry>> {
    use rustls_pki_types::CertificateDer;
    use rustls_pki_types::pem::PemObject;
    let bytes = std::fs::read(file).with_context(|| format!("{}: cannot read", file.display()))?;
    let mut out = Vec::new();
    for der in CertificateDer::pem_slice_iter(&bytes) {
        let der = der.map_err(|e| anyhow!("{}: not a PEM certificate: {e}", file.display()))?;
        let (_, cert) = x509_parser::parse_x509_certificate(&der)
            .map_err(|e| anyhow!("{}: not an X.509 certificate: {e}", file.display()))?;
        let subject = cert
            .subject()
            .iter_common_name()
            .next()
            .and_then(|cn| cn.as_str().ok())
            .unwrap_or("")
            .to_string();
        out.push(Expiry {
            file: file.display().to_string(),
            subject,
            not_after_unix: cert.validity().not_after.timestamp(),
        });
    }
    if out.is_empty() {
        return Err(anyhow!("{}: holds no certificate", file.display()));
    }
    Ok(out)
}

/// The certificate files a Zenoh configuration uses (`transport/link/tls/…`: the CA, the
/// listening and the connecting certificate), each once.
pub fn zenoh_certificate_files(config: &zenoh::Config) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = Vec::new();
    for key in [
        "transport/link/tls/root_ca_certificate",
        "transport/link/tls/listen_certificate",
        "transport/link/tls/connect_certificate",
    ] {
        let Ok(json) = config.get_json(key) else {
            continue;
        };
        if let Ok(serde_json::Value::String(path)) = serde_json::from_str(&json) {
            let path = PathBuf::from(path);
            if !files.contains(&path) {
                files.push(path);
            }
        }
    }
    files
}

/// The expiry of the certificates of `files`; an unreadable file is an error naming it.
pub fn expiries(files: &[PathBuf]) -> Result<Vec<Expiry>> {
    let mut out = Vec::new();
    for f in files {
        out.extend(read_expiry(f)?);
    }
    Ok(out)
}

/// Now, Unix time, s.
pub fn now_unix() -> i64 {
    OffsetDateTime::now_utc().unix_timestamp()
}

/// A warning line for each certificate that is expiring or expired at `now_unix`.
pub fn warnings(expiries: &[Expiry], now_unix: i64) -> Vec<String> {
    expiries
        .iter()
        .filter(|e| e.status(now_unix) != "ok")
        .map(|e| {
            let left = e.days_left(now_unix);
            if left <= 0.0 {
                format!(
                    "certificate {} ({}) expired {:.1} days ago: its links will be refused",
                    e.file, e.subject, -left
                )
            } else {
                format!(
                    "certificate {} ({}) expires in {:.1} days: renew it (`wheelchair certs`)",
                    e.file, e.subject, left
                )
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issued_certificates_name_their_host_and_report_their_expiry() {
        let dir = tempfile::tempdir().expect("tempdir");
        let made = make_certificates(
            dir.path(),
            "Test CA",
            &["router=localhost,127.0.0.1".into(), "chair-1".into()],
            10,
        )
        .expect("certificates");
        assert!(made.ca_created);
        assert_eq!(made.files.len(), 6);
        let e = read_expiry(&dir.path().join("router.pem")).expect("expiry");
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].subject, "router");
        let now = now_unix();
        let left = e[0].days_left(now);
        assert!((9.9..=10.0).contains(&left), "{left}");
        assert_eq!(e[0].status(now), "expiring");
        assert_eq!(e[0].status(now + 11 * 86_400), "expired");
        assert_eq!(e[0].status(now - 30 * 86_400), "ok");
        assert_eq!(warnings(&e, now).len(), 1);
        // a second run reuses the CA
        let again =
            make_certificates(dir.path(), "Test CA", &["chair-2".into()], 10).expect("second run");
        assert!(!again.ca_created);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(dir.path().join("chair-2-key.pem"))
                .expect("key")
                .permissions()
                .mode();
            assert_eq!(mode & 0o077, 0, "a private key is readable by others");
        }
        let bad = make_certificates(dir.path(), "Test CA", &["../etc".into()], 10);
        assert!(bad.is_err());
    }
}
