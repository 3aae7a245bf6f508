//! `trifuse smooth BAG --out BAG2` (edge): the bag with every `imu/data` orientation and
//! covariance replaced by the offline smoother's (`fusion::smoother`), which uses the
//! future too. Every other message and record is copied unchanged.
//!
//! Input: the bag's `imu/data_raw` (rate and force, body frame) and `imu/mag` (field),
//! by their header stamps, from the first `imu/data` on (before it the node was still
//! measuring the gyro offset, so those rates carry it); a field sample goes with the
//! first inertial sample at or after its stamp, with the bag's `mag_latency_s` as its
//! age. Output: an `imu/data` message is rewritten where the recorded one has
//! the same stamp as a smoothed sample (the node publishes none while it calibrates, and
//! smoothing invents none). Only ENU bags (`world_frame: enu`): the filter's world is ENU.
//! The smoother's memory is bounded (`fusion::smoother`); the bag itself is read into
//! memory, as every bag reader here does.

use crate::bag::reader::{BagReadError, BagReader, StoredMessage};
use crate::bag::recorder::recorded_names;
use crate::bag::writer::{BagError, BagWriter};
use crate::core::fusion::smoother::{SmoothInput, Smoothed, Smoother};
use crate::core::fusion::KalmanParams;
use crate::iface::catalogue::{topic, TopicId};
use crate::iface::cdr::from_cdr;
use crate::iface::msgs::{Imu, MagneticField};
use nalgebra::Vector3;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SmoothError {
    #[error(transparent)]
    Read(#[from] BagReadError),
    #[error(transparent)]
    Write(#[from] BagError),
    #[error("{file}: no {what} topic to smooth")]
    MissingTopic { file: PathBuf, what: &'static str },
    #[error("{file}: message {index} on {topic} is not a valid {type_name}: {reason}")]
    BadMessage {
        file: PathBuf,
        topic: String,
        index: usize,
        type_name: String,
        reason: String,
    },
    #[error("{file}: recorded with world_frame: {frame}; smoothing needs an ENU bag")]
    NotEnu { file: PathBuf, frame: String },
    #[error("{file}: the parameters stored in the bag are unreadable: {reason}")]
    StoredParams { file: PathBuf, reason: String },
    #[error("{file}: already exists; choose another --out (nothing was written)")]
    Exists { file: PathBuf },
}

/// What a smoothing run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SmoothReport {
    /// Inertial samples smoothed, and `imu/data` messages rewritten.
    pub samples: usize,
    pub rewritten: usize,
    /// Messages copied unchanged.
    pub copied: usize,
}

fn v3(v: &crate::iface::msgs::Vector3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// Smooths `input` into `output` with the Kalman parameters and the field's latency of
/// `params` (the bag's own parameters where `None`, as replay uses them).
pub fn smooth_bag(
    input: &Path,
    output: &Path,
    params: Option<&crate::params::Params>,
) -> Result<SmoothReport, SmoothError> {
    if output.exists() {
        return Err(SmoothError::Exists {
            file: output.into(),
        });
    }
    let reader = BagReader::open(input)?;
    let meta = reader.metadata()?;
    let stored = stored_params(&meta, input)?;
    let cfg = params.unwrap_or(&stored).pipeline_config();
    let channels = reader.channels(false)?;
    let msgs = reader.messages(false)?;
    let topics = BagTopics::find(&meta, &channels, input)?;
    let mut inputs = Inputs::read(&msgs, &topics, input)?;
    let init = inputs.start_after_standstill();
    let by_stamp = smooth(&inputs, init, cfg.filter.kalman, cfg.mag_latency_s);
    let mut w = BagWriter::create(output)?;
    copy_header(&mut w, &meta, &channels, input)?;
    let mut report = SmoothReport {
        samples: inputs.raw.len(),
        rewritten: 0,
        copied: 0,
    };
    for (i, m) in msgs.iter().enumerate() {
        if rewrite(&mut w, m, &topics, &by_stamp).map_err(|e| e.at(m, i, input))? {
            report.rewritten += 1;
        } else {
            w.write_cdr(&m.topic, &m.data, m.log_time_ns, m.publish_time_ns)?;
            report.copied += 1;
        }
    }
    w.finish()?;
    Ok(report)
}

/// The parameters the bag was recorded with (the defaults when it stores none); only
/// ENU bags: the filter's world is ENU.
fn stored_params(
    meta: &BTreeMap<String, BTreeMap<String, String>>,
    input: &Path,
) -> Result<crate::params::Params, SmoothError> {
    let mut p = crate::params::Params::default();
    if let Some(yaml) = meta
        .get(crate::bag::recorder::Recorder::SESSION_RECORD)
        .and_then(|m| m.get("params_yaml"))
    {
        p.load_str(yaml, input, "trifuse", "/")
            .map_err(|e| SmoothError::StoredParams {
                file: input.into(),
                reason: e.to_string(),
            })?;
    }
    // The recording's frame is the bag's; the filter's parameters may be the caller's.
    if p.settings().output.world_ned {
        return Err(SmoothError::NotEnu {
            file: input.into(),
            frame: "ned".to_string(),
        });
    }
    Ok(p)
}

/// The bag's names of the catalogue topics the smoother reads and rewrites.
struct BagTopics {
    raw: String,
    data: String,
    mag: Option<String>,
}

impl BagTopics {
    /// From the bag's record of its names, or its serial topic's namespace.
    fn find(
        meta: &BTreeMap<String, BTreeMap<String, String>>,
        channels: &BTreeMap<String, crate::bag::reader::ChannelInfo>,
        input: &Path,
    ) -> Result<Self, SmoothError> {
        let serial = topic(TopicId::Serial);
        let serial_topic = channels
            .iter()
            .find(|(t, c)| serial.msg.is(&c.type_name) && !crate::bag::chunks::is_sent_topic(t))
            .map_or("", |(t, _)| t.as_str());
        let names = recorded_names(meta, serial_topic);
        let find = |id: TopicId| {
            let name = names.of(id);
            channels
                .contains_key(name)
                .then(|| name.to_string())
                .ok_or(SmoothError::MissingTopic {
                    file: input.into(),
                    what: topic(id).name,
                })
        };
        Ok(BagTopics {
            raw: find(TopicId::ImuRaw)?,
            data: find(TopicId::Imu)?,
            mag: find(TopicId::Mag).ok(),
        })
    }
}

/// A message that does not decode, before its place in the bag is known.
struct Undecodable(cdr_encoding::Error);

impl Undecodable {
    fn at(self, m: &StoredMessage, index: usize, file: &Path) -> SmoothError {
        SmoothError::BadMessage {
            file: file.into(),
            topic: m.topic.clone(),
            index,
            type_name: m.type_name.clone(),
            reason: self.0.to_string(),
        }
    }
}

/// The smoother's inputs in stamp order (ns): the inertial samples and the field.
struct Inputs {
    raw: Vec<(u64, Imu)>,
    mags: Vec<(u64, Vector3<f64>)>,
    /// The first `imu/data` stamp: the node's start-up standstill ends there.
    first_data: Option<u64>,
}

impl Inputs {
    fn read(msgs: &[StoredMessage], t: &BagTopics, input: &Path) -> Result<Self, SmoothError> {
        let mut raw: Vec<(u64, Imu)> = Vec::new();
        let mut mags: Vec<(u64, Vector3<f64>)> = Vec::new();
        for (i, m) in msgs.iter().enumerate() {
            let bad = |e| Undecodable(e).at(m, i, input);
            if m.topic == t.raw {
                let imu: Imu = from_cdr(&m.data).map_err(bad)?;
                raw.push((imu.header.stamp.as_nanos(), imu));
            } else if Some(&m.topic) == t.mag.as_ref() {
                let f: MagneticField = from_cdr(&m.data).map_err(bad)?;
                mags.push((f.header.stamp.as_nanos(), v3(&f.magnetic_field)));
            }
        }
        raw.sort_by_key(|r| r.0);
        mags.sort_by_key(|m| m.0);
        let first_data = msgs
            .iter()
            .filter(|m| m.topic == t.data)
            .filter_map(|m| from_cdr::<Imu>(&m.data).ok())
            .map(|i| i.header.stamp.as_nanos())
            .min();
        Ok(Inputs {
            raw,
            mags,
            first_data,
        })
    }

    /// Drops the samples before the first `imu/data` (the node was measuring the gyro
    /// offset: those rates still carry it, and a filter that learnt it there would carry
    /// it on as an error) and returns the means over that standstill (force, field),
    /// which the node starts its filter from: so does this.
    fn start_after_standstill(&mut self) -> Option<(Vector3<f64>, Option<Vector3<f64>>)> {
        let first = self.first_data?;
        let still: Vec<Vector3<f64>> = self
            .raw
            .iter()
            .filter(|r| r.0 < first)
            .map(|r| v3(&r.1.linear_acceleration))
            .collect();
        let field: Vec<Vector3<f64>> = self
            .mags
            .iter()
            .filter(|m| m.0 < first)
            .map(|m| m.1)
            .collect();
        let mean = |v: &[Vector3<f64>]| v.iter().sum::<Vector3<f64>>() / v.len() as f64;
        let init =
            (!still.is_empty()).then(|| (mean(&still), (!field.is_empty()).then(|| mean(&field))));
        self.raw.retain(|r| r.0 >= first);
        init
    }
}

/// Runs the smoother; its estimate by inertial stamp (each field sample goes with the
/// first inertial sample at or after it, `mag_age_s` old).
fn smooth(
    inputs: &Inputs,
    init: Option<(Vector3<f64>, Option<Vector3<f64>>)>,
    p: KalmanParams,
    mag_age_s: f64,
) -> HashMap<u64, Smoothed> {
    let mut sm = Smoother::new(p);
    if let Some((acc, mag)) = &init {
        sm.initialise(acc, mag.as_ref());
    }
    let (raw, mags) = (&inputs.raw, &inputs.mags);
    let mut smoothed = Vec::with_capacity(raw.len());
    let mut next_mag = 0;
    for (stamp, imu) in raw {
        let mut mag = None;
        while next_mag < mags.len() && mags[next_mag].0 <= *stamp {
            mag = Some(mags[next_mag].1);
            next_mag += 1;
        }
        smoothed.extend(sm.push(SmoothInput {
            t_s: imu.header.stamp.as_secs_f64(),
            gyr_rad_s: v3(&imu.angular_velocity),
            acc_m_s2: v3(&imu.linear_acceleration),
            mag_t: mag.map(|m| (m, mag_age_s)),
        }));
    }
    smoothed.extend(sm.finish());
    raw.iter()
        .zip(&smoothed)
        .filter_map(|((s, _), o)| o.map(|o| (*s, o)))
        .collect()
}

/// The new bag's metadata (the input's and this run's) and channels (the input's).
fn copy_header(
    w: &mut BagWriter,
    meta: &BTreeMap<String, BTreeMap<String, String>>,
    channels: &BTreeMap<String, crate::bag::reader::ChannelInfo>,
    input: &Path,
) -> Result<(), SmoothError> {
    for (name, entries) in meta {
        w.write_metadata(name, entries.clone())?;
    }
    w.write_metadata(
        "trifuse_smooth",
        BTreeMap::from([
            ("source".to_string(), input.display().to_string()),
            (
                "method".to_string(),
                "two-filter smoother over the Kalman filter (fusion::smoother)".to_string(),
            ),
        ]),
    )?;
    for (topic, c) in channels {
        w.add_topic_raw(topic, &c.type_name, "ros2msg", &c.schema, &c.metadata)?;
    }
    Ok(())
}

/// Writes `m` with the smoothed orientation if it is an `imu/data` message the smoother
/// has an estimate for; false when it is to be copied unchanged.
fn rewrite(
    w: &mut BagWriter,
    m: &StoredMessage,
    t: &BagTopics,
    by_stamp: &HashMap<u64, Smoothed>,
) -> Result<bool, RewriteError> {
    if m.topic != t.data || !topic(TopicId::Imu).msg.is(&m.type_name) {
        return Ok(false);
    }
    let mut imu: Imu = from_cdr(&m.data).map_err(|e| RewriteError::Decode(Undecodable(e)))?;
    let Some(s) = by_stamp.get(&imu.header.stamp.as_nanos()) else {
        return Ok(false);
    };
    imu.orientation = s.orientation.into();
    imu.orientation_covariance = std::array::from_fn(|k| s.covariance_world[(k / 3, k % 3)]);
    w.write(&m.topic, &imu, m.log_time_ns, m.publish_time_ns)
        .map_err(RewriteError::Write)?;
    Ok(true)
}

/// Why a message could not be rewritten.
enum RewriteError {
    Decode(Undecodable),
    Write(BagError),
}

impl RewriteError {
    fn at(self, m: &StoredMessage, index: usize, file: &Path) -> SmoothError {
        match self {
            RewriteError::Decode(u) => u.at(m, index, file),
            RewriteError::Write(e) => SmoothError::Write(e),
        }
    }
}
