//! An SROS2 keystore without ROS: `trifuse security create-keystore | create-enclave |
//! create-permission`, with sros2's layout and file formats (sros2 `keystore/`), made
//! with OpenSSL (the `openssl` crate, which RustDDS's security plugins link already):
//!
//! ```text
//! DIR/public/ca.cert.pem             self-signed CA, EC prime256v1, CN=sros2CA, 10 years
//! DIR/public/{identity,permissions}_ca.cert.pem -> ca.cert.pem
//! DIR/private/ca.key.pem             PKCS#8, unencrypted (as sros2 writes it)
//! DIR/private/{identity,permissions}_ca.key.pem -> ca.key.pem
//! DIR/enclaves/governance.xml, governance.p7s
//! DIR/enclaves/<enclave>/cert.pem, key.pem   CN=<enclave>, signed by the identity CA
//! DIR/enclaves/<enclave>/permissions.xml, permissions.p7s
//! DIR/enclaves/<enclave>/{identity_ca.cert.pem,permissions_ca.cert.pem,governance.p7s} -> links
//! ```
//!
//! Signed documents are S/MIME, clear-signed as text (PKCS#7 detached, SHA-256), what
//! `openssl smime -sign -text` and sros2 write. The governance differs from sros2's in
//! one element, for a RustDDS limit (docs/security.md): `data_protection_kind` NONE
//! with `metadata_protection_kind` ENCRYPT, which encrypts each whole submessage,
//! payload included.

use std::path::{Path, PathBuf};

use openssl::asn1::Asn1Time;
use openssl::bn::{BigNum, MsbOption};
use openssl::ec::{EcGroup, EcKey};
use openssl::hash::MessageDigest;
use openssl::nid::Nid;
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::{PKey, Private};
use openssl::stack::Stack;
use openssl::x509::extension::BasicConstraints;
use openssl::x509::{X509NameBuilder, X509};

use super::policy::{self, PolicyError};
use super::security::{enclave_dir, SecurityError};

/// How long certificates and permissions are valid, as sros2 makes them.
const VALID_DAYS: u32 = 3650;
const CA_COMMON_NAME: &str = "sros2CA";

#[derive(Debug, thiserror::Error)]
pub enum KeystoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("OpenSSL: {0}")]
    Ssl(#[from] openssl::error::ErrorStack),
    #[error("{0} is not a keystore (run `trifuse security create-keystore` first)")]
    NotAKeystore(PathBuf),
    #[error("{0} already holds a keystore")]
    Exists(PathBuf),
    #[error("enclave '{0}' does not exist (run `trifuse security create-enclave` first)")]
    NoEnclave(String),
    #[error(transparent)]
    Name(#[from] SecurityError),
    #[error(transparent)]
    Policy(#[from] PolicyError),
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T, KeystoreError> {
    r.map_err(|source| KeystoreError::Io {
        path: path.into(),
        source,
    })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), KeystoreError> {
    io(path, std::fs::write(path, bytes))
}

fn read(path: &Path) -> Result<Vec<u8>, KeystoreError> {
    io(path, std::fs::read(path))
}

/// A relative symbolic link `dst` -> `target`, replaced if it exists.
fn link(target: &Path, dst: &Path) -> Result<(), KeystoreError> {
    if dst.symlink_metadata().is_ok() {
        io(dst, std::fs::remove_file(dst))?;
    }
    io(dst, std::os::unix::fs::symlink(target, dst))
}

fn new_key() -> Result<PKey<Private>, KeystoreError> {
    // DDS Security 1.1 sec. 9.3.1: prime256v1.
    let group = EcGroup::from_curve_name(Nid::X9_62_PRIME256V1)?;
    Ok(PKey::from_ec_key(EcKey::generate(&group)?)?)
}

/// Now and now + VALID_DAYS, in seconds since the epoch.
fn validity() -> (i64, i64) {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    (now, now + i64::from(VALID_DAYS) * 86_400)
}

/// `YYYY-MM-DDTHH:MM:SS+00:00` of a Unix time (the civil-from-days algorithm of
/// H. Hinnant, "chrono-Compatible Low-Level Date Algorithms").
pub fn iso8601(t: i64) -> String {
    let (days, secs) = (t.div_euclid(86_400), t.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}+00:00",
        secs / 3600,
        secs % 3600 / 60,
        secs % 60
    )
}

/// A certificate for `cn` with `key`, signed by `issuer` (self-signed without one).
fn certificate(
    cn: &str,
    key: &PKey<Private>,
    issuer: Option<(&X509, &PKey<Private>)>,
    (from, to): (i64, i64),
) -> Result<X509, KeystoreError> {
    let mut name = X509NameBuilder::new()?;
    name.append_entry_by_nid(Nid::COMMONNAME, cn)?;
    let name = name.build();
    let mut b = X509::builder()?;
    b.set_version(2)?;
    let mut serial = BigNum::new()?;
    serial.rand(159, MsbOption::MAYBE_ZERO, false)?;
    let serial = serial.to_asn1_integer()?;
    b.set_serial_number(&serial)?;
    b.set_subject_name(&name)?;
    b.set_issuer_name(issuer.map_or(&*name, |(c, _)| c.subject_name()))?;
    let (from, to) = (Asn1Time::from_unix(from)?, Asn1Time::from_unix(to)?);
    b.set_not_before(&from)?;
    b.set_not_after(&to)?;
    b.set_pubkey(key)?;
    // sros2: CA with path length 1 (critical), else not a CA.
    let bc = if issuer.is_none() {
        BasicConstraints::new().critical().ca().pathlen(1).build()?
    } else {
        BasicConstraints::new().build()?
    };
    b.append_extension(bc)?;
    b.sign(issuer.map_or(key, |(_, k)| k), MessageDigest::sha256())?;
    Ok(b.build())
}

/// `text` clear-signed by the CA (S/MIME, PKCS#7 detached, SHA-256).
fn smime_sign(ca: &X509, key: &PKey<Private>, text: &[u8]) -> Result<Vec<u8>, KeystoreError> {
    let flags = Pkcs7Flags::DETACHED | Pkcs7Flags::TEXT;
    let extra: Stack<X509> = Stack::new()?;
    let p7 = Pkcs7::sign(ca, key, &extra, text, flags)?;
    Ok(p7.to_smime(text, flags)?)
}

/// The keystore's CA (the identity and permissions CA are one, as sros2 makes them).
fn load_ca(ks: &Path) -> Result<(X509, PKey<Private>), KeystoreError> {
    let cert = ks.join("public/permissions_ca.cert.pem");
    let key = ks.join("private/permissions_ca.key.pem");
    if !cert.is_file() || !key.is_file() || !ks.join("enclaves/governance.p7s").is_file() {
        return Err(KeystoreError::NotAKeystore(ks.into()));
    }
    Ok((
        X509::from_pem(&read(&cert)?)?,
        PKey::private_key_from_pem(&read(&key)?)?,
    ))
}

/// The governance: sros2's default (`policy/defaults/dds/governance.xml`) for `domain`,
/// with payload protection left to the submessage's encryption (module note).
pub fn governance_xml(domain: u16) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id>{domain}</id>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    )
}

/// `trifuse security create-keystore DIR`: the CA and the signed governance for DDS
/// domain `domain`.
pub fn create_keystore(ks: &Path, domain: u16) -> Result<(), KeystoreError> {
    if ks.join("enclaves/governance.p7s").is_file() {
        return Err(KeystoreError::Exists(ks.into()));
    }
    for d in ["public", "private", "enclaves"] {
        let p = ks.join(d);
        io(&p, std::fs::create_dir_all(&p))?;
    }
    let key = new_key()?;
    let ca = certificate(CA_COMMON_NAME, &key, None, validity())?;
    write(&ks.join("public/ca.cert.pem"), &ca.to_pem()?)?;
    let key_path = ks.join("private/ca.key.pem");
    write(&key_path, &key.private_key_to_pem_pkcs8()?)?;
    io(
        &key_path,
        std::fs::set_permissions(
            &key_path,
            std::os::unix::fs::PermissionsExt::from_mode(0o600),
        ),
    )?;
    for n in ["identity", "permissions"] {
        link(
            Path::new("ca.cert.pem"),
            &ks.join(format!("public/{n}_ca.cert.pem")),
        )?;
        link(
            Path::new("ca.key.pem"),
            &ks.join(format!("private/{n}_ca.key.pem")),
        )?;
    }
    let gov = governance_xml(domain);
    write(&ks.join("enclaves/governance.xml"), gov.as_bytes())?;
    write(
        &ks.join("enclaves/governance.p7s"),
        &smime_sign(&ca, &key, gov.as_bytes())?,
    )
}

/// `trifuse security create-enclave DIR NAME`: the enclave's key and certificate, the
/// links to the CA and governance, and sros2's default (allow-all) permissions.
pub fn create_enclave(ks: &Path, name: &str, domain: u16) -> Result<PathBuf, KeystoreError> {
    let (ca, ca_key) = load_ca(ks)?;
    let dir = enclave_dir(ks, name)?;
    io(&dir, std::fs::create_dir_all(&dir))?;
    let rel = |p: &str| -> PathBuf {
        // From <ks>/enclaves/<a>/<b> back to <ks>: one `..` per component below ks.
        let depth = dir.strip_prefix(ks).map_or(0, |r| r.components().count());
        let mut up = PathBuf::new();
        for _ in 0..depth {
            up.push("..");
        }
        up.join(p)
    };
    link(
        &rel("public/identity_ca.cert.pem"),
        &dir.join("identity_ca.cert.pem"),
    )?;
    link(
        &rel("public/permissions_ca.cert.pem"),
        &dir.join("permissions_ca.cert.pem"),
    )?;
    link(&rel("enclaves/governance.p7s"), &dir.join("governance.p7s"))?;
    let (cert, key) = (dir.join("cert.pem"), dir.join("key.pem"));
    if !cert.is_file() || !key.is_file() {
        let k = new_key()?;
        let c = certificate(name, &k, Some((&ca, &ca_key)), validity())?;
        write(&key, &k.private_key_to_pem_pkcs8()?)?;
        io(
            &key,
            std::fs::set_permissions(&key, std::os::unix::fs::PermissionsExt::from_mode(0o600)),
        )?;
        write(&cert, &c.to_pem()?)?;
    }
    sign_permissions(ks, name, &policy::default_policy(name), domain)?;
    Ok(dir)
}

/// `trifuse security create-permission DIR NAME POLICY`: the enclave's permissions from
/// the policy file's enclave of that name, signed.
pub fn create_permission(
    ks: &Path,
    name: &str,
    policy_xml: &str,
    domain: u16,
) -> Result<PathBuf, KeystoreError> {
    let dir = enclave_dir(ks, name)?;
    if !dir.join("cert.pem").is_file() {
        return Err(KeystoreError::NoEnclave(name.into()));
    }
    sign_permissions(ks, name, policy_xml, domain)?;
    Ok(dir.join("permissions.p7s"))
}

fn sign_permissions(
    ks: &Path,
    name: &str,
    policy_xml: &str,
    domain: u16,
) -> Result<(), KeystoreError> {
    let (ca, ca_key) = load_ca(ks)?;
    let dir = enclave_dir(ks, name)?;
    let enclave = policy::enclave_of(policy_xml, name)?;
    // Valid as long as the enclave's certificate (sros2 reads them from cert.pem).
    let cert = X509::from_pem(&read(&dir.join("cert.pem"))?)?;
    let epoch = Asn1Time::from_unix(0)?;
    let secs = |t: &openssl::asn1::Asn1TimeRef| -> Result<i64, KeystoreError> {
        let d = epoch.diff(t)?;
        Ok(i64::from(d.days) * 86_400 + i64::from(d.secs))
    };
    let xml = policy::permissions_xml(
        &enclave,
        domain,
        &iso8601(secs(cert.not_before())?),
        &iso8601(secs(cert.not_after())?),
    );
    write(&dir.join("permissions.xml"), xml.as_bytes())?;
    write(
        &dir.join("permissions.p7s"),
        &smime_sign(&ca, &ca_key, xml.as_bytes())?,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_dates() {
        assert_eq!(iso8601(0), "1970-01-01T00:00:00+00:00");
        assert_eq!(iso8601(951_782_400), "2000-02-29T00:00:00+00:00");
        assert_eq!(iso8601(1_797_612_623), "2026-12-18T16:50:23+00:00");
    }

    #[test]
    fn a_keystore_and_enclave_as_sros2_lays_them_out() {
        let ks = std::env::temp_dir().join(format!("trifuse-ks-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&ks);
        create_keystore(&ks, 3).unwrap();
        assert!(matches!(
            create_keystore(&ks, 3),
            Err(KeystoreError::Exists(_))
        ));
        let dir = create_enclave(&ks, "/robot/imu", 3).unwrap();
        assert_eq!(dir, ks.join("enclaves/robot/imu"));
        // Every file the node reads, through the links.
        super::super::security::check_enclave("/robot/imu", &dir).unwrap();
        let cert = X509::from_pem(&std::fs::read(dir.join("cert.pem")).unwrap()).unwrap();
        let (ca, _) = load_ca(&ks).unwrap();
        assert!(cert.verify(&ca.public_key().unwrap()).unwrap());
        let cn = cert.subject_name().entries().next().unwrap().data();
        assert_eq!(cn.as_slice(), b"/robot/imu");
        let perms = std::fs::read_to_string(dir.join("permissions.xml")).unwrap();
        assert!(perms.contains("<id>3</id>") && perms.contains("<topic>rt/*</topic>"));
        assert!(std::fs::read_to_string(dir.join("permissions.p7s"))
            .unwrap()
            .contains("application/x-pkcs7-signature"));
        assert!(matches!(
            create_permission(&ks, "/nobody", &policy::default_policy("/nobody"), 3),
            Err(KeystoreError::NoEnclave(_))
        ));
        let _ = std::fs::remove_dir_all(&ks);
    }
}
