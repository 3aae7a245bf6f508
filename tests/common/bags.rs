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

/// The commands a bag records as sent to the board (`/trifuse/serial_tx`): (code, arg)
/// in order.
pub fn sent_commands(bag: &std::path::Path) -> Vec<(u8, u16)> {
    use trifuse::core::wire::{cobs_decode, parse_command_payload};
    trifuse::bag::reader::BagReader::open(bag)
        .expect("open the bag")
        .messages(false)
        .expect("read the bag")
        .iter()
        .filter(|m| m.topic == "/trifuse/serial_tx")
        .map(|m| {
            let c: trifuse::iface::msgs::SerialChunk =
                trifuse::iface::cdr::from_cdr(&m.data).expect("a SerialChunk");
            let mut p = [0u8; 16];
            let n = cobs_decode(&c.data[..c.data.len() - 1], &mut p).expect("COBS");
            let c = parse_command_payload(&p[..n]).expect("a command");
            (c.code, c.arg)
        })
        .collect()
}

/// Waits until `file` holds `text` at least `n` times (or `limit` passed); its text.
pub fn wait_for_text(
    file: &std::path::Path,
    text: &str,
    n: usize,
    limit: std::time::Duration,
) -> String {
    let start = std::time::Instant::now();
    loop {
        let s = std::fs::read_to_string(file).unwrap_or_default();
        if s.matches(text).count() >= n || start.elapsed() > limit {
            return s;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}
