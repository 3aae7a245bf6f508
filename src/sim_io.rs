//! Virtual-board edge: writes its byte stream to a pseudo-terminal or a file, paced at
//! the sensor's rate (or faster), and hands the ground truth to whoever scores it.

use crate::session::TruthSample;
use crate::signals;
use crate::sim::VirtualBoard;
use crate::wire::{encode_frame, NOMINAL_FRAME_RATE_HZ};
use std::io::Write;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

/// Writes `frames` frames. `speed` 1.0 = real time, 0 = as fast as the sink takes them.
/// Returns the number of frames written.
pub fn stream(
    board: &mut VirtualBoard,
    frames: u64,
    speed: f64,
    out: &mut impl Write,
    truth: Option<&Sender<TruthSample>>,
) -> std::io::Result<u64> {
    let start = Instant::now();
    // Write in batches of about 5 ms so the sleep granularity does not matter.
    let batch = 4u64;
    let mut buf = Vec::with_capacity(batch as usize * crate::wire::WIRE_FRAME_LEN);
    let mut sent = 0;
    while sent < frames && !signals::stop_requested() {
        buf.clear();
        let n = batch.min(frames - sent);
        for _ in 0..n {
            let sf = board.next_frame();
            if let Some(tx) = truth {
                // The scorer may have gone; the stream goes on regardless.
                let _ = tx.send(TruthSample {
                    index: sf.index,
                    q_body_to_world: sf.truth,
                });
            }
            buf.extend_from_slice(&encode_frame(&sf.frame));
        }
        if speed > 0.0 {
            let due = Duration::from_secs_f64(sent as f64 / NOMINAL_FRAME_RATE_HZ / speed);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        out.write_all(&buf)?;
        sent += n;
    }
    out.flush()?;
    Ok(sent)
}
