//! Replay, the bag configuration of the run loop: the serial bytes recorded in a bag go
//! through the same loop and pipeline as a live port (`sources/bag.rs`). With the
//! parameters stored in the bag the outputs are byte-for-byte the recorded ones (the
//! golden comparator sink); with other parameters the data is re-fused.

use super::run_loop::{OnSinkFailure, Options, RunError, RunLoop};
use super::setup::{self, LoadedCalibration, Outputs, RecordingOf};
use super::sink::{Sink, SinkError};
use super::sinks::golden::{Golden, GoldenComparator};
use super::sinks::ros::RosSink;
use super::sinks::truth::{TruthScore, TruthScorer};
use super::sources::bag::BagSource;
use super::stamp_clock::HostClock;
use crate::bag::chunks::{bad, serial_chunks};
use crate::bag::reader::{BagReadError, BagReader, StoredMessage};
use crate::bag::recorder::{recorded_names, Recorder};
use crate::core::calib::Calibration;
use crate::core::output::PipelineStats;
use crate::iface::catalogue::{Origin, TopicId, TopicNames};
use crate::iface::cdr::from_cdr;
use crate::iface::msgs::{DiagnosticArray, QuaternionStamped};
use crate::params::{ParamError, Params};
use crate::ros::node::{RosConfig, RosError, RosNode};
use nalgebra::{Quaternion, UnitQuaternion};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReplayError {
    #[error(transparent)]
    Read(#[from] BagReadError),
    #[error("{file}: stored parameters: {source}")]
    StoredParams { file: PathBuf, source: ParamError },
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error("recording the replay: {0}")]
    Record(#[from] SinkError),
    #[error(transparent)]
    Calibration(crate::core::calib::CalibrationError),
    #[error(transparent)]
    Source(super::source::SourceError),
}

/// Where the parameters of a replay came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamsSource {
    Bag,
    Given,
    Defaults,
}

pub struct ReplayOptions {
    /// Parameters to re-fuse with; `None` = those stored in the bag.
    pub params: Option<Params>,
    /// Playback rate (1 = original timing); `None` = as fast as possible.
    pub rate: Option<f64>,
    pub publish: Option<RosConfig>,
    /// The files the replay writes (bag, CSV).
    pub outputs: Outputs,
}

#[derive(Debug, Clone)]
pub struct ReplayReport {
    pub params_source: ParamsSource,
    pub stats: PipelineStats,
    pub samples: u64,
    pub golden: Golden,
    /// (total, heading, inclination) RMSE, degrees, when the bag holds ground truth.
    pub rmse_deg: Option<(f64, f64, f64)>,
    pub scored: u64,
    /// Counters the recording session stored at its end, if any.
    pub recorded_stats: Option<BTreeMap<String, String>>,
    /// Gyro offset the pipeline ended with, rad/s.
    pub gyro_offset_rad_s: Option<nalgebra::Vector3<f64>>,
    /// Wall time of the processing loop (decode, fuse, encode, compare, record), s;
    /// reading the bag before and finishing the output after are not included.
    pub process_s: f64,
}

/// A recorded output of the pipeline (a per-sample topic of the catalogue).
fn is_output(names: &TopicNames, m: &StoredMessage) -> bool {
    names
        .find(&m.topic)
        .is_some_and(|t| t.recorded && t.origin == Origin::Sample)
}

/// The link reports describe the live port, not the data: replay does not make them.
fn is_link_report(names: &TopicNames, m: &StoredMessage) -> bool {
    m.topic == names.of(TopicId::Diagnostics)
        && from_cdr::<DiagnosticArray>(&m.data).is_ok_and(|d| {
            d.status
                .first()
                .is_some_and(|s| s.name == super::run_loop::LINK_STATUS_NAME)
        })
}

/// The parameters to replay with: given, or the bag's, or the defaults.
fn replay_params(
    reader: &BagReader,
    meta: &BTreeMap<String, BTreeMap<String, String>>,
    given: Option<Params>,
) -> Result<(Params, ParamsSource), ReplayError> {
    if let Some(p) = given {
        return Ok((p, ParamsSource::Given));
    }
    let Some(yaml) = meta
        .get(Recorder::SESSION_RECORD)
        .and_then(|m| m.get("params_yaml"))
    else {
        return Ok((Params::default(), ParamsSource::Defaults));
    };
    let mut p = Params::default();
    p.load_str(yaml, reader.path(), "trifuse", "/")
        .map_err(|source| ReplayError::StoredParams {
            file: reader.path().into(),
            source,
        })?;
    Ok((p, ParamsSource::Bag))
}

/// The calibration the session ran with (stored in the bag) applies again, unless other
/// parameters were given; then their `calibration_file` applies (a missing or bad file
/// is an error naming it), so a `calibrate mag` result can be checked on a recorded bag.
fn replay_calibration(
    reader: &BagReader,
    meta: &BTreeMap<String, BTreeMap<String, String>>,
    params: &Params,
    source: ParamsSource,
) -> Result<Option<(PathBuf, Calibration)>, ReplayError> {
    let cal = match source {
        ParamsSource::Given => match params.settings().calibration_file {
            Some(file) => {
                let c = crate::edge::files::load_calibration(&file)
                    .map_err(ReplayError::Calibration)?;
                Some((file, c))
            }
            None => None,
        },
        ParamsSource::Bag => match meta
            .get(Recorder::CALIBRATION_RECORD)
            .and_then(|m| m.get("calibration_yaml"))
        {
            Some(yaml) => Some((
                reader.path().to_path_buf(),
                Calibration::parse(yaml, reader.path()).map_err(ReplayError::Calibration)?,
            )),
            None => None,
        },
        ParamsSource::Defaults => None,
    };
    Ok(cal)
}

/// The bag's ground truth, by sample.
fn recorded_truth(
    reader: &BagReader,
    names: &TopicNames,
    msgs: &[StoredMessage],
) -> Result<Vec<UnitQuaternion<f64>>, BagReadError> {
    msgs.iter()
        .filter(|m| m.topic == names.of(TopicId::Truth))
        .map(|m| {
            let q: QuaternionStamped =
                from_cdr(&m.data).map_err(|e| bad(reader.path(), &m.topic, e))?;
            let q = q.quaternion;
            Ok(UnitQuaternion::new_normalize(Quaternion::new(
                q.w, q.x, q.y, q.z,
            )))
        })
        .collect()
}

pub fn replay(bag: &Path, opts: ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let meta = reader.metadata()?;
    let (params, params_source) = replay_params(&reader, &meta, opts.params)?;
    let chunks = serial_chunks(&reader, &msgs)?;
    let names = recorded_names(&meta, &chunks[0].topic);
    let truth = recorded_truth(&reader, &names, &msgs)?;
    // The live session corrected receive times by the line time at its baud rate.
    let baud = meta
        .get(Recorder::SESSION_RECORD)
        .and_then(|m| m.get("baud"))
        .and_then(|b| b.parse::<u32>().ok())
        .unwrap_or(crate::core::wire::BAUD_RATE);
    let node = opts
        .publish
        .clone()
        .map(|mut r| {
            r.apply_params(&params);
            RosNode::new(&r)
        })
        .transpose()?;
    let calibration = replay_calibration(&reader, &meta, &params, params_source)?;
    let outputs = setup::output_sinks(
        &opts.outputs,
        RecordingOf {
            params: &params,
            names: names.clone(),
            source: &format!("replay of {}", bag.display()),
            baud,
            with_truth: !truth.is_empty(),
            // A replay's bag stores its parameters, not the calibration file.
            calibration: None,
        },
    )?;
    let pipeline = setup::pipeline(
        &params,
        baud,
        calibration
            .as_ref()
            .map(|(file, calibration)| LoadedCalibration { file, calibration }),
    )
    .map_err(ReplayError::Calibration)?;
    // Whether a topic is an output, asked once per topic rather than per message.
    let mut output_topics: BTreeMap<&str, bool> = BTreeMap::new();
    let recorded: Vec<&[u8]> = msgs
        .iter()
        .filter(|m| {
            *output_topics
                .entry(&m.topic)
                .or_insert_with(|| is_output(&names, m))
                && !is_link_report(&names, m)
        })
        .map(|m| m.data.as_slice())
        .collect();
    let recorded_stats = meta.get(Recorder::STATS_RECORD).cloned();
    let mut sinks: Vec<Box<dyn Sink>> = vec![
        Box::new(GoldenComparator::new(recorded)),
        Box::new(TruthScorer::default()),
    ];
    if let Some(n) = node {
        sinks.push(Box::new(RosSink::new(Rc::new(n))));
    }
    sinks.extend(outputs);
    let mut source = BagSource::new(chunks, truth, baud, opts.rate);
    let r = RunLoop {
        pipeline,
        params,
        source: &mut source,
        sinks,
        endpoints: Vec::new(),
        clock: Box::new(HostClock),
        options: Options {
            on_sink_failure: OnSinkFailure::Stop,
            standstill_hint: false,
            start_inactive: false,
        },
    }
    .run()
    .map_err(|e| match e {
        RunError::Sink(s) => ReplayError::Record(s),
        RunError::Source(s) => ReplayError::Source(s),
    })?;
    let score = r.part::<TruthScore>().copied().unwrap_or_default();
    Ok(ReplayReport {
        params_source,
        golden: r.part::<Golden>().cloned().unwrap_or_default(),
        rmse_deg: score.rmse_deg,
        scored: score.scored,
        stats: r.stats,
        samples: r.samples,
        recorded_stats,
        gyro_offset_rad_s: r.gyro_offset_rad_s,
        process_s: r.process_s,
    })
}
