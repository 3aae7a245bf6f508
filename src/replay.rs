//! Replay: the serial bytes recorded in a bag go through the same pipeline as a live
//! port. With the parameters stored in the bag the outputs are byte-for-byte the
//! recorded ones (golden replay); with other parameters the data is re-fused.

use crate::bag::BagError;
use crate::bag_read::{BagReadError, BagReader, StoredMessage};
use crate::metrics::{errors, Rmse};
use crate::params::{ParamError, Params};
use crate::pipeline::{Pipeline, PipelineStats};
use crate::recorder::Recorder;
use crate::ros::cdr::CdrEncode;
use crate::ros::convert::{messages, MessageConfig};
use crate::ros::msgs::{
    from_cdr, DiagnosticArray, Imu, MagneticField, QuaternionStamped, RosType, SerialChunk,
    Temperature, Time,
};
use crate::ros::node::{RosConfig, RosError, RosNode};
use crate::signals;
use crate::wire::{Decoder, DecoderStats};
use nalgebra::{Quaternion, UnitQuaternion};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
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
    Record(#[from] BagError),
    #[error(transparent)]
    Calibration(crate::calib::CalibrationError),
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
    pub record: Option<PathBuf>,
}

/// Comparison of the replayed outputs with the recorded ones.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Golden {
    pub recorded: u64,
    pub replayed: u64,
    pub identical: u64,
    /// First differing message: (index, topic).
    pub first_difference: Option<(u64, String)>,
}

impl Golden {
    pub fn is_exact(&self) -> bool {
        self.recorded == self.replayed
            && self.identical == self.recorded
            && self.first_difference.is_none()
    }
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
    pub recorded_stats: Option<std::collections::BTreeMap<String, String>>,
    /// Gyro offset the pipeline ended with, rad/s.
    pub gyro_offset_rad_s: Option<nalgebra::Vector3<f64>>,
    /// Wall time of the processing loop (decode, fuse, encode, compare, record), s;
    /// reading the bag before and finishing the output after are not included.
    pub process_s: f64,
}

fn is_output(t: &StoredMessage) -> bool {
    Imu::is(&t.type_name)
        || MagneticField::is(&t.type_name)
        || Temperature::is(&t.type_name)
        || DiagnosticArray::is(&t.type_name)
}

fn bad(file: &Path, topic: &str, e: impl std::fmt::Display) -> BagReadError {
    BagReadError::BadMessage {
        file: file.into(),
        topic: topic.into(),
        reason: e.to_string(),
    }
}

/// One recorded serial read.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// Receive time, exactly as the live pipeline saw it.
    pub stamp: Time,
    pub data: Vec<u8>,
    /// Bag topic it came from.
    pub topic: String,
    /// Serial port it was read from.
    pub port: String,
}

/// The serial chunks of a bag, in order.
pub fn serial_chunks(r: &BagReader, msgs: &[StoredMessage]) -> Result<Vec<Chunk>, BagReadError> {
    let chunks: Vec<_> = msgs
        .iter()
        .filter(|m| SerialChunk::is(&m.type_name))
        .map(|m| {
            let c: SerialChunk = from_cdr(&m.data).map_err(|e| bad(r.path(), &m.topic, e))?;
            Ok(Chunk {
                stamp: c.header.stamp,
                data: c.data,
                topic: m.topic.clone(),
                port: c.header.frame_id,
            })
        })
        .collect::<Result<_, BagReadError>>()?;
    if chunks.is_empty() {
        return Err(BagReadError::MissingTopic {
            file: r.path().into(),
            type_name: SerialChunk::type_name(),
        });
    }
    Ok(chunks)
}

pub fn replay(bag: &Path, opts: ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let meta = reader.metadata()?;
    let (params, params_source) = match opts.params {
        Some(p) => (p, ParamsSource::Given),
        None => match meta
            .get(Recorder::SESSION_RECORD)
            .and_then(|m| m.get("params_yaml"))
        {
            Some(yaml) => {
                let mut p = Params::default();
                p.load_str(yaml, reader.path(), "trifuse", "/")
                    .map_err(|source| ReplayError::StoredParams {
                        file: reader.path().into(),
                        source,
                    })?;
                (p, ParamsSource::Bag)
            }
            None => (Params::default(), ParamsSource::Defaults),
        },
    };
    let chunks = serial_chunks(&reader, &msgs)?;
    let namespace = chunks[0]
        .topic
        .trim_end_matches("/trifuse/serial")
        .to_string();
    let namespace = if namespace.is_empty() {
        "/".to_string()
    } else {
        namespace
    };
    let truth: Vec<UnitQuaternion<f64>> = msgs
        .iter()
        .filter(|m| QuaternionStamped::is(&m.type_name))
        .map(|m| {
            let q: QuaternionStamped =
                from_cdr(&m.data).map_err(|e| bad(reader.path(), &m.topic, e))?;
            let q = q.quaternion;
            Ok(UnitQuaternion::new_normalize(Quaternion::new(
                q.w, q.x, q.y, q.z,
            )))
        })
        .collect::<Result<_, BagReadError>>()?;
    // The link reports describe the live port, not the data: replay does not make them.
    let is_link_report = |m: &StoredMessage| {
        DiagnosticArray::is(&m.type_name)
            && from_cdr::<DiagnosticArray>(&m.data).is_ok_and(|d| {
                d.status
                    .first()
                    .is_some_and(|s| s.name == crate::session::LINK_STATUS_NAME)
            })
    };
    let recorded: Vec<&StoredMessage> = msgs
        .iter()
        .filter(|m| is_output(m) && !is_link_report(m))
        .collect();

    // The live session corrected receive times by the line time at its baud rate.
    let baud = meta
        .get(Recorder::SESSION_RECORD)
        .and_then(|m| m.get("baud"))
        .and_then(|b| b.parse::<u32>().ok())
        .unwrap_or(crate::wire::BAUD_RATE);
    let node = opts
        .publish
        .clone()
        .map(|mut r| {
            r.apply_params(&params);
            RosNode::new(&r)
        })
        .transpose()?;
    let mut rec = match &opts.record {
        Some(p) => Some(Recorder::create(
            p,
            crate::recorder::Topics::new(&namespace),
            !truth.is_empty(),
            &params,
            &format!("replay of {}", bag.display()),
            baud,
        )?),
        None => None,
    };
    let mut pcfg = crate::pipeline::PipelineConfig {
        line_byte_time_s: 10.0 / f64::from(baud.max(1)),
        ..params.pipeline_config()
    };
    // The calibration the session ran with (stored in the bag) applies again, unless
    // other parameters were given; then their `calibration_file` applies (a missing or
    // bad file is an error naming it), so a `calibrate mag` result can be checked on a
    // recorded bag.
    let calibration_file = params.settings().calibration_file;
    if let (ParamsSource::Given, Some(file)) = (params_source, calibration_file) {
        let cal = crate::calib::Calibration::load(&file).map_err(ReplayError::Calibration)?;
        pcfg.apply_calibration(&cal, &file)
            .map_err(ReplayError::Calibration)?;
    }
    if params_source == ParamsSource::Bag {
        if let Some(yaml) = meta
            .get(Recorder::CALIBRATION_RECORD)
            .and_then(|m| m.get("calibration_yaml"))
        {
            let cal = crate::calib::Calibration::parse(yaml, reader.path())
                .map_err(ReplayError::Calibration)?;
            pcfg.apply_calibration(&cal, reader.path())
                .map_err(ReplayError::Calibration)?;
        }
    }
    let mut pipeline = Pipeline::new(pcfg);
    let msg_cfg = MessageConfig {
        hardware_id: chunks[0].port.clone(),
        ..MessageConfig::from_params(&params)
    };
    let mut golden = Golden {
        recorded: recorded.len() as u64,
        ..Golden::default()
    };
    let mut rmse = Rmse::default();
    let mut samples = 0u64;
    let mut rec_err = None;
    let mut cdr_buf = Vec::with_capacity(1024);
    let start = Instant::now();
    let t0 = chunks[0].stamp.as_secs_f64();
    for Chunk {
        stamp, data, port, ..
    } in &chunks
    {
        let recv = &stamp.as_secs_f64();
        if signals::stop_requested() {
            break;
        }
        if let Some(rate) = opts.rate.filter(|r| *r > 0.0) {
            // Saturating (a tiny rate puts the next chunk centuries away), and slept in
            // slices of 50 ms so SIGINT/SIGTERM end the replay within that at any rate.
            let due =
                Duration::try_from_secs_f64(((recv - t0) / rate).max(0.0)).unwrap_or(Duration::MAX);
            while let Some(wait) = due.checked_sub(start.elapsed()) {
                if signals::stop_requested() || wait.is_zero() {
                    break;
                }
                std::thread::sleep(wait.min(Duration::from_millis(50)));
            }
            if signals::stop_requested() {
                break;
            }
        }
        if let Some(r) = rec.as_mut() {
            if let Err(e) = r.serial_chunk(port, data, *stamp) {
                rec_err.get_or_insert(e);
            }
        }
        // An empty chunk marks a reconnect of the live session (`session.rs`).
        if data.is_empty() {
            pipeline.reset_stream();
            continue;
        }
        pipeline.push_bytes(data, *recv, &mut |o| {
            let m = messages(o, &msg_cfg);
            let mut check = |topic_suffix: &str, msg: &dyn CdrEncode| {
                msg.encode_into(&mut cdr_buf);
                let i = golden.replayed as usize;
                golden.replayed += 1;
                match recorded.get(i) {
                    Some(r) if r.data == cdr_buf => golden.identical += 1,
                    _ => {
                        golden
                            .first_difference
                            .get_or_insert((i as u64, topic_suffix.to_string()));
                    }
                }
            };
            // Same order as the recorder writes: data_raw, data, mag.
            check("imu/data_raw", &m.imu_raw);
            if let Some(i) = &m.imu {
                check("imu/data", i);
            }
            if let Some(mg) = &m.mag {
                check("imu/mag", mg);
            }
            if let Some(t) = &m.temperature {
                check("imu/temperature", t);
            }
            if let Some(dg) = &m.diagnostics {
                check("diagnostics", dg);
            }
            if let (Some(q), Some(t)) = (o.orientation, truth.get(samples as usize)) {
                rmse.push(errors(&q, t));
            }
            if let Some(node) = &node {
                node.publish(&m);
            }
            if let Some(r) = rec.as_mut() {
                if let Err(e) = r.messages(&m, *recv) {
                    rec_err.get_or_insert(e);
                }
                if let Some(t) = truth.get(samples as usize) {
                    let msg = QuaternionStamped {
                        header: crate::ros::msgs::Header {
                            stamp: m.imu_raw.header.stamp,
                            frame_id: "world".into(),
                        },
                        quaternion: (*t).into(),
                    };
                    if let Err(e) = r.truth(&msg, *recv) {
                        rec_err.get_or_insert(e);
                    }
                }
            }
            samples += 1;
        });
        if rec_err.is_some() {
            break;
        }
    }
    let process_s = start.elapsed().as_secs_f64();
    if let Some(r) = rec.as_mut() {
        let fin = r.finish(&pipeline.stats());
        if let Some(e) = rec_err.take() {
            return Err(e.into());
        }
        fin?;
    }
    Ok(ReplayReport {
        params_source,
        stats: pipeline.stats(),
        samples,
        golden,
        rmse_deg: rmse.degrees(),
        process_s,
        scored: rmse.count(),
        recorded_stats: meta.get(Recorder::STATS_RECORD).cloned(),
        gyro_offset_rad_s: pipeline.gyro_offset(),
    })
}

/// What `trifuse info` prints.
#[derive(Debug, Clone)]
pub struct BagInfo {
    pub file: PathBuf,
    pub start_ns: u64,
    pub duration_s: f64,
    /// (topic, type, count, rate Hz).
    pub topics: Vec<(String, String, u64, f64)>,
    /// Decoder counters over the recorded serial bytes.
    pub decoder: Option<DecoderStats>,
    pub has_params: bool,
}

pub fn info(bag: &Path) -> Result<BagInfo, BagReadError> {
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let start = msgs.iter().map(|m| m.log_time_ns).min().unwrap_or(0);
    let end = msgs.iter().map(|m| m.log_time_ns).max().unwrap_or(0);
    let duration_s = (end - start) as f64 * 1e-9;
    let mut topics: std::collections::BTreeMap<String, (String, u64)> = Default::default();
    for m in &msgs {
        topics
            .entry(m.topic.clone())
            .or_insert((m.type_name.clone(), 0))
            .1 += 1;
    }
    let decoder = serial_chunks(&reader, &msgs).ok().map(|chunks| {
        let mut d = Decoder::new();
        for c in &chunks {
            if c.data.is_empty() {
                d.reset_stream(); // a reconnect of the live session
            }
            d.push(&c.data).for_each(drop);
        }
        d.stats()
    });
    let has_params = reader.metadata()?.contains_key(Recorder::SESSION_RECORD);
    Ok(BagInfo {
        file: reader.path().into(),
        start_ns: start,
        duration_s,
        topics: topics
            .into_iter()
            .map(|(t, (ty, n))| {
                let rate = if duration_s > 0.0 {
                    n as f64 / duration_s
                } else {
                    0.0
                };
                (t, ty, n, rate)
            })
            .collect(),
        decoder,
        has_params,
    })
}
