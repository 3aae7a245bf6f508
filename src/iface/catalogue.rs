//! The one catalogue of what the node says: every output topic with its name, message
//! type (schema, hash), QoS intent, and whether it is published and recorded. The DDS
//! node, the recorder, the golden comparator, replay, the smoother, the filter node and
//! the CSV sink iterate it; none of them names a topic of its own (a test in `lib.rs`
//! scans the sources for topic names outside this file).
//!
//! Adding a topic: a [`TopicId`], an entry in [`CATALOGUE`] (its place is the order
//! in which the recorder writes and the golden comparator reads a sample's messages),
//! and, for a per-sample topic, its field in `convert::Messages` and [`Messages::get`].

use super::convert::Messages;
use super::msgs::{
    DiagnosticArray, Imu, MagneticField, QuaternionStamped, SerialChunk, Temperature, TfMessage,
};
use super::qos::QosIntent;
use super::schema::RosType;
use super::type_hash::TypeHashError;

/// A topic of the catalogue, by what it carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TopicId {
    /// Rates and forces as measured (corrected), no orientation.
    ImuRaw,
    /// The fused orientation with the rates and forces.
    Imu,
    /// The magnetic field.
    Mag,
    /// The sensor temperature, averaged.
    Temperature,
    /// The raw serial bytes (replay's input).
    Serial,
    /// The 1 Hz health report and the link's report.
    Diagnostics,
    /// The true orientation (simulated or recorded sources).
    Truth,
    /// The board's pose for tf2.
    Tf,
    /// The bytes the host sent to the board (v2 commands): a bag shows what was asked.
    SerialTx,
}

/// The number of topics: [`TopicId`] as `usize` indexes arrays of this length.
pub const TOPICS: usize = 9;

/// A message type by its names and schema.
#[derive(Clone, Copy)]
pub struct MsgType {
    /// `(pkg, Type)`.
    pub name: (&'static str, &'static str),
    schema: fn() -> String,
}

impl MsgType {
    pub const fn of<T: RosType>() -> Self {
        MsgType {
            name: T::NAME,
            schema: T::schema,
        }
    }
    /// `pkg/msg/Type`.
    pub fn type_name(&self) -> String {
        format!("{}/msg/{}", self.name.0, self.name.1)
    }
    /// The `ros2msg` schema text (rosbag2's layout: the type, then its dependencies).
    pub fn schema(&self) -> String {
        (self.schema)()
    }
    /// The REP-2011 type hash (`RIHS01_...`).
    pub fn hash(&self) -> Result<String, TypeHashError> {
        super::type_hash::rihs01(&self.type_name(), &self.schema())
    }
    /// `name == self.type_name()` without building the string.
    pub fn is(&self, name: &str) -> bool {
        name.strip_prefix(self.name.0)
            .and_then(|r| r.strip_prefix("/msg/"))
            == Some(self.name.1)
    }
}

impl std::fmt::Debug for MsgType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/msg/{}", self.name.0, self.name.1)
    }
}

/// Whether a transport publishes the topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Publish {
    Yes,
    /// Only when a parameter asks (`/tf`: `publish_tf`).
    OnRequest,
    No,
}

/// Where a topic's messages come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// A pipeline output's messages (`convert::Messages`), some on every sample.
    Sample,
    /// The source's bytes, as read.
    Bytes,
    /// The source's ground truth, one per sample, when it knows it.
    Truth,
    /// The bytes the host sent to the device.
    Sent,
}

/// One entry of the catalogue.
#[derive(Debug, Clone, Copy)]
pub struct Topic {
    pub id: TopicId,
    /// Relative to the node's namespace (remappable), or global when it starts with `/`.
    pub name: &'static str,
    pub msg: MsgType,
    pub qos: QosIntent,
    pub published: Publish,
    /// Written to a recording (the recorder's channels).
    pub recorded: bool,
    pub origin: Origin,
}

/// Every output topic, in the recorder's channel order.
pub const CATALOGUE: [Topic; TOPICS] = [
    Topic {
        id: TopicId::ImuRaw,
        name: "imu/data_raw",
        msg: MsgType::of::<Imu>(),
        qos: QosIntent::Sensor,
        published: Publish::Yes,
        recorded: true,
        origin: Origin::Sample,
    },
    Topic {
        id: TopicId::Imu,
        name: "imu/data",
        msg: MsgType::of::<Imu>(),
        qos: QosIntent::Sensor,
        published: Publish::Yes,
        recorded: true,
        origin: Origin::Sample,
    },
    Topic {
        id: TopicId::Mag,
        name: "imu/mag",
        msg: MsgType::of::<MagneticField>(),
        qos: QosIntent::Sensor,
        published: Publish::Yes,
        recorded: true,
        origin: Origin::Sample,
    },
    Topic {
        id: TopicId::Temperature,
        name: "imu/temperature",
        msg: MsgType::of::<Temperature>(),
        qos: QosIntent::Sensor,
        published: Publish::Yes,
        recorded: true,
        origin: Origin::Sample,
    },
    Topic {
        id: TopicId::Serial,
        name: "trifuse/serial",
        msg: MsgType::of::<SerialChunk>(),
        qos: QosIntent::Internal,
        published: Publish::No,
        recorded: true,
        origin: Origin::Bytes,
    },
    Topic {
        id: TopicId::Diagnostics,
        // Global by ROS convention: the aggregator listens there.
        name: "/diagnostics",
        msg: MsgType::of::<DiagnosticArray>(),
        qos: QosIntent::Diagnostics,
        published: Publish::Yes,
        recorded: true,
        origin: Origin::Sample,
    },
    Topic {
        id: TopicId::Truth,
        name: "trifuse/ground_truth",
        msg: MsgType::of::<QuaternionStamped>(),
        qos: QosIntent::Internal,
        published: Publish::No,
        recorded: true,
        origin: Origin::Truth,
    },
    Topic {
        id: TopicId::Tf,
        name: "/tf",
        msg: MsgType::of::<TfMessage>(),
        qos: QosIntent::Tf,
        // tf2 interpolates: a 102.4 Hz pose (`convert::TF_DECIMATION`) need not be kept.
        published: Publish::OnRequest,
        recorded: false,
        origin: Origin::Sample,
    },
    Topic {
        id: TopicId::SerialTx,
        name: "trifuse/serial_tx",
        msg: MsgType::of::<SerialChunk>(),
        qos: QosIntent::Internal,
        published: Publish::No,
        recorded: true,
        origin: Origin::Sent,
    },
];

/// The catalogue entry of `id`.
pub fn topic(id: TopicId) -> &'static Topic {
    &CATALOGUE[id as usize]
}

impl Topic {
    /// The fully resolved name in `namespace` after `remaps` (global names stay).
    pub fn resolve(&self, namespace: &str, remaps: &[(String, String)]) -> String {
        if self.name.starts_with('/') {
            self.name.to_string()
        } else {
            super::names::remap(remaps, self.name, namespace)
        }
    }

    /// Whether a transport publishes it (`on_request`: the parameter that asks for an
    /// optional topic, `publish_tf`).
    pub fn is_published(&self, on_request: bool) -> bool {
        match self.published {
            Publish::Yes => true,
            Publish::OnRequest => on_request,
            Publish::No => false,
        }
    }
}

/// The resolved name of every topic (a node's, or a bag's).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicNames([String; TOPICS]);

impl TopicNames {
    pub fn resolve(namespace: &str, remaps: &[(String, String)]) -> Self {
        TopicNames(std::array::from_fn(|i| {
            CATALOGUE[i].resolve(namespace, remaps)
        }))
    }
    pub fn of(&self, id: TopicId) -> &str {
        &self.0[id as usize]
    }
    /// Replaces one topic's name (a bag's record of the names it was made with).
    pub fn set(&mut self, id: TopicId, name: String) {
        self.0[id as usize] = name;
    }
    /// The topic a resolved name belongs to.
    pub fn find(&self, name: &str) -> Option<&'static Topic> {
        self.0.iter().position(|n| n == name).map(|i| &CATALOGUE[i])
    }
    /// The namespace of a bag whose serial topic is `serial` (no remap of it).
    pub fn namespace_of_serial(serial: &str) -> Option<String> {
        let rel = topic(TopicId::Serial).name;
        let ns = serial.strip_suffix(rel)?.strip_suffix('/')?;
        Some(if ns.is_empty() { "/".into() } else { ns.into() })
    }
}

/// One message of a sample, by reference, with its type.
#[derive(Debug, Clone, Copy)]
pub enum MsgRef<'a> {
    Imu(&'a Imu),
    Mag(&'a MagneticField),
    Temperature(&'a Temperature),
    Diagnostics(&'a DiagnosticArray),
    Tf(&'a TfMessage),
}

impl MsgRef<'_> {
    /// The stamp in its header (ns), for a recording's publish time.
    pub fn stamp_ns(&self) -> u64 {
        match self {
            MsgRef::Imu(m) => m.header.stamp.as_nanos(),
            MsgRef::Mag(m) => m.header.stamp.as_nanos(),
            MsgRef::Temperature(m) => m.header.stamp.as_nanos(),
            MsgRef::Diagnostics(m) => m.header.stamp.as_nanos(),
            MsgRef::Tf(m) => m
                .transforms
                .first()
                .map_or(0, |t| t.header.stamp.as_nanos()),
        }
    }

    /// The message's type (must equal its topic's: a unit test checks).
    pub fn msg_type(&self) -> MsgType {
        match self {
            MsgRef::Imu(_) => MsgType::of::<Imu>(),
            MsgRef::Mag(_) => MsgType::of::<MagneticField>(),
            MsgRef::Temperature(_) => MsgType::of::<Temperature>(),
            MsgRef::Diagnostics(_) => MsgType::of::<DiagnosticArray>(),
            MsgRef::Tf(_) => MsgType::of::<TfMessage>(),
        }
    }
}

impl super::cdr::CdrEncode for MsgRef<'_> {
    #[inline]
    fn encode(&self, w: &mut super::cdr::CdrWriter) {
        match self {
            MsgRef::Imu(m) => m.encode(w),
            MsgRef::Mag(m) => m.encode(w),
            MsgRef::Temperature(m) => m.encode(w),
            MsgRef::Diagnostics(m) => m.encode(w),
            MsgRef::Tf(m) => m.encode(w),
        }
    }
}

/// The per-sample topics (origin `Sample`) in catalogue order, and how many there are,
/// all or only the recorded ones: derived from [`CATALOGUE`] at compile time, so
/// walking a sample's messages (every sink, every sample) filters nothing.
const fn sample_topics(recorded_only: bool) -> ([&'static Topic; TOPICS], usize) {
    let mut out = [&CATALOGUE[0]; TOPICS];
    let (mut i, mut n) = (0, 0);
    while i < TOPICS {
        let t = &CATALOGUE[i];
        if matches!(t.origin, Origin::Sample) && (t.recorded || !recorded_only) {
            out[n] = t;
            n += 1;
        }
        i += 1;
    }
    (out, n)
}
const SAMPLE_TOPICS: ([&Topic; TOPICS], usize) = sample_topics(false);
const RECORDED_SAMPLE_TOPICS: ([&Topic; TOPICS], usize) = sample_topics(true);

impl Messages {
    /// The sample's message on `id`, if this sample has one.
    #[inline]
    pub fn get(&self, id: TopicId) -> Option<MsgRef<'_>> {
        match id {
            TopicId::ImuRaw => Some(MsgRef::Imu(&self.imu_raw)),
            TopicId::Imu => self.imu.as_ref().map(MsgRef::Imu),
            TopicId::Mag => self.mag.as_ref().map(MsgRef::Mag),
            TopicId::Temperature => self.temperature.as_ref().map(MsgRef::Temperature),
            TopicId::Diagnostics => self.diagnostics.as_ref().map(MsgRef::Diagnostics),
            TopicId::Tf => self.tf.as_ref().map(MsgRef::Tf),
            TopicId::Serial | TopicId::Truth | TopicId::SerialTx => None,
        }
    }

    /// The sample's messages in catalogue order, each with its topic.
    #[inline]
    pub fn iter(&self) -> impl Iterator<Item = (&'static Topic, MsgRef<'_>)> {
        SAMPLE_TOPICS.0[..SAMPLE_TOPICS.1]
            .iter()
            .filter_map(|t| self.get(t.id).map(|m| (*t, m)))
    }

    /// The sample's recorded messages in catalogue order (the recorder's, and so the
    /// golden comparison's).
    #[inline]
    pub fn recorded(&self) -> impl Iterator<Item = (&'static Topic, MsgRef<'_>)> {
        RECORDED_SAMPLE_TOPICS.0[..RECORDED_SAMPLE_TOPICS.1]
            .iter()
            .filter_map(|t| self.get(t.id).map(|m| (*t, m)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::iface::msgs::TransformStamped;

    fn every_message() -> Messages {
        Messages {
            imu: Some(Imu::default()),
            mag: Some(MagneticField::default()),
            diagnostics: Some(DiagnosticArray::default()),
            temperature: Some(Temperature::default()),
            tf: Some(TfMessage {
                transforms: vec![TransformStamped::default()],
            }),
            ..Messages::default()
        }
    }

    #[test]
    fn each_id_has_its_place_and_each_sample_topic_its_message() {
        for (i, t) in CATALOGUE.iter().enumerate() {
            assert_eq!(t.id as usize, i, "{:?} is not at its index", t.id);
        }
        let m = every_message();
        let sample: Vec<TopicId> = CATALOGUE
            .iter()
            .filter(|t| t.origin == Origin::Sample)
            .map(|t| t.id)
            .collect();
        let got: Vec<TopicId> = m.iter().map(|(t, _)| t.id).collect();
        // A topic in the catalogue without its field in Messages (or the reverse)
        // fails here.
        assert_eq!(got, sample);
        for (t, msg) in m.iter() {
            assert_eq!(msg.msg_type().type_name(), t.msg.type_name(), "{:?}", t.id);
        }
    }

    #[test]
    fn names_resolve_in_the_namespace_and_globals_stay() {
        let remaps = vec![("imu/data".to_string(), "imu/filtered".to_string())];
        let n = TopicNames::resolve("/robot1", &remaps);
        assert_eq!(n.of(TopicId::ImuRaw), "/robot1/imu/data_raw");
        assert_eq!(n.of(TopicId::Imu), "/robot1/imu/filtered");
        assert_eq!(n.of(TopicId::Serial), "/robot1/trifuse/serial");
        assert_eq!(n.of(TopicId::Diagnostics), "/diagnostics");
        assert_eq!(n.of(TopicId::Tf), "/tf");
        assert_eq!(n.find("/robot1/imu/filtered").unwrap().id, TopicId::Imu);
        assert_eq!(
            TopicNames::namespace_of_serial("/robot1/trifuse/serial").as_deref(),
            Some("/robot1")
        );
        assert_eq!(
            TopicNames::namespace_of_serial("/trifuse/serial").as_deref(),
            Some("/")
        );
    }

    #[test]
    fn hashes_and_schemas_come_from_the_type() {
        for t in &CATALOGUE {
            assert!(t.msg.hash().unwrap().starts_with("RIHS01_"), "{:?}", t.id);
            assert!(t.msg.is(&t.msg.type_name()));
            assert!(!t.msg.schema().is_empty());
        }
    }
}
