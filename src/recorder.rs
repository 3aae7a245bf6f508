//! What a session records: the node's topics, the raw serial bytes and, for simulated
//! sources, the ground truth. One writer, topics fixed at creation.

use crate::bag::{BagError, BagWriter};
use crate::ros::convert::Messages;
use crate::ros::msgs::{Header, Imu, MagneticField, QuaternionStamped, SerialChunk, Time};
use std::path::Path;

/// Bag topic names (absolute, in the node's namespace for the published ones).
#[derive(Debug, Clone)]
pub struct Topics {
    pub imu_raw: String,
    pub imu: String,
    pub mag: String,
    pub serial: String,
    pub truth: String,
}

impl Topics {
    pub fn new(namespace: &str) -> Self {
        let ns = namespace.trim_end_matches('/');
        Topics {
            imu_raw: format!("{ns}/imu/data_raw"),
            imu: format!("{ns}/imu/data"),
            mag: format!("{ns}/imu/mag"),
            serial: format!("{ns}/trifuse/serial"),
            truth: format!("{ns}/trifuse/ground_truth"),
        }
    }
}

pub struct Recorder {
    bag: BagWriter,
    topics: Topics,
}

impl Recorder {
    pub fn create(path: &Path, namespace: &str, with_truth: bool) -> Result<Self, BagError> {
        let topics = Topics::new(namespace);
        let mut bag = BagWriter::create(path)?;
        bag.add_topic::<Imu>(&topics.imu_raw)?;
        bag.add_topic::<Imu>(&topics.imu)?;
        bag.add_topic::<MagneticField>(&topics.mag)?;
        bag.add_topic::<SerialChunk>(&topics.serial)?;
        if with_truth {
            bag.add_topic::<QuaternionStamped>(&topics.truth)?;
        }
        Ok(Recorder { bag, topics })
    }

    pub fn serial_chunk(
        &mut self,
        port: &str,
        data: &[u8],
        receive_s: f64,
    ) -> Result<(), BagError> {
        let stamp = Time::from_secs_f64(receive_s);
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
        Ok(())
    }

    pub fn truth(&mut self, msg: &QuaternionStamped, receive_s: f64) -> Result<(), BagError> {
        let log = Time::from_secs_f64(receive_s).as_nanos();
        self.bag
            .write(&self.topics.truth, msg, log, msg.header.stamp.as_nanos())
    }

    pub fn finish(&mut self) -> Result<(), BagError> {
        self.bag.finish()
    }

    pub fn path(&self) -> &Path {
        self.bag.path()
    }
}
