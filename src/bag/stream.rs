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
            checked: Vec::new(),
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

/// The messages of a bag, one at a time ([`BagIndex::stream`]); after an error, nothing.
pub struct BagStream {
    files: Vec<PathBuf>,
    next: usize,
    current: Option<(PathBuf, mcap::io::MessageReader<BufReader<File>>)>,
    /// Channel ids of the current file whose encodings were checked.
    checked: Vec<bool>,
    done: bool,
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
        let options = mcap::sans_io::LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(RECORD_LIMIT);
        let reader = mcap::io::MessageReader::new_with_options(
            BufReader::with_capacity(1 << 16, f),
            options,
        );
        self.current = Some((file, reader));
        self.checked.clear();
        Ok(true)
    }
}

impl Iterator for BagStream {
    type Item = Result<StreamedMessage, BagReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let Some((file, reader)) = self.current.as_mut() else {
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
            match reader.next() {
                None => self.current = None,
                Some(Err(source)) => {
                    self.done = true;
                    return Some(Err(BagReadError::Corrupt {
                        file: file.clone(),
                        source,
                    }));
                }
                Some(Ok(m)) => {
                    // The summary checked every channel's encodings; a channel that
                    // only the data section declares is checked here, once.
                    let id = usize::from(m.channel.id);
                    if !self.checked.get(id).copied().unwrap_or(false) {
                        if let Err(e) = ros2_channel(file, &m.channel) {
                            self.done = true;
                            return Some(Err(e));
                        }
                        if self.checked.len() <= id {
                            self.checked.resize(id + 1, false);
                        }
                        self.checked[id] = true;
                    }
                    return Some(Ok(StreamedMessage {
                        channel: m.channel,
                        log_time_ns: m.log_time,
                        publish_time_ns: m.publish_time,
                        data: m.data.into_owned(),
                    }));
                }
            }
        }
        None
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
