//! MCAP recording in the rosbag2 layout (profile `ros2`, `ros2msg` schemas, `cdr`
//! payloads identical to the DDS ones, zstd (or lz4, or uncompressed) chunks, summary and
//! indexes).
//!
//! A path ending in `.mcap` is one file. Any other path is a rosbag2 bag directory:
//! `<dir>/<name>_0.mcap` plus `<dir>/metadata.yaml`, which `ros2 bag` and `rosbags` need.
//! The file is written without a user-space buffer, so every completed chunk is on disk
//! at once and survives a SIGKILL (`trifuse bag recover` salvages it).
//!
//! A directory bag can be split as rosbag2 splits one ([`Split`]: `max_bag_size`,
//! `max_bag_duration`): `<name>_0.mcap`, `<name>_1.mcap`, ..., each a whole MCAP file
//! with every schema, channel and session metadata record of the bag, and one
//! `metadata.yaml` listing them all. Splitting is also what keeps a day-long
//! recording's memory flat: the file's chunk indexes stay in memory until it ends
//! (77 bytes plus 10 per channel, per 256 KiB chunk).
//!
//! The MCAP records are ours (`mcap_out.rs`; why there).

use super::mcap_out::{Codec, CompressorThread, McapOut};
use crate::iface::cdr::CdrEncode;
use crate::iface::schema::RosType;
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
    /// A write (or the file's sync) failed: the OS's error (a full disk: "No space left
    /// on device"), or, after it, the refusal of every later write.
    #[error("{file}: {source}")]
    Write {
        file: PathBuf,
        source: std::io::Error,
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
    #[error("{file}: max_bag_size and max_bag_duration split a rosbag2 bag directory; give a directory rather than a .mcap file")]
    SplitNeedsDirectory { file: PathBuf },
}

/// When a directory bag goes on in its next file, as rosbag2's `max_bag_size` and
/// `max_bag_duration`; zero is no limit. A file ends before the first message that
/// would start once it has reached either limit, so it overshoots the size by less
/// than one chunk plus its summary (chunks are written whole).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Split {
    /// Bytes written to a file (compressed chunks and records), 0: unlimited.
    pub max_bytes: u64,
    /// Span of a file's receive times, ns; 0: unlimited.
    pub max_duration_ns: u64,
}

impl Split {
    pub const NONE: Split = Split {
        max_bytes: 0,
        max_duration_ns: 0,
    };

    fn active(self) -> bool {
        self.max_bytes > 0 || self.max_duration_ns > 0
    }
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

/// Chunk size before compression. Small enough that a SIGKILL loses under half a
/// second (a recording of every topic takes about 0.7 MB/s at 819.2 frames/s), large
/// enough that the chunk index kept per chunk until a file ends stays small (encoded:
/// 77 bytes plus 10 per channel in the chunk; the mcap crate's writer kept about 550:
/// issue 26.4).
const CHUNK_BYTES: usize = 256 * 1024;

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
    /// The codec's level: zstd 1, its fastest standard level (a replay records 40 %
    /// faster than at zstd's default 3, for a bag 3.5 % larger: docs/benchmarks.md);
    /// lz4's default.
    fn level(self) -> u32 {
        match self {
            Compression::Zstd => 1,
            _ => 0,
        }
    }

    fn codec(self) -> Codec {
        match self {
            Compression::Zstd => Codec::Zstd(self.level() as i32),
            Compression::Lz4 => Codec::Lz4(self.level()),
            Compression::None => Codec::None,
        }
    }
}

/// A topic declared in a bag being written (its place in the writer's list).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel(usize);

#[derive(Debug, Clone)]
struct TopicInfo {
    /// Its channel id in the file being written.
    channel: u16,
    /// What declares it again in the next file of a split bag.
    topic: String,
    schema_encoding: String,
    schema: Vec<u8>,
    metadata: BTreeMap<String, String>,
    type_name: String,
    qos: String,
    /// REP-2011 hash of the type (`RIHS01_…`), "" when the schema is not `ros2msg`.
    type_hash: String,
    count: u64,
}

/// One finished file of the bag, as `metadata.yaml` lists it.
#[derive(Debug, Clone)]
struct FileSpan {
    name: String,
    first_ns: Option<u64>,
    last_ns: u64,
    count: u64,
}

pub struct BagWriter {
    /// The file being written.
    file: PathBuf,
    /// Bag directory (rosbag2 layout) when not a plain file, and its name.
    dir: Option<(PathBuf, String)>,
    writer: Option<McapOut<File>>,
    /// A finished file's compressor thread, for the next file of a split bag.
    compressor: Option<CompressorThread>,
    compression: Compression,
    split: Split,
    topics: Vec<TopicInfo>,
    by_name: BTreeMap<String, Channel>,
    /// Every metadata record so far: each file of a split bag carries them all.
    records: Vec<(String, BTreeMap<String, String>)>,
    sequence: u32,
    /// The files before the current one, and the current one's span so far.
    done: Vec<FileSpan>,
    current: FileSpan,
    /// Earlier files of a split bag being synced to disk off the recording's thread (an
    /// fsync of a 256 MiB file takes seconds; the serial port's buffer holds 0.1 s).
    syncing: Vec<(PathBuf, std::thread::JoinHandle<std::io::Result<()>>)>,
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
        Self::create_split(path, compression, Split::NONE)
    }

    /// Creates `path`; a directory bag goes on in a new file whenever `split` says.
    pub fn create_split(
        path: &Path,
        compression: Compression,
        split: Split,
    ) -> Result<Self, BagError> {
        let is_file = path.extension().is_some_and(|e| e == "mcap");
        if is_file && split.active() {
            return Err(BagError::SplitNeedsDirectory { file: path.into() });
        }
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
                Some((path.to_path_buf(), name)),
            )
        };
        let mut w = BagWriter {
            current: FileSpan::new(&file),
            file,
            dir,
            writer: None,
            compressor: None,
            compression,
            split,
            topics: Vec::new(),
            by_name: BTreeMap::new(),
            records: Vec::new(),
            sequence: 0,
            done: Vec::new(),
            syncing: Vec::new(),
            scratch: Vec::with_capacity(1024),
        };
        w.writer = Some(w.open_file()?);
        Ok(w)
    }

    /// Creates `self.file` and starts its MCAP stream. The file is not buffered: each
    /// chunk is assembled in memory and written with one write, so a killed recording
    /// ends on a whole chunk.
    fn open_file(&mut self) -> Result<McapOut<File>, BagError> {
        let file = &self.file;
        let f = File::create(file).map_err(|source| BagError::Create {
            file: file.clone(),
            source,
        })?;
        McapOut::with_compressor(
            f,
            "ros2",
            concat!("trifuse ", env!("CARGO_PKG_VERSION")),
            self.compression.codec(),
            CHUNK_BYTES,
            self.compressor.take(),
        )
        .map_err(|e| self.write_err(e))
    }

    /// Ends the current file (summary, indexes) and syncs it to disk: here, or, with
    /// `in_background`, on a thread that [`BagWriter::finish`] joins.
    fn close_file(&mut self, in_background: bool) -> Result<(), BagError> {
        let Some(mut w) = self.writer.take() else {
            return Ok(());
        };
        w.finish().map_err(|e| self.write_err(e))?;
        // The compressor's thread goes on to the next file of a split bag.
        self.compressor = w.take_compressor();
        let f = w.into_inner();
        if in_background {
            let handle = std::thread::Builder::new()
                .name("bag-sync".into())
                .spawn(move || f.sync_all());
            match handle {
                Ok(h) => self.syncing.push((self.file.clone(), h)),
                // No thread to be had: sync here rather than not at all.
                Err(e) => return Err(self.write_err(e)),
            }
            return Ok(());
        }
        f.sync_all().map_err(|e| self.write_err(e))
    }

    /// Joins the earlier files' syncs (`all`: waits for every one; else only those
    /// done); the first that failed is the error.
    fn join_syncs(&mut self, all: bool) -> Result<(), BagError> {
        let mut first = None;
        let (done, running): (Vec<_>, Vec<_>) = std::mem::take(&mut self.syncing)
            .into_iter()
            .partition(|(_, h)| all || h.is_finished());
        self.syncing = running;
        for (file, h) in done {
            let r = h
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("the sync thread panicked")));
            if let Err(source) = r {
                first.get_or_insert(BagError::Write { file, source });
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// Whether a message received at `log_time_ns` starts the next file.
    fn full(&mut self, log_time_ns: u64) -> Result<bool, BagError> {
        let Some(first) = self.current.first_ns else {
            return Ok(false);
        };
        let s = self.split;
        if s.max_duration_ns > 0 && log_time_ns.saturating_sub(first) >= s.max_duration_ns {
            return Ok(true);
        }
        if s.max_bytes == 0 {
            return Ok(false);
        }
        let r = self
            .writer
            .as_mut()
            .map_or(Ok(false), |w| w.reached(s.max_bytes));
        r.map_err(|e| self.write_err(e))
    }

    /// Ends this file and goes on in the next, declaring every topic and writing every
    /// metadata record again, so each file stands alone.
    fn next_file(&mut self) -> Result<(), BagError> {
        let Some((dir, name)) = &self.dir else {
            return Ok(());
        };
        let next = dir.join(format!("{name}_{}.mcap", self.done.len() + 1));
        // Syncs that are done are joined now: an unjoined thread keeps its stack.
        self.join_syncs(false)?;
        self.close_file(true)?;
        let span = std::mem::replace(&mut self.current, FileSpan::new(&next));
        self.done.push(span);
        self.file = next;
        let mut w = self.open_file()?;
        let file = &self.file;
        for t in &mut self.topics {
            let r = w
                .add_schema(&t.type_name, &t.schema_encoding, &t.schema)
                .and_then(|s| w.add_channel(s, &t.topic, "cdr", &t.metadata));
            t.channel = r.map_err(|source| BagError::Write {
                file: file.clone(),
                source,
            })?;
        }
        for (name, entries) in &self.records {
            w.write_metadata(name, entries)
                .map_err(|e| self.write_err(e))?;
        }
        self.writer = Some(w);
        Ok(())
    }

    fn w(&mut self) -> Result<&mut McapOut<File>, BagError> {
        // No clone of the path per message: only a finished writer needs it.
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(BagError::Finished {
                file: self.file.clone(),
            }),
        }
    }

    fn write_err(&self, source: std::io::Error) -> BagError {
        BagError::Write {
            file: self.file.clone(),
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
        let channel = r.map_err(|e| self.write_err(e))?;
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
            topic: topic.into(),
            schema_encoding: schema_encoding.into(),
            schema: schema.to_vec(),
            metadata: metadata.clone(),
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
        if self.split.active() && self.full(log_time_ns)? {
            self.next_file()?;
        }
        let info = &mut self.topics[ch.0];
        info.count += 1;
        let channel_id = info.channel;
        self.sequence = self.sequence.wrapping_add(1);
        let c = &mut self.current;
        c.first_ns.get_or_insert(log_time_ns);
        c.last_ns = c.last_ns.max(log_time_ns);
        c.count += 1;
        let sequence = self.sequence;
        let r = self
            .w()?
            .write_message(channel_id, sequence, log_time_ns, publish_time_ns, data);
        r.map_err(|e| self.write_err(e))
    }

    /// Writes an MCAP metadata record (e.g. the parameters used).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        let r = self.w()?.write_metadata(name, &entries);
        r.map_err(|e| self.write_err(e))?;
        if self.split.active() {
            self.records.push((name.into(), entries));
        }
        Ok(())
    }

    /// Writes the summary and indexes (and `metadata.yaml` for a directory). Idempotent.
    pub fn finish(&mut self) -> Result<(), BagError> {
        if self.writer.is_none() {
            return Ok(());
        }
        let closed = self.close_file(false);
        let synced = self.join_syncs(true);
        closed?;
        synced?;
        if let Some((dir, _)) = &self.dir {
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
        let files: Vec<&FileSpan> = self.done.iter().chain([&self.current]).collect();
        let start = files.iter().filter_map(|f| f.first_ns).min().unwrap_or(0);
        let end = files.iter().map(|f| f.last_ns).max().unwrap_or(0);
        let dur = end.saturating_sub(start);
        let total: u64 = self.topics.iter().map(|t| t.count).sum();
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
                Y::Sequence(files.iter().map(|f| Y::String(f.name.clone())).collect()),
            ),
            (
                "files",
                Y::Sequence(
                    files
                        .iter()
                        .map(|f| {
                            let first = f.first_ns.unwrap_or(start);
                            map(vec![
                                ("path", Y::String(f.name.clone())),
                                (
                                    "starting_time",
                                    map(vec![("nanoseconds_since_epoch", n(first))]),
                                ),
                                (
                                    "duration",
                                    map(vec![("nanoseconds", n(f.last_ns.saturating_sub(first)))]),
                                ),
                                ("message_count", n(f.count)),
                            ])
                        })
                        .collect(),
                ),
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

impl FileSpan {
    fn new(file: &Path) -> Self {
        FileSpan {
            name: file
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
            first_ns: None,
            last_ns: 0,
            count: 0,
        }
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
