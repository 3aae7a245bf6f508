//! What `trifuse info` prints: topics, counts, rates, duration, and the decoder's
//! counters over the recorded serial bytes.

use super::chunks::serial_chunks;
use super::reader::{BagReadError, BagReader};
use super::recorder::Recorder;
use crate::core::wire::{Decoder, DecoderStats, Event, Reply};
use std::path::{Path, PathBuf};

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub name: String,
    pub type_name: String,
    pub count: u64,
    pub rate_hz: f64,
}

#[derive(Debug, Clone)]
pub struct BagInfo {
    /// The bag's files in order (a split bag's `NAME_0.mcap`, `NAME_1.mcap`, ...).
    pub files: Vec<PathBuf>,
    pub start_ns: u64,
    pub duration_s: f64,
    pub topics: Vec<TopicInfo>,
    /// Decoder counters over the recorded serial bytes.
    pub decoder: Option<DecoderStats>,
    pub has_params: bool,
    /// The board as its last reply in the recorded bytes told (a v2 board), and the
    /// protocol of its data frames.
    pub device: Option<Reply>,
    pub protocol: Option<u8>,
    /// The `trifuse_device` metadata record, when the run wrote one.
    pub device_record: Option<std::collections::BTreeMap<String, String>>,
}

pub fn info(bag: &Path) -> Result<BagInfo, BagReadError> {
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let start = msgs.iter().map(|m| m.log_time_ns).min().unwrap_or(0);
    let end = msgs.iter().map(|m| m.log_time_ns).max().unwrap_or(0);
    let duration_s = (end - start) as f64 * 1e-9;
    let mut topics: std::collections::BTreeMap<&str, TopicInfo> = Default::default();
    for m in &msgs {
        topics
            .entry(&m.topic)
            .or_insert_with(|| TopicInfo {
                name: m.topic.clone(),
                type_name: m.type_name.clone(),
                count: 0,
                rate_hz: 0.0,
            })
            .count += 1;
    }
    let (mut device, mut protocol) = (None, None);
    let decoder = serial_chunks(&reader, &msgs).ok().map(|chunks| {
        let mut d = Decoder::new();
        for c in &chunks {
            if c.data.is_empty() {
                d.reset_stream(); // a reconnect of the live run
            }
            for e in d.push(&c.data) {
                match e {
                    Event::Reply(r) => device = Some(*r),
                    Event::Frame(f) => protocol = Some(f.frame.version),
                }
            }
        }
        d.stats()
    });
    let meta = reader.metadata()?;
    let has_params = meta.contains_key(Recorder::SESSION_RECORD);
    let device_record = meta.get(Recorder::DEVICE_RECORD).cloned();
    Ok(BagInfo {
        files: reader.files().map(PathBuf::from).collect(),
        start_ns: start,
        duration_s,
        topics: topics
            .into_values()
            .map(|t| TopicInfo {
                rate_hz: if duration_s > 0.0 {
                    t.count as f64 / duration_s
                } else {
                    0.0
                },
                ..t
            })
            .collect(),
        decoder,
        has_params,
        device,
        protocol,
        device_record,
    })
}
