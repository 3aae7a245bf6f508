//! The bag recorder as a run-loop sink: the raw serial bytes (so replay reproduces the
//! run), every sample's topics, the link's reports, and the ground truth when the source
//! knows it (`bag::recorder` decides the topics and metadata).

use crate::app::sink::{Sample, Sink, SinkError};
use crate::bag::recorder::Recorder;
use crate::core::output::PipelineStats;
use crate::iface::msgs::{DiagnosticArray, Header, QuaternionStamped, Time};

/// Name of the recording's status in `/diagnostics` (sent only once it failed).
pub const RECORD_STATUS_NAME: &str = "trifuse: recording";

pub struct RecorderSink {
    rec: Recorder,
}

const NAME: &str = "recorder";

fn bag_error(e: crate::bag::writer::BagError) -> SinkError {
    SinkError::new(NAME, e)
}

impl RecorderSink {
    pub fn new(rec: Recorder) -> Self {
        RecorderSink { rec }
    }
}

impl Sink for RecorderSink {
    fn name(&self) -> &'static str {
        NAME
    }

    fn bytes(&mut self, port: &str, data: &[u8], stamp: Time) -> Result<(), SinkError> {
        self.rec.serial_chunk(port, data, stamp).map_err(bag_error)
    }

    fn device(&mut self, values: &[(String, String)]) -> Result<(), SinkError> {
        self.rec.device(values).map_err(bag_error)
    }

    fn sent(&mut self, port: &str, data: &[u8], stamp: Time) -> Result<(), SinkError> {
        self.rec.sent_chunk(port, data, stamp).map_err(bag_error)
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        let rec = &mut self.rec;
        s.recorded_cdr(|t, cdr, stamp_ns| rec.message_cdr(t.id, cdr, s.receive_s, stamp_ns))
            .map_err(bag_error)?;
        if let Some(t) = s.truth {
            let msg = QuaternionStamped {
                header: Header {
                    stamp: s.messages.imu_raw.header.stamp,
                    frame_id: "world".into(),
                },
                quaternion: (*t).into(),
            };
            self.rec.truth(&msg, s.receive_s).map_err(bag_error)?;
        }
        Ok(())
    }

    fn status(
        &mut self,
        d: &DiagnosticArray,
        host_s: f64,
        recorded: bool,
    ) -> Result<(), SinkError> {
        if recorded {
            self.rec.diagnostics(d, host_s).map_err(bag_error)?;
        }
        Ok(())
    }

    fn finish(&mut self, stats: &PipelineStats, complete: bool) -> Result<(), SinkError> {
        if complete {
            self.rec.finish(stats)
        } else {
            self.rec.abandon()
        }
        .map_err(bag_error)
    }

    /// A write error (a full disk, a file-size limit): the bag is closed as far as it
    /// can be (every complete chunk is on disk; `trifuse bag recover` mends a torn end).
    fn fail(&mut self, e: &SinkError) -> (String, &'static str) {
        let path = self.rec.path().display().to_string();
        let closed = match self.rec.abandon() {
            Ok(()) => "closed".to_string(),
            Err(c) => {
                format!("not closed cleanly ({c}); `trifuse bag recover` saves its complete chunks")
            }
        };
        // The bag's own error, not the sink's name again.
        let line = format!(
            "recording to {path} failed: {}; the bag is {closed}; publishing goes on",
            e.source
        );
        (line, RECORD_STATUS_NAME)
    }
}
