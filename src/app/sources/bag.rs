//! A bag's recorded serial chunks as the run loop's source (replay): each chunk with the
//! receive stamp the live pipeline was given, so the outputs are reproduced exactly;
//! paced at a playback rate, or as fast as possible.

use crate::app::source::{Event, Source, SourceError};
use crate::bag::chunks::Chunk;
use crate::edge::signals;
use nalgebra::UnitQuaternion;
use std::time::{Duration, Instant};

pub struct BagSource {
    chunks: Vec<Chunk>,
    /// Ground truth by sample index, when the bag holds it.
    truth: Vec<UnitQuaternion<f64>>,
    baud: u32,
    /// Playback rate (1 = original timing); `None` = as fast as possible.
    rate: Option<f64>,
    /// The next chunk to give.
    next: usize,
    /// The chunk given last (its port names the bytes).
    current: usize,
    start: Option<Instant>,
}

/// Pacing sleeps in slices of this, so SIGINT/SIGTERM end a replay within it at any rate.
const SLEEP_SLICE: Duration = Duration::from_millis(50);

impl BagSource {
    /// `chunks` must not be empty (`bag::chunks::serial_chunks` refuses a bag without).
    pub fn new(
        chunks: Vec<Chunk>,
        truth: Vec<UnitQuaternion<f64>>,
        baud: u32,
        rate: Option<f64>,
    ) -> Self {
        BagSource {
            chunks,
            truth,
            baud,
            rate: rate.filter(|r| *r > 0.0),
            next: 0,
            current: 0,
            start: None,
        }
    }

    /// Sleeps until the chunk is due at the playback rate; false if a signal came.
    fn wait_until_due(&mut self, stamp_s: f64, rate: f64) -> bool {
        let start = *self.start.get_or_insert_with(Instant::now);
        let t0 = self.chunks[0].stamp.as_secs_f64();
        // Saturating: a tiny rate puts the next chunk centuries away.
        let due =
            Duration::try_from_secs_f64(((stamp_s - t0) / rate).max(0.0)).unwrap_or(Duration::MAX);
        while let Some(wait) = due.checked_sub(start.elapsed()) {
            if signals::stop_requested() || wait.is_zero() {
                break;
            }
            std::thread::sleep(wait.min(SLEEP_SLICE));
        }
        !signals::stop_requested()
    }
}

impl Source for BagSource {
    fn name(&self) -> &str {
        &self.chunks[self.current].port
    }

    fn baud(&self) -> u32 {
        self.baud
    }

    fn next(&mut self, buf: &mut Vec<u8>, _: &mut Vec<String>) -> Result<Event, SourceError> {
        let Some(c) = self.chunks.get(self.next) else {
            return Ok(Event::End);
        };
        let stamp = c.stamp;
        if let Some(rate) = self.rate {
            if !self.wait_until_due(stamp.as_secs_f64(), rate) {
                return Ok(Event::End);
            }
        }
        self.current = self.next;
        self.next += 1;
        let c = &self.chunks[self.current];
        buf.clear();
        // An empty chunk marks a reconnect of the live run (`sources/serial.rs`).
        if c.data.is_empty() {
            return Ok(Event::Break { stamp });
        }
        buf.extend_from_slice(&c.data);
        Ok(Event::Bytes { stamp: Some(stamp) })
    }

    fn has_truth(&self) -> bool {
        !self.truth.is_empty()
    }

    fn truth(&mut self, _seq: u64, index: u64) -> Option<UnitQuaternion<f64>> {
        self.truth.get(index as usize).copied()
    }
}
