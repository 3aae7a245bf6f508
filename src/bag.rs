//! MCAP recording in the rosbag2 layout (profile `ros2`, `ros2msg` schemas, `cdr`
//! payloads identical to the DDS ones, zstd chunks, summary and indexes).

use crate::ros::msgs::{to_cdr, RosType};
use mcap::{records::MessageHeader, WriteOptions, Writer};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BagError {
    #[error("{file}: cannot create: {source}")]
    Create {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {source}")]
    Mcap {
        file: PathBuf,
        source: mcap::McapError,
    },
    #[error("{file}: CDR encoding of {topic}: {source}")]
    Cdr {
        file: PathBuf,
        topic: String,
        source: cdr_encoding::Error,
    },
    #[error("{file}: topic {topic} was not added")]
    UnknownTopic { file: PathBuf, topic: String },
}

/// rosbag2's YAML for one offered QoS profile: sensor data (keep last 5, best effort,
/// volatile, automatic liveliness, infinite durations).
pub const SENSOR_DATA_QOS_YAML: &str = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n";

pub struct BagWriter {
    file: PathBuf,
    writer: Option<Writer<BufWriter<File>>>,
    channels: BTreeMap<String, u16>,
    sequence: u32,
}

impl BagWriter {
    pub fn create(path: &Path) -> Result<Self, BagError> {
        let f = File::create(path).map_err(|source| BagError::Create {
            file: path.into(),
            source,
        })?;
        let writer = WriteOptions::new()
            .profile("ros2")
            .library("trifuse")
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(256 * 1024))
            .create(BufWriter::new(f))
            .map_err(|source| BagError::Mcap {
                file: path.into(),
                source,
            })?;
        Ok(BagWriter {
            file: path.into(),
            writer: Some(writer),
            channels: BTreeMap::new(),
            sequence: 0,
        })
    }

    fn mcap_err(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            file: self.file.clone(),
            source,
        }
    }

    /// Declares `topic` carrying `T`.
    pub fn add_topic<T: RosType>(&mut self, topic: &str) -> Result<(), BagError> {
        let file = self.file.clone();
        let w = self.writer.as_mut().ok_or_else(|| BagError::UnknownTopic {
            file: file.clone(),
            topic: topic.into(),
        })?;
        let schema = w.add_schema(&T::type_name(), "ros2msg", T::schema().as_bytes());
        let schema = schema.map_err(|source| BagError::Mcap {
            file: file.clone(),
            source,
        })?;
        let meta = BTreeMap::from([(
            "offered_qos_profiles".to_string(),
            SENSOR_DATA_QOS_YAML.to_string(),
        )]);
        let ch = w
            .add_channel(schema, topic, "cdr", &meta)
            .map_err(|source| BagError::Mcap { file, source })?;
        self.channels.insert(topic.to_string(), ch);
        Ok(())
    }

    /// Writes one message; `log_time_ns` = receive time, `publish_time_ns` = header stamp.
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        msg: &T,
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let data = to_cdr(msg).map_err(|source| BagError::Cdr {
            file: self.file.clone(),
            topic: topic.into(),
            source,
        })?;
        self.write_cdr(topic, &data, log_time_ns, publish_time_ns)
    }

    /// Writes already-encoded CDR bytes.
    pub fn write_cdr(
        &mut self,
        topic: &str,
        data: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let Some(&channel_id) = self.channels.get(topic) else {
            return Err(BagError::UnknownTopic {
                file: self.file.clone(),
                topic: topic.into(),
            });
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let r = match self.writer.as_mut() {
            Some(w) => w.write_to_known_channel(&header, data),
            None => {
                return Err(BagError::UnknownTopic {
                    file: self.file.clone(),
                    topic: topic.into(),
                })
            }
        };
        r.map_err(|e| self.mcap_err(e))
    }

    /// Writes the summary and indexes and closes the file. Idempotent.
    pub fn finish(&mut self) -> Result<(), BagError> {
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(|e| self.mcap_err(e))?;
            let mut inner = w.into_inner();
            std::io::Write::flush(&mut inner).map_err(|e| self.mcap_err(mcap::McapError::Io(e)))?;
        }
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.file
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        // Best effort on an early exit path: a finished file beats a truncated one.
        let _ = self.finish();
    }
}
