//! What a session records: every recorded topic of the catalogue (`iface::catalogue`),
//! in the node's names, with the QoS the node offers it with, and the session's
//! metadata. One writer, channels fixed at creation.

use crate::bag::writer::{qos_yaml, BagError, BagWriter, Channel, Compression, Split};
use crate::core::output::PipelineStats;
use crate::iface::catalogue::{Origin, TopicId, TopicNames, CATALOGUE, TOPICS};
use crate::iface::convert::Messages;
use crate::iface::msgs::{DiagnosticArray, Header, QuaternionStamped, SerialChunk, Time};
use crate::iface::qos::{apply, Override};
use std::collections::BTreeMap;
use std::path::Path;

/// What a recording is made with (the configuration layer fills it in).
pub struct RecorderConfig<'a> {
    /// The topics' resolved names (the node's, remaps applied).
    pub names: TopicNames,
    /// Record the ground truth (the source knows it).
    pub with_truth: bool,
    pub compression: Compression,
    /// When a directory bag goes on in its next file.
    pub split: Split,
    /// The parameters the session runs with, as a ROS 2 parameter file (replay's).
    pub params_yaml: String,
    /// The QoS override parameters, so each topic's offered QoS is what the node offers.
    pub qos_overrides: &'a [Override],
    /// The source, in words (a port, "replay of <bag>").
    pub source: &'a str,
    pub baud: u32,
}

pub struct Recorder {
    bag: BagWriter,
    /// Each topic's channel; `None`: not recorded in this session.
    channels: [Option<Channel>; TOPICS],
}

/// The topic names a bag was recorded with: the `TOPICS_RECORD` metadata where present,
/// else the catalogue's names in the namespace of its serial topic (bags before it).
pub fn recorded_names(
    meta: &BTreeMap<String, BTreeMap<String, String>>,
    serial_topic: &str,
) -> TopicNames {
    let namespace = TopicNames::namespace_of_serial(serial_topic).unwrap_or_else(|| "/".into());
    let mut names = TopicNames::resolve(&namespace, &[]);
    if let Some(m) = meta.get(Recorder::TOPICS_RECORD) {
        for t in &CATALOGUE {
            if let Some(n) = m.get(&format!("{:?}", t.id)) {
                names.set(t.id, n.clone());
            }
        }
    }
    names
}

impl Recorder {
    /// Metadata record holding the parameters a session ran with (`params_yaml`).
    pub const SESSION_RECORD: &'static str = "trifuse";
    /// Metadata record holding the decoder and pipeline counters at the end.
    pub const STATS_RECORD: &'static str = "trifuse_stats";
    /// Metadata record naming each catalogue topic's channel (`<TopicId>`: name).
    pub const TOPICS_RECORD: &'static str = "trifuse_topics";

    pub fn create(path: &Path, c: RecorderConfig<'_>) -> Result<Self, BagError> {
        let mut bag = BagWriter::create_split(path, c.compression, c.split)?;
        bag.write_metadata(
            Self::SESSION_RECORD,
            BTreeMap::from([
                ("params_yaml".to_string(), c.params_yaml),
                ("source".to_string(), c.source.to_string()),
                ("baud".to_string(), c.baud.to_string()),
                (
                    "trifuse_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ]),
        )?;
        let mut channels = [None; TOPICS];
        let mut names = BTreeMap::new();
        for t in CATALOGUE.iter().filter(|t| t.recorded) {
            if t.origin == Origin::Truth && !c.with_truth {
                continue;
            }
            let name = c.names.of(t.id);
            // Each topic with the QoS the node offers it with (overrides applied).
            let qos = apply(t.qos.qos(), name, c.qos_overrides);
            channels[t.id as usize] = Some(bag.add_msg_type(name, &t.msg, &qos_yaml(&qos))?);
            names.insert(format!("{:?}", t.id), name.to_string());
        }
        bag.write_metadata(Self::TOPICS_RECORD, names)?;
        Ok(Recorder { bag, channels })
    }

    fn channel(&self, id: TopicId) -> Option<Channel> {
        self.channels[id as usize]
    }

    /// `stamp` is the receive time exactly as the pipeline was given it (`as_secs_f64`).
    pub fn serial_chunk(&mut self, port: &str, data: &[u8], stamp: Time) -> Result<(), BagError> {
        self.chunk(TopicId::Serial, port, data, stamp)
    }

    /// Bytes on one of the serial topics, stamped `stamp` (log and header).
    fn chunk(&mut self, id: TopicId, port: &str, data: &[u8], stamp: Time) -> Result<(), BagError> {
        let Some(ch) = self.channel(id) else {
            return Ok(());
        };
        let msg = SerialChunk {
            header: Header {
                stamp,
                frame_id: port.into(),
            },
            data: data.to_vec(),
        };
        let t = stamp.as_nanos();
        self.bag.write_to(ch, &msg, t, t)
    }

    /// Bytes the host sent to the board (a v2 command), at `stamp`.
    pub fn sent_chunk(&mut self, port: &str, data: &[u8], stamp: Time) -> Result<(), BagError> {
        self.chunk(TopicId::SerialTx, port, data, stamp)
    }

    /// One recorded message of a sample, already in CDR (`app::sink::Sample::recorded_cdr`).
    pub fn message_cdr(
        &mut self,
        topic: TopicId,
        cdr: &[u8],
        receive_s: f64,
        stamp_ns: u64,
    ) -> Result<(), BagError> {
        match self.channels[topic as usize] {
            Some(ch) => {
                let log = Time::from_secs_f64(receive_s).as_nanos();
                self.bag.write_cdr_to(ch, cdr, log, stamp_ns)
            }
            None => Ok(()),
        }
    }

    /// One sample's recorded messages, in catalogue order.
    pub fn messages(&mut self, m: &Messages, receive_s: f64) -> Result<(), BagError> {
        let log = Time::from_secs_f64(receive_s).as_nanos();
        for (t, msg) in m.recorded() {
            if let Some(ch) = self.channels[t.id as usize] {
                self.bag.write_to(ch, &msg, log, msg.stamp_ns())?;
            }
        }
        Ok(())
    }

    /// Metadata record of the board (identity, configuration), written when it is known.
    pub const DEVICE_RECORD: &'static str = "trifuse_device";

    pub fn device(&mut self, values: &[(String, String)]) -> Result<(), BagError> {
        self.bag
            .write_metadata(Self::DEVICE_RECORD, values.iter().cloned().collect())
    }

    /// Metadata record holding the calibration file applied (`calibration_yaml`).
    pub const CALIBRATION_RECORD: &'static str = "trifuse_calibration";

    pub fn calibration(&mut self, cal: &crate::core::calib::Calibration) -> Result<(), BagError> {
        self.bag.write_metadata(
            Self::CALIBRATION_RECORD,
            BTreeMap::from([("calibration_yaml".to_string(), cal.to_yaml())]),
        )
    }

    /// A diagnostics message not tied to a sample (the link report).
    pub fn diagnostics(&mut self, msg: &DiagnosticArray, receive_s: f64) -> Result<(), BagError> {
        let Some(ch) = self.channel(TopicId::Diagnostics) else {
            return Ok(());
        };
        let log = Time::from_secs_f64(receive_s).as_nanos();
        self.bag.write_to(ch, msg, log, msg.header.stamp.as_nanos())
    }

    pub fn truth(&mut self, msg: &QuaternionStamped, receive_s: f64) -> Result<(), BagError> {
        let Some(ch) = self.channel(TopicId::Truth) else {
            return Ok(());
        };
        let log = Time::from_secs_f64(receive_s).as_nanos();
        self.bag.write_to(ch, msg, log, msg.header.stamp.as_nanos())
    }

    /// Writes the final counters and closes the bag.
    pub fn finish(&mut self, stats: &PipelineStats) -> Result<(), BagError> {
        let d = stats.decoder;
        let entries = [
            ("bytes_in", d.bytes_in),
            ("frames_ok", d.frames_ok),
            ("crc_errors", d.crc_errors),
            ("framing_errors", d.framing_errors),
            ("version_errors", d.version_errors),
            ("lost_frames", d.lost_frames),
            ("out_of_order", d.out_of_order),
            ("skipped_bytes", d.skipped_bytes),
            ("stale_frames", stats.stale_frames),
            ("restarts", stats.restarts),
            ("mag_samples", stats.mag_samples),
        ];
        self.bag.write_metadata(
            Self::STATS_RECORD,
            entries
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        )?;
        self.bag.finish()
    }

    /// Closes the bag without counters (an error path).
    pub fn abandon(&mut self) -> Result<(), BagError> {
        self.bag.finish()
    }

    pub fn path(&self) -> &Path {
        self.bag.path()
    }
}
