//! Reading what a test recorded.

/// Messages on `topic` in a bag (complete, strict read).
pub fn count_messages(bag: &std::path::Path, topic: &str) -> u64 {
    trifuse::bag::reader::BagReader::open(bag)
        .expect("open the bag")
        .messages(false)
        .expect("read the bag")
        .iter()
        .filter(|m| m.topic == topic)
        .count() as u64
}
