//! rmw_zenoh's mapping of the ROS 2 graph onto Zenoh, pure (no session): data keys,
//! liveliness tokens, the QoS chunk, the attachment, the type hashes of the types the
//! catalogue does not hold, and rmw_zenoh's environment. Sources: rmw_zenoh
//! `docs/design.md`, `liveliness_utils.cpp`, `attachment_helpers.cpp`, `qos.cpp`,
//! `zenoh_config.cpp` (Jazzy 0.2.9+, Kilted 0.6.6); the facts and the version notes are
//! in `docs/zenoh.md`.

/// `pkg/msg/Type` (or `pkg/srv/Type`) as rmw_zenoh writes it in keys:
/// `pkg::msg::dds_::Type_`.
pub fn dds_type(ros_type: &str) -> String {
    let mut parts = ros_type.split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(pkg), Some(kind), Some(name)) => format!("{pkg}::{kind}::dds_::{name}_"),
        _ => ros_type.to_string(),
    }
}

/// The key a topic's samples (or a service's queries) travel on:
/// `<domain>/<name without its outer slashes>/<dds type>/<hash>`.
pub fn data_key(domain: u16, fqn: &str, ros_type: &str, hash: &str) -> String {
    let name = fqn.strip_prefix('/').unwrap_or(fqn);
    let name = name.strip_suffix('/').unwrap_or(name);
    format!("{domain}/{name}/{}/{hash}", dds_type(ros_type))
}

/// A name as one key chunk: every `/` becomes `%`; an empty name is `%` (a chunk may not
/// be empty).
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// The kinds of graph entity, as their token names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    Publisher,
    Subscription,
    Server,
    Client,
}

impl EntityKind {
    fn chunk(self) -> &'static str {
        match self {
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
            EntityKind::Server => "SS",
            EntityKind::Client => "SC",
        }
    }
}

/// The QoS of an entity as its token carries it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosKey {
    pub reliable: bool,
    pub transient_local: bool,
    /// `None`: keep all.
    pub depth: Option<u32>,
    /// Lifespan in whole seconds (none: infinite).
    pub lifespan_s: Option<u32>,
}

impl QosKey {
    /// Reliable, volatile, keep last `depth`.
    pub const fn reliable(depth: u32) -> Self {
        QosKey {
            reliable: true,
            transient_local: false,
            depth: Some(depth),
            lifespan_s: None,
        }
    }

    /// `REL:DUR:HIST,DEPTH:DL_S,DL_NS:LS_S,LS_NS:LIV,LEASE_S,LEASE_NS`, each field
    /// written only where it differs from rmw_zenoh's default (reliable, volatile,
    /// keep last, depth 42, infinite deadline, lifespan and lease, automatic liveliness).
    /// Reliable, volatile, keep last 10 is `::,10:,:,:,,`.
    pub fn chunk(&self) -> String {
        let rel = if self.reliable { "" } else { "2" };
        let dur = if self.transient_local { "1" } else { "" };
        let (hist, depth) = match self.depth {
            None => ("2".to_string(), String::new()),
            Some(42) => (String::new(), String::new()),
            Some(d) => (String::new(), d.to_string()),
        };
        let lifespan = match self.lifespan_s {
            Some(s) => format!("{s},0"),
            None => ",".into(),
        };
        format!("{rel}:{dur}:{hist},{depth}:,:{lifespan}:,,")
    }
}

/// Who a token belongs to: the session, the node and where it sits in the graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeKey {
    pub domain: u16,
    /// The session's Zenoh id (lowercase hex).
    pub zid: String,
    /// The node's id in its session.
    pub nid: u64,
    /// The security enclave (`/` without one).
    pub enclave: String,
    /// Absolute namespace (`/`).
    pub namespace: String,
    pub name: String,
}

/// The liveliness key expression prefix of the ROS graph of `domain`.
pub fn graph_prefix(domain: u16) -> String {
    format!("@ros2_lv/{domain}")
}

impl NodeKey {
    fn head(&self, eid: u64, kind: &str) -> String {
        format!(
            "{}/{}/{}/{eid}/{kind}/{}/{}/{}",
            graph_prefix(self.domain),
            self.zid,
            self.nid,
            mangle(&self.enclave),
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The node's own token (`NN`; its entity id is the node id).
    pub fn node_token(&self) -> String {
        self.head(self.nid, "NN")
    }

    /// An entity's token: the node's chunks, then the topic (or service) name, its DDS
    /// type, its hash and its QoS.
    pub fn entity_token(
        &self,
        eid: u64,
        kind: EntityKind,
        fqn: &str,
        ros_type: &str,
        hash: &str,
        qos: &QosKey,
    ) -> String {
        format!(
            "{}/{}/{}/{hash}/{}",
            self.head(eid, kind.chunk()),
            mangle(fqn),
            dds_type(ros_type),
            qos.chunk()
        )
    }
}

/// Length of the attachment every sample, query and reply carries.
pub const ATTACHMENT_LEN: usize = 33;

/// The attachment (rmw_zenoh Jazzy 0.2.4+, Kilted): the sequence number and the source
/// time (ns since the UNIX epoch) as little-endian i64, then the GID as a sequence of 16
/// bytes (its length, 16, as one LEB128 byte), as zenoh-ext serialises `(i64, i64,
/// [u8; 16])`.
pub fn attachment(seq: i64, source_ns: i64, gid: &[u8; 16]) -> [u8; ATTACHMENT_LEN] {
    let mut a = [0u8; ATTACHMENT_LEN];
    a[..8].copy_from_slice(&seq.to_le_bytes());
    a[8..16].copy_from_slice(&source_ns.to_le_bytes());
    a[16] = 16;
    a[17..].copy_from_slice(gid);
    a
}

/// The fields of an [`attachment`]; `None` if it is not one.
pub fn parse_attachment(a: &[u8]) -> Option<(i64, i64, [u8; 16])> {
    if a.len() != ATTACHMENT_LEN || a[16] != 16 {
        return None;
    }
    let seq = i64::from_le_bytes(a[..8].try_into().ok()?);
    let ns = i64::from_le_bytes(a[8..16].try_into().ok()?);
    Some((seq, ns, a[17..].try_into().ok()?))
}

/// REP-2011 hashes of the types the node speaks over Zenoh that are not in the
/// catalogue (whose hashes `iface::type_hash` computes from `msg_mapping`). From the
/// rosidl-generated type descriptions (`share/<pkg>/<kind>/<Type>.json`) of ROS 2
/// Jazzy and Kilted, which agree; `tests/zenoh_peers.rs` compares them with the wheels'.
pub mod hashes {
    pub const LOG: &str = "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac";
    pub const PARAMETER_EVENT: &str =
        "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204";
    pub const TRIGGER: &str =
        "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f";
    pub const LIST_PARAMETERS: &str =
        "RIHS01_3e6062bfbb27bfb8730d4cef2558221f51a11646d78e7bb30a1e83afac3aad9d";
    pub const GET_PARAMETERS: &str =
        "RIHS01_bf9803d5c74cf989a5de3e0c2e99444599a627c7ff75f97b8c05b01003675cbc";
    pub const GET_PARAMETER_TYPES: &str =
        "RIHS01_da199c878688b3e530bdfe3ca8f74cb9fa0c303101e980a9e8f260e25e1c80ca";
    pub const SET_PARAMETERS: &str =
        "RIHS01_56eed9a67e169f9cb6c1f987bc88f868c14a8fc9f743a263bc734c154015d7e0";
    pub const SET_PARAMETERS_ATOMICALLY: &str =
        "RIHS01_0e192ef259c07fc3c07a13191d27002222e65e00ccec653ca05e856f79285fcd";
    pub const DESCRIBE_PARAMETERS: &str =
        "RIHS01_845b484d71eb0673dae682f2e3ba3c4851a65a3dcfb97bddd82c5b57e91e4cff";
}

/// `ZENOH_ROUTER_CHECK_ATTEMPTS`: how long to wait for a router before going on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RouterCheck {
    /// Negative: do not wait.
    Skip,
    /// N checks, one a second (unset: 1).
    Attempts(u32),
    /// 0 (or not a number, as rmw_zenoh reads it): until one answers.
    Forever,
}

impl RouterCheck {
    pub fn from_env(value: Option<&str>) -> Self {
        match value.map(str::trim) {
            None => RouterCheck::Attempts(1),
            Some(v) => match v.parse::<i64>() {
                Ok(n) if n < 0 => RouterCheck::Skip,
                Ok(n) if n > 0 => RouterCheck::Attempts(n.min(u32::MAX as i64) as u32),
                _ => RouterCheck::Forever,
            },
        }
    }
}

/// `ZENOH_CONFIG_OVERRIDE`: `key/path=json5;key2=json5`, split on `;`, then on the
/// first `=`. A pair without `=` is returned as an error (rmw_zenoh skips it with a
/// warning; so do we).
pub fn config_overrides(text: &str) -> Vec<Result<(String, String), String>> {
    text.split(';')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => {
                Ok((k.trim().to_string(), v.trim().to_string()))
            }
            _ => Err(p.to_string()),
        })
        .collect()
}

/// The session configuration rmw_zenoh's nodes use when `ZENOH_SESSION_CONFIG_URI` is
/// unset (its DEFAULT_RMW_ZENOH_SESSION_CONFIG, the settings that matter): a peer that
/// connects to the router on `tcp/localhost:7447`, listens on a free loopback port, no
/// multicast scouting (the router's gossip introduces the peers), timestamps on.
pub const DEFAULT_SESSION_CONFIG: &str = r#"{
  mode: "peer",
  connect: { endpoints: ["tcp/localhost:7447"] },
  listen: { endpoints: ["tcp/localhost:0"] },
  scouting: {
    multicast: { enabled: false },
    gossip: { enabled: true, multihop: false,
              target: { router: ["router", "peer"], peer: ["router"] },
              autoconnect: { router: [], peer: ["router", "peer"] } },
  },
  timestamping: { enabled: { router: true, peer: true, client: true } },
  queries_default_timeout: 600000,
}"#;

#[cfg(test)]
mod tests {
    use super::*;

    const IMU: &str = "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b";

    #[test]
    fn keys_follow_rmw_zenoh_design() {
        // design.md's example, and ours.
        assert_eq!(
            data_key(0, "/chatter", "std_msgs/msg/String", "RIHS01_df"),
            "0/chatter/std_msgs::msg::dds_::String_/RIHS01_df"
        );
        assert_eq!(
            data_key(7, "/robot1/imu/data", "sensor_msgs/msg/Imu", IMU),
            format!("7/robot1/imu/data/sensor_msgs::msg::dds_::Imu_/{IMU}")
        );
        assert_eq!(
            data_key(0, "/trifuse/reset", "std_srvs/srv/Trigger", "H"),
            "0/trifuse/reset/std_srvs::srv::dds_::Trigger_/H"
        );
    }

    #[test]
    fn tokens_have_nine_or_thirteen_chunks() {
        let n = NodeKey {
            domain: 0,
            zid: "aac3178e146ba6f1fc6e6a4085e77f21".into(),
            nid: 0,
            enclave: "/".into(),
            namespace: "/".into(),
            name: "trifuse".into(),
        };
        assert_eq!(
            n.node_token(),
            "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/trifuse"
        );
        let t = n.entity_token(
            10,
            EntityKind::Publisher,
            "/imu/data",
            "sensor_msgs/msg/Imu",
            IMU,
            &QosKey::reliable(10),
        );
        assert_eq!(
            t,
            format!("@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MP/%/%/trifuse/%imu%data/sensor_msgs::msg::dds_::Imu_/{IMU}/::,10:,:,:,,")
        );
        assert_eq!(t.split('/').count(), 13);
        assert_eq!(n.node_token().split('/').count(), 9);
        let ns = NodeKey {
            namespace: "/robot1".into(),
            ..n
        };
        assert!(ns.node_token().ends_with("/NN/%/%robot1/trifuse"));
    }

    #[test]
    fn qos_chunk_writes_only_what_differs_from_the_default() {
        assert_eq!(QosKey::reliable(10).chunk(), "::,10:,:,:,,");
        assert_eq!(QosKey::reliable(42).chunk(), "::,:,:,:,,");
        let best_effort = QosKey {
            reliable: false,
            ..QosKey::reliable(5)
        };
        assert_eq!(best_effort.chunk(), "2::,5:,:,:,,");
        let rosout = QosKey {
            transient_local: true,
            lifespan_s: Some(10),
            ..QosKey::reliable(1000)
        };
        assert_eq!(rosout.chunk(), ":1:,1000:,:10,0:,,");
        let all = QosKey {
            depth: None,
            ..QosKey::reliable(1)
        };
        assert_eq!(all.chunk(), "::2,:,:,:,,");
    }

    #[test]
    fn attachment_is_33_bytes_and_round_trips() {
        let gid: [u8; 16] = std::array::from_fn(|i| i as u8);
        let a = attachment(1, 123, &gid);
        let mut want = vec![1, 0, 0, 0, 0, 0, 0, 0, 123, 0, 0, 0, 0, 0, 0, 0, 16];
        want.extend(0..16u8);
        assert_eq!(a.to_vec(), want);
        assert_eq!(parse_attachment(&a), Some((1, 123, gid)));
        assert_eq!(parse_attachment(&a[..32]), None);
        let mut bad = a;
        bad[16] = 15;
        assert_eq!(parse_attachment(&bad), None);
    }

    #[test]
    fn environment_as_rmw_zenoh_reads_it() {
        assert_eq!(RouterCheck::from_env(None), RouterCheck::Attempts(1));
        assert_eq!(RouterCheck::from_env(Some("3")), RouterCheck::Attempts(3));
        assert_eq!(RouterCheck::from_env(Some("0")), RouterCheck::Forever);
        assert_eq!(RouterCheck::from_env(Some("x")), RouterCheck::Forever);
        assert_eq!(RouterCheck::from_env(Some("-1")), RouterCheck::Skip);
        assert_eq!(
            config_overrides(r#"mode="client";connect/endpoints=["tcp/10.0.0.1:7447"];bad"#),
            vec![
                Ok(("mode".into(), "\"client\"".into())),
                Ok((
                    "connect/endpoints".into(),
                    r#"["tcp/10.0.0.1:7447"]"#.into()
                )),
                Err("bad".into()),
            ]
        );
        assert_eq!(
            dds_type("std_srvs/srv/Trigger"),
            "std_srvs::srv::dds_::Trigger_"
        );
    }
}
