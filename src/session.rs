//! A live session: serial port -> pipeline -> ROS topics and/or bag. Used by `run` and
//! `demo` alike (replay feeds the same pipeline from a bag instead of a port).

use crate::bag::BagError;
use crate::metrics::{errors, Rmse};
use crate::params::Params;
use crate::pipeline::{Pipeline, PipelineStats};
use crate::recorder::Recorder;
use crate::ros::convert::{messages, MessageConfig};
use crate::ros::msgs::{Header, QuaternionStamped, Time};
use crate::ros::node::{RosConfig, RosError, RosNode};
use crate::serial::{SerialError, SerialPort};
use crate::signals;
use nalgebra::UnitQuaternion;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SessionError {
    #[error(transparent)]
    Serial(#[from] SerialError),
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error("recording: {0}")]
    Bag(#[from] BagError),
}

/// True orientation of one simulated frame.
#[derive(Debug, Clone, Copy)]
pub struct TruthSample {
    pub index: u64,
    pub q_body_to_world: UnitQuaternion<f64>,
}

pub struct SessionConfig {
    pub port: String,
    pub baud: u32,
    pub params: Params,
    pub ros: Option<RosConfig>,
    pub record: Option<PathBuf>,
    /// Ground truth from a simulated source, by frame index.
    pub truth: Option<Receiver<TruthSample>>,
    /// Set by a simulated source when it has sent everything; the session then ends
    /// once the port has been quiet for `quiet`.
    pub source_done: Option<Arc<AtomicBool>>,
    pub quiet: Duration,
}

#[derive(Debug, Clone, Copy, Default)]
pub struct Summary {
    pub stats: PipelineStats,
    pub samples: u64,
    pub publish_failures: u64,
    /// (total, heading, inclination) RMSE in degrees against ground truth.
    pub rmse_deg: Option<(f64, f64, f64)>,
    pub scored: u64,
}

fn now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

pub fn run(mut cfg: SessionConfig) -> Result<Summary, SessionError> {
    let mut port = SerialPort::open(&cfg.port, cfg.baud)?;
    let mut pipeline = Pipeline::new(cfg.params.pipeline_config());
    let msg_cfg = MessageConfig {
        hardware_id: cfg.port.clone(),
        ..MessageConfig::from_params(&cfg.params)
    };
    let namespace = cfg
        .ros
        .as_ref()
        .map_or("/".to_string(), |r| r.namespace.clone());
    let node = cfg.ros.as_ref().map(RosNode::new).transpose()?;
    let mut rec = cfg
        .record
        .as_ref()
        .map(|p| Recorder::create(p, &namespace, cfg.truth.is_some(), &cfg.params, &cfg.port))
        .transpose()?;
    let mut truth_q: VecDeque<TruthSample> = VecDeque::new();
    let mut rmse = Rmse::default();
    let mut summary = Summary::default();
    let mut buf = vec![0u8; 4096];
    let mut last_data = Instant::now();
    let mut result = Ok(());

    while !signals::stop_requested() {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) => {
                result = Err(e.into());
                break;
            }
        };
        if n == 0 {
            let done = cfg
                .source_done
                .as_ref()
                .is_some_and(|d| d.load(Ordering::SeqCst));
            if done && last_data.elapsed() >= cfg.quiet {
                break;
            }
            continue;
        }
        last_data = Instant::now();
        // The pipeline sees exactly what the bag stores, so replay reproduces it.
        let recv_stamp = Time::from_secs_f64(now_s());
        let recv = recv_stamp.as_secs_f64();
        let chunk = &buf[..n];
        if let Some(r) = rec.as_mut() {
            if let Err(e) = r.serial_chunk(&cfg.port, chunk, recv_stamp) {
                result = Err(e.into());
                break;
            }
        }
        let mut err = None;
        pipeline.push_bytes(chunk, recv, &mut |o| {
            summary.samples += 1;
            let m = messages(o, &msg_cfg);
            if let Some(node) = &node {
                summary.publish_failures += node.publish(&m) as u64;
            }
            if let Some(r) = rec.as_mut() {
                if let Err(e) = r.messages(&m, recv) {
                    err.get_or_insert(e);
                }
            }
            if let Some(rx) = &cfg.truth {
                truth_q.extend(rx.try_iter());
                while truth_q.front().is_some_and(|t| t.index < o.seq) {
                    truth_q.pop_front();
                }
                if let Some(t) = truth_q.front().filter(|t| t.index == o.seq) {
                    if let Some(q) = o.orientation {
                        rmse.push(errors(&q, &t.q_body_to_world));
                    }
                    if let Some(r) = rec.as_mut() {
                        let msg = QuaternionStamped {
                            header: Header {
                                stamp: Time::from_secs_f64(o.time.stamp_s),
                                frame_id: "world".into(),
                            },
                            quaternion: t.q_body_to_world.into(),
                        };
                        if let Err(e) = r.truth(&msg, recv) {
                            err.get_or_insert(e);
                        }
                    }
                }
            }
        });
        if let Some(e) = err {
            result = Err(e.into());
            break;
        }
    }
    // Finish the bag whatever happened: recorded data is never left without a summary.
    if let Some(r) = rec.as_mut() {
        let fin = if result.is_ok() {
            r.finish(&pipeline.stats())
        } else {
            r.abandon()
        };
        if result.is_ok() {
            result = fin.map_err(SessionError::from);
        }
    }
    cfg.truth.take();
    result?;
    summary.stats = pipeline.stats();
    summary.rmse_deg = rmse.degrees();
    summary.scored = rmse.count();
    Ok(summary)
}
