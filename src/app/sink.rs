//! A sink of the run loop: where the pipeline's outputs go.
//!
//! A new sink is a new file implementing [`Sink`] plus the line that chooses it
//! (`setup::output_sinks` for the outputs a user asks for); the loop (`run_loop.rs`)
//! and the report do not change for it. The sinks today: `sinks/ros.rs` (the DDS
//! publisher), `sinks/recorder.rs` (the bag), `sinks/csv.rs` (a CSV file for plotting),
//! `sinks/truth.rs` (the ground-truth scorer), `sinks/golden.rs` (the comparison with a
//! recording's outputs).

use super::report::RunReport;
use crate::core::output::{Output, PipelineStats};
use crate::iface::catalogue::Topic;
use crate::iface::cdr::CdrEncode;
use crate::iface::convert::Messages;
use crate::iface::msgs::{DiagnosticArray, Time};
use nalgebra::UnitQuaternion;
use thiserror::Error;

/// A sink's failure: which sink, and why (its own error, boxed: the loop does not know
/// the sinks' error types).
#[derive(Debug, Error)]
#[error("{sink}: {source}")]
pub struct SinkError {
    pub sink: &'static str,
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync + 'static>,
}

impl SinkError {
    pub fn new(sink: &'static str, e: impl std::error::Error + Send + Sync + 'static) -> Self {
        SinkError {
            sink,
            source: Box::new(e),
        }
    }
}

/// One sample as every sink sees it.
pub struct Sample<'a> {
    pub output: &'a Output,
    pub messages: &'a Messages,
    /// The receive time the pipeline was given, s.
    pub receive_s: f64,
    /// The true orientation, when the source knows it.
    pub truth: Option<&'a UnitQuaternion<f64>>,
    /// The recorded messages' CDR, encoded on first use ([`Sample::recorded_cdr`]).
    pub cdr: &'a RecordedCdr,
}

/// A sample's recorded messages in CDR, encoded once for every sink that wants the
/// bytes: the golden comparator and the recorder each encoded them (a replay with
/// `--record` did it twice; issue 26.3). The run loop keeps one and clears it per
/// sample, so its buffers are reused.
#[derive(Default)]
pub struct RecordedCdr {
    inner: std::cell::RefCell<CdrScratch>,
}

#[derive(Default)]
struct CdrScratch {
    filled: bool,
    bytes: Vec<u8>,
    /// Each message: its topic, where its bytes end, its header stamp (ns).
    entries: Vec<(&'static Topic, usize, u64)>,
}

impl RecordedCdr {
    /// Forgets the last sample's bytes (keeps the buffers).
    pub fn clear(&self) {
        self.inner.borrow_mut().filled = false;
    }
}

impl Sample<'_> {
    /// Calls `f` with each recorded message of the sample, in catalogue order: its topic,
    /// its CDR bytes (encapsulation header included) and its header stamp (ns). The
    /// first sink to ask encodes them; `f`'s first error ends the walk.
    pub fn recorded_cdr<E>(
        &self,
        mut f: impl FnMut(&'static Topic, &[u8], u64) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut c = self.cdr.inner.borrow_mut();
        if !c.filled {
            let c = &mut *c;
            c.bytes.clear();
            c.entries.clear();
            for (t, msg) in self.messages.recorded() {
                msg.encode_append(&mut c.bytes);
                c.entries.push((t, c.bytes.len(), msg.stamp_ns()));
            }
            c.filled = true;
        }
        let mut start = 0;
        for &(t, end, stamp) in &c.entries {
            f(t, &c.bytes[start..end], stamp)?;
            start = end;
        }
        Ok(())
    }
}

pub trait Sink {
    /// The sink's name in errors and reports ("recorder", "ros", ...).
    fn name(&self) -> &'static str;

    /// The raw bytes, exactly as the pipeline is given them (`port`: their hardware id).
    fn bytes(&mut self, _port: &str, _data: &[u8], _stamp: Time) -> Result<(), SinkError> {
        Ok(())
    }

    /// The byte stream broke at `stamp` (a reconnect, an activation).
    /// The board's identity and configuration, each time its state changes (the bag keeps
    /// it as metadata).
    fn device(&mut self, _values: &[(String, String)]) -> Result<(), SinkError> {
        Ok(())
    }

    /// Bytes the host sent to the device (a v2 command), at `stamp`.
    fn sent(&mut self, _port: &str, _data: &[u8], _stamp: Time) -> Result<(), SinkError> {
        Ok(())
    }

    fn stream_break(&mut self, port: &str, stamp: Time) -> Result<(), SinkError> {
        self.bytes(port, &[], stamp)
    }

    /// One pipeline output with its messages.
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError>;

    /// A status not tied to a sample (the link's 1 Hz report, a failed sink's status);
    /// `recorded` is false for a status that goes to DDS only.
    fn status(
        &mut self,
        _d: &DiagnosticArray,
        _host_s: f64,
        _recorded: bool,
    ) -> Result<(), SinkError> {
        Ok(())
    }

    /// A log line for the ROS log (`/rosout`); the console has it already.
    fn log(&mut self, _warn: bool, _line: &str) {}

    /// The end of the run: `complete` is false after a source failed (a bag is then
    /// closed without its final counters).
    fn finish(&mut self, _stats: &PipelineStats, _complete: bool) -> Result<(), SinkError> {
        Ok(())
    }

    /// A failure the run goes on without this sink (or stops on): it closes what it can
    /// and says what happened (one line, and the `/diagnostics` status name it is
    /// reported under).
    fn fail(&mut self, e: &SinkError) -> (String, &'static str) {
        (e.to_string(), "trifuse")
    }

    /// Adds what this sink measured to the run's report (`RunReport::put`).
    fn report(&self, _r: &mut RunReport) {}
}
