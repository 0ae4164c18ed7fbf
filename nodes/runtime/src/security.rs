//! ROS 2 security (SROS2) for every participant of the stack: DDS Security's builtin plugins in
//! rustdds (PKI authentication, access control from signed governance and permissions, AES-GCM
//! encryption), configured the ROS 2 way, and the keystore that `asv security` makes.
//!
//! The environment, as rcl reads it: `ROS_SECURITY_ENABLE` (`true` turns it on; unset or `false`
//! off), `ROS_SECURITY_STRATEGY` (`Enforce`: a participant without its enclave's files does not
//! start; `Permissive`, ROS 2's default: it starts without security and says so),
//! `ROS_SECURITY_KEYSTORE` (the keystore directory) and `ROS_SECURITY_ENCLAVE_OVERRIDE` (an
//! enclave for every participant of the process instead of its own: `/asv/planner` for the
//! planner node of namespace `/asv`, `/asv/operator` for an `asv` command).
//!
//! The keystore has SROS2's layout: `public/` (ca.cert.pem, identity_ca.cert.pem,
//! permissions_ca.cert.pem), `private/` (the CA's key), `enclaves/governance.xml|.p7s` and one
//! directory per enclave under `enclaves/` with cert.pem, key.pem, identity_ca.cert.pem,
//! permissions_ca.cert.pem, governance.p7s, permissions.xml and permissions.p7s. One CA (ECDSA
//! P-256) is both the identity and the permissions CA, as `ros2 security create_keystore` makes
//! it; documents are S/MIME-signed as `openssl smime -sign -text` signs them. Each node's
//! permissions name exactly the topics and services it uses ([`node_topics`]).

use asv_msgs::topics::{self, TopicInfo};
use openssl::asn1::{Asn1Integer, Asn1Time};
use openssl::bn::BigNum;
use openssl::ec::{EcGroup, EcKey};
use openssl::hash::MessageDigest;
use openssl::nid::Nid;
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::{PKey, Private};
use openssl::stack::Stack;
use openssl::x509::extension::{BasicConstraints, KeyUsage};
use openssl::x509::{X509, X509NameBuilder};
use std::path::{Path, PathBuf};

/// The files of an enclave, by their ROS 2 names.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// The enclave of an `asv` command (an operator's console: it may read and write every topic
/// and call every node's parameter services) under namespace `ns`.
pub fn operator_enclave(ns: &str) -> String {
    format!("{}/operator", ns.trim_end_matches('/'))
}

/// Why security could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SecurityError {
    #[error("{var} `{value}` is not supported (expected {expected})")]
    Variable {
        var: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("ROS_SECURITY_ENABLE is true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    #[error(
        "enclave `{enclave}`: {missing} missing in {dir} (ROS_SECURITY_STRATEGY=Enforce; make it with `asv security create-enclave KEYSTORE {enclave}`)"
    )]
    Missing {
        enclave: String,
        dir: String,
        missing: String,
    },
    #[error("bad enclave name `{0}`: {1}")]
    Name(String, String),
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    #[error("{0}: {1}")]
    Crypto(String, openssl::error::ErrorStack),
    #[error("{0}")]
    Keystore(String),
}

/// How a participant without its enclave's files is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    Enforce,
    Permissive,
}

/// The security a participant runs with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Settings {
    pub keystore: PathBuf,
    pub strategy: Strategy,
    /// The enclave, e.g. `/asv/planner`.
    pub enclave: String,
}

impl Settings {
    /// From the environment, for a participant whose own enclave is `enclave`; None when
    /// security is off.
    pub fn from_env(enclave: &str) -> Result<Option<Settings>, SecurityError> {
        let var = |name: &str| std::env::var(name).ok().filter(|v| !v.trim().is_empty());
        Settings::from_vars(
            var("ROS_SECURITY_ENABLE").as_deref(),
            var("ROS_SECURITY_STRATEGY").as_deref(),
            var("ROS_SECURITY_KEYSTORE").as_deref(),
            var("ROS_SECURITY_ENCLAVE_OVERRIDE").as_deref(),
            enclave,
        )
    }

    /// From the variables' values (None: unset).
    pub fn from_vars(
        enable: Option<&str>,
        strategy: Option<&str>,
        keystore: Option<&str>,
        enclave_override: Option<&str>,
        enclave: &str,
    ) -> Result<Option<Settings>, SecurityError> {
        match enable.map(str::trim) {
            None | Some("false") => return Ok(None),
            Some("true") => {}
            Some(other) => {
                return Err(SecurityError::Variable {
                    var: "ROS_SECURITY_ENABLE",
                    value: other.to_owned(),
                    expected: "true or false",
                });
            }
        }
        let strategy = match strategy.map(str::trim) {
            None | Some("Permissive") => Strategy::Permissive,
            Some("Enforce") => Strategy::Enforce,
            Some(other) => {
                return Err(SecurityError::Variable {
                    var: "ROS_SECURITY_STRATEGY",
                    value: other.to_owned(),
                    expected: "Enforce or Permissive",
                });
            }
        };
        let keystore = PathBuf::from(keystore.ok_or(SecurityError::NoKeystore)?);
        let enclave = enclave_override.unwrap_or(enclave).to_owned();
        check_enclave_name(&enclave)?;
        Ok(Some(Settings {
            keystore,
            strategy,
            enclave,
        }))
    }

    /// The enclave's directory in the keystore.
    pub fn enclave_dir(&self) -> PathBuf {
        enclave_dir(&self.keystore, &self.enclave)
    }

    /// The enclave's files that are not there (none: it can start secured).
    pub fn missing(&self) -> Vec<&'static str> {
        let dir = self.enclave_dir();
        ENCLAVE_FILES
            .into_iter()
            .filter(|f| !dir.join(f).is_file())
            .collect()
    }

    /// What the participant runs with: the enclave's directory, or None where Permissive lets
    /// it run without its files (said on the log); Enforce without them is an error.
    pub fn resolve(&self) -> Result<Option<PathBuf>, SecurityError> {
        let missing = self.missing();
        if missing.is_empty() {
            return Ok(Some(self.enclave_dir()));
        }
        match self.strategy {
            Strategy::Enforce => Err(SecurityError::Missing {
                enclave: self.enclave.clone(),
                dir: self.enclave_dir().display().to_string(),
                missing: missing.join(", "),
            }),
            Strategy::Permissive => {
                tracing::warn!(
                    "security: enclave `{}` has no {} in {}: running WITHOUT security (ROS_SECURITY_STRATEGY=Permissive)",
                    self.enclave,
                    missing.join(", "),
                    self.enclave_dir().display()
                );
                Ok(None)
            }
        }
    }
}

/// `/asv/planner` -> KEYSTORE/enclaves/asv/planner.
pub fn enclave_dir(keystore: &Path, enclave: &str) -> PathBuf {
    let mut dir = keystore.join("enclaves");
    for part in enclave.split('/').filter(|p| !p.is_empty()) {
        dir.push(part);
    }
    dir
}

fn check_enclave_name(name: &str) -> Result<(), SecurityError> {
    let bad = |why: &str| Err(SecurityError::Name(name.to_owned(), why.to_owned()));
    if !name.starts_with('/') || name.len() < 2 {
        return bad("an enclave is an absolute path such as /asv/planner");
    }
    if name.split('/').skip(1).any(|p| {
        p.is_empty()
            || p == "."
            || p == ".."
            || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    }) {
        return bad("each part is letters, digits and underscores");
    }
    Ok(())
}

/// What a participant may publish and subscribe: DDS topic names (`rt/asv/waypoint`,
/// `rq/asv/planner/get_parametersRequest`), `*` for any.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Grants {
    pub publish: Vec<String>,
    pub subscribe: Vec<String>,
}

/// The DDS name of a topic of the table under namespace `ns`.
fn dds_topic(ns: &str, t: &TopicInfo) -> String {
    format!(
        "rt{}",
        crate::dds::topic_name(ns, t.name).trim_end_matches('/')
    )
}

/// The topics each node of the stack publishes and subscribes (its own, beside what every node
/// has: [`node_grants`]). None for a name that is not one of the four nodes.
pub fn node_topics(node: &str) -> Option<(Vec<TopicInfo>, Vec<TopicInfo>)> {
    use topics::*;
    let (publish, subscribe) = match node {
        "sensor_sim" => (
            vec![
                CLOCK.info(),
                GROUND_TRUTH.info(),
                GROUND_TRUTH_GRID.info(),
                NAVIGATION_MAP.info(),
                OBSERVATIONS.info(),
            ],
            vec![ODOMETRY.info(), WAYPOINT.info()],
        ),
        "waypoint_follower" => (
            vec![
                ARRIVAL.info(),
                FIX.info(),
                ODOMETRY.info(),
                TF.info(),
                TF_STATIC.info(),
            ],
            vec![CLOCK.info(), WAYPOINT.info()],
        ),
        "field_estimator" => (
            vec![
                MAP.info(),
                MAP_GRID.info(),
                MAP_INFO.info(),
                MAP_METRICS.info(),
            ],
            vec![GROUND_TRUTH.info(), OBSERVATIONS.info()],
        ),
        "planner" => (
            vec![
                PLAN.info(),
                STATUS.info(),
                TRACK.info(),
                WAYPOINT.info(),
                WAYPOINT_GEO.info(),
            ],
            vec![
                ARRIVAL.info(),
                MAP.info(),
                MAP_INFO.info(),
                NAVIGATION_MAP.info(),
                ODOMETRY.info(),
            ],
        ),
        _ => return None,
    };
    Some((publish, subscribe))
}

/// The parameter services of every node (ros2-client's, as rclcpp's).
const PARAMETER_SERVICES: [&str; 6] = [
    "describe_parameters",
    "get_parameter_types",
    "get_parameters",
    "list_parameters",
    "set_parameters",
    "set_parameters_atomically",
];

/// The grants of enclave `enclave`: a node's (`/asv/planner`: its topics, its parameter
/// services, /rosout, /parameter_events, /clock, ros_discovery_info) or the operator's (`*`).
pub fn node_grants(enclave: &str) -> Result<Grants, SecurityError> {
    check_enclave_name(enclave)?;
    let (ns, node) = enclave.rsplit_once('/').unwrap_or(("", enclave));
    let ns = if ns.is_empty() { "/" } else { ns };
    if node == "operator" {
        return Ok(Grants {
            publish: vec!["*".into()],
            subscribe: vec!["*".into()],
        });
    }
    let (publish, subscribe) = node_topics(node).ok_or_else(|| {
        SecurityError::Keystore(format!(
            "no permissions known for enclave `{enclave}`: its last part names a node (sensor_sim, waypoint_follower, field_estimator, planner) or `operator` (an `asv` command)"
        ))
    })?;
    let mut g = Grants {
        publish: publish.iter().map(|t| dds_topic(ns, t)).collect(),
        subscribe: subscribe.iter().map(|t| dds_topic(ns, t)).collect(),
    };
    let base = format!("{}/{node}", ns.trim_end_matches('/'));
    for srv in PARAMETER_SERVICES {
        g.subscribe.push(format!("rq{base}/{srv}Request"));
        g.publish.push(format!("rr{base}/{srv}Reply"));
    }
    g.publish.push(dds_topic(ns, &topics::ROSOUT.info()));
    g.publish
        .push(dds_topic(ns, &topics::PARAMETER_EVENTS.info()));
    g.subscribe
        .push(dds_topic(ns, &topics::PARAMETER_EVENTS.info()));
    // ros2-client's spinner reads /clock in every node (for use_sim_time).
    let clock = dds_topic(ns, &topics::CLOCK.info());
    if !g.subscribe.contains(&clock) {
        g.subscribe.push(clock);
    }
    for both in [&mut g.publish, &mut g.subscribe] {
        both.push("ros_discovery_info".into());
        both.sort();
        both.dedup();
    }
    Ok(g)
}

/// The governance of every domain: only authenticated participants with permissions join,
/// each topic's readers and writers checked against their permissions, and every RTPS message
/// between two participants encrypted (AES-GCM, discovery and liveliness included). SROS2's
/// defaults protect each sample's payload and submessage instead (`data_protection_kind`,
/// `metadata_protection_kind` ENCRYPT); rustdds 0.15.1 cannot decode a fragmented sample so
/// protected (a map, 200 kB, fails with "DataFrag serializedData length exceeds
/// fragmentsInSubmessage x fragmentSize"), so the whole message is encrypted instead: the same
/// confidentiality on the wire, one key per pair of participants rather than per endpoint.
pub fn governance_xml() -> String {
    r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>0</min>
          <max>232</max>
        </id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    .to_owned()
}

/// The permissions of `enclave` (its certificate's subject `CN=<enclave>`), valid from
/// `not_before` to `not_after` (`YYYY-MM-DDTHH:MM:SS`, UTC) on every domain; anything not
/// granted is denied.
pub fn permissions_xml(
    enclave: &str,
    grants: &Grants,
    not_before: &str,
    not_after: &str,
) -> String {
    let topics = |names: &[String]| {
        names
            .iter()
            .map(|n| format!("            <topic>{}</topic>\n", xml_escape(n)))
            .collect::<String>()
    };
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{name}">
      <subject_name>CN={name}</subject_name>
      <validity>
        <not_before>{not_before}</not_before>
        <not_after>{not_after}</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range>
            <min>0</min>
            <max>232</max>
          </id_range>
        </domains>
        <publish>
          <topics>
{publish}          </topics>
        </publish>
        <subscribe>
          <topics>
{subscribe}          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"#,
        name = xml_escape(enclave),
        publish = topics(&grants.publish),
        subscribe = topics(&grants.subscribe),
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn crypto<T>(what: &str, r: Result<T, openssl::error::ErrorStack>) -> Result<T, SecurityError> {
    r.map_err(|e| SecurityError::Crypto(what.to_owned(), e))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), SecurityError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| SecurityError::Io(parent.display().to_string(), e))?;
    }
    std::fs::write(path, bytes).map_err(|e| SecurityError::Io(path.display().to_string(), e))
}

fn read(path: &Path) -> Result<Vec<u8>, SecurityError> {
    std::fs::read(path).map_err(|e| SecurityError::Io(path.display().to_string(), e))
}

/// A fresh ECDSA P-256 key.
fn new_key() -> Result<PKey<Private>, SecurityError> {
    let group = crypto("P-256", EcGroup::from_curve_name(Nid::X9_62_PRIME256V1))?;
    let ec = crypto("key generation", EcKey::generate(&group))?;
    crypto("key generation", PKey::from_ec_key(ec))
}

/// A certificate for `subject` (a CN) with `key`, signed by `issuer` (None: self-signed, a CA).
fn certificate(
    cn: &str,
    key: &PKey<Private>,
    issuer: Option<(&X509, &PKey<Private>)>,
    days: u32,
) -> Result<X509, SecurityError> {
    fn c<T>(r: Result<T, openssl::error::ErrorStack>) -> Result<T, SecurityError> {
        crypto("certificate", r)
    }
    let mut name = c(X509NameBuilder::new())?;
    c(name.append_entry_by_text("CN", cn))?;
    let name = name.build();
    let mut b = c(X509::builder())?;
    c(b.set_version(2))?;
    let mut serial = c(BigNum::new())?;
    c(serial.rand(64, openssl::bn::MsbOption::MAYBE_ZERO, false))?;
    let serial: Asn1Integer = c(serial.to_asn1_integer())?;
    c(b.set_serial_number(&serial))?;
    c(b.set_subject_name(&name))?;
    c(b.set_pubkey(key))?;
    let (from, to) = (
        c(Asn1Time::days_from_now(0))?,
        c(Asn1Time::days_from_now(days))?,
    );
    c(b.set_not_before(&from))?;
    c(b.set_not_after(&to))?;
    match issuer {
        None => {
            c(b.set_issuer_name(&name))?;
            c(b.append_extension(c(BasicConstraints::new().critical().ca().build())?))?;
            c(b.append_extension(c(KeyUsage::new()
                .critical()
                .key_cert_sign()
                .crl_sign()
                .digital_signature()
                .build())?))?;
            c(b.sign(key, MessageDigest::sha256()))?;
        }
        Some((ca, ca_key)) => {
            c(b.set_issuer_name(ca.subject_name()))?;
            c(b.append_extension(c(BasicConstraints::new().critical().build())?))?;
            c(b.append_extension(c(KeyUsage::new()
                .critical()
                .digital_signature()
                .key_agreement()
                .build())?))?;
            c(b.sign(ca_key, MessageDigest::sha256()))?;
        }
    }
    Ok(b.build())
}

/// `text` signed by the CA as `openssl smime -sign -text` signs it (detached, multipart/signed).
fn smime_sign(text: &str, ca: &X509, ca_key: &PKey<Private>) -> Result<Vec<u8>, SecurityError> {
    fn c<T>(r: Result<T, openssl::error::ErrorStack>) -> Result<T, SecurityError> {
        crypto("signing", r)
    }
    let flags = Pkcs7Flags::TEXT | Pkcs7Flags::DETACHED;
    let certs = c(Stack::new())?;
    let p7 = c(Pkcs7::sign(ca, ca_key, &certs, text.as_bytes(), flags))?;
    c(p7.to_smime(text.as_bytes(), flags))
}

/// How long certificates and permissions are valid.
const VALID_DAYS: u32 = 3650;

/// Makes a keystore in `dir` (which must not hold one): the CA and the signed governance.
pub fn create_keystore(dir: &Path) -> Result<(), SecurityError> {
    if dir.join("public/ca.cert.pem").exists() || dir.join("enclaves").exists() {
        return Err(SecurityError::Keystore(format!(
            "{} already holds a keystore",
            dir.display()
        )));
    }
    let key = new_key()?;
    let ca = certificate("asv_ca", &key, None, VALID_DAYS)?;
    let ca_pem = crypto("certificate", ca.to_pem())?;
    for name in [
        "ca.cert.pem",
        "identity_ca.cert.pem",
        "permissions_ca.cert.pem",
    ] {
        write(&dir.join("public").join(name), &ca_pem)?;
    }
    let key_pem = crypto("key", key.private_key_to_pem_pkcs8())?;
    write(&dir.join("private/ca.key.pem"), &key_pem)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let private = dir.join("private");
        for p in [private.join("ca.key.pem"), private.clone()] {
            let mode = if p.is_dir() { 0o700 } else { 0o600 };
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode))
                .map_err(|e| SecurityError::Io(p.display().to_string(), e))?;
        }
    }
    let governance = governance_xml();
    write(&dir.join("enclaves/governance.xml"), governance.as_bytes())?;
    write(
        &dir.join("enclaves/governance.p7s"),
        &smime_sign(&governance, &ca, &key)?,
    )?;
    Ok(())
}

/// Makes enclave `name` (`/asv/planner`) in the keystore `dir`: its key, its certificate
/// (`CN=<name>`, signed by the keystore's CA), the CA and the governance, and its permissions
/// ([`node_grants`]) signed. Returns the enclave's directory.
pub fn create_enclave(dir: &Path, name: &str) -> Result<PathBuf, SecurityError> {
    let grants = node_grants(name)?;
    let ca_pem = read(&dir.join("public/ca.cert.pem"))?;
    let ca = crypto("the keystore's CA", X509::from_pem(&ca_pem))?;
    let ca_key = crypto(
        "the keystore's CA key",
        PKey::private_key_from_pem(&read(&dir.join("private/ca.key.pem"))?),
    )?;
    let enclave = enclave_dir(dir, name);
    if enclave.join("cert.pem").exists() {
        return Err(SecurityError::Keystore(format!(
            "enclave `{name}` already exists in {}",
            enclave.display()
        )));
    }
    let key = new_key()?;
    let cert = certificate(name, &key, Some((&ca, &ca_key)), VALID_DAYS)?;
    write(
        &enclave.join("key.pem"),
        &crypto("key", key.private_key_to_pem_pkcs8())?,
    )?;
    write(
        &enclave.join("cert.pem"),
        &crypto("certificate", cert.to_pem())?,
    )?;
    write(&enclave.join("identity_ca.cert.pem"), &ca_pem)?;
    write(&enclave.join("permissions_ca.cert.pem"), &ca_pem)?;
    write(
        &enclave.join("governance.p7s"),
        &read(&dir.join("enclaves/governance.p7s"))?,
    )?;
    let (from, to) = validity(VALID_DAYS);
    let permissions = permissions_xml(name, &grants, &from, &to);
    write(&enclave.join("permissions.xml"), permissions.as_bytes())?;
    write(
        &enclave.join("permissions.p7s"),
        &smime_sign(&permissions, &ca, &ca_key)?,
    )?;
    Ok(enclave)
}

/// (now, now + days) as the permissions' dates, UTC, to the second.
fn validity(days: u32) -> (String, String) {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    (utc(now), utc(now + u64::from(days) * 86_400))
}

/// Seconds since the epoch as `YYYY-MM-DDTHH:MM:SS` (UTC).
fn utc(secs: u64) -> String {
    let t = crate::Utc::of(secs);
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
        t.year, t.month, t.day, t.hour, t.minute, t.second
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_environment_is_read_as_rcl_reads_it() {
        assert_eq!(
            Settings::from_vars(None, None, None, None, "/asv/planner").unwrap(),
            None
        );
        assert_eq!(
            Settings::from_vars(Some("false"), None, Some("/k"), None, "/asv/planner").unwrap(),
            None
        );
        let s = Settings::from_vars(
            Some("true"),
            Some("Enforce"),
            Some("/k"),
            None,
            "/asv/planner",
        )
        .unwrap()
        .unwrap();
        assert_eq!(s.strategy, Strategy::Enforce);
        assert_eq!(s.enclave_dir(), PathBuf::from("/k/enclaves/asv/planner"));
        let s = Settings::from_vars(Some("true"), None, Some("/k"), Some("/x/y"), "/asv/planner")
            .unwrap()
            .unwrap();
        assert_eq!(
            (s.strategy, s.enclave.as_str()),
            (Strategy::Permissive, "/x/y")
        );
        for (enable, strategy, keystore, want) in [
            (Some("yes"), None, Some("/k"), "ROS_SECURITY_ENABLE `yes`"),
            (
                Some("true"),
                Some("enforce"),
                Some("/k"),
                "ROS_SECURITY_STRATEGY `enforce`",
            ),
            (Some("true"), None, None, "ROS_SECURITY_KEYSTORE is not set"),
        ] {
            let err = Settings::from_vars(enable, strategy, keystore, None, "/asv/planner")
                .unwrap_err()
                .to_string();
            assert!(err.contains(want), "{err}");
        }
        let err = Settings::from_vars(Some("true"), None, Some("/k"), Some("/a/../b"), "/x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("`/a/../b`"), "{err}");
    }

    #[test]
    fn a_node_is_granted_its_own_topics_and_services_only() {
        let g = node_grants("/asv/waypoint_follower").unwrap();
        assert!(g.publish.contains(&"rt/asv/odom".to_owned()));
        assert!(g.subscribe.contains(&"rt/asv/waypoint".to_owned()));
        assert!(!g.publish.contains(&"rt/asv/waypoint".to_owned()));
        assert!(
            g.publish.contains(&"rt/tf".to_owned()) && g.publish.contains(&"rt/rosout".to_owned())
        );
        assert!(
            g.subscribe
                .contains(&"rq/asv/waypoint_follower/set_parametersRequest".to_owned())
        );
        assert!(
            g.publish
                .contains(&"rr/asv/waypoint_follower/set_parametersReply".to_owned())
        );
        assert!(!g.publish.iter().any(|t| t.contains('*')));
        let p = node_grants("/fleet/one/planner").unwrap();
        assert!(
            p.publish.contains(&"rt/fleet/one/waypoint".to_owned()),
            "{p:?}"
        );
        assert_eq!(
            node_grants("/asv/operator").unwrap().publish,
            vec!["*".to_owned()]
        );
        let err = node_grants("/asv/autopilot").unwrap_err().to_string();
        assert!(
            err.contains("`/asv/autopilot`") && err.contains("planner"),
            "{err}"
        );
    }

    #[test]
    fn a_keystore_and_an_enclave_are_made_and_signed_by_one_ca() {
        let dir = tempfile::tempdir().unwrap();
        let ks = dir.path().join("keystore");
        create_keystore(&ks).unwrap();
        assert!(
            create_keystore(&ks)
                .unwrap_err()
                .to_string()
                .contains("already holds")
        );
        let e = create_enclave(&ks, "/asv/planner").unwrap();
        for f in ENCLAVE_FILES {
            assert!(e.join(f).is_file(), "{f}");
        }
        let ca = X509::from_pem(&std::fs::read(ks.join("public/ca.cert.pem")).unwrap()).unwrap();
        let cert = X509::from_pem(&std::fs::read(e.join("cert.pem")).unwrap()).unwrap();
        assert!(cert.verify(&ca.public_key().unwrap()).unwrap());
        let cn = cert
            .subject_name()
            .entries()
            .next()
            .unwrap()
            .data()
            .as_slice()
            .to_vec();
        assert_eq!(cn, b"/asv/planner");
        // The signed permissions verify against the CA and carry the document.
        let signed = std::fs::read(e.join("permissions.p7s")).unwrap();
        let (p7, content) = Pkcs7::from_smime(&signed).unwrap();
        let mut store = openssl::x509::store::X509StoreBuilder::new().unwrap();
        store.add_cert(ca).unwrap();
        let store = store.build();
        let mut out = Vec::new();
        p7.verify(
            &Stack::new().unwrap(),
            &store,
            content.as_deref(),
            Some(&mut out),
            Pkcs7Flags::TEXT,
        )
        .unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(
            text.contains("<subject_name>CN=/asv/planner</subject_name>"),
            "{text}"
        );
        assert!(text.contains("<topic>rt/asv/waypoint</topic>"));
        assert!(
            create_enclave(&ks, "/asv/planner")
                .unwrap_err()
                .to_string()
                .contains("already exists")
        );
        let s = Settings {
            keystore: ks.clone(),
            strategy: Strategy::Enforce,
            enclave: "/asv/sensor_sim".into(),
        };
        let err = s.resolve().unwrap_err().to_string();
        assert!(
            err.contains("cert.pem") && err.contains("create-enclave"),
            "{err}"
        );
        let s = Settings {
            strategy: Strategy::Permissive,
            ..s
        };
        assert_eq!(s.resolve().unwrap(), None);
    }

    #[test]
    fn dates_are_utc() {
        assert_eq!(utc(0), "1970-01-01T00:00:00");
        assert_eq!(utc(1_797_862_383), "2026-12-21T14:13:03");
    }
}
