//! MCAP recording in the rosbag2 layout (profile `ros2`, `ros2msg` schemas, `cdr`
//! payloads identical to the DDS ones, zstd (or lz4, or uncompressed) chunks, summary and
//! indexes).
//!
//! A path ending in `.mcap` is one file. Any other path is a rosbag2 bag directory:
//! `<dir>/<name>_0.mcap` plus `<dir>/metadata.yaml`, which `ros2 bag` and `rosbags` need.
//! The file is written without a user-space buffer, so every completed chunk is on disk
//! at once and survives a SIGKILL (`trifuse bag recover` salvages it).

use crate::iface::cdr::CdrEncode;
use crate::iface::schema::RosType;
use mcap::{records::MessageHeader, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BagError {
    #[error("{file}: cannot create: {source}")]
    Create {
        file: PathBuf,
        source: std::io::Error,
    },
    /// A write failed. `os` is the first error the file itself returned (a full disk:
    /// "No space left on device"): the mcap crate reports only its own state after it.
    #[error("{file}: {}", match os { Some(os) => format!("{os} (then: {source})"), None => source.to_string() })]
    Mcap {
        file: PathBuf,
        os: Option<String>,
        source: mcap::McapError,
    },
    #[error("{file}: topic {topic} was not added")]
    UnknownTopic { file: PathBuf, topic: String },
    #[error("{file}: already exists; pass --overwrite to replace it (as ros2 bag record refuses an existing bag)")]
    Exists { file: PathBuf },
    #[error("{file}: exists and is not a bag (a folder with other files); not replaced, even with --overwrite")]
    NotABag { file: PathBuf },
    #[error("{file}: cannot create: the folder {parent} does not exist")]
    NoFolder { file: PathBuf, parent: PathBuf },
    #[error("{file}: already finished")]
    Finished { file: PathBuf },
}

/// Makes way for a new recording at `path` (a `.mcap` file, else a rosbag2 directory):
/// nothing there is fine; an existing one is refused unless `overwrite`, and with it only
/// a bag is removed (an `.mcap` file, or a directory holding nothing but
/// `metadata.yaml` and `.mcap` files); a folder with anything else is never deleted.
/// The folder the bag goes into must exist.
pub fn prepare_new(path: &Path, overwrite: bool) -> Result<(), BagError> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(BagError::NoFolder {
            file: path.into(),
            parent: parent.into(),
        });
    }
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return Ok(());
    };
    if !overwrite {
        return Err(BagError::Exists { file: path.into() });
    }
    let create = |source| BagError::Create {
        file: path.into(),
        source,
    };
    if meta.is_dir() {
        let entries: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(create)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        let bag_file = |p: &PathBuf| {
            p.is_file()
                && (p.file_name().is_some_and(|n| n == "metadata.yaml")
                    || p.extension().is_some_and(|e| e == "mcap"))
        };
        if !entries.iter().all(bag_file) {
            return Err(BagError::NotABag { file: path.into() });
        }
        std::fs::remove_dir_all(path).map_err(create)
    } else if path.extension().is_some_and(|e| e == "mcap") {
        std::fs::remove_file(path).map_err(create)
    } else {
        Err(BagError::NotABag { file: path.into() })
    }
}

/// rosbag2's YAML for one offered QoS profile (`offered_qos_profiles`): the rmw enum
/// values (history 1 keep last, 2 keep all; reliability 1 reliable, 2 best effort;
/// durability 1 transient local, 2 volatile), automatic liveliness, infinite durations.
pub fn qos_yaml(q: &crate::iface::qos::Qos) -> String {
    let (history, depth) = match q.history {
        crate::iface::qos::History::KeepLast(d) => (1, d),
        crate::iface::qos::History::KeepAll => (2, 0),
    };
    let reliability = if q.reliable { 1 } else { 2 };
    let durability = if q.transient_local { 1 } else { 2 };
    let inf = "    sec: 2147483647\n    nsec: 4294967295\n";
    format!(
        "- history: {history}\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  deadline:\n{inf}  lifespan:\n{inf}  liveliness: 1\n  liveliness_lease_duration:\n{inf}  avoid_ros_namespace_conventions: false\n"
    )
}

/// Chunk size before compression. Small enough that a SIGKILL loses under a second.
const CHUNK_BYTES: u64 = 128 * 1024;

/// Chunk compression (`bag_compression` parameter). zstd makes the smallest bags; `none`
/// makes recording a memory copy (the replay throughput figures, docs/benchmarks.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    #[default]
    Zstd,
    Lz4,
    None,
}

impl Compression {
    /// The parameter's values, in the order of [`Self::ALL`].
    pub const NAMES: [&'static str; 3] = ["zstd", "lz4", "none"];
    const ALL: [Compression; 3] = [Compression::Zstd, Compression::Lz4, Compression::None];

    /// From the parameter's value; an unknown name is `None` (never a silent default).
    pub fn from_name(s: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .position(|n| *n == s)
            .map(|i| Self::ALL[i])
    }
    pub fn name(self) -> &'static str {
        Self::NAMES[Self::ALL.iter().position(|c| *c == self).unwrap_or(0)]
    }
    fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        }
    }
}

/// The bag file, remembering the first error the OS returned for it: the mcap crate
/// turns a failed write into "attempted another write after a write method failed" on
/// the next one, and the user must be told the real cause.
struct OsErrorFile {
    file: File,
    first_error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl OsErrorFile {
    fn keep<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            if let Ok(mut first) = self.first_error.lock() {
                first.get_or_insert_with(|| e.to_string());
            }
        }
        r
    }
}

impl std::io::Write for OsErrorFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.file.write(buf);
        self.keep(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.file.flush();
        self.keep(r)
    }
}

impl std::io::Seek for OsErrorFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        let r = self.file.seek(pos);
        self.keep(r)
    }
}

/// A topic declared in a bag being written (its place in the writer's list).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel(usize);

#[derive(Debug, Clone)]
struct TopicInfo {
    channel: u16,
    type_name: String,
    qos: String,
    /// REP-2011 hash of the type (`RIHS01_…`), "" when the schema is not `ros2msg`.
    type_hash: String,
    count: u64,
}

pub struct BagWriter {
    file: PathBuf,
    /// Bag directory (rosbag2 layout) when not a plain file.
    dir: Option<PathBuf>,
    writer: Option<Writer<OsErrorFile>>,
    topics: Vec<TopicInfo>,
    by_name: BTreeMap<String, Channel>,
    first_os_error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    sequence: u32,
    first_ns: Option<u64>,
    last_ns: u64,
    /// Reused CDR buffer (no allocation per message).
    scratch: Vec<u8>,
}

impl BagWriter {
    /// Creates `path` (a `.mcap` file or a bag directory), zstd chunks.
    pub fn create(path: &Path) -> Result<Self, BagError> {
        Self::create_with(path, Compression::Zstd)
    }

    /// Creates `path` with the given chunk compression.
    pub fn create_with(path: &Path, compression: Compression) -> Result<Self, BagError> {
        let is_file = path.extension().is_some_and(|e| e == "mcap");
        let (file, dir) = if is_file {
            (path.to_path_buf(), None)
        } else {
            std::fs::create_dir_all(path).map_err(|source| BagError::Create {
                file: path.into(),
                source,
            })?;
            let name = path
                .file_name()
                .map_or("bag".into(), |n| n.to_string_lossy().into_owned());
            (
                path.join(format!("{name}_0.mcap")),
                Some(path.to_path_buf()),
            )
        };
        let f = File::create(&file).map_err(|source| BagError::Create {
            file: file.clone(),
            source,
        })?;
        let first_os_error = std::sync::Arc::default();
        let f = OsErrorFile {
            file: f,
            first_error: std::sync::Arc::clone(&first_os_error),
        };
        let writer = WriteOptions::new()
            .profile("ros2")
            .library(concat!("trifuse ", env!("CARGO_PKG_VERSION")))
            .compression(compression.mcap())
            .chunk_size(Some(CHUNK_BYTES))
            // Each chunk is assembled in memory and written with one write: no small
            // writes to the unbuffered file, and a killed recording ends on a whole chunk.
            .disable_seeking(true)
            .create(f)
            .map_err(|source| BagError::Mcap {
                file: file.clone(),
                os: first_os_error.lock().ok().and_then(|e| e.clone()),
                source,
            })?;
        Ok(BagWriter {
            file,
            dir,
            writer: Some(writer),
            topics: Vec::new(),
            by_name: BTreeMap::new(),
            first_os_error,
            sequence: 0,
            first_ns: None,
            last_ns: 0,
            scratch: Vec::with_capacity(1024),
        })
    }

    fn w(&mut self) -> Result<&mut Writer<OsErrorFile>, BagError> {
        let file = self.file.clone();
        self.writer.as_mut().ok_or(BagError::Finished { file })
    }

    fn mcap_err(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            file: self.file.clone(),
            os: self.first_os_error.lock().ok().and_then(|e| e.clone()),
            source,
        }
    }

    /// Declares `topic` with a schema and channel metadata given as they are.
    pub fn add_topic_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        metadata: &BTreeMap<String, String>,
    ) -> Result<Channel, BagError> {
        let w = self.w()?;
        let r = w
            .add_schema(type_name, schema_encoding, schema)
            .and_then(|s| w.add_channel(s, topic, "cdr", metadata));
        let channel = r.map_err(|e| self.mcap_err(e))?;
        let qos = metadata
            .get("offered_qos_profiles")
            .cloned()
            .unwrap_or_default();
        // A schema the hasher cannot read (a foreign bag being copied) gets "", as rosbag2
        // writes for a type it has no description of.
        let type_hash = match (schema_encoding, std::str::from_utf8(schema)) {
            ("ros2msg", Ok(text)) => {
                crate::iface::type_hash::rihs01(type_name, text).unwrap_or_default()
            }
            _ => String::new(),
        };
        let handle = Channel(self.topics.len());
        self.topics.push(TopicInfo {
            channel,
            type_name: type_name.into(),
            qos,
            type_hash,
            count: 0,
        });
        self.by_name.insert(topic.into(), handle);
        Ok(handle)
    }

    /// Declares `topic` carrying `T`, offered with the QoS `qos_yaml` describes
    /// ([`qos_yaml`]).
    pub fn add_topic<T: RosType>(
        &mut self,
        topic: &str,
        qos_yaml: &str,
    ) -> Result<Channel, BagError> {
        self.add_msg_type(
            topic,
            &crate::iface::catalogue::MsgType::of::<T>(),
            qos_yaml,
        )
    }

    /// Declares `topic` carrying `msg` (a catalogue entry's type).
    pub fn add_msg_type(
        &mut self,
        topic: &str,
        msg: &crate::iface::catalogue::MsgType,
        qos_yaml: &str,
    ) -> Result<Channel, BagError> {
        let meta = BTreeMap::from([("offered_qos_profiles".to_string(), qos_yaml.to_string())]);
        self.add_topic_raw(
            topic,
            &msg.type_name(),
            "ros2msg",
            msg.schema().as_bytes(),
            &meta,
        )
    }

    /// The channel of a declared topic.
    pub fn channel(&self, topic: &str) -> Result<Channel, BagError> {
        self.by_name
            .get(topic)
            .copied()
            .ok_or_else(|| BagError::UnknownTopic {
                file: self.file.clone(),
                topic: topic.into(),
            })
    }

    /// Writes one message; `log_time_ns` = receive time, `publish_time_ns` = header stamp.
    pub fn write<T: CdrEncode + ?Sized>(
        &mut self,
        topic: &str,
        msg: &T,
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let ch = self.channel(topic)?;
        self.write_to(ch, msg, log_time_ns, publish_time_ns)
    }

    /// Writes one message to a declared channel (no look-up by name).
    pub fn write_to<T: CdrEncode + ?Sized>(
        &mut self,
        ch: Channel,
        msg: &T,
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let mut data = std::mem::take(&mut self.scratch);
        msg.encode_into(&mut data);
        let r = self.write_cdr_to(ch, &data, log_time_ns, publish_time_ns);
        self.scratch = data;
        r
    }

    /// Writes already-encoded CDR bytes.
    pub fn write_cdr(
        &mut self,
        topic: &str,
        data: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let ch = self.channel(topic)?;
        self.write_cdr_to(ch, data, log_time_ns, publish_time_ns)
    }

    /// Writes already-encoded CDR bytes to a declared channel.
    pub fn write_cdr_to(
        &mut self,
        ch: Channel,
        data: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let info = &mut self.topics[ch.0];
        info.count += 1;
        let channel_id = info.channel;
        self.sequence = self.sequence.wrapping_add(1);
        self.first_ns.get_or_insert(log_time_ns);
        self.last_ns = self.last_ns.max(log_time_ns);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let r = self.w()?.write_to_known_channel(&header, data);
        r.map_err(|e| self.mcap_err(e))
    }

    /// Writes an MCAP metadata record (e.g. the parameters used).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        let r = self.w()?.write_metadata(&mcap::records::Metadata {
            name: name.into(),
            metadata: entries,
        });
        r.map_err(|e| self.mcap_err(e))
    }

    /// Writes the summary and indexes (and `metadata.yaml` for a directory). Idempotent.
    pub fn finish(&mut self) -> Result<(), BagError> {
        let Some(mut w) = self.writer.take() else {
            return Ok(());
        };
        w.finish().map_err(|e| self.mcap_err(e))?;
        let f = w.into_inner();
        f.file
            .sync_all()
            .map_err(|e| self.mcap_err(mcap::McapError::Io(e)))?;
        if let Some(dir) = &self.dir {
            let yaml = self.metadata_yaml();
            let path = dir.join("metadata.yaml");
            std::fs::write(&path, yaml)
                .map_err(|source| BagError::Create { file: path, source })?;
        }
        Ok(())
    }

    /// rosbag2 `metadata.yaml` (version 8 layout, storage mcap: v6 added `custom_data`, v7
    /// `ros_distro`, v8 each topic's `type_description_hash`), built as a YAML tree so
    /// the multi-line QoS strings are quoted correctly.
    fn metadata_yaml(&self) -> String {
        use serde_yaml::{Mapping, Value as Y};
        fn map(entries: Vec<(&str, Y)>) -> Y {
            Y::Mapping(
                entries
                    .into_iter()
                    .map(|(k, v)| (Y::String(k.into()), v))
                    .collect::<Mapping>(),
            )
        }
        let n = |v: u64| Y::Number(v.into());
        let start = self.first_ns.unwrap_or(0);
        let dur = self.last_ns.saturating_sub(start);
        let total: u64 = self.topics.iter().map(|t| t.count).sum();
        let file = self
            .file
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        // By name, as rosbag2 lists them.
        let topics = self
            .by_name
            .iter()
            .map(|(name, ch)| (name, &self.topics[ch.0]))
            .map(|(name, t)| {
                map(vec![
                    (
                        "topic_metadata",
                        map(vec![
                            ("name", Y::String(name.clone())),
                            ("type", Y::String(t.type_name.clone())),
                            ("serialization_format", Y::String("cdr".into())),
                            ("offered_qos_profiles", Y::String(t.qos.clone())),
                            ("type_description_hash", Y::String(t.type_hash.clone())),
                        ]),
                    ),
                    ("message_count", n(t.count)),
                ])
            })
            .collect();
        let info = map(vec![
            ("version", n(8)),
            ("storage_identifier", Y::String("mcap".into())),
            ("duration", map(vec![("nanoseconds", n(dur))])),
            (
                "starting_time",
                map(vec![("nanoseconds_since_epoch", n(start))]),
            ),
            ("message_count", n(total)),
            ("topics_with_message_count", Y::Sequence(topics)),
            ("compression_format", Y::String(String::new())),
            ("compression_mode", Y::String(String::new())),
            (
                "relative_file_paths",
                Y::Sequence(vec![Y::String(file.clone())]),
            ),
            (
                "files",
                Y::Sequence(vec![map(vec![
                    ("path", Y::String(file)),
                    (
                        "starting_time",
                        map(vec![("nanoseconds_since_epoch", n(start))]),
                    ),
                    ("duration", map(vec![("nanoseconds", n(dur))])),
                    ("message_count", n(total)),
                ])]),
            ),
            ("custom_data", Y::Mapping(Mapping::new())),
            // The ROS 2 release whose message definitions and hashes these are.
            ("ros_distro", Y::String("jazzy".into())),
        ]);
        serde_yaml::to_string(&map(vec![("rosbag2_bagfile_information", info)])).unwrap_or_default()
    }

    /// The .mcap file being written.
    pub fn path(&self) -> &Path {
        &self.file
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        // An early-exit path: a finished file beats one without a summary.
        let _ = self.finish();
    }
}

#[cfg(test)]
mod prepare_tests {
    use super::*;

    /// A full disk (`/dev/full` answers every write with ENOSPC): the error names it,
    /// whatever the mcap crate says after it.
    #[test]
    fn a_full_disk_is_named_in_the_error() {
        let d = std::env::temp_dir().join(format!("trifuse-full-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let path = d.join("full.mcap");
        std::os::unix::fs::symlink("/dev/full", &path).unwrap();
        // The header is written at once, so creating may fail already; else a write.
        let e = match BagWriter::create(&path) {
            Err(e) => e,
            Ok(mut w) => {
                let qos = qos_yaml(&crate::iface::qos::QosIntent::Sensor.qos());
                let ch = w
                    .add_topic::<crate::iface::msgs::Imu>("/imu", &qos)
                    .unwrap();
                let imu = crate::iface::msgs::Imu::default();
                (0..100_000u64)
                    .find_map(|i| w.write_to(ch, &imu, i, i).err())
                    .or_else(|| w.finish().err())
                    .expect("writes to a full disk fail")
            }
        };
        assert!(e.to_string().contains("No space left on device"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_existing_bag_is_refused_or_replaced_and_a_foreign_folder_never_deleted() {
        let d = std::env::temp_dir().join(format!("trifuse-prep-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("bag")).unwrap();
        std::fs::write(d.join("bag/metadata.yaml"), "x").unwrap();
        std::fs::write(d.join("bag/bag_0.mcap"), "x").unwrap();
        std::fs::create_dir_all(d.join("photos")).unwrap();
        std::fs::write(d.join("photos/cat.jpg"), "x").unwrap();
        std::fs::write(d.join("a.mcap"), "x").unwrap();
        assert!(prepare_new(&d.join("new.mcap"), false).is_ok());
        for p in ["bag", "a.mcap", "photos"] {
            let e = prepare_new(&d.join(p), false).unwrap_err().to_string();
            assert!(
                e.contains("already exists") && e.contains("--overwrite"),
                "{e}"
            );
        }
        let e = prepare_new(&d.join("photos"), true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a bag"), "{e}");
        assert!(
            d.join("photos/cat.jpg").exists(),
            "a foreign folder was touched"
        );
        prepare_new(&d.join("bag"), true).unwrap();
        prepare_new(&d.join("a.mcap"), true).unwrap();
        assert!(!d.join("bag").exists() && !d.join("a.mcap").exists());
        let e = prepare_new(Path::new("/nonexistent/x.mcap"), false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cannot create") && e.contains("does not exist"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
