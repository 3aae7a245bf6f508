//! What a session records: the node's topics, the raw serial bytes and, for simulated
//! sources, the ground truth. One writer, topics fixed at creation.

use crate::bag::writer::{BagError, BagWriter};
use crate::core::pipeline::PipelineStats;
use crate::params::Params;
use crate::ros::convert::Messages;
use crate::ros::msgs::{
    DiagnosticArray, Header, Imu, MagneticField, QuaternionStamped, SerialChunk, Temperature, Time,
};
use std::collections::BTreeMap;
use std::path::Path;

/// Bag topic names (absolute, in the node's namespace for the published ones).
#[derive(Debug, Clone)]
pub struct Topics {
    pub imu_raw: String,
    pub imu: String,
    pub mag: String,
    pub temperature: String,
    pub serial: String,
    pub truth: String,
    pub diagnostics: String,
}

impl Topics {
    pub fn new(namespace: &str) -> Self {
        Self::remapped(namespace, &[])
    }

    /// With topic remaps (`-r from:=to`), so the bag has the names the node publishes.
    pub fn remapped(namespace: &str, remaps: &[(String, String)]) -> Self {
        let ns = namespace.trim_end_matches('/');
        let r = |base: &str| crate::ros::args::remap(remaps, base, namespace);
        Topics {
            imu_raw: r("imu/data_raw"),
            imu: r("imu/data"),
            mag: r("imu/mag"),
            temperature: r("imu/temperature"),
            serial: format!("{ns}/trifuse/serial"),
            truth: format!("{ns}/trifuse/ground_truth"),
            // /diagnostics is global by ROS convention (the aggregator listens there).
            diagnostics: "/diagnostics".to_string(),
        }
    }
}

pub struct Recorder {
    bag: BagWriter,
    topics: Topics,
}

impl Recorder {
    /// Metadata record holding the parameters a session ran with (`params_yaml`).
    pub const SESSION_RECORD: &'static str = "trifuse";
    /// Metadata record holding the decoder and pipeline counters at the end.
    pub const STATS_RECORD: &'static str = "trifuse_stats";

    pub fn create(
        path: &Path,
        topics: Topics,
        with_truth: bool,
        params: &Params,
        source: &str,
        baud: u32,
    ) -> Result<Self, BagError> {
        let compression =
            crate::bag::writer::Compression::from_param(&params.settings().record.compression);
        let mut bag = BagWriter::create_with(path, compression)?;
        bag.write_metadata(
            Self::SESSION_RECORD,
            BTreeMap::from([
                ("params_yaml".to_string(), params.to_yaml()),
                ("source".to_string(), source.to_string()),
                ("baud".to_string(), baud.to_string()),
                (
                    "trifuse_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ]),
        )?;
        // Each topic with the QoS the node offers it with (overrides applied); the
        // serial bytes and the truth are not published and get the sensor default.
        use crate::ros::qos::{apply, bag_yaml, diagnostics_qos, sensor_publisher_qos};
        let ov = params.qos_overrides();
        let sensor = |t: &str| bag_yaml(&apply(sensor_publisher_qos(), t, &ov));
        bag.add_topic::<Imu>(&topics.imu_raw, &sensor(&topics.imu_raw))?;
        bag.add_topic::<Imu>(&topics.imu, &sensor(&topics.imu))?;
        bag.add_topic::<MagneticField>(&topics.mag, &sensor(&topics.mag))?;
        bag.add_topic::<Temperature>(&topics.temperature, &sensor(&topics.temperature))?;
        let internal = bag_yaml(&sensor_publisher_qos());
        bag.add_topic::<SerialChunk>(&topics.serial, &internal)?;
        bag.add_topic::<DiagnosticArray>(&topics.diagnostics, &bag_yaml(&diagnostics_qos()))?;
        if with_truth {
            bag.add_topic::<QuaternionStamped>(&topics.truth, &internal)?;
        }
        Ok(Recorder { bag, topics })
    }

    /// `stamp` is the receive time exactly as the pipeline was given it (`as_secs_f64`).
    pub fn serial_chunk(&mut self, port: &str, data: &[u8], stamp: Time) -> Result<(), BagError> {
        let msg = SerialChunk {
            header: Header {
                stamp,
                frame_id: port.into(),
            },
            data: data.to_vec(),
        };
        let t = stamp.as_nanos();
        self.bag.write(&self.topics.serial, &msg, t, t)
    }

    pub fn messages(&mut self, m: &Messages, receive_s: f64) -> Result<(), BagError> {
        let log = Time::from_secs_f64(receive_s).as_nanos();
        self.bag.write(
            &self.topics.imu_raw,
            &m.imu_raw,
            log,
            m.imu_raw.header.stamp.as_nanos(),
        )?;
        if let Some(i) = &m.imu {
            self.bag
                .write(&self.topics.imu, i, log, i.header.stamp.as_nanos())?;
        }
        if let Some(mg) = &m.mag {
            self.bag
                .write(&self.topics.mag, mg, log, mg.header.stamp.as_nanos())?;
        }
        if let Some(t) = &m.temperature {
            self.bag
                .write(&self.topics.temperature, t, log, t.header.stamp.as_nanos())?;
        }
        if let Some(dg) = &m.diagnostics {
            self.bag.write(
                &self.topics.diagnostics,
                dg,
                log,
                dg.header.stamp.as_nanos(),
            )?;
        }
        Ok(())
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
        let log = Time::from_secs_f64(receive_s).as_nanos();
        self.bag.write(
            &self.topics.diagnostics,
            msg,
            log,
            msg.header.stamp.as_nanos(),
        )
    }

    pub fn truth(&mut self, msg: &QuaternionStamped, receive_s: f64) -> Result<(), BagError> {
        let log = Time::from_secs_f64(receive_s).as_nanos();
        self.bag
            .write(&self.topics.truth, msg, log, msg.header.stamp.as_nanos())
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
