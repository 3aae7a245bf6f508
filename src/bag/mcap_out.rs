//! The MCAP writer: records laid out as the MCAP specification (mcap.dev/spec, version
//! 0x30) says, written by us because the mcap crate's writer costs 600 to 700 ns per
//! message into an uncompressed chunk (its records pass four nested writers and a
//! serialiser), more than the whole replay's budget per frame (issue 26.3). Here a
//! message is one append to the open chunk and two to its channel's index.
//!
//! A file: magic, Header; Schema and Channel records when declared, Metadata records
//! when written (all outside chunks, so a killed recording keeps them once written);
//! Chunks of at most `chunk_bytes` uncompressed records, each followed by one Message
//! Index per channel it holds, each written with one `write` (the caller's file is
//! unbuffered: a completed chunk is on disk at once); then Data End (the data section's
//! CRC-32), the summary (Schemas, Channels, Statistics, Chunk Indexes, Metadata Indexes,
//! Summary Offsets), the Footer (the summary's CRC-32) and the magic again.
//!
//! The summary is kept encoded while the file is written: a chunk's index is 77 bytes
//! plus 10 per channel in it, held until the file ends.
//!
//! Compression off the caller's thread (issue 26.3): with zstd or lz4 on a machine that
//! gives this process a second core, a chunk is compressed on a thread of its own while
//! the caller fills the next one (the pipeline's thread never waits for zstd unless the
//! compressor falls a whole chunk behind). The compressed chunk is written by the caller
//! when it seals the next chunk, or before any other record, so the file is the same,
//! byte for byte, as without the thread, and a split falls at the same message
//! ([`McapOut::reached`]). What the thread costs: a killed recording loses up to two
//! chunks instead of one (a 256 KiB chunk is about 0.35 s of the board's data). On one
//! core (`available_parallelism` 1, e.g. under `taskset -c 0`) chunks are compressed
//! inline, as before.
//!
//! Checked against third-party readers (Python `mcap` with CRC validation,
//! `mcap-ros2-support`, `rosbags`) and by `tests/peers/check_mcap.py`, which walks every
//! record and index of a file as the specification lays them out.

use std::collections::BTreeMap;
use std::io::{self, Write};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

/// The file's first and last 8 bytes.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (spec "Records").
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// A Message record's fixed part: opcode, length, channel id, sequence, log and publish
/// times.
const MESSAGE_HEAD: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// A Chunk record's header without its compression's name: opcode, length, first and
/// last log times, uncompressed size, CRC, the name's length, the records' length.
const CHUNK_HEAD: usize = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8;

/// How chunks are compressed (the spec's well-known `zstd` and `lz4`, or none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    None,
    /// zstd at this level (one frame per chunk).
    Zstd(i32),
    /// LZ4 frame format at this level, without block checksums (the chunk's CRC covers
    /// the data; some MCAP readers fail on LZ4 block checksums, as the mcap crate notes).
    Lz4(u32),
}

impl Codec {
    fn name(self) -> &'static str {
        match self {
            Codec::None => "",
            Codec::Zstd(_) => "zstd",
            Codec::Lz4(_) => "lz4",
        }
    }
}

enum Compressor {
    None,
    Zstd(Box<zstd::bulk::Compressor<'static>>),
    Lz4(u32),
}

impl Compressor {
    fn new(codec: Codec) -> io::Result<Self> {
        Ok(match codec {
            Codec::None => Compressor::None,
            Codec::Zstd(level) => Compressor::Zstd(Box::new(zstd::bulk::Compressor::new(level)?)),
            Codec::Lz4(level) => Compressor::Lz4(level),
        })
    }

    /// Compresses `raw[head..]` into `out` after `head` bytes left for the chunk
    /// record's header. `Compressor::None` is never asked (its chunk is its own output).
    fn compress(&mut self, raw: &[u8], head: usize, mut out: Vec<u8>) -> io::Result<Vec<u8>> {
        match self {
            Compressor::None => {
                out.clear();
                out.extend_from_slice(raw);
                Ok(out)
            }
            Compressor::Zstd(z) => {
                let bound = zstd::zstd_safe::compress_bound(raw.len() - head);
                out.resize(head + bound, 0);
                let n = z.compress_to_buffer(&raw[head..], &mut out[head..])?;
                out.truncate(head + n);
                Ok(out)
            }
            Compressor::Lz4(level) => {
                out.clear();
                out.resize(head, 0);
                let mut enc = lz4::EncoderBuilder::new()
                    .level(*level)
                    .block_checksum(lz4::liblz4::BlockChecksum::NoBlockChecksum)
                    .build(out)?;
                enc.write_all(&raw[head..])?;
                let (out, r) = enc.finish();
                r?;
                Ok(out)
            }
        }
    }
}

/// A chunk for the compressor thread: its bytes (records after `head` bytes of room),
/// and a buffer for the output.
struct Job {
    raw: Vec<u8>,
    head: usize,
    out: Vec<u8>,
}

/// A compressed chunk back from the thread: the raw buffer for reuse, the output (room
/// for the header, then the compressed records) and the records' CRC-32.
struct Done {
    raw: Vec<u8>,
    out: io::Result<Vec<u8>>,
    crc: crc32fast::Hasher,
}

/// The compressor's thread: one chunk in, one out, in order. A split bag hands it from
/// one file to the next ([`McapOut::take_compressor`]), so a day of recording starts it
/// once, not once per file.
pub struct CompressorThread {
    codec: Codec,
    jobs: Option<SyncSender<Job>>,
    done: Receiver<Done>,
    handle: Option<JoinHandle<()>>,
}

impl CompressorThread {
    fn spawn(codec: Codec) -> io::Result<Self> {
        let mut c = Compressor::new(codec)?;
        let (jobs, inbox) = sync_channel::<Job>(1);
        let (outbox, done) = sync_channel::<Done>(1);
        let handle = std::thread::Builder::new()
            .name("mcap-compress".into())
            .spawn(move || {
                for Job { raw, head, out } in inbox {
                    let mut crc = crc32fast::Hasher::new();
                    crc.update(&raw[head..]);
                    let out = c.compress(&raw, head, out);
                    if outbox.send(Done { raw, out, crc }).is_err() {
                        break;
                    }
                }
            })?;
        Ok(CompressorThread {
            codec,
            jobs: Some(jobs),
            done,
            handle: Some(handle),
        })
    }
}

impl Drop for CompressorThread {
    fn drop(&mut self) {
        // The thread ends when its inbox closes; a chunk it is on is dropped with it.
        self.jobs = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// What a sealed chunk's record and indexes need besides its bytes.
struct Sealed {
    start_ns: u64,
    end_ns: u64,
    uncompressed_size: u64,
    /// Per channel id: the chunk's Message Index entries (log time, offset), encoded.
    index: Vec<Vec<u8>>,
}

impl Sealed {
    /// The most the chunk can take in the file: its record (zstd's and lz4's bounds are
    /// below n + n/128 + 1 KiB) and its Message Indexes.
    fn written_bound(&self, head: usize) -> u64 {
        let n = self.uncompressed_size;
        let index: usize = self.index.iter().map(|e| 15 + e.len()).sum();
        head as u64 + n + n / 128 + 1024 + index as u64
    }
}

/// Whether chunks get their own compressor thread: only with a codec, and only where
/// this process may run on a second core (the thread would otherwise only add switches).
fn compressor_thread_wanted(codec: Codec) -> bool {
    codec != Codec::None && std::thread::available_parallelism().is_ok_and(|n| n.get() > 1)
}

/// An MCAP file being written to `W` (see the module's documentation).
pub struct McapOut<W: Write> {
    out: W,
    /// Bytes given to `out`: the file offset of the next record.
    pos: u64,
    /// CRC-32 of every byte given to `out` (the Data End record's).
    data_crc: crc32fast::Hasher,
    codec: Codec,
    compressor: Compressor,
    chunk_bytes: usize,
    /// The open chunk: room for its record's header (`head` bytes), then its records,
    /// uncompressed.
    chunk: Vec<u8>,
    head: usize,
    /// Log times of the open chunk's first and last messages (min, max).
    chunk_times: Option<(u64, u64)>,
    /// Per channel id: the open chunk's Message Index entries (log time, offset), encoded.
    index: Vec<Vec<u8>>,
    /// A compressed chunk record and its indexes, assembled for one write.
    compressed: Vec<u8>,
    /// The compressor's thread (see the module's documentation), the chunk it has, and
    /// the buffers that come back from it for the next chunks.
    thread: Option<CompressorThread>,
    in_flight: Option<Sealed>,
    spare_chunk: Vec<u8>,
    spare_index: Vec<Vec<u8>>,
    /// The summary so far, encoded: Schema records, Channel records, Chunk Indexes,
    /// Metadata Indexes.
    schemas: Vec<u8>,
    channels: Vec<u8>,
    chunk_indexes: Vec<u8>,
    metadata_indexes: Vec<u8>,
    /// Declared schemas (name, encoding, data) and channels (their record's content), to
    /// give an identical declaration its first id.
    schema_keys: Vec<(String, String, Vec<u8>)>,
    channel_keys: Vec<Vec<u8>>,
    /// Messages per channel id (index 0 unused: ids start at 1).
    counts: Vec<u64>,
    times: Option<(u64, u64)>,
    metadata_count: u32,
    chunk_count: u32,
    /// A write failed: the file is not a valid MCAP stream beyond it.
    failed: bool,
    finished: bool,
}

fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_str(b: &mut Vec<u8>, s: &str) {
    put_u32(b, s.len() as u32);
    b.extend_from_slice(s.as_bytes());
}
/// A map of strings: its byte length, then key and value of each entry (in key order).
fn put_map(b: &mut Vec<u8>, m: &BTreeMap<String, String>) {
    let len: usize = m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
    put_u32(b, len as u32);
    for (k, v) in m {
        put_str(b, k);
        put_str(b, v);
    }
}

/// Appends one record: opcode, length, and the content `f` writes.
fn record(b: &mut Vec<u8>, opcode: u8, f: impl FnOnce(&mut Vec<u8>)) {
    b.push(opcode);
    let at = b.len();
    put_u64(b, 0);
    f(b);
    let len = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&len.to_le_bytes());
}

fn failed_before() -> io::Error {
    io::Error::other("an earlier write to this MCAP file failed")
}

impl<W: Write> McapOut<W> {
    /// Starts a file: magic and Header (`profile`, `library`), written at once.
    pub fn new(
        out: W,
        profile: &str,
        library: &str,
        codec: Codec,
        chunk_bytes: usize,
    ) -> io::Result<Self> {
        let threaded = compressor_thread_wanted(codec);
        Self::with_thread(out, profile, library, codec, chunk_bytes, threaded)
    }

    /// [`Self::new`] with the compressor's thread chosen by the caller (`threaded`; no
    /// thread for `Codec::None`, and none if one cannot be started).
    pub fn with_thread(
        out: W,
        profile: &str,
        library: &str,
        codec: Codec,
        chunk_bytes: usize,
        threaded: bool,
    ) -> io::Result<Self> {
        let thread = if threaded && codec != Codec::None {
            CompressorThread::spawn(codec).ok()
        } else {
            None
        };
        Self::build(out, profile, library, codec, chunk_bytes, thread)
    }

    /// [`Self::new`] for the next file of a split bag: with the previous file's
    /// compressor thread if it had one for this codec, else as `new` decides.
    pub fn with_compressor(
        out: W,
        profile: &str,
        library: &str,
        codec: Codec,
        chunk_bytes: usize,
        thread: Option<CompressorThread>,
    ) -> io::Result<Self> {
        match thread {
            Some(t) if t.codec == codec => {
                Self::build(out, profile, library, codec, chunk_bytes, Some(t))
            }
            _ => Self::new(out, profile, library, codec, chunk_bytes),
        }
    }

    fn build(
        out: W,
        profile: &str,
        library: &str,
        codec: Codec,
        chunk_bytes: usize,
        thread: Option<CompressorThread>,
    ) -> io::Result<Self> {
        let compressor = if thread.is_some() {
            Compressor::None
        } else {
            Compressor::new(codec)?
        };
        let mut w = McapOut {
            out,
            pos: 0,
            data_crc: crc32fast::Hasher::new(),
            codec,
            compressor,
            chunk_bytes,
            chunk: Vec::with_capacity(chunk_bytes + 4096),
            head: CHUNK_HEAD + codec.name().len(),
            chunk_times: None,
            index: Vec::new(),
            compressed: Vec::new(),
            thread,
            in_flight: None,
            spare_chunk: Vec::new(),
            spare_index: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            schema_keys: Vec::new(),
            channel_keys: Vec::new(),
            counts: vec![0],
            times: None,
            metadata_count: 0,
            chunk_count: 0,
            failed: false,
            finished: false,
        };
        w.chunk.resize(w.head, 0);
        let mut b = MAGIC.to_vec();
        record(&mut b, op::HEADER, |b| {
            put_str(b, profile);
            put_str(b, library);
        });
        w.emit(&b)?;
        Ok(w)
    }

    /// Gives `bytes` to the file in one write, counted and checksummed; a chunk the
    /// compressor's thread has goes first, so records keep their order.
    fn emit(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.complete_in_flight()?;
        let mut crc = crc32fast::Hasher::new();
        crc.update(bytes);
        self.emit_checked(bytes, &crc)
    }

    /// [`Self::emit`] of bytes whose CRC the caller has (`crc`).
    fn emit_checked(&mut self, bytes: &[u8], crc: &crc32fast::Hasher) -> io::Result<()> {
        if self.failed || self.finished {
            return Err(failed_before());
        }
        if let Err(e) = self.out.write_all(bytes) {
            self.failed = true;
            return Err(e);
        }
        self.data_crc.combine(crc);
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Declares a schema and returns its id (from 1); an identical one gets its id again.
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        if let Some(i) = self
            .schema_keys
            .iter()
            .position(|(n, e, d)| n == name && e == encoding && d == data)
        {
            return Ok(i as u16 + 1);
        }
        let id = u16::try_from(self.schema_keys.len() + 1)
            .map_err(|_| io::Error::other("more than 65535 schemas"))?;
        let mut b = Vec::new();
        record(&mut b, op::SCHEMA, |b| {
            put_u16(b, id);
            put_str(b, name);
            put_str(b, encoding);
            put_u32(b, data.len() as u32);
            b.extend_from_slice(data);
        });
        self.emit(&b)?;
        self.schemas.extend_from_slice(&b);
        self.schema_keys
            .push((name.into(), encoding.into(), data.to_vec()));
        Ok(id)
    }

    /// Declares a channel of schema `schema_id` (0: none) and returns its id (from 1); an
    /// identical one gets its id again.
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> io::Result<u16> {
        if usize::from(schema_id) > self.schema_keys.len() {
            return Err(io::Error::other(format!(
                "channel {topic}: schema {schema_id} was not added"
            )));
        }
        let mut key = Vec::new();
        put_u16(&mut key, schema_id);
        put_str(&mut key, topic);
        put_str(&mut key, message_encoding);
        put_map(&mut key, metadata);
        if let Some(i) = self.channel_keys.iter().position(|k| *k == key) {
            return Ok(i as u16 + 1);
        }
        let id = u16::try_from(self.channel_keys.len() + 1)
            .map_err(|_| io::Error::other("more than 65535 channels"))?;
        let mut b = Vec::new();
        record(&mut b, op::CHANNEL, |b| {
            put_u16(b, id);
            b.extend_from_slice(&key);
        });
        self.emit(&b)?;
        self.channels.extend_from_slice(&b);
        self.channel_keys.push(key);
        self.index.resize_with(usize::from(id) + 1, Vec::new);
        self.counts.resize(usize::from(id) + 1, 0);
        Ok(id)
    }

    /// Appends a message to the open chunk; a full chunk is written.
    #[inline]
    pub fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> io::Result<()> {
        let ch = usize::from(channel_id);
        if ch == 0 || ch >= self.index.len() {
            return Err(io::Error::other(format!(
                "message on channel {channel_id}, which was not added"
            )));
        }
        if self.failed || self.finished {
            return Err(failed_before());
        }
        let offset = (self.chunk.len() - self.head) as u64;
        let mut head = [0u8; MESSAGE_HEAD];
        head[0] = op::MESSAGE;
        let len = (MESSAGE_HEAD - 9 + data.len()) as u64;
        head[1..9].copy_from_slice(&len.to_le_bytes());
        head[9..11].copy_from_slice(&channel_id.to_le_bytes());
        head[11..15].copy_from_slice(&sequence.to_le_bytes());
        head[15..23].copy_from_slice(&log_time_ns.to_le_bytes());
        head[23..31].copy_from_slice(&publish_time_ns.to_le_bytes());
        self.chunk.extend_from_slice(&head);
        self.chunk.extend_from_slice(data);
        let entry = &mut self.index[ch];
        entry.extend_from_slice(&log_time_ns.to_le_bytes());
        entry.extend_from_slice(&offset.to_le_bytes());
        self.counts[ch] += 1;
        self.chunk_times = Some(match self.chunk_times {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        if self.chunk.len() - self.head >= self.chunk_bytes {
            self.finish_chunk()?;
        }
        Ok(())
    }

    /// Writes a Metadata record (outside any chunk) and indexes it.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        let mut b = Vec::new();
        record(&mut b, op::METADATA, |b| {
            put_str(b, name);
            put_map(b, entries);
        });
        // The chunk the compressor's thread has goes first: the record's offset is after it.
        self.complete_in_flight()?;
        let offset = self.pos;
        self.emit(&b)?;
        self.metadata_count += 1;
        record(&mut self.metadata_indexes, op::METADATA_INDEX, |m| {
            put_u64(m, offset);
            put_u64(m, b.len() as u64);
            put_str(m, name);
        });
        Ok(())
    }

    /// Seals the open chunk: compressed and written here, or handed to the compressor's
    /// thread (after the chunk it had is written).
    fn finish_chunk(&mut self) -> io::Result<()> {
        let Some((start_ns, end_ns)) = self.chunk_times.take() else {
            return Ok(());
        };
        if self.failed || self.finished {
            return Err(failed_before());
        }
        let head = self.head;
        // The open chunk's indexes go with it; the spare set (cleared) takes their place.
        let channels = self.index.len();
        let index = std::mem::replace(&mut self.index, std::mem::take(&mut self.spare_index));
        self.index.resize_with(channels, Vec::new);
        let sealed = Sealed {
            start_ns,
            end_ns,
            uncompressed_size: (self.chunk.len() - head) as u64,
            index,
        };
        if self.thread.is_some() {
            self.complete_in_flight()?;
            let mut next = std::mem::take(&mut self.spare_chunk);
            next.clear();
            next.reserve(self.chunk_bytes + 4096);
            next.resize(head, 0);
            let raw = std::mem::replace(&mut self.chunk, next);
            let out = std::mem::take(&mut self.compressed);
            let sent = self
                .thread
                .as_ref()
                .and_then(|t| t.jobs.as_ref())
                .map(|j| j.send(Job { raw, head, out }));
            if !matches!(sent, Some(Ok(()))) {
                self.failed = true;
                return Err(io::Error::other("the chunk compressor's thread has ended"));
            }
            self.in_flight = Some(sealed);
            return Ok(());
        }
        let mut records_crc = crc32fast::Hasher::new();
        records_crc.update(&self.chunk[head..]);
        let mut out = match &mut self.compressor {
            Compressor::None => std::mem::take(&mut self.chunk),
            c => c.compress(&self.chunk, head, std::mem::take(&mut self.compressed))?,
        };
        let r = self.write_chunk(sealed, &mut out, &records_crc);
        out.truncate(head);
        match self.codec {
            Codec::None => self.chunk = out,
            _ => {
                self.compressed = out;
                self.chunk.truncate(head);
            }
        }
        r
    }

    /// Waits for the chunk the compressor's thread has, if any, and writes it.
    fn complete_in_flight(&mut self) -> io::Result<()> {
        let Some(sealed) = self.in_flight.take() else {
            return Ok(());
        };
        let done = self.thread.as_ref().and_then(|t| t.done.recv().ok());
        let Some(Done { raw, out, crc }) = done else {
            self.failed = true;
            return Err(io::Error::other("the chunk compressor's thread has ended"));
        };
        self.spare_chunk = raw;
        let mut out = match out {
            Ok(o) => o,
            Err(e) => {
                self.failed = true;
                return Err(e);
            }
        };
        let r = self.write_chunk(sealed, &mut out, &crc);
        out.truncate(self.head);
        self.compressed = out;
        r
    }

    /// Writes a sealed chunk: `out` holds room for the chunk record's header, then its
    /// records (compressed, or as they are); `records_crc` is theirs uncompressed. The
    /// header is filled in the room left (no copy of the records), the Message Indexes
    /// are appended, all of it goes in one write, and the Chunk Index is kept for the
    /// summary. The data section's CRC takes the records' CRC over (`combine`) rather
    /// than a second pass when they are not compressed.
    fn write_chunk(
        &mut self,
        s: Sealed,
        out: &mut Vec<u8>,
        records_crc: &crc32fast::Hasher,
    ) -> io::Result<()> {
        let head = self.head;
        let Sealed {
            start_ns,
            end_ns,
            uncompressed_size,
            mut index,
        } = s;
        let uncompressed_crc = records_crc.clone().finalize();
        let compressed_size = (out.len() - head) as u64;
        let compression = self.codec.name();
        let mut h = Vec::with_capacity(head);
        h.push(op::CHUNK);
        put_u64(&mut h, (out.len() - 9) as u64);
        put_u64(&mut h, start_ns);
        put_u64(&mut h, end_ns);
        put_u64(&mut h, uncompressed_size);
        put_u32(&mut h, uncompressed_crc);
        put_str(&mut h, compression);
        put_u64(&mut h, compressed_size);
        debug_assert_eq!(h.len(), head);
        out[..head].copy_from_slice(&h);
        let chunk_start = self.pos;
        let chunk_length = out.len() as u64;
        let mut offsets: Vec<(u16, u64)> = Vec::new();
        for (id, entries) in index.iter_mut().enumerate() {
            if entries.is_empty() {
                continue;
            }
            offsets.push((id as u16, chunk_start + out.len() as u64));
            record(out, op::MESSAGE_INDEX, |b| {
                put_u16(b, id as u16);
                put_u32(b, entries.len() as u32);
                b.extend_from_slice(entries);
            });
            entries.clear();
        }
        self.spare_index = index;
        let index_length = out.len() as u64 - chunk_length;
        let crc = match self.codec {
            Codec::None => {
                let mut c = crc32fast::Hasher::new();
                c.update(&out[..head]);
                c.combine(records_crc);
                c.update(&out[chunk_length as usize..]);
                c
            }
            _ => {
                let mut c = crc32fast::Hasher::new();
                c.update(out);
                c
            }
        };
        self.emit_checked(out, &crc)?;
        record(&mut self.chunk_indexes, op::CHUNK_INDEX, |c| {
            put_u64(c, start_ns);
            put_u64(c, end_ns);
            put_u64(c, chunk_start);
            put_u64(c, chunk_length);
            put_u32(c, (offsets.len() * 10) as u32);
            for (id, at) in &offsets {
                put_u16(c, *id);
                put_u64(c, *at);
            }
            put_u64(c, index_length);
            put_str(c, compression);
            put_u64(c, compressed_size);
            put_u64(c, uncompressed_size);
        });
        self.chunk_count += 1;
        self.times = Some(match self.times {
            None => (start_ns, end_ns),
            Some((a, b)) => (a.min(start_ns), b.max(end_ns)),
        });
        Ok(())
    }

    /// Writes the open chunk, Data End, the summary, the Footer and the magic. After it
    /// every write is refused; calling it again does nothing.
    pub fn finish(&mut self) -> io::Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finish_chunk()?;
        self.complete_in_flight()?;
        let mut b = Vec::new();
        let data_crc = self.data_crc.clone().finalize();
        record(&mut b, op::DATA_END, |b| put_u32(b, data_crc));
        let summary_start = self.pos + b.len() as u64;
        let s0 = b.len();
        let (start_ns, end_ns) = self.times.unwrap_or((0, 0));
        let message_count: u64 = self.counts.iter().sum();
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let at = |b: &Vec<u8>| summary_start + (b.len() - s0) as u64;
        for (opcode, bytes) in [(op::SCHEMA, &self.schemas), (op::CHANNEL, &self.channels)] {
            if !bytes.is_empty() {
                groups.push((opcode, at(&b), bytes.len() as u64));
                b.extend_from_slice(bytes);
            }
        }
        let stats_at = at(&b);
        record(&mut b, op::STATISTICS, |b| {
            put_u64(b, message_count);
            put_u16(b, self.schema_keys.len() as u16);
            put_u32(b, self.channel_keys.len() as u32);
            put_u32(b, 0); // attachments
            put_u32(b, self.metadata_count);
            put_u32(b, self.chunk_count);
            put_u64(b, start_ns);
            put_u64(b, end_ns);
            let with = self.counts.iter().filter(|c| **c > 0).count();
            put_u32(b, (with * 10) as u32);
            for (id, n) in self.counts.iter().enumerate() {
                if *n > 0 {
                    put_u16(b, id as u16);
                    put_u64(b, *n);
                }
            }
        });
        groups.push((op::STATISTICS, stats_at, at(&b) - stats_at));
        for (opcode, bytes) in [
            (op::CHUNK_INDEX, &self.chunk_indexes),
            (op::METADATA_INDEX, &self.metadata_indexes),
        ] {
            if !bytes.is_empty() {
                groups.push((opcode, at(&b), bytes.len() as u64));
                b.extend_from_slice(bytes);
            }
        }
        let offsets_at = at(&b);
        for (opcode, start, len) in groups {
            record(&mut b, op::SUMMARY_OFFSET, |b| {
                b.push(opcode);
                put_u64(b, start);
                put_u64(b, len);
            });
        }
        // The footer's CRC covers the summary and the footer up to the CRC itself.
        b.push(op::FOOTER);
        put_u64(&mut b, 8 + 8 + 4);
        put_u64(&mut b, summary_start);
        put_u64(&mut b, offsets_at);
        let summary_crc = crc32fast::hash(&b[s0..]);
        put_u32(&mut b, summary_crc);
        b.extend_from_slice(MAGIC);
        self.emit(&b)?;
        self.finished = true;
        self.out.flush()
    }

    /// The file's bytes written so far (without a chunk the compressor's thread has).
    pub fn position(&self) -> u64 {
        self.pos
    }

    /// Whether the file has reached `limit` bytes (a split bag's size limit), the chunk
    /// the compressor's thread has counted: while that chunk could take the file to the
    /// limit, this waits for it and writes it, so the answer, and the split, are what
    /// they are without the thread.
    pub fn reached(&mut self, limit: u64) -> io::Result<bool> {
        if let Some(s) = &self.in_flight {
            if self.pos + s.written_bound(self.head) >= limit {
                self.complete_in_flight()?;
            }
        }
        Ok(self.pos >= limit)
    }

    /// The compressor's thread, for the next file ([`Self::with_compressor`]); only
    /// after [`Self::finish`] (before it, the file still needs it).
    pub fn take_compressor(&mut self) -> Option<CompressorThread> {
        if self.finished {
            self.thread.take()
        } else {
            None
        }
    }

    /// The underlying writer (after [`Self::finish`], a complete file).
    pub fn into_inner(self) -> W {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> BTreeMap<String, String> {
        BTreeMap::from([("offered_qos_profiles".to_string(), "- depth: 5".to_string())])
    }

    /// A file of three channels and several chunks, read back by the mcap crate's reader
    /// (an independent implementation): every message, in order, with its channel,
    /// times and bytes; the summary's statistics, chunk indexes and metadata.
    fn roundtrip(codec: Codec, threaded: bool) {
        let mut w =
            McapOut::with_thread(Vec::new(), "ros2", "test", codec, 4096, threaded).unwrap();
        let s = w.add_schema("a/msg/A", "ros2msg", b"int32 x").unwrap();
        assert_eq!(w.add_schema("a/msg/A", "ros2msg", b"int32 x").unwrap(), s);
        let ids: Vec<u16> = ["/a", "/b", "/c"]
            .iter()
            .map(|t| w.add_channel(s, t, "cdr", &meta()).unwrap())
            .collect();
        assert_eq!(ids, [1, 2, 3]);
        w.write_metadata("session", &meta()).unwrap();
        let mut sent = Vec::new();
        for i in 0..1000u32 {
            let ch = ids[(i % 3) as usize];
            let data: Vec<u8> = (0..(i % 50) as u8).collect();
            let t = 1_000 + u64::from(i) * 7;
            w.write_message(ch, i, t, t + 1, &data).unwrap();
            sent.push((ch, i, t, data));
        }
        w.finish().unwrap();
        assert!(w.write_message(ids[0], 0, 0, 0, b"").is_err());
        let bytes = w.into_inner();
        let got: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.id, m.sequence, m.log_time, m.data.into_owned())
            })
            .collect();
        assert_eq!(got, sent);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.clone().unwrap();
        assert_eq!(stats.message_count, 1000);
        assert_eq!(stats.channel_count, 3);
        assert_eq!(stats.metadata_count, 1);
        assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
        assert!(summary.chunk_indexes.len() > 1);
        assert_eq!(
            (stats.message_start_time, stats.message_end_time),
            (1000, 1000 + 999 * 7)
        );
        assert_eq!(summary.channels[&2].topic, "/b");
        // The message indexes the chunk indexes point to give each chunk's messages.
        let mut indexed = 0;
        for ci in &summary.chunk_indexes {
            for entries in summary.read_message_indexes(&bytes, ci).unwrap().values() {
                indexed += entries.len();
            }
        }
        assert_eq!(indexed, 1000);
        assert_eq!(summary.metadata_indexes[0].name, "session");
        // The CRCs: the data section's (Data End, just before the summary) and the
        // summary's (the Footer's last field, over the summary and the Footer before it).
        let n = bytes.len();
        let footer = n - MAGIC.len() - 29;
        let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap());
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
        let summary_start = u64_at(footer + 9) as usize;
        let data_end = summary_start - 13;
        assert_eq!(bytes[data_end], op::DATA_END);
        assert_eq!(u32_at(data_end + 9), crc32fast::hash(&bytes[..data_end]));
        assert_eq!(
            u32_at(footer + 25),
            crc32fast::hash(&bytes[summary_start..footer + 25])
        );
        // Each chunk holds its own records only, compressed (the data repeats).
        for ci in &summary.chunk_indexes {
            let compressed = ci.compressed_size < ci.uncompressed_size / 2;
            assert_eq!(compressed, codec != Codec::None, "{ci:?}");
        }
    }

    #[test]
    fn files_read_back_by_the_mcap_crate_uncompressed_zstd_and_lz4() {
        for threaded in [false, true] {
            roundtrip(Codec::None, threaded);
            roundtrip(Codec::Zstd(1), threaded);
            roundtrip(Codec::Lz4(0), threaded);
        }
    }

    /// Messages of varied bytes (they compress, but not to nothing), a metadata record
    /// between chunks, and the size limit asked after every message as a split bag does:
    /// the file and every answer of `reached`.
    fn written(codec: Codec, threaded: bool, limit: u64) -> (Vec<u8>, Vec<bool>) {
        let mut w = McapOut::with_thread(Vec::new(), "ros2", "t", codec, 2048, threaded).unwrap();
        assert_eq!(w.thread.is_some(), threaded && codec != Codec::None);
        let s = w.add_schema("a/msg/A", "ros2msg", b"int32 x").unwrap();
        let a = w.add_channel(s, "/a", "cdr", &meta()).unwrap();
        let mut answers = Vec::new();
        let mut x = 1u32;
        for i in 0..3000u32 {
            if i == 1500 {
                w.write_metadata("middle", &meta()).unwrap();
            }
            if i == 2000 {
                // A channel declared late, while a chunk may be with the thread.
                w.add_channel(s, "/late", "cdr", &meta()).unwrap();
            }
            let data: Vec<u8> = (0..40)
                .map(|_| {
                    x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                    (x >> 27) as u8
                })
                .collect();
            let ch = if i >= 2000 && i % 2 == 0 { a + 1 } else { a };
            w.write_message(ch, i, u64::from(i), u64::from(i), &data)
                .unwrap();
            answers.push(w.reached(limit).unwrap());
        }
        w.finish().unwrap();
        (w.into_inner(), answers)
    }

    /// The compressor's thread changes no byte of the file and no answer of the size
    /// limit (so a split bag splits at the same message), for both codecs.
    #[test]
    fn the_compressor_thread_writes_the_same_file() {
        for codec in [Codec::Zstd(1), Codec::Lz4(0)] {
            let (inline, at) = written(codec, false, 60_000);
            let (threaded, at_t) = written(codec, true, 60_000);
            assert!(at.contains(&true) && at.contains(&false), "{codec:?}");
            assert_eq!(at, at_t, "{codec:?}: the limit's answers");
            assert!(inline == threaded, "{codec:?}: the files differ");
            mcap::Summary::read(&threaded).unwrap().unwrap();
        }
    }

    #[test]
    fn a_message_on_an_undeclared_channel_is_refused() {
        let mut w = McapOut::new(Vec::new(), "ros2", "test", Codec::None, 4096).unwrap();
        let e = w.write_message(1, 0, 0, 0, b"x").unwrap_err();
        assert!(e.to_string().contains("not added"), "{e}");
        let e = w.add_channel(3, "/x", "cdr", &meta()).unwrap_err();
        assert!(e.to_string().contains("schema 3"), "{e}");
    }

    /// A split bag's next file takes the finished file's compressor thread (not before
    /// the file is finished), and writes what a fresh writer writes.
    #[test]
    fn the_next_file_takes_the_compressor_thread_on() {
        let fill = |w: &mut McapOut<Vec<u8>>| {
            let s = w.add_schema("a/msg/A", "ros2msg", b"int32 x").unwrap();
            let a = w.add_channel(s, "/a", "cdr", &meta()).unwrap();
            for i in 0..2000u32 {
                let data: Vec<u8> = (0..40).map(|k| (i * 7 + k) as u8).collect();
                w.write_message(a, i, u64::from(i), u64::from(i), &data)
                    .unwrap();
            }
            w.finish().unwrap();
        };
        let codec = Codec::Zstd(1);
        let mut first = McapOut::with_thread(Vec::new(), "ros2", "t", codec, 2048, true).unwrap();
        let s = first.add_schema("a/msg/A", "ros2msg", b"").unwrap();
        first.add_channel(s, "/a", "cdr", &meta()).unwrap();
        assert!(
            first.take_compressor().is_none(),
            "taken before the file ends"
        );
        first.finish().unwrap();
        let thread = first.take_compressor();
        assert!(thread.is_some());
        let mut next =
            McapOut::with_compressor(Vec::new(), "ros2", "t", codec, 2048, thread).unwrap();
        assert!(next.thread.is_some());
        fill(&mut next);
        let mut fresh = McapOut::with_thread(Vec::new(), "ros2", "t", codec, 2048, false).unwrap();
        fill(&mut fresh);
        assert!(next.into_inner() == fresh.into_inner(), "the files differ");
        // A thread for another codec is not taken on.
        let mut lz =
            McapOut::with_thread(Vec::new(), "ros2", "t", Codec::Lz4(0), 2048, true).unwrap();
        lz.finish().unwrap();
        let other =
            McapOut::with_compressor(Vec::new(), "ros2", "t", codec, 2048, lz.take_compressor())
                .unwrap();
        assert_eq!(
            other.thread.as_ref().map(|t| t.codec),
            other.thread.as_ref().map(|_| codec)
        );
    }

    /// A writer whose output fails: the error comes back, and every later write is
    /// refused (the file beyond it would not be MCAP).
    #[test]
    fn a_failed_write_refuses_the_rest() {
        struct Full(usize);
        impl Write for Full {
            fn write(&mut self, b: &[u8]) -> io::Result<usize> {
                if self.0 < b.len() {
                    return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
                }
                self.0 -= b.len();
                Ok(b.len())
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        for (codec, threaded) in [(Codec::None, false), (Codec::Zstd(1), true)] {
            let mut w =
                McapOut::with_thread(Full(1000), "ros2", "t", codec, 256, threaded).unwrap();
            let s = w.add_schema("a/msg/A", "ros2msg", b"").unwrap();
            let c = w.add_channel(s, "/a", "cdr", &meta()).unwrap();
            // Bytes that do not compress away, so the disk fills either way.
            let data: Vec<u8> = (0..64u32).map(|i| (i * 151 % 251) as u8).collect();
            let e = (0..1000)
                .find_map(|i| w.write_message(c, i, 0, 0, &data).err())
                .unwrap();
            assert!(e.to_string().contains("disk full"), "{codec:?}: {e}");
            let e = w.finish().unwrap_err();
            assert!(e.to_string().contains("earlier write"), "{codec:?}: {e}");
        }
    }
}
