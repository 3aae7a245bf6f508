//! A byte source of the run loop: where the board's bytes come from.
//!
//! A new source is a new file implementing [`Source`]; the loop (`run_loop.rs`) does not
//! change for it. The sources today: `sources/serial.rs` (a serial port, with reconnect
//! and backoff), `sources/pty.rs` (the virtual board writing into a pseudo-terminal, read
//! as a port), `sources/bag.rs` (a bag's recorded chunks with their receive stamps).

use crate::core::link::LinkReport;
use crate::core::wire::DecoderStats;
use crate::edge::serial::SerialError;
use crate::iface::msgs::Time;
use nalgebra::UnitQuaternion;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SourceError {
    #[error(transparent)]
    Serial(#[from] SerialError),
    #[error("creating a pseudo-terminal: {0}")]
    Pty(#[source] serialport::Error),
    #[error("creating a pseudo-terminal: it has no name")]
    PtyName,
    /// A bag being replayed turned out damaged while it streamed.
    #[error(transparent)]
    Bag(#[from] crate::bag::reader::BagReadError),
}

/// What one read of a source gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// New bytes are in the buffer. `stamp`: their recorded receive time (a bag), or
    /// `None` for a live source: the loop stamps them with its clock.
    Bytes { stamp: Option<Time> },
    /// The byte stream broke (a reconnect): the decoder drops its partial frame, and the
    /// bag gets an empty chunk at `stamp`, so replay drops it at the same place.
    Break { stamp: Time },
    /// Nothing to read just now.
    Idle,
    /// The source has nothing more to give.
    End,
}

pub trait Source {
    /// The hardware id: the port's name (messages' `hardware_id`, the bag's chunks).
    fn name(&self) -> &str;

    /// The line's baud rate (receive-time correction, the bag's metadata).
    fn baud(&self) -> u32;

    /// Reads what is there into `buf` (cleared first). Link events (lost, reconnected)
    /// go into `notices`; the loop logs them.
    fn next(&mut self, buf: &mut Vec<u8>, notices: &mut Vec<String>) -> Result<Event, SourceError>;

    /// Sends bytes to the device (a v2 command). `Ok(false)`: this source has no device to
    /// talk to (a bag) or the port is closed just now; the command's retry covers it.
    fn send(&mut self, _bytes: &[u8]) -> Result<bool, SourceError> {
        Ok(false)
    }

    /// The source knows the true orientation of its samples (simulated, or recorded).
    fn has_truth(&self) -> bool {
        false
    }

    /// The true orientation of the sample with frame counter `seq`, the `index`-th
    /// sample of the run.
    fn truth(&mut self, _seq: u64, _index: u64) -> Option<UnitQuaternion<f64>> {
        None
    }

    /// Opens the device (a managed node's configure); the message says what was done.
    fn open(&mut self) -> Result<String, SourceError> {
        Ok(format!("{} opened", self.name()))
    }

    /// Closes the device (a managed node's cleanup, and the end of a run).
    fn close(&mut self) -> String {
        format!("{} closed", self.name())
    }

    /// The link's report, asked once a second of host time (live sources only).
    fn link_report(&mut self, _now_s: f64, _decoder: &DecoderStats) -> Option<LinkReport> {
        None
    }

    /// Reconnects so far.
    fn reconnects(&self) -> u64 {
        0
    }
}
