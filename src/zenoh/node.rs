//! The node on Zenoh, as rmw_zenoh maps it (`mapping`): one session (rmw_zenoh's
//! configuration and environment), the node's liveliness token, a publisher per
//! published catalogue topic plus `/rosout` and `/parameter_events` (each with its token
//! and the 33-byte attachment), a queryable per service (the Trigger services and the
//! six rcl_interfaces parameter services, answered through `ParamDesk` as on DDS), and
//! the `/clock` subscriber of use_sim_time. The run loop drives it through
//! `app::middleware::Middleware`, exactly as the DDS node.
//!
//! Everything is volatile, as the DDS node's topics: `/rosout` too (rclcpp makes it
//! transient local; a late `ros2 topic echo /rosout` misses earlier lines).

use super::mapping::{self, hashes, EntityKind, NodeKey, QosKey, RouterCheck};
use crate::core::device::{Outcome, RequestId};
use crate::iface::catalogue::{MsgRef, TopicId, CATALOGUE, TOPICS};
use crate::iface::convert::Messages;
use crate::iface::msgs::{Clock, DiagnosticArray, DiagnosticStatus, KeyValue, Time};
use crate::iface::schema::RosType;
use crate::ros::node::{RosConfig, Service};
use crate::ros::param_services as ps;
use ::zenoh::Wait;
use std::cell::{Cell, RefCell};
use std::time::{Duration, Instant};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ZenohError {
    #[error("Zenoh configuration {file}: {reason}")]
    ConfigFile { file: String, reason: String },
    #[error("Zenoh configuration: {reason}")]
    Config { reason: String },
    #[error("Zenoh session: {0}")]
    Open(String),
    #[error("declaring {what} on Zenoh: {reason}")]
    Declare { what: String, reason: String },
    #[error("type hash of {0}: {1}")]
    Hash(String, String),
    #[error("security: {0}")]
    Security(#[from] crate::ros::security::SecurityError),
}

fn declare<T>(what: &str, r: ::zenoh::Result<T>) -> Result<T, ZenohError> {
    r.map_err(|e| ZenohError::Declare {
        what: what.into(),
        reason: e.to_string(),
    })
}

fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

/// CDR of a serde message with its 4-byte little-endian encapsulation header, as
/// rmw_zenoh sends it.
fn cdr<T: serde::Serialize>(m: &T) -> Vec<u8> {
    let mut out = vec![0, 1, 0, 0];
    // Our message structs always serialise.
    if let Ok(body) = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(m) {
        out.extend(body);
    }
    out
}

/// The session configuration: `ZENOH_SESSION_CONFIG_URI`'s file, or rmw_zenoh's default;
/// then `ZENOH_CONFIG_OVERRIDE`'s pairs. Returns the pairs it skipped.
pub fn session_config() -> Result<(::zenoh::Config, Vec<String>), ZenohError> {
    let mut config = match std::env::var("ZENOH_SESSION_CONFIG_URI") {
        Ok(file) if !file.is_empty() => {
            ::zenoh::Config::from_file(&file).map_err(|e| ZenohError::ConfigFile {
                file: file.clone(),
                reason: e.to_string(),
            })?
        }
        _ => ::zenoh::Config::from_json5(mapping::DEFAULT_SESSION_CONFIG).map_err(|e| {
            ZenohError::Config {
                reason: e.to_string(),
            }
        })?,
    };
    let mut skipped = Vec::new();
    if let Ok(text) = std::env::var("ZENOH_CONFIG_OVERRIDE") {
        for pair in mapping::config_overrides(&text) {
            match pair {
                Ok((k, v)) => {
                    if let Err(e) = config.insert_json5(&k, &v) {
                        skipped.push(format!("{k}={v}: {e}"));
                    }
                }
                Err(p) => skipped.push(format!("{p}: not key=value")),
            }
        }
    }
    Ok((config, skipped))
}

/// A publisher with its token's GID and its sequence number.
struct Pub {
    publisher: ::zenoh::pubsub::Publisher<'static>,
    gid: [u8; 16],
    seq: Cell<i64>,
    _token: ::zenoh::liveliness::LivelinessToken,
}

impl Pub {
    fn put(&self, payload: Vec<u8>) -> bool {
        let seq = self.seq.get() + 1;
        self.seq.set(seq);
        let att = mapping::attachment(seq, now_ns(), &self.gid);
        self.publisher
            .put(payload)
            .attachment(att.to_vec())
            .wait()
            .is_ok()
    }
}

type Queryable =
    ::zenoh::query::Queryable<::zenoh::handlers::FifoChannelHandler<::zenoh::query::Query>>;

/// A service's queryable and its token.
struct Srv {
    queryable: Queryable,
    _token: ::zenoh::liveliness::LivelinessToken,
}

impl Srv {
    fn take(&self) -> Vec<::zenoh::query::Query> {
        let mut q = Vec::new();
        while let Ok(Some(query)) = self.queryable.try_recv() {
            q.push(query);
        }
        q
    }
}

/// Answers a query with `payload`: the reply's attachment carries the request's sequence
/// number and client GID (how the client matches it), our send time.
fn reply(query: &::zenoh::query::Query, payload: Vec<u8>) -> bool {
    let (seq, gid) = query
        .attachment()
        .and_then(|a| mapping::parse_attachment(&a.to_bytes()))
        .map_or((0, [0; 16]), |(s, _, g)| (s, g));
    query
        .reply(query.key_expr().clone(), payload)
        .attachment(mapping::attachment(seq, now_ns(), &gid).to_vec())
        .wait()
        .is_ok()
}

/// The request's CDR body, decoded.
fn request<T: serde::de::DeserializeOwned>(query: &::zenoh::query::Query) -> Option<T> {
    let bytes = query.payload()?.to_bytes();
    crate::iface::cdr::from_cdr(&bytes).ok()
}

/// A Trigger request waiting for its answer.
pub struct ZenohCall {
    pub service: Service,
    query: ::zenoh::query::Query,
}

/// rcl_interfaces/msg/Log, as `/rosout` carries it.
#[derive(serde::Serialize)]
struct Log {
    stamp: Time,
    level: u8,
    name: String,
    msg: String,
    file: String,
    function: String,
    line: u32,
}

const PARAM_SERVICES: [(&str, &str, &str); 6] = [
    ("list_parameters", "ListParameters", hashes::LIST_PARAMETERS),
    ("get_parameters", "GetParameters", hashes::GET_PARAMETERS),
    (
        "get_parameter_types",
        "GetParameterTypes",
        hashes::GET_PARAMETER_TYPES,
    ),
    ("set_parameters", "SetParameters", hashes::SET_PARAMETERS),
    (
        "set_parameters_atomically",
        "SetParametersAtomically",
        hashes::SET_PARAMETERS_ATOMICALLY,
    ),
    (
        "describe_parameters",
        "DescribeParameters",
        hashes::DESCRIBE_PARAMETERS,
    ),
];

const TRIGGERS: [(Service, &str); 4] = [
    (Service::CalibrateGyro, "calibrate_gyro"),
    (Service::Reset, "reset"),
    (Service::SelfTest, "self_test"),
    (Service::GyroAutonull, "gyro_autonull"),
];

pub struct ZenohNode {
    // Field order = drop order: the entities and their tokens, then the node's token,
    // then the session (rmw_zenoh drops the node token last: peers forget the node then).
    publishers: [Option<Pub>; TOPICS],
    rosout: Pub,
    parameter_events: Pub,
    triggers: Vec<(Service, Srv)>,
    params: Vec<Srv>,
    desk: RefCell<ps::ParamDesk<::zenoh::query::Query>>,
    clock: Option<(
        ::zenoh::pubsub::Subscriber<::zenoh::handlers::FifoChannelHandler<::zenoh::sample::Sample>>,
        ::zenoh::liveliness::LivelinessToken,
    )>,
    others:
        ::zenoh::pubsub::Subscriber<::zenoh::handlers::FifoChannelHandler<::zenoh::sample::Sample>>,
    seen: RefCell<Vec<String>>,
    fqn: String,
    node_name: String,
    /// The router's id once one answered; when it was first missed.
    router: RefCell<(Option<String>, Option<Instant>)>,
    endpoints: String,
    _node_token: ::zenoh::liveliness::LivelinessToken,
    session: ::zenoh::Session,
}

/// The enclave rcl would give the node (`ROS_SECURITY_ENCLAVE_OVERRIDE`, else `/`).
fn enclave() -> String {
    std::env::var("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .ok()
        .filter(|e| !e.is_empty())
        .unwrap_or_else(|| "/".into())
}

/// The session and the node's place in the graph, as both Zenoh nodes (the driver and
/// `trifuse filter`) open them.
struct Graph {
    session: ::zenoh::Session,
    /// The router's id, if one answered the start-up checks.
    router: Option<String>,
    /// The connect endpoints, for messages.
    endpoints: String,
    key: NodeKey,
    node_token: ::zenoh::liveliness::LivelinessToken,
}

impl Graph {
    /// Opens the session (rmw_zenoh's configuration and environment), waits for a
    /// router as `ZENOH_ROUTER_CHECK_ATTEMPTS` says (`log` hears how it went), and
    /// declares the node's token.
    fn open(cfg: &RosConfig, log: &mut dyn FnMut(bool, String)) -> Result<Self, ZenohError> {
        // SROS2 is DDS Security: Enforce refuses Zenoh, Permissive says it is unsecured.
        use crate::ros::security::{Security, SecurityError};
        let sec = Security::resolve(
            &cfg.security,
            cfg.enclave_arg.as_deref(),
            Err(SecurityError::Zenoh),
        )?;
        if let Some(line) = sec.log_line() {
            log(line.0, line.1);
        }
        // RUST_LOG=zenoh=debug shows the session's own log (nothing without RUST_LOG).
        ::zenoh::try_init_log_from_env();
        let (config, skipped) = session_config()?;
        for s in skipped {
            log(true, format!("ZENOH_CONFIG_OVERRIDE: skipped {s}"));
        }
        let endpoints = config
            .get_json("connect/endpoints")
            .unwrap_or_else(|_| "[]".into());
        let session = ::zenoh::open(config)
            .wait()
            .map_err(|e| ZenohError::Open(e.to_string()))?;
        let check =
            RouterCheck::from_env(std::env::var("ZENOH_ROUTER_CHECK_ATTEMPTS").ok().as_deref());
        let router = wait_for_router(&session, check);
        match (&router, check) {
            (Some(z), _) => log(false, format!("zenoh: connected to router {z}")),
            (None, RouterCheck::Skip) => {}
            (None, _) => log(
                true,
                format!("zenoh: no router answered on {endpoints}; going on (rmw_zenohd, or ZENOH_SESSION_CONFIG_URI / ZENOH_CONFIG_OVERRIDE for another)"),
            ),
        }
        let key = NodeKey {
            domain: cfg.domain_id,
            zid: session.zid().to_string(),
            nid: 0,
            enclave: enclave(),
            namespace: cfg.namespace.clone(),
            name: cfg.node_name.clone(),
        };
        let node_token = declare(
            "the node's liveliness token",
            session.liveliness().declare_token(key.node_token()).wait(),
        )?;
        Ok(Graph {
            session,
            router,
            endpoints,
            key,
            node_token,
        })
    }
}

/// A publisher of `name` with its token (entity `eid` of the node `key`).
fn declare_pub(
    session: &::zenoh::Session,
    key: &NodeKey,
    eid: u64,
    name: &str,
    ros_type: &str,
    hash: &str,
    qos: QosKey,
) -> Result<Pub, ZenohError> {
    let token_key = key.entity_token(eid, EntityKind::Publisher, name, ros_type, hash, &qos);
    let gid = xxhash_rust::xxh3::xxh3_128(token_key.as_bytes()).to_le_bytes();
    let publisher = declare(
        name,
        session
            .declare_publisher(mapping::data_key(key.domain, name, ros_type, hash))
            .congestion_control(::zenoh::qos::CongestionControl::Drop)
            .wait(),
    )?;
    let token = declare(name, session.liveliness().declare_token(token_key).wait())?;
    Ok(Pub {
        publisher,
        gid,
        seq: Cell::new(0),
        _token: token,
    })
}

type Samples =
    ::zenoh::pubsub::Subscriber<::zenoh::handlers::FifoChannelHandler<::zenoh::sample::Sample>>;

/// A subscriber of `name` with its token. It listens to any hash (`*`): a publisher of
/// another distribution's definition still reaches it, as rmw_zenoh's subscribers do.
fn declare_sub(
    session: &::zenoh::Session,
    key: &NodeKey,
    eid: u64,
    name: &str,
    ros_type: &str,
    hash: &str,
    qos: QosKey,
) -> Result<(Samples, ::zenoh::liveliness::LivelinessToken), ZenohError> {
    let token_key = key.entity_token(eid, EntityKind::Subscription, name, ros_type, hash, &qos);
    let sub = declare(
        name,
        session
            .declare_subscriber(mapping::data_key(key.domain, name, ros_type, "*"))
            .wait(),
    )?;
    let token = declare(name, session.liveliness().declare_token(token_key).wait())?;
    Ok((sub, token))
}

/// The QoS of a catalogue topic (its intent, then the override parameters).
fn qos_key(t: &crate::iface::catalogue::Topic, name: &str, cfg: &RosConfig) -> QosKey {
    let q = crate::iface::qos::apply(t.qos.qos(), name, &cfg.qos_overrides);
    QosKey {
        reliable: q.reliable,
        transient_local: q.transient_local,
        depth: match q.history {
            crate::iface::qos::History::KeepLast(d) => Some(d as u32),
            crate::iface::qos::History::KeepAll => None,
        },
        lifespan_s: None,
    }
}

fn hash_of(t: &crate::iface::catalogue::Topic) -> Result<String, ZenohError> {
    t.msg
        .hash()
        .map_err(|e| ZenohError::Hash(t.msg.type_name(), e.to_string()))
}

/// `trifuse filter` on Zenoh: the raw-IMU and field topics in, the orientation out, as
/// the DDS filter node (`app::filter_node`) names them.
pub struct ZenohFilterIo {
    raw: (Samples, ::zenoh::liveliness::LivelinessToken),
    mag: (Samples, ::zenoh::liveliness::LivelinessToken),
    out: Pub,
    _node_token: ::zenoh::liveliness::LivelinessToken,
    _session: ::zenoh::Session,
}

impl ZenohFilterIo {
    pub fn new(cfg: &RosConfig, log: &mut dyn FnMut(bool, String)) -> Result<Self, ZenohError> {
        let g = Graph::open(cfg, log)?;
        let (raw_t, mag_t, out_t) = (
            crate::iface::catalogue::topic(TopicId::ImuRaw),
            crate::iface::catalogue::topic(TopicId::Mag),
            crate::iface::catalogue::topic(TopicId::Imu),
        );
        // Sensor-data QoS in (best effort, keep last 5), as the DDS filter subscribes.
        let sensor = QosKey {
            reliable: false,
            ..QosKey::reliable(5)
        };
        let sub = |t: &crate::iface::catalogue::Topic, eid| {
            let name = t.resolve(&cfg.namespace, &cfg.remaps);
            declare_sub(
                &g.session,
                &g.key,
                eid,
                &name,
                &t.msg.type_name(),
                &hash_of(t)?,
                sensor,
            )
        };
        let raw = sub(raw_t, 1)?;
        let mag = sub(mag_t, 2)?;
        let out_name = out_t.resolve(&cfg.namespace, &cfg.remaps);
        let out = declare_pub(
            &g.session,
            &g.key,
            3,
            &out_name,
            &out_t.msg.type_name(),
            &hash_of(out_t)?,
            qos_key(out_t, &out_name, cfg),
        )?;
        Ok(ZenohFilterIo {
            raw,
            mag,
            out,
            _node_token: g.node_token,
            _session: g.session,
        })
    }

    /// The next raw IMU message, if one arrived (one that does not decode is skipped).
    pub fn take_raw(&self) -> Option<crate::iface::msgs::Imu> {
        take_decoded(&self.raw.0)
    }

    pub fn take_mag(&self) -> Option<crate::iface::msgs::MagneticField> {
        take_decoded(&self.mag.0)
    }

    /// Publishes one orientation message; false when the put failed.
    pub fn publish(&self, m: &crate::iface::msgs::Imu) -> bool {
        self.out.put(crate::iface::cdr::to_cdr(&MsgRef::Imu(m)))
    }
}

fn take_decoded<T: serde::de::DeserializeOwned>(sub: &Samples) -> Option<T> {
    while let Ok(Some(s)) = sub.try_recv() {
        if let Ok(m) = crate::iface::cdr::from_cdr::<T>(&s.payload().to_bytes()) {
            return Some(m);
        }
    }
    None
}

impl ZenohNode {
    /// Opens the session, waits for a router as `ZENOH_ROUTER_CHECK_ATTEMPTS` says
    /// (`log` hears how it went), and declares the node's entities.
    pub fn new(cfg: &RosConfig, log: &mut dyn FnMut(bool, String)) -> Result<Self, ZenohError> {
        let Graph {
            session,
            router,
            endpoints,
            key,
            node_token,
        } = Graph::open(cfg, log)?;
        let domain = cfg.domain_id;
        let mut eid = 0;
        let mut next = || {
            eid += 1;
            eid
        };
        let publisher = |name: &str, ros_type: &str, hash: &str, qos: QosKey, eid: u64| {
            declare_pub(&session, &key, eid, name, ros_type, hash, qos)
        };
        let mut publishers: [Option<Pub>; TOPICS] = std::array::from_fn(|_| None);
        for t in CATALOGUE.iter().filter(|t| t.is_published(cfg.publish_tf)) {
            let name = t.resolve(&cfg.namespace, &cfg.remaps);
            let qos = qos_key(t, &name, cfg);
            let hash = hash_of(t)?;
            publishers[t.id as usize] =
                Some(publisher(&name, &t.msg.type_name(), &hash, qos, next())?);
        }
        let rosout = publisher(
            "/rosout",
            "rcl_interfaces/msg/Log",
            hashes::LOG,
            QosKey::reliable(1000),
            next(),
        )?;
        let parameter_events = publisher(
            "/parameter_events",
            "rcl_interfaces/msg/ParameterEvent",
            hashes::PARAMETER_EVENT,
            QosKey::reliable(1000),
            next(),
        )?;
        let node_path = format!("{}/{}", cfg.namespace.trim_end_matches('/'), cfg.node_name);
        let server = |srv: &str, ros_type: &str, hash: &str, eid: u64| {
            let name = format!("{node_path}/{srv}");
            let token_key = key.entity_token(
                eid,
                EntityKind::Server,
                &name,
                ros_type,
                hash,
                &QosKey::reliable(10),
            );
            let queryable = declare(
                &name,
                session
                    .declare_queryable(mapping::data_key(domain, &name, ros_type, hash))
                    .complete(true)
                    .wait(),
            )?;
            let token = declare(&name, session.liveliness().declare_token(token_key).wait())?;
            Ok::<_, ZenohError>(Srv {
                queryable,
                _token: token,
            })
        };
        let mut triggers = Vec::new();
        for (service, srv) in TRIGGERS {
            triggers.push((
                service,
                server(srv, "std_srvs/srv/Trigger", hashes::TRIGGER, next())?,
            ));
        }
        let mut params = Vec::new();
        for (srv, ty, hash) in PARAM_SERVICES {
            params.push(server(
                srv,
                &format!("rcl_interfaces/srv/{ty}"),
                hash,
                next(),
            )?);
        }
        let clock = if cfg.use_sim_time {
            let ty = Clock::type_name();
            let hash = crate::iface::catalogue::MsgType::of::<Clock>()
                .hash()
                .map_err(|e| ZenohError::Hash(ty.clone(), e.to_string()))?;
            let qos = QosKey {
                reliable: false,
                ..QosKey::reliable(1)
            };
            Some(declare_sub(
                &session,
                &key,
                next(),
                "/clock",
                &ty,
                &hash,
                qos,
            )?)
        } else {
            None
        };
        // Other nodes of this name: their NN tokens, now and later.
        let others = declare(
            "the graph watch",
            session
                .liveliness()
                .declare_subscriber(format!(
                    "{}/*/*/*/NN/*/{}/{}",
                    mapping::graph_prefix(domain),
                    mapping::mangle(&cfg.namespace),
                    mapping::mangle(&cfg.node_name)
                ))
                .history(true)
                .wait(),
        )?;
        Ok(ZenohNode {
            publishers,
            rosout,
            parameter_events,
            triggers,
            params,
            desk: RefCell::new(ps::ParamDesk::default()),
            clock,
            others,
            seen: RefCell::new(vec![key.zid.clone()]),
            fqn: node_path,
            node_name: cfg.node_name.clone(),
            router: RefCell::new((router, None)),
            endpoints,
            _node_token: node_token,
            session,
        })
    }

    /// One sample's messages on their topics; returns the puts that failed.
    pub fn publish(&self, m: &Messages) -> usize {
        m.iter()
            .filter_map(|(t, msg)| Some((self.publishers[t.id as usize].as_ref()?, msg)))
            .filter(|(p, msg)| !p.put(crate::iface::cdr::to_cdr(msg)))
            .count()
    }

    pub fn publish_diagnostics(&self, d: &DiagnosticArray) -> usize {
        let p = &self.publishers[TopicId::Diagnostics as usize];
        usize::from(
            p.as_ref()
                .is_some_and(|p| !p.put(crate::iface::cdr::to_cdr(&MsgRef::Diagnostics(d)))),
        )
    }

    pub fn log(&self, warn: bool, msg: &str) {
        use crate::edge::logging::{to_rosout, Level};
        if !to_rosout(if warn { Level::Warn } else { Level::Info }) {
            return;
        }
        let log = Log {
            stamp: Time::from_secs_f64(now_ns() as f64 * 1e-9),
            level: if warn { 30 } else { 20 },
            name: self.node_name.clone(),
            msg: msg.into(),
            file: file!().into(),
            function: "trifuse::app::run_loop".into(),
            line: line!(),
        };
        self.rosout.put(cdr(&log));
    }

    pub fn poll_services(&self) -> Vec<ZenohCall> {
        let mut calls = Vec::new();
        for (service, srv) in &self.triggers {
            for query in srv.take() {
                calls.push(ZenohCall {
                    service: *service,
                    query,
                });
            }
        }
        calls
    }

    pub fn respond(&self, call: ZenohCall, success: bool, message: String) -> bool {
        let resp = crate::iface::msgs::TriggerResponse { success, message };
        reply(&call.query, cdr(&resp))
    }

    fn answer(query: ::zenoh::query::Query, a: ps::ParamAnswer) {
        let payload = match a {
            ps::ParamAnswer::List(r) => cdr(&r),
            ps::ParamAnswer::Get(r) => cdr(&r),
            ps::ParamAnswer::GetTypes(r) => cdr(&r),
            ps::ParamAnswer::Describe(r) => cdr(&r),
            ps::ParamAnswer::Set(r) => cdr(&r),
            ps::ParamAnswer::SetAtomically(r) => cdr(&r),
        };
        // A failed reply means the client left.
        let _ = reply(&query, payload);
    }

    pub fn serve_parameters(
        &self,
        params: &mut crate::params::Params,
        device: ps::AskDevice<'_>,
    ) -> Vec<(String, String)> {
        let mut changed = Vec::new();
        let mut desk = self.desk.borrow_mut();
        for (i, srv) in self.params.iter().enumerate() {
            for query in srv.take() {
                let call = match i {
                    0 => request(&query).map(ps::ParamCall::List),
                    1 => request(&query).map(ps::ParamCall::Get),
                    2 => request(&query).map(ps::ParamCall::GetTypes),
                    3 => request(&query).map(ps::ParamCall::Set),
                    4 => request(&query).map(ps::ParamCall::SetAtomically),
                    _ => request(&query).map(ps::ParamCall::Describe),
                };
                let Some(call) = call else {
                    // Not a request of this service: an error reply, not a guess.
                    let _ = query
                        .reply_err(b"trifuse: not a CDR request of this service".to_vec())
                        .wait();
                    continue;
                };
                if let Some((q, a)) = desk.take(params, query, call, device, &mut changed) {
                    Self::answer(q, a);
                }
            }
        }
        drop(desk);
        self.changed_values(params, changed)
    }

    pub fn complete_sets(
        &self,
        params: &mut crate::params::Params,
        done: &[(RequestId, Outcome)],
    ) -> Vec<(String, String)> {
        let mut changed = Vec::new();
        let answers = self.desk.borrow_mut().complete(params, done, &mut changed);
        for (q, a) in answers {
            Self::answer(q, a);
        }
        self.changed_values(params, changed)
    }

    fn changed_values(
        &self,
        params: &crate::params::Params,
        changed: Vec<String>,
    ) -> Vec<(String, String)> {
        if !changed.is_empty() {
            let event = ps::event(params, &changed, &self.fqn, now_ns() as f64 * 1e-9);
            self.parameter_events.put(cdr(&event));
        }
        ps::with_values(params, changed)
    }

    /// Other sessions announcing a node of this name.
    pub fn duplicate_names(&self) -> Vec<String> {
        let mut lines = Vec::new();
        while let Ok(Some(s)) = self.others.try_recv() {
            if s.kind() != ::zenoh::sample::SampleKind::Put {
                continue;
            }
            let zid = s
                .key_expr()
                .as_str()
                .split('/')
                .nth(2)
                .unwrap_or("")
                .to_string();
            let mut seen = self.seen.borrow_mut();
            if !seen.contains(&zid) {
                lines.push(format!(
                    "another node named {} is on the ROS graph (Zenoh session {zid}): node names must be unique; give one another name or namespace (--ros-args -r __node:=<name> or -r __ns:=<namespace>)",
                    self.fqn
                ));
                seen.push(zid);
            }
        }
        lines
    }

    pub fn poll_clock(&self) -> Option<Time> {
        let (sub, _) = self.clock.as_ref()?;
        let mut latest = None;
        while let Ok(Some(s)) = sub.try_recv() {
            if let Ok(c) = crate::iface::cdr::from_cdr::<Clock>(&s.payload().to_bytes()) {
                latest = Some(c.clock);
            }
        }
        latest
    }

    /// The router link for `/diagnostics` ("trifuse: zenoh"), and a log line when it
    /// changed.
    pub fn status(&self) -> (DiagnosticStatus, Option<(bool, String)>) {
        let now = self.router_zid();
        let mut r = self.router.borrow_mut();
        let line = match (&r.0, &now) {
            (None, Some(z)) => Some((false, format!("zenoh: connected to router {z}"))),
            (Some(z), None) => Some((
                true,
                format!("zenoh: lost router {z}; retrying {}", self.endpoints),
            )),
            _ => None,
        };
        if now.is_none() && r.1.is_none() {
            r.1 = Some(Instant::now());
        }
        r.0 = now.clone();
        let (level, message) = match &now {
            Some(z) => (0u8, format!("connected to router {z}")),
            None => (1u8, format!("no router: retrying {}", self.endpoints)),
        };
        let status = DiagnosticStatus {
            level,
            name: "trifuse: zenoh".into(),
            message,
            hardware_id: self.session.zid().to_string(),
            values: vec![
                KeyValue {
                    key: "session".into(),
                    value: self.session.zid().to_string(),
                },
                KeyValue {
                    key: "router".into(),
                    value: now.unwrap_or_default(),
                },
                KeyValue {
                    key: "peers".into(),
                    value: self.session.info().peers_zid().wait().count().to_string(),
                },
            ],
        };
        (status, line)
    }

    fn router_zid(&self) -> Option<String> {
        self.session
            .info()
            .routers_zid()
            .wait()
            .next()
            .map(|z| z.to_string())
    }
}

/// Checks for a router as `check` says, one check a second (rmw_zenoh's interval).
fn wait_for_router(session: &::zenoh::Session, check: RouterCheck) -> Option<String> {
    let attempts = match check {
        RouterCheck::Skip => return None,
        RouterCheck::Attempts(n) => Some(n),
        RouterCheck::Forever => None,
    };
    let mut tried = 0u32;
    loop {
        if let Some(z) = session.info().routers_zid().wait().next() {
            return Some(z.to_string());
        }
        tried += 1;
        if attempts.is_some_and(|n| tried >= n) || crate::edge::signals::stop_requested() {
            return None;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
}
