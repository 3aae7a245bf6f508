//! The ground-truth scorer as a run-loop sink: the orientation error (BROAD metric,
//! `core::metrics`) of every sample whose truth the source knows.

use crate::app::report::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};
use crate::core::metrics::{errors, Rmse};

/// The scorer's part of the report.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthScore {
    /// (total, heading, inclination) RMSE in degrees; `None` before any scored sample.
    pub rmse_deg: Option<(f64, f64, f64)>,
    pub scored: u64,
}

#[derive(Default)]
pub struct TruthScorer {
    rmse: Rmse,
}

impl Sink for TruthScorer {
    fn name(&self) -> &'static str {
        "truth scorer"
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        if let (Some(q), Some(t)) = (s.output.orientation, s.truth) {
            self.rmse.push(errors(&q, t));
        }
        Ok(())
    }

    fn report(&self, r: &mut RunReport) {
        r.put(TruthScore {
            rmse_deg: self.rmse.degrees(),
            scored: self.rmse.count(),
        });
    }
}
