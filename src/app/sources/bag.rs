//! A bag's recorded serial chunks as the run loop's source (replay): each chunk with the
//! receive stamp the live pipeline was given, so the outputs are reproduced exactly;
//! paced at a playback rate, or as fast as possible.
//!
//! The bag streams through a [`BagFeed`]: one pass, one message at a time, so a day of
//! recording replays in the memory of a chunk. The feed reads one serial chunk ahead:
//! what a live run recorded after a chunk (its samples' outputs, their ground truth) is
//! queued before the pipeline processes that chunk, for the golden comparator and the
//! truth scorer, which share the feed.

use crate::app::source::{Event, Source, SourceError};
use crate::bag::chunks::Chunk;
use crate::bag::reader::BagReadError;
use crate::bag::stream::{BagStream, MessageView};
use crate::edge::signals;
use nalgebra::UnitQuaternion;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// What a recorded message is to the replay.
pub enum Recorded {
    /// A serial read: the source's input.
    Chunk(Chunk),
    /// A pipeline output the replay must reproduce (golden comparison).
    Output,
    /// A sample's ground truth.
    Truth(UnitQuaternion<f64>),
    /// Anything else (link reports, calibration, ...).
    Other,
}

/// Sorts each message into [`Recorded`]; a message that does not decode is an error.
pub type Classify = Box<dyn FnMut(&MessageView<'_>) -> Result<Recorded, BagReadError>>;

/// The bag as the replay consumes it (see the module header).
pub struct BagFeed {
    stream: BagStream,
    classify: Classify,
    /// The next serial chunk, read ahead; `None` once the bag has no more.
    ahead: Option<Chunk>,
    started: bool,
    /// Recorded outputs not yet compared, and how many were queued in all; compared
    /// ones come back to `spare` (no allocation per message).
    outputs: VecDeque<Vec<u8>>,
    outputs_total: u64,
    spare: Vec<Vec<u8>>,
    /// Ground truth from sample index `truth_base` on.
    truth: VecDeque<UnitQuaternion<f64>>,
    truth_base: u64,
}

impl BagFeed {
    pub fn new(stream: BagStream, classify: Classify) -> Self {
        BagFeed {
            stream,
            classify,
            ahead: None,
            started: false,
            outputs: VecDeque::new(),
            outputs_total: 0,
            spare: Vec::new(),
            truth: VecDeque::new(),
            truth_base: 0,
        }
    }

    /// Reads up to the next serial chunk, queueing what comes before it.
    fn read_to_chunk(&mut self) -> Result<Option<Chunk>, BagReadError> {
        while let Some(m) = self.stream.next_message() {
            let m = m?;
            match (self.classify)(&m)? {
                Recorded::Chunk(c) => return Ok(Some(c)),
                Recorded::Output => {
                    let mut v = self.spare.pop().unwrap_or_default();
                    v.clear();
                    v.extend_from_slice(m.data);
                    self.outputs.push_back(v);
                    self.outputs_total += 1;
                }
                Recorded::Truth(q) => self.truth.push_back(q),
                Recorded::Other => {}
            }
        }
        Ok(None)
    }

    /// Reads the first serial chunk ahead (once).
    fn start(&mut self) -> Result<(), BagReadError> {
        if !self.started {
            self.started = true;
            self.ahead = self.read_to_chunk()?;
        }
        Ok(())
    }

    /// The serial port the first chunk names, if the bag has a chunk.
    pub fn first_port(&mut self) -> Result<Option<String>, BagReadError> {
        self.start()?;
        Ok(self.ahead.as_ref().map(|c| c.port.clone()))
    }

    /// The next serial chunk (everything recorded up to the one after it queued).
    pub fn next_chunk(&mut self) -> Result<Option<Chunk>, BagReadError> {
        self.start()?;
        let Some(c) = self.ahead.take() else {
            return Ok(None);
        };
        self.ahead = self.read_to_chunk()?;
        Ok(Some(c))
    }

    /// The next recorded output, in the recorder's order.
    pub fn next_output(&mut self) -> Option<Vec<u8>> {
        self.outputs.pop_front()
    }

    /// Gives back a buffer [`Self::next_output`] gave, for a later output.
    pub fn recycle(&mut self, v: Vec<u8>) {
        // A sample has a handful of outputs; more spares than that are never used.
        if self.spare.len() < 64 {
            self.spare.push(v);
        }
    }

    /// Recorded outputs met so far (all of them once the source has ended).
    pub fn outputs_total(&self) -> u64 {
        self.outputs_total
    }

    /// Ground truth of sample `index` (asked in increasing order), if recorded.
    pub fn truth(&mut self, index: u64) -> Option<UnitQuaternion<f64>> {
        while self.truth_base < index && self.truth.pop_front().is_some() {
            self.truth_base += 1;
        }
        (self.truth_base == index).then(|| self.truth.front().copied())?
    }
}

pub struct BagSource {
    feed: Rc<RefCell<BagFeed>>,
    /// The bag holds ground truth.
    has_truth: bool,
    baud: u32,
    /// Playback rate (1 = original timing); `None` = as fast as possible.
    rate: Option<f64>,
    /// Port of the chunk given last (it names the bytes).
    port: String,
    /// Stamp of the first chunk and when it was given (pacing).
    start: Option<(f64, Instant)>,
}

/// Pacing sleeps in slices of this, so SIGINT/SIGTERM end a replay within it at any rate.
const SLEEP_SLICE: Duration = Duration::from_millis(50);

impl BagSource {
    /// `port`: the serial port the bag names (before the first chunk is read).
    pub fn new(
        feed: Rc<RefCell<BagFeed>>,
        has_truth: bool,
        port: String,
        baud: u32,
        rate: Option<f64>,
    ) -> Self {
        BagSource {
            feed,
            has_truth,
            baud,
            rate: rate.filter(|r| *r > 0.0),
            port,
            start: None,
        }
    }

    /// Sleeps until the chunk is due at the playback rate; false if a signal came.
    fn wait_until_due(&mut self, stamp_s: f64, rate: f64) -> bool {
        let (t0, start) = *self.start.get_or_insert_with(|| (stamp_s, Instant::now()));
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
        &self.port
    }

    fn baud(&self) -> u32 {
        self.baud
    }

    fn next(&mut self, buf: &mut Vec<u8>, _: &mut Vec<String>) -> Result<Event, SourceError> {
        let next = self.feed.borrow_mut().next_chunk()?;
        let Some(c) = next else {
            return Ok(Event::End);
        };
        let stamp = c.stamp;
        if let Some(rate) = self.rate {
            if !self.wait_until_due(stamp.as_secs_f64(), rate) {
                return Ok(Event::End);
            }
        }
        self.port = c.port;
        buf.clear();
        // An empty chunk marks a reconnect of the live run (`sources/serial.rs`).
        if c.data.is_empty() {
            return Ok(Event::Break { stamp });
        }
        buf.extend_from_slice(&c.data);
        Ok(Event::Bytes { stamp: Some(stamp) })
    }

    fn has_truth(&self) -> bool {
        self.has_truth
    }

    fn truth(&mut self, _seq: u64, index: u64) -> Option<UnitQuaternion<f64>> {
        self.feed.borrow_mut().truth(index)
    }
}
