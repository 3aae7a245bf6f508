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
use super::sources::bag::{BagFeed, BagSource, Classify, Recorded};
use super::stamp_clock::HostClock;
use crate::bag::chunks::{bad, is_sent_topic, Chunk};
use crate::bag::reader::BagReadError;
use crate::bag::recorder::{recorded_names, Recorder};
use crate::bag::stream::{BagIndex, MessageView};
use crate::core::calib::Calibration;
use crate::core::output::PipelineStats;
use crate::iface::catalogue::{Origin, TopicId, TopicNames};
use crate::iface::cdr::{from_cdr, quaternion_stamped_from_cdr, serial_chunk_from_cdr};
use crate::iface::msgs::{DiagnosticArray, SerialChunk};
use crate::iface::schema::RosType;
use crate::params::{ParamError, Params};
use crate::ros::node::{RosConfig, RosError, RosNode};
use nalgebra::{Quaternion, UnitQuaternion};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReplayError {
    #[error(transparent)]
    Read(#[from] BagReadError),
    #[error("{file}: stored parameters: {source}")]
    StoredParams { file: PathBuf, source: ParamError },
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error(transparent)]
    Node(Box<super::live::LiveError>),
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
    /// `--transport`, if given (`middleware::Transport::select`).
    pub transport: Option<super::middleware::Transport>,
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
    /// Wall time of the processing loop (read the bag as it streams, decode, fuse,
    /// encode, compare, record), s; opening the bag's summaries before and finishing the
    /// output after are not included.
    pub process_s: f64,
}

/// A recorded output of the pipeline (a per-sample topic of the catalogue).
fn is_output(names: &TopicNames, topic: &str) -> bool {
    names
        .find(topic)
        .is_some_and(|t| t.recorded && t.origin == Origin::Sample)
}

/// The link reports and the board's status describe the live port and the commands, not
/// the data: replay does not make them.
fn is_link_report(data: &[u8]) -> bool {
    from_cdr::<DiagnosticArray>(data).is_ok_and(|d| {
        d.status.first().is_some_and(|s| {
            s.name == super::run_loop::LINK_STATUS_NAME
                || s.name == super::run_loop::DEVICE_STATUS_NAME
        })
    })
}

/// The parameters to replay with: given, or the bag's, or the defaults.
fn replay_params(
    bag_file: &Path,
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
    p.load_str(yaml, bag_file, "trifuse", "/")
        .map_err(|source| ReplayError::StoredParams {
            file: bag_file.into(),
            source,
        })?;
    Ok((p, ParamsSource::Bag))
}

/// The calibration the session ran with (stored in the bag) applies again, unless other
/// parameters were given; then their `calibration_file` applies (a missing or bad file
/// is an error naming it), so a `calibrate mag` result can be checked on a recorded bag.
fn replay_calibration(
    bag_file: &Path,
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
                bag_file.to_path_buf(),
                Calibration::parse(yaml, bag_file).map_err(ReplayError::Calibration)?,
            )),
            None => None,
        },
        ParamsSource::Defaults => None,
    };
    Ok(cal)
}

/// What each recorded message is to the replay: its input (serial chunks), what it
/// must reproduce (the per-sample outputs, not the link reports), its ground truth.
fn classifier(file: PathBuf, names: TopicNames) -> Classify {
    #[derive(Clone, Copy, PartialEq)]
    enum Kind {
        Serial,
        Truth,
        Output,
        /// `/diagnostics`, recorded as an output: one unless a link report.
        Diagnostics,
        Other,
    }
    // Each channel's kind, found once: the reader shares one `Arc` per channel of a
    // file among its messages (a bag has a handful of channels; kept, so no address
    // is reused).
    let mut kinds: Vec<(Arc<mcap::Channel<'static>>, Kind)> = Vec::new();
    Box::new(move |m: &MessageView<'_>| {
        let known = kinds.iter().find(|(c, _)| Arc::ptr_eq(c, m.channel));
        let kind = match known {
            Some((_, k)) => *k,
            None => {
                let topic = m.topic();
                let k = if SerialChunk::is(m.type_name()) && !is_sent_topic(topic) {
                    Kind::Serial
                } else if topic == names.of(TopicId::Truth) {
                    Kind::Truth
                } else if topic == names.of(TopicId::Diagnostics) && is_output(&names, topic) {
                    Kind::Diagnostics
                } else if is_output(&names, topic) {
                    Kind::Output
                } else {
                    Kind::Other
                };
                kinds.push((Arc::clone(m.channel), k));
                k
            }
        };
        Ok(match kind {
            Kind::Serial => {
                let c = serial_chunk_from_cdr(m.data).map_err(|e| bad(&file, m.topic(), e))?;
                Recorded::Chunk(Chunk {
                    stamp: c.header.stamp,
                    data: c.data,
                    topic: m.topic().to_string(),
                    port: c.header.frame_id,
                })
            }
            Kind::Truth => {
                let (_, q) =
                    quaternion_stamped_from_cdr(m.data).map_err(|e| bad(&file, m.topic(), e))?;
                Recorded::Truth(UnitQuaternion::new_normalize(Quaternion::new(
                    q.w, q.x, q.y, q.z,
                )))
            }
            Kind::Output => Recorded::Output,
            Kind::Diagnostics if !is_link_report(m.data) => Recorded::Output,
            Kind::Diagnostics | Kind::Other => Recorded::Other,
        })
    })
}

pub fn replay(bag: &Path, opts: ReplayOptions) -> Result<ReplayReport, ReplayError> {
    // Streamed: the summaries now, the messages while the pipeline runs.
    let index = BagIndex::open(bag)?;
    let bag_file = index.path().to_path_buf();
    let meta = index.metadata();
    let channels = index.channels();
    let (params, params_source) = replay_params(&bag_file, &meta, opts.params)?;
    let serial_topic = channels
        .iter()
        .find(|(t, c)| SerialChunk::is(&c.type_name) && !is_sent_topic(t))
        .map(|(t, _)| t.clone())
        .ok_or_else(|| BagReadError::MissingTopic {
            file: bag_file.clone(),
            type_name: SerialChunk::type_name(),
        })?;
    let names = recorded_names(&meta, &serial_topic);
    let has_truth = channels.contains_key(names.of(TopicId::Truth));
    // The live session corrected receive times by the line time at its baud rate.
    let baud = meta
        .get(Recorder::SESSION_RECORD)
        .and_then(|m| m.get("baud"))
        .and_then(|b| b.parse::<u32>().ok())
        .unwrap_or(crate::core::wire::BAUD_RATE);
    let node: Option<Box<dyn Sink>> = match opts.publish.clone() {
        None => None,
        Some(mut r) => {
            use super::middleware::Transport;
            r.apply_params(&params);
            let t = Transport::select(
                opts.transport,
                &params.settings().ros.transport,
                std::env::var("RMW_IMPLEMENTATION").ok().as_deref(),
            );
            Some(match t {
                Transport::Dds => Box::new(RosSink::new(Rc::new(RosNode::new(&r)?))),
                Transport::Zenoh => Box::new(RosSink::new(
                    super::live::zenoh_node(&r).map_err(|e| ReplayError::Node(Box::new(e)))?,
                )),
            })
        }
    };
    let calibration = replay_calibration(&bag_file, &meta, &params, params_source)?;
    let outputs = setup::output_sinks(
        &opts.outputs,
        RecordingOf {
            params: &params,
            names: names.clone(),
            source: &format!("replay of {}", bag.display()),
            baud,
            with_truth: has_truth,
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
    let feed = Rc::new(RefCell::new(BagFeed::new(
        index.stream(),
        classifier(bag_file.clone(), names.clone()),
    )));
    let recorded_stats = meta.get(Recorder::STATS_RECORD).cloned();
    let mut sinks: Vec<Box<dyn Sink>> = vec![
        Box::new(GoldenComparator::new(Rc::clone(&feed))),
        Box::new(TruthScorer::default()),
    ];
    sinks.extend(node);
    sinks.extend(outputs);
    // The source is named by its port before its first read (a bag without a serial
    // read is refused as serial_chunks refuses it).
    let port = feed
        .borrow_mut()
        .first_port()?
        .ok_or_else(|| BagReadError::MissingTopic {
            file: bag_file.clone(),
            type_name: SerialChunk::type_name(),
        })?;
    let mut source = BagSource::new(feed, has_truth, port, baud, opts.rate);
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
        // Replay sends nothing: the recorded replies act in the pipeline as they did.
        device: None,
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
