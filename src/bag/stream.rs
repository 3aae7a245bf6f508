//! A finished bag read as a stream, in bounded memory (replay): each file's summary
//! section gives its channels and metadata records up front (the footer points to it,
//! its metadata index to each record), and the messages then come one at a time, file
//! after file, each chunk decompressed when it is reached. A day of recording replays in
//! the memory of one chunk, where [`BagReader`](super::reader::BagReader) holds every
//! file and every message (the offline tools, which need the whole bag, keep it).
//!
//! A file without a summary (a killed recording) is refused as truncated, as replay
//! always did: `trifuse bag recover` finishes it. Damage found while streaming (a chunk
//! whose CRC or records do not check, a record longer than any trifuse writes) is an
//! error naming the file, after the messages before it.

use super::reader::{mcap_files, ros2_channel, BagReadError, ChannelInfo, StoredMessage};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Longest record the stream accepts, bytes (compressed or not). trifuse's chunks are
/// 256 KiB before compression; a longer length is damage, refused rather than
/// allocated.
const RECORD_LIMIT: usize = 64 << 20;
/// Footer record: opcode, length, summary start, summary offset start, CRC.
const FOOTER_LEN: u64 = 1 + 8 + 8 + 8 + 4;
const OP_FOOTER: u8 = 0x02;
/// Bytes read for the header record (profile, library).
const HEADER_PROBE: u64 = 4096;

/// One file's summary: its channels and its metadata records.
#[derive(Debug, Default)]
struct FileSummary {
    channels: BTreeMap<String, ChannelInfo>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// A bag opened for streaming: every file's summary read, no message yet.
pub struct BagIndex {
    files: Vec<PathBuf>,
    summaries: Vec<FileSummary>,
}

impl BagIndex {
    /// Opens every file of the bag (a `.mcap` file or a rosbag2 directory) and reads its
    /// header (magic, profile) and summary (channels, metadata, every schema `ros2msg`).
    pub fn open(path: &Path) -> Result<Self, BagReadError> {
        let files = mcap_files(path)?;
        let summaries = files
            .iter()
            .map(|f| read_summary(f))
            .collect::<Result<_, _>>()?;
        Ok(BagIndex { files, summaries })
    }

    /// The bag's first file (where errors about the bag as a whole point).
    pub fn path(&self) -> &Path {
        &self.files[0]
    }

    /// Metadata records by name (a later file's record of a name replaces an earlier's).
    pub fn metadata(&self) -> BTreeMap<String, BTreeMap<String, String>> {
        let mut out = BTreeMap::new();
        for s in &self.summaries {
            out.extend(s.metadata.clone());
        }
        out
    }

    /// Every channel of every file by topic (the first file that has a topic describes it).
    pub fn channels(&self) -> BTreeMap<String, ChannelInfo> {
        let mut out = BTreeMap::new();
        for s in &self.summaries {
            for (t, c) in &s.channels {
                out.entry(t.clone()).or_insert_with(|| c.clone());
            }
        }
        out
    }

    /// The messages, file after file, each in file order.
    pub fn stream(&self) -> BagStream {
        BagStream {
            files: self.files.clone(),
            next: 0,
            current: None,
            done: false,
        }
    }
}

/// One streamed message: its channel (shared by all its messages, not copied) and its
/// bytes.
#[derive(Debug, Clone)]
pub struct StreamedMessage {
    pub channel: Arc<mcap::Channel<'static>>,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: Vec<u8>,
}

impl StreamedMessage {
    pub fn topic(&self) -> &str {
        &self.channel.topic
    }

    /// The schema's name (the ROS type); "" without a schema.
    pub fn type_name(&self) -> &str {
        self.channel.schema.as_ref().map_or("", |s| s.name.as_str())
    }

    /// As the whole-bag reader gives it.
    pub fn into_stored(self) -> StoredMessage {
        StoredMessage {
            topic: self.topic().to_string(),
            type_name: self.type_name().to_string(),
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            data: self.data,
        }
    }
}

/// One message of the stream, borrowed from the stream's buffers until the next call
/// ([`BagStream::next_message`]): no copy and no allocation per message.
#[derive(Debug, Clone, Copy)]
pub struct MessageView<'a> {
    pub channel: &'a Arc<mcap::Channel<'static>>,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: &'a [u8],
}

impl MessageView<'_> {
    pub fn topic(&self) -> &str {
        &self.channel.topic
    }

    /// The schema's name (the ROS type); "" without a schema.
    pub fn type_name(&self) -> &str {
        self.channel.schema.as_ref().map_or("", |s| s.name.as_str())
    }

    /// An owned copy.
    pub fn to_owned(&self) -> StreamedMessage {
        StreamedMessage {
            channel: Arc::clone(self.channel),
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            data: self.data.to_vec(),
        }
    }
}

/// The messages of a bag, one at a time ([`BagIndex::stream`]); after an error, nothing.
///
/// The records are read here, as the MCAP specification lays them out, rather than
/// through the mcap crate's message reader: it parsed each record through a
/// serialiser, looked its channel up in a hash map and copied each message into a
/// vector of its own, about a third of a replay's time (perf, issue 26.3). Each chunk
/// is read into one buffer, decompressed into another (both reused), its CRC checked
/// before any of its messages is given, and its messages are then lent out in place.
pub struct BagStream {
    files: Vec<PathBuf>,
    next: usize,
    current: Option<FileCursor>,
    done: bool,
}

/// Where a file's data section is being read.
struct FileCursor {
    file: PathBuf,
    r: BufReader<File>,
    schemas: BTreeMap<u16, Arc<mcap::Schema<'static>>>,
    /// Channels by id, each checked once (`ros2_channel`).
    channels: Vec<Option<Arc<mcap::Channel<'static>>>>,
    /// The top-level record being read.
    rec: Vec<u8>,
    /// The current chunk's records, decompressed, and the next one's offset in them.
    raw: Vec<u8>,
    at: usize,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

/// Where the next message is: in `rec` (a message outside chunks) or `raw`.
struct Found {
    in_chunk: bool,
    channel: u16,
    log_time_ns: u64,
    publish_time_ns: u64,
    data: std::ops::Range<usize>,
}

mod opcode {
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const FOOTER: u8 = 0x02;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian fields of a record body, each checked against its end.
struct Fields<'a> {
    b: &'a [u8],
    i: usize,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], mcap::McapError> {
        let end = self.i.checked_add(n).filter(|e| *e <= self.b.len());
        let end = end.ok_or_else(|| mcap::McapError::UnexpectedEoc)?;
        let s = &self.b[self.i..end];
        self.i = end;
        Ok(s)
    }
    fn u16(&mut self) -> Result<u16, mcap::McapError> {
        Ok(u16::from_le_bytes(
            self.take(2)?.try_into().unwrap_or_default(),
        ))
    }
    fn u32(&mut self) -> Result<u32, mcap::McapError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or_default(),
        ))
    }
    fn u64(&mut self) -> Result<u64, mcap::McapError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn bytes32(&mut self) -> Result<&'a [u8], mcap::McapError> {
        let n = self.u32()? as usize;
        self.take(n)
    }
    fn string(&mut self) -> Result<String, mcap::McapError> {
        let b = self.bytes32()?;
        String::from_utf8(b.to_vec())
            .map_err(|e| mcap::McapError::DecompressionError(format!("a string is not UTF-8: {e}")))
    }
}

/// A Message record's body: channel id, sequence, log and publish times, then the data.
fn message_at(body: &[u8], base: usize) -> Result<Found, mcap::McapError> {
    let mut f = Fields { b: body, i: 0 };
    let channel = f.u16()?;
    let _sequence = f.u32()?;
    let log_time_ns = f.u64()?;
    let publish_time_ns = f.u64()?;
    Ok(Found {
        in_chunk: false,
        channel,
        log_time_ns,
        publish_time_ns,
        data: base + f.i..base + body.len(),
    })
}

impl FileCursor {
    fn corrupt(&self, source: mcap::McapError) -> BagReadError {
        BagReadError::Corrupt {
            file: self.file.clone(),
            source,
        }
    }

    fn schema(&mut self, body: &[u8]) -> Result<(), mcap::McapError> {
        let mut f = Fields { b: body, i: 0 };
        let id = f.u16()?;
        let name = f.string()?;
        let encoding = f.string()?;
        let data = f.bytes32()?.to_vec();
        let s = mcap::Schema {
            id,
            name,
            encoding,
            data: std::borrow::Cow::Owned(data),
        };
        self.schemas.entry(id).or_insert_with(|| Arc::new(s));
        Ok(())
    }

    fn channel(&mut self, body: &[u8]) -> Result<(), BagReadError> {
        let parse = |this: &Self| -> Result<mcap::Channel<'static>, mcap::McapError> {
            let mut f = Fields { b: body, i: 0 };
            let id = f.u16()?;
            let schema_id = f.u16()?;
            let topic = f.string()?;
            let message_encoding = f.string()?;
            let map = f.bytes32()?;
            let mut m = Fields { b: map, i: 0 };
            let mut metadata = BTreeMap::new();
            while m.i < map.len() {
                let k = m.string()?;
                let v = m.string()?;
                metadata.insert(k, v);
            }
            let schema = match schema_id {
                0 => None,
                s => Some(Arc::clone(this.schemas.get(&s).ok_or_else(|| {
                    mcap::McapError::UnknownSchema(topic.clone(), s)
                })?)),
            };
            Ok(mcap::Channel {
                id,
                topic,
                schema,
                message_encoding,
                metadata,
            })
        };
        let c = parse(self).map_err(|e| self.corrupt(e))?;
        let id = usize::from(c.id);
        if self.channels.get(id).is_some_and(Option::is_some) {
            return Ok(());
        }
        ros2_channel(&self.file, &c)?;
        if self.channels.len() <= id {
            self.channels.resize(id + 1, None);
        }
        self.channels[id] = Some(Arc::new(c));
        Ok(())
    }

    /// Decompresses the chunk in `rec` into `raw` and checks its CRC.
    fn open_chunk(&mut self) -> Result<(), mcap::McapError> {
        let rec = std::mem::take(&mut self.rec);
        let r = self.open_chunk_of(&rec);
        self.rec = rec;
        r
    }

    fn open_chunk_of(&mut self, rec: &[u8]) -> Result<(), mcap::McapError> {
        let mut f = Fields { b: rec, i: 0 };
        let _start = f.u64()?;
        let _end = f.u64()?;
        let size = f.u64()?;
        let crc = f.u32()?;
        let compression = f.bytes32()?;
        let n = f.u64()?;
        let data = f.take(usize::try_from(n).map_err(|_| mcap::McapError::ChunkTooLarge(n))?)?;
        if size > RECORD_LIMIT as u64 {
            return Err(mcap::McapError::ChunkTooLarge(size));
        }
        let size = size as usize;
        self.raw.clear();
        match compression {
            b"" => self.raw.extend_from_slice(data),
            b"zstd" => {
                let z = match &mut self.zstd {
                    Some(z) => z,
                    None => self.zstd.insert(zstd::bulk::Decompressor::new()?),
                };
                self.raw.resize(size, 0);
                let got = z
                    .decompress_to_buffer(data, &mut self.raw[..])
                    .map_err(|e| mcap::McapError::DecompressionError(e.to_string()))?;
                self.raw.truncate(got);
            }
            b"lz4" => {
                let mut d = lz4::Decoder::new(data)?;
                self.raw.reserve(size);
                std::io::copy(&mut (&mut d).take(size as u64 + 1), &mut self.raw)
                    .map_err(|e| mcap::McapError::DecompressionError(e.to_string()))?;
            }
            other => {
                return Err(mcap::McapError::UnsupportedCompression(
                    String::from_utf8_lossy(other).into_owned(),
                ))
            }
        }
        if self.raw.len() != size {
            return Err(mcap::McapError::DecompressionError(format!(
                "the chunk holds {} bytes, its header says {size}",
                self.raw.len()
            )));
        }
        if crc != 0 {
            let calculated = crc32fast::hash(&self.raw);
            if calculated != crc {
                return Err(mcap::McapError::BadChunkCrc {
                    saved: crc,
                    calculated,
                });
            }
        }
        self.at = 0;
        Ok(())
    }

    /// The next record inside the current chunk that is a message (schemas and channels
    /// on the way are taken in); `None` at the chunk's end.
    fn next_in_chunk(&mut self) -> Result<Option<Found>, BagReadError> {
        while self.at < self.raw.len() {
            let i = self.at;
            if self.raw.len() - i < 9 {
                return Err(self.corrupt(mcap::McapError::UnexpectedEoc));
            }
            let op = self.raw[i];
            let len = u64::from_le_bytes(self.raw[i + 1..i + 9].try_into().unwrap_or_default());
            let end = usize::try_from(len)
                .ok()
                .and_then(|l| (i + 9).checked_add(l))
                .filter(|e| *e <= self.raw.len())
                .ok_or_else(|| self.corrupt(mcap::McapError::UnexpectedEoc))?;
            self.at = end;
            let raw = std::mem::take(&mut self.raw);
            let body = &raw[i + 9..end];
            let r = match op {
                opcode::MESSAGE => message_at(body, i + 9)
                    .map(|mut m| {
                        m.in_chunk = true;
                        Some(m)
                    })
                    .map_err(|e| self.corrupt(e)),
                opcode::SCHEMA => self.schema(body).map(|_| None).map_err(|e| self.corrupt(e)),
                opcode::CHANNEL => self.channel(body).map(|_| None),
                _ => Ok(None),
            };
            self.raw = raw;
            if let Some(m) = r? {
                return Ok(Some(m));
            }
        }
        Ok(None)
    }

    /// The next message of the file; `None` at its data section's end.
    fn next(&mut self) -> Result<Option<Found>, BagReadError> {
        loop {
            if let Some(m) = self.next_in_chunk()? {
                return Ok(Some(m));
            }
            let mut head = [0u8; 9];
            match self.r.read_exact(&mut head) {
                Ok(()) => {}
                // The data section ends at Data End; a file without one ends here.
                Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
                Err(source) => {
                    return Err(BagReadError::Io {
                        file: self.file.clone(),
                        source,
                    })
                }
            }
            let op = head[0];
            let len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
            if op == opcode::DATA_END || op == opcode::FOOTER {
                return Ok(None);
            }
            if len > RECORD_LIMIT as u64 {
                return Err(self.corrupt(mcap::McapError::RecordTooLarge { opcode: op, len }));
            }
            self.rec.clear();
            let got = (&mut self.r)
                .take(len)
                .read_to_end(&mut self.rec)
                .map_err(io_err(&self.file))?;
            if got as u64 != len {
                return Err(self.corrupt(mcap::McapError::UnexpectedEof));
            }
            let rec = std::mem::take(&mut self.rec);
            let r = match op {
                opcode::MESSAGE => message_at(&rec, 0).map(Some).map_err(|e| self.corrupt(e)),
                opcode::SCHEMA => self.schema(&rec).map(|_| None).map_err(|e| self.corrupt(e)),
                opcode::CHANNEL => self.channel(&rec).map(|_| None),
                _ => Ok(None),
            };
            self.rec = rec;
            if let Some(m) = r? {
                return Ok(Some(m));
            }
            if op == opcode::CHUNK {
                self.open_chunk().map_err(|e| self.corrupt(e))?;
            }
        }
    }
}

impl BagStream {
    fn open_next(&mut self) -> Result<bool, BagReadError> {
        let Some(file) = self.files.get(self.next).cloned() else {
            return Ok(false);
        };
        self.next += 1;
        let f = File::open(&file).map_err(|source| BagReadError::Io {
            file: file.clone(),
            source,
        })?;
        let mut r = BufReader::with_capacity(1 << 16, f);
        // The magic was checked when the bag was opened (`read_summary`).
        let mut magic = [0u8; 8];
        r.read_exact(&mut magic).map_err(io_err(&file))?;
        self.current = Some(FileCursor {
            file,
            r,
            schemas: BTreeMap::new(),
            channels: Vec::new(),
            rec: Vec::new(),
            raw: Vec::new(),
            at: 0,
            zstd: None,
        });
        Ok(true)
    }

    /// Where the next message is, and in which file's buffers.
    fn advance(&mut self) -> Option<Result<Found, BagReadError>> {
        while !self.done {
            let Some(cur) = self.current.as_mut() else {
                match self.open_next() {
                    Ok(true) => continue,
                    Ok(false) => self.done = true,
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                }
                continue;
            };
            match cur.next() {
                Ok(None) => self.current = None,
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Ok(Some(m)) => {
                    let known = cur
                        .channels
                        .get(usize::from(m.channel))
                        .is_some_and(Option::is_some);
                    if !known {
                        self.done = true;
                        let e = mcap::McapError::UnknownChannel(0, m.channel);
                        return Some(Err(cur.corrupt(e)));
                    }
                    return Some(Ok(m));
                }
            }
        }
        None
    }

    /// The next message, lent until the next call; after an error, nothing.
    pub fn next_message(&mut self) -> Option<Result<MessageView<'_>, BagReadError>> {
        let found = match self.advance()? {
            Ok(f) => f,
            Err(e) => return Some(Err(e)),
        };
        let cur = self.current.as_ref()?;
        let channel = cur.channels.get(usize::from(found.channel))?.as_ref()?;
        let buf = if found.in_chunk { &cur.raw } else { &cur.rec };
        Some(Ok(MessageView {
            channel,
            log_time_ns: found.log_time_ns,
            publish_time_ns: found.publish_time_ns,
            data: &buf[found.data],
        }))
    }
}

impl Iterator for BagStream {
    type Item = Result<StreamedMessage, BagReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_message().map(|r| r.map(|m| m.to_owned()))
    }
}

fn io_err(file: &Path) -> impl Fn(std::io::Error) -> BagReadError + '_ {
    move |source| BagReadError::Io {
        file: file.into(),
        source,
    }
}

fn truncated(file: &Path, detail: &str) -> BagReadError {
    BagReadError::Truncated {
        file: file.into(),
        detail: detail.into(),
    }
}

fn read_at(f: &mut File, file: &Path, at: u64, len: u64) -> Result<Vec<u8>, BagReadError> {
    let mut buf = vec![0; len as usize];
    f.seek(SeekFrom::Start(at)).map_err(io_err(file))?;
    f.read_exact(&mut buf).map_err(io_err(file))?;
    Ok(buf)
}

/// Reads the records of a byte range that holds whole records (no magic).
fn records(bytes: &[u8]) -> impl Iterator<Item = mcap::McapResult<Record<'_>>> {
    mcap::read::LinearReader::sans_magic(bytes)
}

/// The header's profile and the summary of one file, through its footer.
fn read_summary(file: &Path) -> Result<FileSummary, BagReadError> {
    let mut f = File::open(file).map_err(io_err(file))?;
    let len = f.metadata().map_err(io_err(file))?.len();
    let magic_len = mcap::MAGIC.len() as u64;
    let head = read_at(&mut f, file, 0, len.min(HEADER_PROBE))?;
    if head.len() < mcap::MAGIC.len() || head[..mcap::MAGIC.len()] != *mcap::MAGIC {
        return Err(BagReadError::NotMcap { file: file.into() });
    }
    let profile = match records(&head[mcap::MAGIC.len()..]).next() {
        Some(Ok(Record::Header(h))) => h.profile,
        _ => return Err(truncated(file, "no header record")),
    };
    if profile != "ros2" {
        return Err(BagReadError::WrongProfile {
            file: file.into(),
            profile,
        });
    }
    if len < 2 * magic_len + FOOTER_LEN {
        return Err(truncated(file, "no footer"));
    }
    let tail = read_at(
        &mut f,
        file,
        len - magic_len - FOOTER_LEN,
        magic_len + FOOTER_LEN,
    )?;
    if tail[FOOTER_LEN as usize..] != *mcap::MAGIC {
        return Err(truncated(file, "no end magic"));
    }
    let u64_at = |i: usize| u64::from_le_bytes(tail[i..i + 8].try_into().unwrap_or_default());
    if tail[0] != OP_FOOTER || u64_at(1) != FOOTER_LEN - 9 {
        return Err(truncated(file, "no footer record before the end magic"));
    }
    let summary_start = u64_at(9);
    let footer_at = len - magic_len - FOOTER_LEN;
    if summary_start == 0 {
        return Err(truncated(file, "no summary section"));
    }
    if summary_start < magic_len || summary_start > footer_at {
        return Err(truncated(file, "the footer points outside the file"));
    }
    let summary = read_at(&mut f, file, summary_start, footer_at - summary_start)?;
    let corrupt = |source| BagReadError::Corrupt {
        file: file.into(),
        source,
    };
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    let mut channels = Vec::new();
    let mut metadata_at = Vec::new();
    for r in records(&summary) {
        match r.map_err(corrupt)? {
            Record::Schema { header, data } => {
                schemas.insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) => channels.push(c),
            Record::MetadataIndex(m) => metadata_at.push((m.offset, m.length)),
            _ => {}
        }
    }
    let mut out = FileSummary::default();
    for c in channels {
        let (name, encoding, data) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
        if encoding != "ros2msg" || c.message_encoding != "cdr" {
            return Err(BagReadError::UnknownSchema {
                file: file.into(),
                topic: c.topic,
                schema: name,
                encoding: format!("schema {encoding}, messages {}", c.message_encoding),
            });
        }
        out.channels.entry(c.topic).or_insert(ChannelInfo {
            type_name: name,
            schema: data,
            metadata: c.metadata,
        });
    }
    for (at, n) in metadata_at {
        if n > RECORD_LIMIT as u64 || at.saturating_add(n) > summary_start {
            return Err(truncated(file, "a metadata index points outside the data"));
        }
        let bytes = read_at(&mut f, file, at, n)?;
        let first = records(&bytes).next();
        match first {
            Some(Ok(Record::Metadata(m))) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Some(Err(source)) => return Err(corrupt(source)),
            _ => {
                return Err(truncated(
                    file,
                    "a metadata index points at no metadata record",
                ))
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::reader::BagReader;

    fn library_bag(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("bags")
            .join(name)
    }

    /// The stream gives what the whole-bag reader gives: every message, the same
    /// metadata and channels.
    #[test]
    fn the_stream_matches_the_whole_bag_reader() {
        for name in ["kalman_tilt", "corrupted_link"] {
            let bag = library_bag(name);
            let whole = BagReader::open(&bag).unwrap();
            let index = BagIndex::open(&bag).unwrap();
            assert_eq!(index.metadata(), whole.metadata().unwrap(), "{name}");
            assert_eq!(index.channels(), whole.channels(false).unwrap(), "{name}");
            let streamed: Vec<StoredMessage> =
                index.stream().map(|m| m.unwrap().into_stored()).collect();
            assert_eq!(streamed, whole.messages(false).unwrap(), "{name}");
        }
    }

    /// Each chunk codec trifuse writes (and messages across several chunks) streams as
    /// the whole-bag reader (the mcap crate's) reads it, the lent messages equal to the
    /// owned ones.
    #[test]
    fn every_codec_streams_as_the_whole_bag_reader_reads_it() {
        use crate::bag::writer::{qos_yaml, BagWriter, Compression};
        let dir = std::env::temp_dir().join(format!("trifuse-codecs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for c in [Compression::Zstd, Compression::Lz4, Compression::None] {
            let path = dir.join(format!("{}.mcap", c.name()));
            let _ = std::fs::remove_file(&path);
            let mut w = BagWriter::create_with(&path, c).unwrap();
            let qos = qos_yaml(&crate::iface::qos::QosIntent::Sensor.qos());
            let a = w.add_topic::<crate::iface::msgs::Imu>("/a", &qos).unwrap();
            let b = w
                .add_topic::<crate::iface::msgs::Temperature>("/b", &qos)
                .unwrap();
            for i in 0..3000u64 {
                let mut imu = crate::iface::msgs::Imu::default();
                imu.angular_velocity.x = i as f64;
                w.write_to(a, &imu, i, i).unwrap();
                if i % 7 == 0 {
                    w.write_to(b, &crate::iface::msgs::Temperature::default(), i, i)
                        .unwrap();
                }
            }
            w.finish().unwrap();
            let whole = BagReader::open(&path).unwrap().messages(false).unwrap();
            let index = BagIndex::open(&path).unwrap();
            let mut s = index.stream();
            let mut lent = Vec::new();
            while let Some(m) = s.next_message() {
                lent.push(m.unwrap().to_owned().into_stored());
            }
            assert_eq!(lent.len(), 3000 + 429, "{}", c.name());
            assert_eq!(lent, whole, "{}", c.name());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A cut file is refused before any message, a damaged chunk ends the stream with an
    /// error naming the file.
    #[test]
    fn cut_and_damaged_files_are_named() {
        let src = crate::bag::reader::mcap_files(&library_bag("shaking"))
            .unwrap()
            .remove(0);
        let bytes = std::fs::read(&src).unwrap();
        let dir = std::env::temp_dir().join(format!("trifuse-stream-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cut = dir.join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
        let e = match BagIndex::open(&cut) {
            Ok(_) => panic!("a cut file was opened"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("cut.mcap") && e.contains("truncated"), "{e}");
        // Inside the compressed records of the first chunk past the middle (the top
        // level is opcode, u64 length, body; a chunk is opcode 0x06).
        let mut at = mcap::MAGIC.len();
        while !(bytes[at] == 0x06 && at > bytes.len() / 2) {
            at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        }
        let mut b = bytes.clone();
        b[at + 200..at + 204].copy_from_slice(&[0xde, 0xad, 0xbe, 0xef]);
        let damaged = dir.join("damaged.mcap");
        std::fs::write(&damaged, &b).unwrap();
        let index = BagIndex::open(&damaged).unwrap();
        let results: Vec<_> = index.stream().collect();
        let last = results.last().unwrap();
        let e = last.as_ref().expect_err("an error at the end").to_string();
        assert!(e.contains("damaged.mcap"), "{e}");
        assert!(results[..results.len() - 1].iter().all(|r| r.is_ok()));
        assert!(
            results.len() > 100,
            "the messages before the damage came first"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
