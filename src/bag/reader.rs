//! Reading trifuse bags back (replay, info, recover), with errors that name the file and
//! say what is wrong: not MCAP, wrong profile, truncated, unknown schema.

use mcap::read::Options;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BagReadError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: not an MCAP file (no MCAP magic at the start)")]
    NotMcap { file: PathBuf },
    #[error("{file}: bag directory without a .mcap file")]
    NoMcapInDir { file: PathBuf },
    #[error("{file}: MCAP profile {profile:?}, expected \"ros2\" (a rosbag2 bag)")]
    WrongProfile { file: PathBuf, profile: String },
    #[error("{file}: truncated ({detail}); `trifuse bag recover` salvages its complete chunks")]
    Truncated { file: PathBuf, detail: String },
    #[error("{file}: topic {topic}: schema {schema:?} ({encoding}) is not one trifuse reads")]
    UnknownSchema {
        file: PathBuf,
        topic: String,
        schema: String,
        encoding: String,
    },
    #[error("{file}: no topic of type {type_name}")]
    MissingTopic { file: PathBuf, type_name: String },
    #[error("{file}: damaged at byte {offset} ({reason}); `trifuse bag recover` saves the intact chunks")]
    DamagedChunk {
        file: PathBuf,
        offset: usize,
        reason: String,
    },
    #[error("{file}: corrupt: {source}")]
    Corrupt {
        file: PathBuf,
        source: mcap::McapError,
    },
    #[error("{file}: topic {topic}: message does not decode: {reason}")]
    BadMessage {
        file: PathBuf,
        topic: String,
        reason: String,
    },
}

/// One message as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredMessage {
    pub topic: String,
    pub type_name: String,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: Vec<u8>,
}

/// The channel's type name, or an error unless its schema is `ros2msg` and its messages
/// `cdr` (the only channels trifuse reads).
pub(crate) fn ros2_channel(file: &Path, c: &mcap::Channel<'_>) -> Result<String, BagReadError> {
    let (type_name, encoding) = c
        .schema
        .as_ref()
        .map_or((String::new(), String::new()), |s| {
            (s.name.clone(), s.encoding.clone())
        });
    if encoding != "ros2msg" || c.message_encoding != "cdr" {
        return Err(BagReadError::UnknownSchema {
            file: file.into(),
            topic: c.topic.clone(),
            schema: type_name,
            encoding: format!("schema {encoding}, messages {}", c.message_encoding),
        });
    }
    Ok(type_name)
}

/// Schema and metadata of one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    pub type_name: String,
    /// The schema text (`ros2msg`).
    pub schema: Vec<u8>,
    pub metadata: BTreeMap<String, String>,
}

/// A bag read into memory (trifuse bags are small; a long one still fits easily): one
/// `.mcap` file, or every file of a rosbag2 directory in order ([`mcap_files`]).
pub struct BagReader {
    parts: Vec<McapFile>,
}

/// One `.mcap` file of a bag.
struct McapFile {
    file: PathBuf,
    data: Vec<u8>,
    /// The first chunk, in file order, whose records do not parse (offset, reason). The
    /// mcap crate would allocate a damaged record length inside a chunk as it is, so
    /// its readers only see the file before that chunk.
    damage: Option<(usize, String)>,
}

/// The `.mcap` files of a path that is a file or a rosbag2 bag directory, in order: the
/// ones `metadata.yaml` lists (`relative_file_paths`, as rosbag2 reads a split bag), or,
/// without a readable one (a recording killed before it was written), every `.mcap` in
/// the directory by the number that ends its name (`NAME_0`, `NAME_1`, ... `NAME_10`).
pub fn mcap_files(path: &Path) -> Result<Vec<PathBuf>, BagReadError> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    if let Some(listed) = listed_files(path) {
        return Ok(listed);
    }
    let rd = std::fs::read_dir(path).map_err(|source| BagReadError::Io {
        file: path.into(),
        source,
    })?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    let number = |p: &PathBuf| -> Option<u64> {
        let stem = p.file_stem()?.to_str()?;
        stem.rsplit('_').next()?.parse().ok()
    };
    files.sort_by(|a, b| (number(a), a).cmp(&(number(b), b)));
    if files.is_empty() {
        return Err(BagReadError::NoMcapInDir { file: path.into() });
    }
    Ok(files)
}

/// The files `dir/metadata.yaml` lists, if it is there and lists any.
fn listed_files(dir: &Path) -> Option<Vec<PathBuf>> {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).ok()?;
    let y: serde_yaml::Value = serde_yaml::from_str(&text).ok()?;
    let list = y
        .get("rosbag2_bagfile_information")?
        .get("relative_file_paths")?
        .as_sequence()?;
    let files: Vec<PathBuf> = list
        .iter()
        .filter_map(|f| f.as_str())
        .map(|f| dir.join(f))
        .collect();
    (!files.is_empty()).then_some(files)
}

impl BagReader {
    /// Opens every file of the bag and checks the start of each (magic, profile).
    /// Truncation is found by [`BagReader::check_complete`] or while iterating.
    pub fn open(path: &Path) -> Result<Self, BagReadError> {
        let parts = mcap_files(path)?
            .into_iter()
            .map(McapFile::open)
            .collect::<Result<_, _>>()?;
        Ok(BagReader { parts })
    }

    /// The bag's first file (where a bag's parameters and names are reported from).
    pub fn path(&self) -> &Path {
        &self.parts[0].file
    }

    /// The bag's files, in order.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.parts.iter().map(|p| p.file.as_path())
    }

    /// Errors unless every file ends properly (footer, summary) and every chunk parses.
    pub fn check_complete(&self) -> Result<(), BagReadError> {
        self.parts.iter().try_for_each(McapFile::check_complete)
    }

    /// Metadata records by name (a later file's record of a name replaces an earlier's).
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, BagReadError> {
        let mut out = BTreeMap::new();
        for p in &self.parts {
            out.extend(p.metadata()?);
        }
        Ok(out)
    }

    /// Every message, file after file, each in file order. `lenient`: stop quietly at a
    /// truncated tail (recover); otherwise a damaged or missing end is an error.
    pub fn messages(&self, lenient: bool) -> Result<Vec<StoredMessage>, BagReadError> {
        let mut out = Vec::new();
        for p in &self.parts {
            out.extend(p.messages(lenient)?);
        }
        Ok(out)
    }

    /// Schemas and metadata of every channel of every file (the first file that has a
    /// topic describes it).
    pub fn channels(&self, lenient: bool) -> Result<BTreeMap<String, ChannelInfo>, BagReadError> {
        let mut out = BTreeMap::new();
        for p in &self.parts {
            for (topic, c) in p.channels(lenient)? {
                out.entry(topic).or_insert(c);
            }
        }
        Ok(out)
    }
}

impl McapFile {
    fn open(file: PathBuf) -> Result<Self, BagReadError> {
        let data = std::fs::read(&file).map_err(|source| BagReadError::Io {
            file: file.clone(),
            source,
        })?;
        if data.len() < mcap::MAGIC.len() || data[..mcap::MAGIC.len()] != *mcap::MAGIC {
            return Err(BagReadError::NotMcap { file });
        }
        let damage = first_damaged_chunk(&data);
        let r = McapFile { file, data, damage };
        let profile = r.profile()?;
        if profile != "ros2" {
            return Err(BagReadError::WrongProfile {
                file: r.file,
                profile,
            });
        }
        Ok(r)
    }

    fn corrupt(&self, source: mcap::McapError) -> BagReadError {
        BagReadError::Corrupt {
            file: self.file.clone(),
            source,
        }
    }

    fn profile(&self) -> Result<String, BagReadError> {
        let mut lr =
            mcap::read::LinearReader::new_with_options(&self.data, Options::IgnoreEndMagic.into())
                .map_err(|e| self.corrupt(e))?;
        match lr.next() {
            Some(Ok(mcap::records::Record::Header(h))) => Ok(h.profile),
            Some(Err(e)) => Err(self.corrupt(e)),
            _ => Err(BagReadError::Truncated {
                file: self.file.clone(),
                detail: "no header record".into(),
            }),
        }
    }

    /// The bytes the mcap crate's readers may see: all, or those before a damaged chunk.
    fn readable(&self) -> &[u8] {
        self.damage
            .as_ref()
            .map_or(&self.data[..], |(off, _)| &self.data[..*off])
    }

    fn damaged(&self) -> Result<(), BagReadError> {
        match &self.damage {
            Some((offset, reason)) => Err(BagReadError::DamagedChunk {
                file: self.file.clone(),
                offset: *offset,
                reason: reason.clone(),
            }),
            None => Ok(()),
        }
    }

    /// Errors unless the file ends properly (footer, summary) and every chunk parses.
    fn check_complete(&self) -> Result<(), BagReadError> {
        let n = self.data.len();
        if n < 16 || self.data[n - mcap::MAGIC.len()..] != *mcap::MAGIC {
            return Err(BagReadError::Truncated {
                file: self.file.clone(),
                detail: "no end magic".into(),
            });
        }
        self.damaged()?;
        match mcap::Summary::read(&self.data) {
            Ok(Some(_)) => Ok(()),
            Ok(None) => Err(BagReadError::Truncated {
                file: self.file.clone(),
                detail: "no summary section".into(),
            }),
            Err(e) => Err(BagReadError::Truncated {
                file: self.file.clone(),
                detail: e.to_string(),
            }),
        }
    }

    /// Metadata records by name.
    fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, BagReadError> {
        let mut out = BTreeMap::new();
        let lr = mcap::read::LinearReader::new_with_options(
            self.readable(),
            Options::IgnoreEndMagic.into(),
        )
        .map_err(|e| self.corrupt(e))?;
        for rec in lr {
            match rec {
                Ok(mcap::records::Record::Metadata(m)) => {
                    out.insert(m.name, m.metadata);
                }
                Ok(_) => {}
                Err(_) => break, // a truncated tail: what came before stands
            }
        }
        Ok(out)
    }

    /// Messages in file order; `lenient` also reads a file that ends anywhere.
    fn stream(&self, lenient: bool) -> Result<mcap::MessageStream<'_>, BagReadError> {
        let opts = if lenient {
            Options::IgnoreEndMagic.into()
        } else {
            self.damaged()?;
            enumset::EnumSet::empty()
        };
        mcap::MessageStream::new_with_options(self.readable(), opts).map_err(|e| self.corrupt(e))
    }

    /// Every message in file order (see [`BagReader::messages`]).
    fn messages(&self, lenient: bool) -> Result<Vec<StoredMessage>, BagReadError> {
        if !lenient {
            self.check_complete()?;
        }
        let stream = self.stream(lenient)?;
        let mut out = Vec::new();
        for m in stream {
            let m = match m {
                Ok(m) => m,
                Err(_) if lenient => break,
                Err(e) => return Err(self.corrupt(e)),
            };
            let type_name = ros2_channel(&self.file, &m.channel)?;
            out.push(StoredMessage {
                topic: m.channel.topic.clone(),
                type_name,
                log_time_ns: m.log_time,
                publish_time_ns: m.publish_time,
                data: m.data.into_owned(),
            });
        }
        Ok(out)
    }

    /// Schemas and metadata of every channel: topic -> (type, schema text, channel metadata).
    fn channels(&self, lenient: bool) -> Result<BTreeMap<String, ChannelInfo>, BagReadError> {
        let stream = self.stream(lenient)?;
        let mut out = BTreeMap::new();
        for m in stream {
            let Ok(m) = m else { break };
            if out.contains_key(&m.channel.topic) {
                continue;
            }
            let (name, data) = m
                .channel
                .schema
                .as_ref()
                .map_or((String::new(), Vec::new()), |s| {
                    (s.name.clone(), s.data.to_vec())
                });
            out.insert(
                m.channel.topic.clone(),
                ChannelInfo {
                    type_name: name,
                    schema: data,
                    metadata: m.channel.metadata.clone(),
                },
            );
        }
        Ok(out)
    }
}

/// Copies every message of every intact chunk of `input` into a new, finished bag at
/// `output`; returns the number of messages saved and of chunks kept whose CRC
/// disagrees.
///
/// The file is walked record by record (opcode, length, body). Where a record does not
/// parse (bytes overwritten, a torn write, a truncated end), the walk resynchronises:
/// it moves on byte by byte until the next record that parses, and a chunk counts only
/// when it decompresses with its CRC. So damage costs the chunk it hits, not the rest
/// of the file. Schemas and channels are taken wherever they are found (in chunks or in
/// the summary); a message whose channel is known nowhere is dropped.
pub fn recover(input: &Path, output: &Path) -> Result<(u64, u64), RecoverError> {
    let r = BagReader::open(input)?;
    let mut w = crate::bag::writer::BagWriter::create(output)?;
    let (mut n, mut crc_damaged) = (0, 0);
    let mut added: Vec<String> = Vec::new();
    // File after file: channel ids are each file's own.
    for part in &r.parts {
        let found = scan_records(&part.data);
        let mut topics: BTreeMap<u16, String> = BTreeMap::new();
        for (id, c) in &found.channels {
            let Some((name, encoding, data)) = found.schemas.get(&c.schema_id) else {
                continue;
            };
            if encoding != "ros2msg" || topics.values().any(|t| t == &c.topic) {
                continue;
            }
            if !added.contains(&c.topic) {
                w.add_topic_raw(&c.topic, name, encoding, data, &c.metadata)?;
                added.push(c.topic.clone());
            }
            topics.insert(*id, c.topic.clone());
        }
        for (name, entries) in found.metadata {
            w.write_metadata(&name, entries)?;
        }
        for (channel, log, publish, data) in &found.messages {
            if let Some(t) = topics.get(channel) {
                w.write_cdr(t, data, *log, *publish)?;
                n += 1;
            }
        }
        crc_damaged += found.crc_damaged_chunks;
    }
    w.finish()?;
    Ok((n, crc_damaged))
}

/// The records of one chunk record and whether its CRC alone disagrees, or why it
/// cannot be read. A damaged size field must not be allocated (found by fuzzing: 7.8e18
/// bytes, an abort): real chunks are 256 KiB before compression (older bags 128 KiB), so one that claims more
/// than 64 times the file, and over 64 MiB, is damage.
fn read_chunk(
    record: &[u8],
    header: &mcap::records::ChunkHeader,
    file_len: usize,
) -> Result<(Vec<mcap::records::Record<'static>>, bool), ChunkDamage> {
    let limit = (file_len as u64).saturating_mul(64).max(64 << 20);
    if header.uncompressed_size > limit {
        return Err(ChunkDamage::Size(header.uncompressed_size));
    }
    let mut recs = Vec::new();
    let mut crc_bad = false;
    for r in chunk_records(record, header.uncompressed_size) {
        match r {
            Ok(r) => recs.push(r),
            Err(mcap::McapError::BadChunkCrc { .. }) => crc_bad = true,
            Err(e) => return Err(ChunkDamage::Records(e)),
        }
    }
    Ok((recs, crc_bad))
}

/// Why a chunk cannot be read.
#[derive(Debug, Error)]
enum ChunkDamage {
    #[error("uncompressed size {0} bytes")]
    Size(u64),
    #[error(transparent)]
    Records(mcap::McapError),
}

/// True when an attachment record's body holds the fields its lengths claim (MCAP spec:
/// log_time, create_time, name, media_type, data_len, data, crc). The mcap crate's
/// `parse_record` slices a shorter one and panics (found by fuzzing), so no attachment
/// reaches it unchecked.
fn attachment_fits(body: &[u8]) -> bool {
    let u32_at = |i: usize| -> Option<u64> {
        Some(u64::from(u32::from_le_bytes(
            body.get(i..i + 4)?.try_into().ok()?,
        )))
    };
    let u64_at = |i: usize| -> Option<u64> {
        Some(u64::from_le_bytes(body.get(i..i + 8)?.try_into().ok()?))
    };
    let fits = || -> Option<bool> {
        let mut i: u64 = 16; // log_time, create_time
        i = i
            .checked_add(4)?
            .checked_add(u32_at(usize::try_from(i).ok()?)?)?; // name
        i = i
            .checked_add(4)?
            .checked_add(u32_at(usize::try_from(i).ok()?)?)?; // media_type
        let data_len = u64_at(usize::try_from(i).ok()?)?;
        let end = i.checked_add(8)?.checked_add(data_len)?.checked_add(4)?; // data, crc
        Some(end <= body.len() as u64)
    };
    fits().unwrap_or(false)
}

/// `mcap::read::parse_record`, with attachments checked first ([`attachment_fits`]).
fn parse_checked(opcode: u8, body: &[u8]) -> mcap::McapResult<mcap::records::Record<'_>> {
    if opcode == mcap::records::op::ATTACHMENT && !attachment_fits(body) {
        return Err(mcap::McapError::UnexpectedEoc);
    }
    mcap::read::parse_record(opcode, body)
}

/// The records in one chunk record (`record`: opcode, length, body), decompressed and
/// CRC-checked by the mcap crate's sans-I/O reader, with each record bounded by the
/// chunk's uncompressed size. (The crate's `ChunkReader` has no bound: a damaged record
/// length inside a chunk was allocated as it was, 7.8e18 bytes, found by fuzzing.)
/// Reading stops at the first error, which is the last item.
fn chunk_records(
    record: &[u8],
    uncompressed_size: u64,
) -> Vec<mcap::McapResult<mcap::records::Record<'static>>> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            // The bound also applies to the chunk's header and compressed data, which the
            // record's own length bounds (a chunk of a few bytes has a longer header: a
            // bound of the uncompressed size alone refused it; found by fuzzing).
            .with_record_length_limit(
                usize::try_from(uncompressed_size)
                    .unwrap_or(usize::MAX)
                    .max(record.len()),
            ),
    );
    let mut rest = record;
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                let r = parse_checked(opcode, data).map(|r| r.into_owned());
                let stop = r.is_err();
                out.push(r);
                if stop {
                    break;
                }
            }
            Err(e) => {
                // A CRC mismatch is reported after the chunk's records; keep going past it.
                let crc = matches!(e, mcap::McapError::BadChunkCrc { .. });
                out.push(Err(e));
                if !crc {
                    break;
                }
            }
        }
    }
    out
}

/// Walks the records of `data` in file order (as the mcap crate's linear readers do) and
/// returns the first record that the crate must not read: a chunk whose records do not
/// parse within its own bounds, or a record longer than the rest of the file; its
/// offset and why. CRC mismatches are left to the readers, which report them.
fn first_damaged_chunk(data: &[u8]) -> Option<(usize, String)> {
    use mcap::records::{op, Record};
    let mut i = mcap::MAGIC.len();
    while i + 9 <= data.len() {
        let opcode = data[i];
        let len = u64::from_le_bytes(data[i + 1..i + 9].try_into().unwrap_or([0; 8]));
        if opcode == op::FOOTER {
            return None;
        }
        if len > (data.len() - i - 9) as u64 {
            // A cut-off last record, or a damaged length: the crate's readers must stop
            // before it (a length near 2^64 overflowed in its reader; found by fuzzing).
            return Some((
                i,
                format!(
                    "a record of {len} bytes where {} remain",
                    data.len() - i - 9
                ),
            ));
        }
        let end = i + 9 + len as usize;
        if opcode == op::ATTACHMENT && !attachment_fits(&data[i + 9..end]) {
            return Some((i, "an attachment shorter than its lengths".into()));
        }
        if opcode == op::CHUNK {
            match mcap::read::parse_record(opcode, &data[i + 9..end]) {
                Ok(Record::Chunk { header, .. }) => {
                    if let Err(reason) = read_chunk(&data[i..end], &header, data.len()) {
                        return Some((i, reason.to_string()));
                    }
                }
                Ok(_) => {}
                Err(e) => return Some((i, e.to_string())),
            }
        }
        i = end;
    }
    None
}

/// What a resynchronising walk over an MCAP file found.
#[derive(Default)]
struct Scan {
    /// id -> (name, encoding, text)
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, mcap::records::Channel>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    /// (channel, log time, publish time, data)
    messages: Vec<(u16, u64, u64, Vec<u8>)>,
    /// Chunks kept although their CRC disagrees (their data may be damaged).
    crc_damaged_chunks: u64,
}

fn scan_records(buf: &[u8]) -> Scan {
    use mcap::records::{op, Record};
    let mut out = Scan::default();
    let take = |rec: Record, out: &mut Scan| match rec {
        Record::Schema { header, data } => {
            out.schemas.entry(header.id).or_insert((
                header.name,
                header.encoding,
                data.into_owned(),
            ));
        }
        Record::Channel(c) => {
            out.channels.entry(c.id).or_insert(c);
        }
        Record::Message { header, data } => out.messages.push((
            header.channel_id,
            header.log_time,
            header.publish_time,
            data.into_owned(),
        )),
        Record::Metadata(m) if !out.metadata.iter().any(|(n, _)| n == &m.name) => {
            out.metadata.push((m.name, m.metadata));
        }
        _ => {}
    };
    let mut i = mcap::MAGIC.len().min(buf.len());
    while i + 9 <= buf.len() {
        let opcode = buf[i];
        let len = u64::from_le_bytes(buf[i + 1..i + 9].try_into().unwrap_or([0; 8]));
        let known = (op::HEADER..=op::DATA_END).contains(&opcode);
        let fits = len <= (buf.len() - i - 9) as u64;
        if !(known && fits) {
            i += 1;
            continue;
        }
        let body = &buf[i + 9..i + 9 + len as usize];
        let ok = match parse_checked(opcode, body) {
            Ok(Record::Chunk { header, .. }) => {
                // A chunk counts when every record decompresses and parses. One whose
                // CRC alone disagrees is kept (a byte changed inside a message, as the
                // Python reader keeps it) and counted, so the user knows.
                let record = &buf[i..i + 9 + len as usize];
                let read = read_chunk(record, &header, buf.len());
                let whole = read.is_ok();
                if let Ok((recs, crc_bad)) = read {
                    if crc_bad {
                        out.crc_damaged_chunks += 1;
                    }
                    for r in recs {
                        take(r, &mut out);
                    }
                }
                whole
            }
            Ok(rec) => {
                take(rec, &mut out);
                true
            }
            Err(_) => false,
        };
        i += if ok { 9 + len as usize } else { 1 };
    }
    out
}

#[derive(Debug, Error)]
pub enum RecoverError {
    #[error(transparent)]
    Read(#[from] BagReadError),
    #[error(transparent)]
    Write(#[from] crate::bag::writer::BagError),
}

#[cfg(test)]
mod split_tests {
    use super::*;
    use crate::bag::writer::{qos_yaml, BagWriter};
    use crate::iface::msgs::{Header, Temperature, Time};

    /// A bag of one topic, `temperature` messages numbered from `first`.
    fn write(path: &Path, first: u32, n: u32) {
        let mut w = BagWriter::create(path).unwrap();
        let qos = qos_yaml(&crate::iface::qos::QosIntent::Sensor.qos());
        let ch = w.add_topic::<Temperature>("/t", &qos).unwrap();
        for i in first..first + n {
            let m = Temperature {
                header: Header {
                    stamp: Time {
                        sec: i as i32,
                        nanosec: 0,
                    },
                    frame_id: String::new(),
                },
                temperature: f64::from(i),
                variance: 0.0,
            };
            let t = u64::from(i) * 1_000_000_000;
            w.write_to(ch, &m, t, t).unwrap();
        }
        w.write_metadata(
            "part",
            BTreeMap::from([("first".into(), first.to_string())]),
        )
        .unwrap();
        w.finish().unwrap();
    }

    /// A rosbag2 directory of several files is read whole, in the order its
    /// metadata.yaml lists them (here not the names' order), and without one by the
    /// number that ends each name.
    #[test]
    fn every_file_of_a_split_bag_is_read_in_order() {
        let d = std::env::temp_dir().join(format!("trifuse-split-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        write(&d.join("b_2.mcap"), 0, 5);
        write(&d.join("b_10.mcap"), 5, 3);
        write(&d.join("a_1.mcap"), 8, 4);
        std::fs::write(
            d.join("metadata.yaml"),
            "rosbag2_bagfile_information:\n  relative_file_paths:\n  - b_2.mcap\n  - b_10.mcap\n  - a_1.mcap\n",
        )
        .unwrap();
        let values = |r: &BagReader| -> Vec<u32> {
            r.messages(false)
                .unwrap()
                .iter()
                .map(|m| {
                    crate::iface::cdr::from_cdr::<Temperature>(&m.data)
                        .unwrap()
                        .temperature as u32
                })
                .collect()
        };
        let r = BagReader::open(&d).unwrap();
        assert_eq!(values(&r), (0..12).collect::<Vec<_>>());
        assert_eq!(r.files().count(), 3);
        assert_eq!(
            r.metadata().unwrap()["part"]["first"],
            "8",
            "the last file's record"
        );
        assert_eq!(r.channels(false).unwrap().len(), 1);
        // No metadata.yaml: by the number ending each name (1, 2, 10).
        std::fs::remove_file(d.join("metadata.yaml")).unwrap();
        let r = BagReader::open(&d).unwrap();
        let v = values(&r);
        assert_eq!(&v[..4], &[8, 9, 10, 11]);
        assert_eq!(&v[4..9], &[0, 1, 2, 3, 4]);
        // Recover saves the messages of every file.
        let out = d.join("saved.mcap");
        assert_eq!(recover(&d, &out).unwrap().0, 12);
        let _ = std::fs::remove_dir_all(&d);
    }
}
