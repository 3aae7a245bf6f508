//! DDS node and publishers (ros2-client 0.12): one publisher per published topic of
//! the catalogue (`iface::catalogue`). Topic names are built absolute from the namespace
//! (a relative name in a root-namespace node becomes `rt//imu/data`).

use super::security::Security;
use crate::iface::catalogue::{MsgRef, MsgType, Topic, TopicId, CATALOGUE, TOPICS};
use crate::iface::convert::Messages;
use crate::iface::msgs::{
    Clock, DiagnosticArray, Imu, MagneticField, Temperature, TfMessage, Time, TriggerRequest,
    TriggerResponse,
};
use crate::iface::schema::RosType;
use ros2_client::{
    qos::History, Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Server, ServiceMapping, ServiceTypeName,
};
use std::net::Ipv4Addr;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum RosError {
    #[error("DDS participant (domain {domain}): {reason}")]
    Participant { domain: u16, reason: String },
    #[error(
        "ROS_DOMAIN_ID={value:?} is not a ROS domain id (0..232); unset it or give one in range"
    )]
    DomainId { value: String },
    #[error("ROS name '{name}': {reason}")]
    Name { name: String, reason: String },
    #[error("creating {what}: {reason}")]
    Create { what: String, reason: String },
    #[error("security: {0}")]
    Security(#[from] super::security::SecurityError),
    #[error("security: the DDS participant refused enclave '{enclave}' ({dir}): {reason}")]
    SecureParticipant {
        enclave: String,
        dir: String,
        reason: String,
    },
}

/// Where the node lives on the DDS graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosConfig {
    pub domain_id: u16,
    /// Announce and send only on 127.0.0.1 (ROS_LOCALHOST_ONLY, and the demo's default).
    pub localhost_only: bool,
    /// Absolute namespace, e.g. `/` or `/robot1`.
    pub namespace: String,
    pub node_name: String,
    /// Take time from `/clock` (parameter use_sim_time).
    pub use_sim_time: bool,
    /// Topic remaps (`-r from:=to`).
    pub remaps: Vec<(String, String)>,
    /// Request/reply mapping of the Trigger services (`service_mapping` parameter):
    /// Enhanced is what rmw_fastrtps (ROS 2's default RMW) speaks, Cyclone what
    /// rmw_cyclonedds speaks. One per node: the two share topic names and a server of
    /// one mapping would misread the other's requests.
    pub service_mapping: ServiceMapping,
    /// Create the `/tf` publisher (`publish_tf`).
    pub publish_tf: bool,
    /// QoS override parameters (`qos_overrides./<topic>.publisher.<policy>`).
    pub qos_overrides: Vec<crate::iface::qos::Override>,
    /// Serve the lifecycle_msgs interface (`lifecycle`): the node starts unconfigured.
    pub lifecycle: bool,
    /// SROS2: the security variables (`ROS_SECURITY_*`) and `--enclave`
    /// (`security.rs`); resolved when the participant is made.
    pub security: super::security::SecurityEnv,
    pub enclave_arg: Option<String>,
}

/// The node's std_srvs/Trigger services.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Service {
    /// `~/calibrate_gyro`: measure the gyro offset at standstill now.
    CalibrateGyro,
    /// `~/reset`: restart the orientation filter.
    Reset,
    /// `~/self_test`: the ADIS16350's internal self-test on a v2 board.
    SelfTest,
    /// `~/gyro_autonull`: the ADIS16350's gyro auto-null on a v2 board, at standstill.
    GyroAutonull,
}

use super::param_services as ps;

/// The rcl_interfaces parameter services of the node.
struct ParamServers {
    list: Server<ps::ListParametersRequest, ps::ListParametersResponse>,
    get: Server<ps::GetParametersRequest, ps::GetParametersResponse>,
    get_types: Server<ps::GetParameterTypesRequest, ps::GetParameterTypesResponse>,
    set: Server<ps::SetParametersRequest, ps::SetParametersResponse>,
    set_atomically: Server<ps::SetParametersAtomicallyRequest, ps::SetParametersAtomicallyResponse>,
    describe: Server<ps::DescribeParametersRequest, ps::DescribeParametersResponse>,
}

/// A request to answer with [`RosNode::respond`].
pub struct ServiceCall {
    pub service: Service,
    id: ros2_client::RmwRequestId,
}

impl RosConfig {
    /// Absolute name of one of the node's relative topics, remaps applied.
    pub fn topic_name(&self, base: &str) -> String {
        crate::iface::names::remap(&self.remaps, base, &self.namespace)
    }
}

impl RosConfig {
    /// The parameters that shape the node's graph entities: `/tf`, the service
    /// mapping and the QoS overrides.
    pub fn apply_params(&mut self, p: &crate::params::Params) {
        let r = p.settings().ros;
        self.publish_tf = r.publish_tf;
        self.service_mapping = if r.service_mapping_cyclone {
            ServiceMapping::Cyclone
        } else {
            ServiceMapping::Enhanced
        };
        self.qos_overrides = r.qos_overrides;
        self.lifecycle = r.lifecycle;
    }

    /// Domain and localhost-only from the environment, as rclcpp reads them.
    pub fn from_env(node_name: &str) -> Result<Self, RosError> {
        let domain_id = domain_id_from_env()?;
        let localhost_only = std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v == "1")
            || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").is_ok_and(|v| v == "LOCALHOST");
        Ok(RosConfig {
            domain_id,
            localhost_only,
            namespace: "/".into(),
            node_name: node_name.into(),
            use_sim_time: false,
            remaps: Vec::new(),
            service_mapping: ServiceMapping::Enhanced,
            publish_tf: false,
            qos_overrides: Vec::new(),
            lifecycle: false,
            security: super::security::SecurityEnv::from_env(),
            enclave_arg: None,
        })
    }
}

/// `ROS_DOMAIN_ID` as rcl reads it: unset or empty is 0, else 0..=232.
pub fn domain_id_from_env() -> Result<u16, RosError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or(RosError::DomainId { value: s }),
        _ => Ok(0),
    }
}

/// Watches `ros_discovery_info` (rmw_dds_common/ParticipantEntitiesInfo, which every
/// ROS 2 participant publishes with the names of its nodes) for another participant
/// announcing this node's fully qualified name. ROS 2 node names must be unique; rcl
/// warns about a duplicate too (on its /rosout logger).
struct NameWatch {
    reader: std::cell::RefCell<
        rustdds::no_key::DataReader<
            ros2_client::entities_info::ParticipantEntitiesInfo,
            rustdds::CDRDeserializerAdapter<ros2_client::entities_info::ParticipantEntitiesInfo>,
        >,
    >,
    own: ros2_client::gid::Gid,
    fqn: String,
    /// Participants already reported.
    seen: std::cell::RefCell<Vec<ros2_client::gid::Gid>>,
    _subscriber: rustdds::Subscriber,
}

impl NameWatch {
    fn new(context: &Context, fqn: String) -> Result<Self, RosError> {
        use ros2_client::builtin_topics::ros_discovery as rd;
        let dp = context.domain_participant();
        let topic = create(
            rd::TOPIC_NAME,
            dp.create_topic(
                rd::TOPIC_NAME.to_string(),
                rd::TYPE_NAME.to_string(),
                &rd::QOS_PUB,
                rustdds::TopicKind::NoKey,
            ),
        )?;
        let subscriber = create(
            "ros_discovery_info subscriber",
            dp.create_subscriber(&rd::QOS_PUB),
        )?;
        // The topic has no key, so every participant's sample lands in one instance:
        // keep many, or the newest (often our own) hides the others.
        let qos = rd::QOS_PUB.modify_by(
            &rustdds::QosPolicyBuilder::new()
                .history(rustdds::policy::History::KeepLast { depth: 64 })
                .build(),
        );
        let reader = create(
            "ros_discovery_info reader",
            subscriber.create_datareader_no_key_cdr(&topic, Some(qos)),
        )?;
        Ok(NameWatch {
            reader: std::cell::RefCell::new(reader),
            own: ros2_client::gid::Gid::from(rustdds::RTPSEntity::guid(&dp)),
            fqn,
            seen: std::cell::RefCell::new(Vec::new()),
            _subscriber: subscriber,
        })
    }

    /// Participants newly seen announcing our name.
    fn poll(&self) -> Vec<String> {
        let mut found = Vec::new();
        let mut reader = self.reader.borrow_mut();
        while let Ok(Some(sample)) = reader.take_next_sample() {
            let info = sample.value();
            let gid = info.gid();
            if gid == self.own {
                continue;
            }
            let same = info
                .nodes()
                .iter()
                .any(|n| n.fully_qualified_name() == self.fqn);
            let mut seen = self.seen.borrow_mut();
            if same && !seen.contains(&gid) {
                seen.push(gid);
                found.push(format!("{gid:?}"));
            } else if !same {
                // That participant renamed or dropped the node: report it again if it
                // comes back.
                seen.retain(|g| *g != gid);
            }
        }
        found
    }
}

/// A typed DDS writer for one catalogue topic.
enum AnyPublisher {
    Imu(Publisher<Imu>),
    Mag(Publisher<MagneticField>),
    Temperature(Publisher<Temperature>),
    Diagnostics(Publisher<DiagnosticArray>),
    Tf(Publisher<TfMessage>),
}

impl AnyPublisher {
    /// The writer of `msg`'s type on `topic`.
    fn new(
        node: &mut Node,
        topic: &rustdds::Topic,
        name: &str,
        msg: &MsgType,
    ) -> Result<Self, RosError> {
        let what = || format!("{name} publisher");
        let e = |e: ros2_client::CreateError| RosError::Create {
            what: what(),
            reason: format!("{e:?}"),
        };
        Ok(if msg.name == Imu::NAME {
            AnyPublisher::Imu(node.create_publisher(topic, None).map_err(e)?)
        } else if msg.name == MagneticField::NAME {
            AnyPublisher::Mag(node.create_publisher(topic, None).map_err(e)?)
        } else if msg.name == Temperature::NAME {
            AnyPublisher::Temperature(node.create_publisher(topic, None).map_err(e)?)
        } else if msg.name == DiagnosticArray::NAME {
            AnyPublisher::Diagnostics(node.create_publisher(topic, None).map_err(e)?)
        } else if msg.name == TfMessage::NAME {
            AnyPublisher::Tf(node.create_publisher(topic, None).map_err(e)?)
        } else {
            return Err(RosError::Create {
                what: what(),
                reason: format!("no DDS writer for {msg:?}"),
            });
        })
    }

    /// Writes `m`; false when the write failed (or `m` is not this writer's type).
    fn publish(&self, m: MsgRef<'_>) -> bool {
        match (self, m) {
            (AnyPublisher::Imu(p), MsgRef::Imu(m)) => p.publish(m.clone()).is_ok(),
            (AnyPublisher::Mag(p), MsgRef::Mag(m)) => p.publish(m.clone()).is_ok(),
            (AnyPublisher::Temperature(p), MsgRef::Temperature(m)) => p.publish(m.clone()).is_ok(),
            (AnyPublisher::Diagnostics(p), MsgRef::Diagnostics(m)) => p.publish(m.clone()).is_ok(),
            (AnyPublisher::Tf(p), MsgRef::Tf(m)) => p.publish(m.clone()).is_ok(),
            _ => false,
        }
    }
}

pub struct RosNode {
    // Field order = drop order: publishers before the node and context.
    /// Each published topic's writer, by `TopicId`.
    publishers: [Option<AnyPublisher>; TOPICS],
    calibrate_gyro: Server<TriggerRequest, TriggerResponse>,
    reset: Server<TriggerRequest, TriggerResponse>,
    self_test: Server<TriggerRequest, TriggerResponse>,
    gyro_autonull: Server<TriggerRequest, TriggerResponse>,
    params: ParamServers,
    /// The parameter services' logic; sets of device parameters wait there.
    desk: std::cell::RefCell<ps::ParamDesk<ros2_client::RmwRequestId>>,
    /// `/parameter_events`, after each accepted remote set.
    parameter_events: Publisher<ps::ParameterEvent>,
    lifecycle: Option<super::lifecycle_services::LifecycleServers>,
    clock: Option<ros2_client::Subscription<Clock>>,
    graph: NameWatch,
    security: Security,
    _node: Node,
    _context: Context,
}

pub(crate) fn create<T>(what: &str, r: Result<T, impl std::fmt::Debug>) -> Result<T, RosError> {
    r.map_err(|e| RosError::Create {
        what: what.into(),
        reason: format!("{e:?}"),
    })
}

/// The DDS participant, context and node for `cfg` (domain, localhost-only, name,
/// security); ros2-client's own parameter services are off (ours answer,
/// `param_services`).
pub fn open_node(cfg: &RosConfig) -> Result<(Context, Node, Security), RosError> {
    let built = if cfg!(feature = "security") {
        Ok(())
    } else {
        Err(super::security::SecurityError::NotBuilt)
    };
    let security = Security::resolve(&cfg.security, cfg.enclave_arg.as_deref(), built)?;
    {
        use crate::edge::logging::{console, Level};
        if let Some((warn, line)) = security.log_line() {
            console(if warn { Level::Warn } else { Level::Info }, &line);
        }
        if let Security::On(e) = &security {
            if let Some(w) = e.governance.payload_warning() {
                console(Level::Warn, &w);
            }
        }
    }
    let participant = {
        let mut b = rustdds::DomainParticipantBuilder::new(cfg.domain_id);
        if cfg.localhost_only {
            b = b.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        #[cfg(feature = "security")]
        if let Security::On(e) = &security {
            // sros2 writes unencrypted keys: no password.
            b = b.builtin_security(
                rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
                    &e.dir,
                    String::new(),
                ),
            );
        }
        b.build().map_err(|err| match &security {
            Security::On(e) => RosError::SecureParticipant {
                enclave: e.name.clone(),
                dir: e.dir.display().to_string(),
                reason: format!("{err:?}"),
            },
            _ => RosError::Participant {
                domain: cfg.domain_id,
                reason: format!("{err:?}"),
            },
        })?
    };
    let context = create("context", Context::from_domain_participant(participant))?;
    let node_name = NodeName::new(&cfg.namespace, &cfg.node_name).map_err(|e| RosError::Name {
        name: cfg.node_name.clone(),
        reason: format!("{e:?}"),
    })?;
    let node = create(
        "node",
        context.new_node(
            node_name,
            NodeOptions::new()
                .enable_rosout(true)
                .start_parameter_services(false),
        ),
    )?;
    Ok((context, node, security))
}

/// A server for the private service `<node_path>/<leaf>` of type `pkg/srv/ty`.
pub(crate) fn server<Req, Resp>(
    node: &mut Node,
    cfg: &RosConfig,
    node_path: &str,
    leaf: &str,
    (pkg, ty): (&str, &str),
    qos: &QosProfile,
) -> Result<Server<Req, Resp>, RosError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let full = format!("{node_path}/{leaf}");
    let name = Name::new(node_path, leaf).map_err(|e| RosError::Name {
        name: full.clone(),
        reason: format!("{e:?}"),
    })?;
    create(
        &full,
        node.create_server(
            cfg.service_mapping,
            &name,
            &ServiceTypeName::new(pkg, ty),
            qos.clone(),
            qos.clone(),
        ),
    )
}
/// The DDS topic of catalogue entry `t` in the node's names (remaps applied), with QoS
/// `qos`.
pub fn dds_topic(
    node: &mut Node,
    cfg: &RosConfig,
    t: &Topic,
    qos: &QosProfile,
) -> Result<rustdds::Topic, RosError> {
    let full = t.resolve(&cfg.namespace, &cfg.remaps);
    let (parent, leaf) = full.rsplit_once('/').unwrap_or(("", &full));
    let name = Name::new(if parent.is_empty() { "/" } else { parent }, leaf).map_err(|e| {
        RosError::Name {
            name: full.clone(),
            reason: format!("{e:?}"),
        }
    })?;
    let (pkg, ty) = t.msg.name;
    create(
        &full,
        node.create_topic(&name, MessageTypeName::new(pkg, ty), qos),
    )
}

/// A writer for every published topic of the catalogue, with its QoS (overrides
/// applied): an override naming a topic the node does not publish is a typo, and
/// refused.
fn publishers(
    node: &mut Node,
    cfg: &RosConfig,
) -> Result<[Option<AnyPublisher>; TOPICS], RosError> {
    let published = || CATALOGUE.iter().filter(|t| t.is_published(cfg.publish_tf));
    let ours: Vec<String> = published()
        .filter(|t| t.qos.overridable())
        .map(|t| t.resolve(&cfg.namespace, &cfg.remaps))
        .collect();
    if let Some(o) = cfg.qos_overrides.iter().find(|o| !ours.contains(&o.topic)) {
        return Err(RosError::Name {
            name: format!("qos_overrides.{}", o.topic),
            reason: format!(
                "the node publishes no such topic (its sensor topics: {})",
                ours.join(", ")
            ),
        });
    }
    let mut writers: [Option<AnyPublisher>; TOPICS] = Default::default();
    for t in published() {
        let full = t.resolve(&cfg.namespace, &cfg.remaps);
        let qos = super::qos::publisher_qos(t.qos, &full, &cfg.qos_overrides);
        let topic = dds_topic(node, cfg, t, &qos)?;
        writers[t.id as usize] = Some(AnyPublisher::new(node, &topic, &full, &t.msg)?);
    }
    Ok(writers)
}

/// A global topic the node subscribes (`/clock`) of type `pkg/msg/ty`.
fn global_topic(
    node: &mut Node,
    leaf: &str,
    (pkg, ty): (&str, &str),
    qos: &QosProfile,
) -> Result<rustdds::Topic, RosError> {
    let full = format!("/{leaf}");
    let name = Name::new("/", leaf).map_err(|e| RosError::Name {
        name: full.clone(),
        reason: format!("{e:?}"),
    })?;
    create(
        &full,
        node.create_topic(&name, MessageTypeName::new(pkg, ty), qos),
    )
}

/// The rcl_interfaces parameter services, under the node's private names.
fn param_servers(
    node: &mut Node,
    cfg: &RosConfig,
    node_path: &str,
    q: &QosProfile,
) -> Result<ParamServers, RosError> {
    let rcl = |t| ("rcl_interfaces", t);
    Ok(ParamServers {
        list: server(
            node,
            cfg,
            node_path,
            "list_parameters",
            rcl("ListParameters"),
            q,
        )?,
        get: server(
            node,
            cfg,
            node_path,
            "get_parameters",
            rcl("GetParameters"),
            q,
        )?,
        get_types: server(
            node,
            cfg,
            node_path,
            "get_parameter_types",
            rcl("GetParameterTypes"),
            q,
        )?,
        set: server(
            node,
            cfg,
            node_path,
            "set_parameters",
            rcl("SetParameters"),
            q,
        )?,
        set_atomically: server(
            node,
            cfg,
            node_path,
            "set_parameters_atomically",
            rcl("SetParametersAtomically"),
            q,
        )?,
        describe: server(
            node,
            cfg,
            node_path,
            "describe_parameters",
            rcl("DescribeParameters"),
            q,
        )?,
    })
}

/// `/parameter_events`: rmw_qos_profile_parameter_events (reliable, volatile, keep last
/// 1000), as rclcpp's parameter service publishes it.
fn parameter_events_publisher(node: &mut Node) -> Result<Publisher<ps::ParameterEvent>, RosError> {
    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1000 });
    let t = global_topic(
        node,
        "parameter_events",
        ("rcl_interfaces", "ParameterEvent"),
        &qos,
    )?;
    create(
        "/parameter_events publisher",
        node.create_publisher(&t, None),
    )
}

/// `/clock` (use_sim_time): best effort keeps last 1 and matches reliable and
/// best-effort publishers.
fn clock_subscription(node: &mut Node) -> Result<ros2_client::Subscription<Clock>, RosError> {
    let qos = QosProfile::subscription_default().history(History::KeepLast { depth: 1 });
    let t = global_topic(node, "clock", ("rosgraph_msgs", "Clock"), &qos)?;
    create("/clock subscription", node.create_subscription(&t, None))
}

impl RosNode {
    pub fn new(cfg: &RosConfig) -> Result<Self, RosError> {
        let (context, mut node, security) = open_node(cfg)?;
        let publishers = publishers(&mut node, cfg)?;
        // Services are private names: /<ns>/<node>/calibrate_gyro.
        let node_path = format!("{}/{}", cfg.namespace.trim_end_matches('/'), cfg.node_name);
        // rmw_qos_profile_services_default: reliable, volatile, keep last 10.
        let q = &QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
        let trigger = ("std_srvs", "Trigger");
        let calibrate_gyro = server(&mut node, cfg, &node_path, "calibrate_gyro", trigger, q)?;
        let reset = server(&mut node, cfg, &node_path, "reset", trigger, q)?;
        let self_test = server(&mut node, cfg, &node_path, "self_test", trigger, q)?;
        let gyro_autonull = server(&mut node, cfg, &node_path, "gyro_autonull", trigger, q)?;
        let params = param_servers(&mut node, cfg, &node_path, q)?;
        let parameter_events = parameter_events_publisher(&mut node)?;
        let lifecycle = cfg
            .lifecycle
            .then(|| super::lifecycle_services::LifecycleServers::new(&mut node, cfg, &node_path))
            .transpose()?;
        let graph = NameWatch::new(&context, node.fully_qualified_name())?;
        let clock = cfg
            .use_sim_time
            .then(|| clock_subscription(&mut node))
            .transpose()?;
        Ok(RosNode {
            publishers,
            parameter_events,
            calibrate_gyro,
            reset,
            self_test,
            gyro_autonull,
            params,
            desk: std::cell::RefCell::new(ps::ParamDesk::default()),
            lifecycle,
            clock,
            graph,
            security,
            _node: node,
            _context: context,
        })
    }

    /// The security state (`security.rs`), for the log and `/diagnostics`.
    pub fn security(&self) -> &Security {
        &self.security
    }

    /// Requests that arrived since the last call.
    pub fn poll_services(&self) -> Vec<ServiceCall> {
        let mut calls = Vec::new();
        for (service, server) in [
            (Service::CalibrateGyro, &self.calibrate_gyro),
            (Service::Reset, &self.reset),
            (Service::SelfTest, &self.self_test),
            (Service::GyroAutonull, &self.gyro_autonull),
        ] {
            while let Ok(Some((id, _))) = server.receive_request() {
                calls.push(ServiceCall { service, id });
            }
        }
        calls
    }

    /// Logs to `/rosout` (rcl_interfaces/Log, as rclcpp's loggers do). `warn` selects
    /// WARN over INFO.
    pub fn log(&self, warn: bool, msg: &str) {
        use crate::edge::logging::{to_rosout, Level};
        use ros2_client::rosout::RosoutRaw;
        // `--log-level` and `--disable-rosout-logs` filter /rosout as they do stderr.
        if !to_rosout(if warn { Level::Warn } else { Level::Info }) {
            return;
        }
        let level = if warn {
            ros2_client::ros2::LogLevel::Warn
        } else {
            ros2_client::ros2::LogLevel::Info
        };
        self._node.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            level,
            self._node.base_name(),
            msg,
            file!(),
            "trifuse::app::run_loop",
            line!(),
        );
    }

    /// Answers the parameter services from `params` (remote sets are validated and
    /// applied there). A set that changes what a v2 board is set to goes to `device`
    /// first: given an id, the answer waits for the board ([`Self::complete_sets`]);
    /// given `None` (no v2 board), the set applies at once. Returns the names that
    /// changed, with their new values.
    pub fn serve_parameters(
        &self,
        params: &mut crate::params::Params,
        device: ps::AskDevice<'_>,
    ) -> Vec<(String, String)> {
        let s = &self.params;
        let mut calls = Vec::new();
        while let Ok(Some((id, r))) = s.list.receive_request() {
            calls.push((id, ps::ParamCall::List(r)));
        }
        while let Ok(Some((id, r))) = s.get.receive_request() {
            calls.push((id, ps::ParamCall::Get(r)));
        }
        while let Ok(Some((id, r))) = s.get_types.receive_request() {
            calls.push((id, ps::ParamCall::GetTypes(r)));
        }
        while let Ok(Some((id, r))) = s.describe.receive_request() {
            calls.push((id, ps::ParamCall::Describe(r)));
        }
        while let Ok(Some((id, r))) = s.set.receive_request() {
            calls.push((id, ps::ParamCall::Set(r)));
        }
        while let Ok(Some((id, r))) = s.set_atomically.receive_request() {
            calls.push((id, ps::ParamCall::SetAtomically(r)));
        }
        let mut changed = Vec::new();
        let mut desk = self.desk.borrow_mut();
        for (id, call) in calls {
            if let Some((id, answer)) = desk.take(params, id, call, device, &mut changed) {
                self.answer(id, answer);
            }
        }
        self.changed_values(params, changed)
    }

    /// Sends a parameter service's answer; a failed send means the client left.
    fn answer(&self, id: ros2_client::RmwRequestId, a: ps::ParamAnswer) {
        let s = &self.params;
        let _ = match a {
            ps::ParamAnswer::List(r) => s.list.send_response(id, r),
            ps::ParamAnswer::Get(r) => s.get.send_response(id, r),
            ps::ParamAnswer::GetTypes(r) => s.get_types.send_response(id, r),
            ps::ParamAnswer::Describe(r) => s.describe.send_response(id, r),
            ps::ParamAnswer::Set(r) => s.set.send_response(id, r),
            ps::ParamAnswer::SetAtomically(r) => s.set_atomically.send_response(id, r),
        };
    }

    /// Sets that waited for the board (`ps::ParamDesk::complete`). Returns the names
    /// that changed, with their new values.
    pub fn complete_sets(
        &self,
        params: &mut crate::params::Params,
        done: &[(crate::core::device::RequestId, crate::core::device::Outcome)],
    ) -> Vec<(String, String)> {
        let mut changed = Vec::new();
        let answers = self.desk.borrow_mut().complete(params, done, &mut changed);
        for (id, a) in answers {
            self.answer(id, a);
        }
        self.changed_values(params, changed)
    }

    /// Publishes the parameter event of `changed` and lists them with their values.
    fn changed_values(
        &self,
        params: &crate::params::Params,
        changed: Vec<String>,
    ) -> Vec<(String, String)> {
        if !changed.is_empty() {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            let event = ps::event(params, &changed, &self._node.fully_qualified_name(), now);
            // A failed write loses one event no one may listen to; the set stands.
            let _ = self.parameter_events.publish(event);
        }
        ps::with_values(params, changed)
    }

    /// Answers a request; a failed send is reported as false (the client may be gone).
    pub fn respond(&self, call: ServiceCall, success: bool, message: String) -> bool {
        let server = match call.service {
            Service::CalibrateGyro => &self.calibrate_gyro,
            Service::Reset => &self.reset,
            Service::SelfTest => &self.self_test,
            Service::GyroAutonull => &self.gyro_autonull,
        };
        server
            .send_response(call.id, TriggerResponse { success, message })
            .is_ok()
    }

    /// One line per other participant newly seen announcing this node's fully qualified
    /// name on `ros_discovery_info`.
    pub fn duplicate_names(&self) -> Vec<String> {
        self.graph
            .poll()
            .into_iter()
            .map(|gid| {
                format!(
                    "another node named {} is on the ROS graph (DDS participant {gid}): node names must be unique, so tools and services may reach the wrong one; give one another name or namespace (--ros-args -r __node:=<name> or -r __ns:=<namespace>)",
                    self.graph.fqn
                )
            })
            .collect()
    }

    /// Serves the lifecycle interface (nothing without `lifecycle`); `work` performs a
    /// transition's work (`lifecycle_services::LifecycleServers::serve`).
    pub fn serve_lifecycle(
        &self,
        lc: &mut crate::core::lifecycle::Lifecycle,
        work: impl FnMut(
            crate::core::lifecycle::Work,
        ) -> Result<String, crate::core::lifecycle::WorkError>,
    ) -> Vec<super::lifecycle_services::Changed> {
        self.lifecycle
            .as_ref()
            .map_or_else(Vec::new, |l| l.serve(lc, work))
    }

    /// The newest `/clock` time received since the last call (use_sim_time).
    pub fn poll_clock(&self) -> Option<Time> {
        let sub = self.clock.as_ref()?;
        let mut latest = None;
        while let Ok(Some((c, _))) = sub.take() {
            latest = Some(c.clock);
        }
        latest
    }

    /// Publishes one diagnostics message (a status not tied to a sample).
    pub fn publish_diagnostics(&self, d: &DiagnosticArray) -> usize {
        let w = &self.publishers[TopicId::Diagnostics as usize];
        usize::from(
            w.as_ref()
                .is_some_and(|w| !w.publish(MsgRef::Diagnostics(d))),
        )
    }

    /// Publishes one sample's messages, each on its topic's writer. A failed write (a
    /// best-effort drop, or a reliable window full of a stalled reader's unacknowledged
    /// samples: `ros::qos`) is counted, never waited for.
    pub fn publish(&self, m: &Messages) -> usize {
        m.iter()
            .filter_map(|(t, msg)| Some((self.publishers[t.id as usize].as_ref()?, msg)))
            .filter(|(w, msg)| !w.publish(*msg))
            .count()
    }
}
