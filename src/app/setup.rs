//! The set-up every configuration of the run loop shares, written once: the pipeline
//! from the parameters (line time of the baud rate, calibration applied), and the
//! recorder (topics in the node's names, the calibration in the bag so replay applies it
//! again, ground truth when the source knows it).

use super::sinks::recorder::RecorderSink;
use crate::bag::recorder::{Recorder, Topics};
use crate::bag::writer::BagError;
use crate::core::calib::{Calibration, CalibrationError};
use crate::core::pipeline::{Pipeline, PipelineConfig};
use crate::params::Params;
use std::path::Path;

/// A calibration file's contents and where they came from (for its errors).
pub struct LoadedCalibration<'a> {
    pub file: &'a Path,
    pub calibration: &'a Calibration,
}

/// The pipeline for `params` on a line of `baud`, with the calibration over them.
pub fn pipeline(
    params: &Params,
    baud: u32,
    calibration: Option<LoadedCalibration<'_>>,
) -> Result<Pipeline, CalibrationError> {
    let mut cfg = PipelineConfig {
        line_byte_time_s: 10.0 / f64::from(baud.max(1)),
        ..params.pipeline_config()
    };
    if let Some(c) = calibration {
        cfg.apply_calibration(c.calibration, c.file)?;
    }
    Ok(Pipeline::new(cfg))
}

/// What a recording is of.
pub struct RecordingOf<'a> {
    pub params: &'a Params,
    /// The bag's topic names (the node's, remaps applied).
    pub topics: Topics,
    /// The source, in words (a port, "replay of <bag>").
    pub source: &'a str,
    pub baud: u32,
    pub with_truth: bool,
    pub calibration: Option<&'a Calibration>,
}

/// The recorder sink writing a new bag at `path`.
pub fn recorder(path: &Path, of: RecordingOf<'_>) -> Result<RecorderSink, BagError> {
    let mut rec = Recorder::create(
        path,
        of.topics,
        of.with_truth,
        of.params,
        of.source,
        of.baud,
    )?;
    if let Some(cal) = of.calibration {
        rec.calibration(cal)?;
    }
    Ok(RecorderSink::new(rec))
}
