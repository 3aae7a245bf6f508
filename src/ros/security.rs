//! SROS2: which enclave the node runs in, read from the environment as rcl reads it
//! (rcl `security.c`, ROS 2 design "ROS 2 DDS-Security integration"), and whether its
//! files are there. The DDS participant then loads them with RustDDS's built-in plugins
//! (PKI-DH, Permissions 1.0, AES-GCM-GMAC; `node::open_node`, cargo feature `security`).
//!
//! - `ROS_SECURITY_ENABLE=true` (exactly) turns it on.
//! - The enclave: `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--ros-args --enclave E`, else `/`.
//! - Its directory: `<ROS_SECURITY_KEYSTORE>/enclaves/<enclave>`, as sros2 lays it out.
//! - `ROS_SECURITY_STRATEGY=Enforce`: anything missing or broken refuses to start, naming
//!   the file and why. Anything else (rcl's default, Permissive): a warning, and the node
//!   runs unsecured.
//!
//! Decisions and the interop findings: `docs/security.md`.

use std::path::{Path, PathBuf};

/// The files of an enclave, by sros2's names (DDS Security 1.1 sec. 9.3 and 9.4).
pub const ENCLAVE_FILES: [(&str, FileKind); 6] = [
    ("identity_ca.cert.pem", FileKind::Certificate),
    ("cert.pem", FileKind::Certificate),
    ("key.pem", FileKind::PrivateKey),
    ("permissions_ca.cert.pem", FileKind::Certificate),
    ("governance.p7s", FileKind::Signed),
    ("permissions.p7s", FileKind::Signed),
];

/// What an enclave file must look like (checked by its PEM or S/MIME framing; the
/// cryptographic checks are the plugins').
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    Certificate,
    PrivateKey,
    Signed,
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SecurityError {
    #[error("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    #[error("enclave '{enclave}': no directory {dir}")]
    NoEnclave { enclave: String, dir: PathBuf },
    #[error("enclave '{enclave}': {file}: {reason}")]
    BadFile {
        enclave: String,
        file: PathBuf,
        reason: String,
    },
    #[error("enclave name '{0}' is not an absolute ROS namespace (e.g. /trifuse)")]
    BadName(String),
    #[error("ROS_SECURITY_ENABLE=true, but this trifuse was built without DDS Security (cargo feature `security`)")]
    NotBuilt,
    #[error("ROS_SECURITY_ENABLE=true, but DDS Security does not apply to the Zenoh transport (secure its links with TLS: README \"Over Zenoh\")")]
    Zenoh,
}

/// rcl's strategy when the enclave cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    Enforce,
    Permissive,
}

/// The security variables of the environment.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SecurityEnv {
    pub enable: bool,
    pub keystore: Option<PathBuf>,
    pub enclave_override: Option<String>,
    pub enforce: bool,
}

impl SecurityEnv {
    /// From `get` (the process environment in `from_env`).
    pub fn from_vars(get: impl Fn(&str) -> Option<String>) -> Self {
        let set = |k: &str| get(k).filter(|v| !v.is_empty());
        SecurityEnv {
            enable: get("ROS_SECURITY_ENABLE").as_deref() == Some("true"),
            keystore: set("ROS_SECURITY_KEYSTORE").map(PathBuf::from),
            enclave_override: set("ROS_SECURITY_ENCLAVE_OVERRIDE"),
            enforce: get("ROS_SECURITY_STRATEGY").as_deref() == Some("Enforce"),
        }
    }

    pub fn from_env() -> Self {
        Self::from_vars(|k| std::env::var(k).ok())
    }
}

/// The enclave the node runs in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Enclave {
    /// Its name, e.g. `/trifuse`.
    pub name: String,
    pub dir: PathBuf,
    pub strategy: Strategy,
    /// What the governance protects (read from its signed text).
    pub governance: Governance,
}

/// The node's security state, for the participant and `/diagnostics`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Security {
    /// `ROS_SECURITY_ENABLE` is not `true`.
    #[default]
    Off,
    On(Enclave),
    /// Permissive, and the enclave could not be used: unsecured, and why.
    Fallback(String),
}

impl Security {
    /// The state for the environment `env`, the `--enclave` argument and whether DDS
    /// Security is built in and applies (`Err(NotBuilt | Zenoh)` otherwise).
    pub fn resolve(
        env: &SecurityEnv,
        enclave_arg: Option<&str>,
        usable: Result<(), SecurityError>,
    ) -> Result<Security, SecurityError> {
        if !env.enable {
            return Ok(Security::Off);
        }
        let strategy = if env.enforce {
            Strategy::Enforce
        } else {
            Strategy::Permissive
        };
        let name = env
            .enclave_override
            .as_deref()
            .or(enclave_arg)
            .unwrap_or("/")
            .to_string();
        let found = usable.and_then(|()| {
            let keystore = env.keystore.as_deref().ok_or(SecurityError::NoKeystore)?;
            let dir = enclave_dir(keystore, &name)?;
            check_enclave(&name, &dir)?;
            let governance = Governance::read(&dir.join("governance.p7s"));
            Ok(Enclave {
                name: name.clone(),
                dir,
                strategy,
                governance,
            })
        });
        match (found, strategy) {
            (Ok(e), _) => Ok(Security::On(e)),
            (Err(e), Strategy::Enforce) => Err(e),
            (Err(e), Strategy::Permissive) => Ok(Security::Fallback(e.to_string())),
        }
    }

    /// A line for the log at start-up (none when off).
    pub fn log_line(&self) -> Option<(bool, String)> {
        match self {
            Security::Off => None,
            Security::On(e) => Some((
                false,
                format!(
                    "security: enclave {} ({}, {:?}); {}",
                    e.name,
                    e.dir.display(),
                    e.strategy,
                    e.governance.summary()
                ),
            )),
            Security::Fallback(why) => Some((
                true,
                format!("security: Permissive, running UNSECURED: {why}"),
            )),
        }
    }
}

impl Security {
    /// The "trifuse: security" status of `/diagnostics`: OK when secured or off by
    /// choice, WARN when Permissive fell back to unsecured.
    pub fn diagnostic(&self) -> crate::iface::msgs::DiagnosticStatus {
        use crate::iface::msgs::{DiagnosticStatus, KeyValue};
        let kv = |k: &str, v: String| KeyValue {
            key: k.into(),
            value: v,
        };
        let (level, message, values) = match self {
            Security::Off => (
                0u8,
                "off (ROS_SECURITY_ENABLE is not true)".to_string(),
                vec![kv("enabled", "false".into())],
            ),
            Security::On(e) => (
                0,
                format!("secured: enclave {}", e.name),
                vec![
                    kv("enabled", "true".into()),
                    kv("enclave", e.name.clone()),
                    kv("directory", e.dir.display().to_string()),
                    kv("strategy", format!("{:?}", e.strategy)),
                    kv("rtps_protection_kind", e.governance.rtps.clone()),
                    kv("discovery_protection_kind", e.governance.discovery.clone()),
                    kv("metadata_protection_kind", e.governance.metadata.clone()),
                    kv("data_protection_kind", e.governance.data.clone()),
                ],
            ),
            Security::Fallback(why) => (
                1,
                format!("UNSECURED (Permissive): {why}"),
                vec![
                    kv("enabled", "false".into()),
                    kv("strategy", "Permissive".into()),
                ],
            ),
        };
        DiagnosticStatus {
            level,
            name: "trifuse: security".into(),
            message,
            hardware_id: String::new(),
            values,
        }
    }
}

/// `<keystore>/enclaves/<name>`; the name is an absolute ROS namespace.
pub fn enclave_dir(keystore: &Path, name: &str) -> Result<PathBuf, SecurityError> {
    let rel = name
        .strip_prefix('/')
        .ok_or_else(|| SecurityError::BadName(name.into()))?;
    let ok = rel.is_empty()
        || rel.split('/').all(|p| {
            !p.is_empty()
                && !p.starts_with(|c: char| c.is_ascii_digit())
                && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        });
    if !ok {
        return Err(SecurityError::BadName(name.into()));
    }
    let mut d = keystore.join("enclaves");
    if !rel.is_empty() {
        d.push(rel);
    }
    Ok(d)
}

/// Every file of the enclave is there, readable and framed as its kind says.
pub fn check_enclave(name: &str, dir: &Path) -> Result<(), SecurityError> {
    if !dir.is_dir() {
        return Err(SecurityError::NoEnclave {
            enclave: name.into(),
            dir: dir.into(),
        });
    }
    for (file, kind) in ENCLAVE_FILES {
        let path = dir.join(file);
        let bad = |reason: String| SecurityError::BadFile {
            enclave: name.into(),
            file: path.clone(),
            reason,
        };
        let text = std::fs::read(&path).map_err(|e| bad(e.to_string()))?;
        let text = String::from_utf8_lossy(&text);
        let (ok, want) = match kind {
            FileKind::Certificate => (
                text.contains("-----BEGIN CERTIFICATE-----"),
                "a PEM certificate",
            ),
            FileKind::PrivateKey => (
                text.contains("-----BEGIN") && text.contains("PRIVATE KEY-----"),
                "a PEM private key",
            ),
            FileKind::Signed => (
                text.contains("pkcs7-signature") && text.contains("<dds"),
                "an S/MIME signed XML document (openssl smime -sign -text)",
            ),
        };
        if !ok {
            return Err(bad(format!("not {want}")));
        }
    }
    Ok(())
}

/// The protection kinds of the governance's first domain rule and topic rule (NONE,
/// SIGN, ENCRYPT, ...), as written in the signed document.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Governance {
    pub allow_unauthenticated: String,
    pub rtps: String,
    pub discovery: String,
    pub metadata: String,
    pub data: String,
}

impl Governance {
    fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        Self::parse(&text)
    }

    pub fn parse(text: &str) -> Self {
        let tag = |t: &str| -> String {
            let open = format!("<{t}>");
            text.split_once(&open)
                .and_then(|(_, rest)| rest.split_once(&format!("</{t}>")))
                .map(|(v, _)| v.trim().to_string())
                .unwrap_or_else(|| "?".into())
        };
        Governance {
            allow_unauthenticated: tag("allow_unauthenticated_participants"),
            rtps: tag("rtps_protection_kind"),
            discovery: tag("discovery_protection_kind"),
            metadata: tag("metadata_protection_kind"),
            data: tag("data_protection_kind"),
        }
    }

    pub fn summary(&self) -> String {
        format!(
            "governance: rtps {}, discovery {}, submessages {}, payloads {}, unauthenticated participants allowed: {}",
            self.rtps, self.discovery, self.metadata, self.data, self.allow_unauthenticated
        )
    }

    /// A payload protection that RustDDS 0.15.1 cannot read from some peers: an encrypted
    /// payload whose length is not a multiple of 4 (docs/security.md).
    pub fn payload_warning(&self) -> Option<String> {
        (self.data != "NONE" && self.data != "?").then(|| {
            format!(
                "security: the governance protects payloads ({}); requests from Fast DDS peers whose \
                 payload is not a multiple of 4 bytes cannot be decoded by RustDDS 0.15.1. \
                 `trifuse security create-keystore` writes data_protection_kind NONE with \
                 metadata_protection_kind ENCRYPT, which encrypts the whole submessage \
                 (docs/security.md)",
                self.data
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> SecurityEnv {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        SecurityEnv::from_vars(|k| pairs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    const SIGNED: &str = "MIME-Version: 1.0\nContent-Type: multipart/signed; protocol=\"application/x-pkcs7-signature\"\n\n<dds><domain_rule><rtps_protection_kind>SIGN</rtps_protection_kind>\n<metadata_protection_kind>ENCRYPT</metadata_protection_kind><data_protection_kind>NONE</data_protection_kind></domain_rule></dds>\n";

    fn enclave(dir: &Path) {
        std::fs::create_dir_all(dir).unwrap();
        for (f, kind) in ENCLAVE_FILES {
            let text = match kind {
                FileKind::Certificate => {
                    "-----BEGIN CERTIFICATE-----\nMII\n-----END CERTIFICATE-----\n"
                }
                FileKind::PrivateKey => {
                    "-----BEGIN PRIVATE KEY-----\nMIG\n-----END PRIVATE KEY-----\n"
                }
                FileKind::Signed => SIGNED,
            };
            std::fs::write(dir.join(f), text).unwrap();
        }
    }

    #[test]
    fn only_true_enables_and_only_enforce_enforces() {
        assert!(!env(&[("ROS_SECURITY_ENABLE", "1")]).enable);
        assert!(!env(&[("ROS_SECURITY_ENABLE", "True")]).enable);
        let e = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "enforce"),
        ]);
        assert!(e.enable && !e.enforce, "rcl compares 'Enforce' exactly");
        assert_eq!(
            Security::resolve(&env(&[]), Some("/x"), Ok(())),
            Ok(Security::Off)
        );
    }

    #[test]
    fn the_override_beats_the_argument_and_the_directory_is_sros2s() {
        let ks = std::env::temp_dir().join(format!("trifuse-sec-{}", std::process::id()));
        enclave(&ks.join("enclaves/robot/imu"));
        let base = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_KEYSTORE", ks.to_str().unwrap()),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ];
        let Security::On(e) = Security::resolve(&env(&base), Some("/robot/imu"), Ok(())).unwrap()
        else {
            panic!("not on")
        };
        assert_eq!(e.dir, ks.join("enclaves/robot/imu"));
        assert_eq!(e.governance.metadata, "ENCRYPT");
        assert_eq!(e.governance.data, "NONE");
        assert!(e.governance.payload_warning().is_none());
        let mut over = base.to_vec();
        over.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "/other"));
        let err = Security::resolve(&env(&over), Some("/robot/imu"), Ok(())).unwrap_err();
        assert!(matches!(&err, SecurityError::NoEnclave { enclave, .. } if enclave == "/other"));
        // Enforce names the broken file; Permissive runs unsecured and says why.
        std::fs::write(ks.join("enclaves/robot/imu/key.pem"), "garbage").unwrap();
        let err = Security::resolve(&env(&base), Some("/robot/imu"), Ok(())).unwrap_err();
        assert!(err.to_string().contains("key.pem") && err.to_string().contains("private key"));
        let permissive = env(&base[..2]);
        let Security::Fallback(why) =
            Security::resolve(&permissive, Some("/robot/imu"), Ok(())).unwrap()
        else {
            panic!("no fallback")
        };
        assert!(why.contains("key.pem"));
        let _ = std::fs::remove_dir_all(&ks);
    }

    #[test]
    fn not_built_or_zenoh_follows_the_strategy() {
        let e = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ]);
        assert_eq!(
            Security::resolve(&e, None, Err(SecurityError::NotBuilt)),
            Err(SecurityError::NotBuilt)
        );
        let e = env(&[("ROS_SECURITY_ENABLE", "true")]);
        assert!(matches!(
            Security::resolve(&e, None, Err(SecurityError::Zenoh)),
            Ok(Security::Fallback(_))
        ));
        assert_eq!(
            Security::resolve(&e, None, Ok(())),
            Ok(Security::Fallback(SecurityError::NoKeystore.to_string()))
        );
    }

    #[test]
    fn diagnostics_say_secured_off_or_unsecured() {
        let on = Security::On(Enclave {
            name: "/trifuse".into(),
            dir: "/ks/enclaves/trifuse".into(),
            strategy: Strategy::Enforce,
            governance: Governance::parse(SIGNED),
        });
        let d = on.diagnostic();
        assert_eq!((d.level, d.name.as_str()), (0, "trifuse: security"));
        assert!(d.message.contains("/trifuse"));
        let kv = |d: &crate::iface::msgs::DiagnosticStatus, k: &str| {
            d.values
                .iter()
                .find(|v| v.key == k)
                .map(|v| v.value.clone())
        };
        assert_eq!(kv(&d, "data_protection_kind").as_deref(), Some("NONE"));
        assert_eq!(kv(&d, "strategy").as_deref(), Some("Enforce"));
        assert_eq!(Security::Off.diagnostic().level, 0);
        let f = Security::Fallback("no keystore".into()).diagnostic();
        assert!(
            f.level == 1 && f.message.contains("UNSECURED") && f.message.contains("no keystore")
        );
        assert!(Security::Off.log_line().is_none());
        assert!(
            Security::Fallback("x".into()).log_line().unwrap().0,
            "a warning"
        );
    }

    #[test]
    fn enclave_names_are_namespaces() {
        let k = Path::new("/ks");
        assert_eq!(enclave_dir(k, "/").unwrap(), Path::new("/ks/enclaves"));
        assert_eq!(
            enclave_dir(k, "/a/b_2").unwrap(),
            Path::new("/ks/enclaves/a/b_2")
        );
        for bad in ["trifuse", "/a/../b", "/a//b", "/2a", "/a b"] {
            assert!(enclave_dir(k, bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn governance_payload_protection_is_flagged() {
        let g = Governance::parse(&SIGNED.replace(">NONE<", ">ENCRYPT<"));
        assert!(g.payload_warning().unwrap().contains("multiple of 4"));
        assert!(g.summary().contains("payloads ENCRYPT"));
    }
}
