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

/// The header stamps (s) of a bag's `/imu/data_raw` messages, in file order.
pub fn imu_raw_stamps(bag: &std::path::Path) -> Vec<f64> {
    trifuse::bag::reader::BagReader::open(bag)
        .expect("open the bag")
        .messages(false)
        .expect("read the bag")
        .iter()
        .filter(|m| m.topic == "/imu/data_raw")
        .map(|m| {
            trifuse::iface::cdr::from_cdr::<trifuse::iface::msgs::Imu>(&m.data)
                .expect("an Imu")
                .header
                .stamp
                .as_secs_f64()
        })
        .collect()
}
