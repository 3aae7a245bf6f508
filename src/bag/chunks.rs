//! The recorded serial reads of a bag: the bytes a run's source gave, with the receive
//! stamps its pipeline was given (replay, `calibrate`, `info`).

use super::reader::{BagReadError, BagReader, StoredMessage};
use crate::iface::cdr::from_cdr;
use crate::iface::msgs::{SerialChunk, Time};
use crate::iface::schema::RosType;

/// One recorded serial read.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// Receive time, exactly as the live pipeline saw it.
    pub stamp: Time,
    pub data: Vec<u8>,
    /// Bag topic it came from.
    pub topic: String,
    /// Serial port it was read from.
    pub port: String,
}

pub(crate) fn bad(file: &std::path::Path, topic: &str, e: impl std::fmt::Display) -> BagReadError {
    BagReadError::BadMessage {
        file: file.into(),
        topic: topic.into(),
        reason: e.to_string(),
    }
}

/// Whether a serial-chunk topic holds what the host sent (v2 commands), not the board's
/// bytes: the catalogue's `trifuse/serial_tx` under any namespace.
pub fn is_sent_topic(topic: &str) -> bool {
    use crate::iface::catalogue::{topic as entry, TopicId};
    topic.ends_with(entry(TopicId::SerialTx).name)
}

/// The serial chunks of a bag, in order; a bag without any is an error naming the type.
pub fn serial_chunks(r: &BagReader, msgs: &[StoredMessage]) -> Result<Vec<Chunk>, BagReadError> {
    let chunks: Vec<_> = msgs
        .iter()
        .filter(|m| SerialChunk::is(&m.type_name) && !is_sent_topic(&m.topic))
        .map(|m| {
            let c: SerialChunk = from_cdr(&m.data).map_err(|e| bad(r.path(), &m.topic, e))?;
            Ok(Chunk {
                stamp: c.header.stamp,
                data: c.data,
                topic: m.topic.clone(),
                port: c.header.frame_id,
            })
        })
        .collect::<Result<_, BagReadError>>()?;
    if chunks.is_empty() {
        return Err(BagReadError::MissingTopic {
            file: r.path().into(),
            type_name: SerialChunk::type_name(),
        });
    }
    Ok(chunks)
}
