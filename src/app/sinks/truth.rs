//! The ground-truth scorer as a run-loop sink: the orientation error (BROAD metric,
//! `core::metrics`) of every sample whose truth the source knows.

use crate::app::run_loop::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};
use crate::core::metrics::{errors, Rmse};

#[derive(Default)]
pub struct TruthScorer {
    rmse: Rmse,
}

impl Sink for TruthScorer {
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        if let (Some(q), Some(t)) = (s.output.orientation, s.truth) {
            self.rmse.push(errors(&q, t));
        }
        Ok(())
    }

    fn report(&self, r: &mut RunReport) {
        r.rmse_deg = self.rmse.degrees();
        r.scored = self.rmse.count();
    }
}
