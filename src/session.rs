//! A live session: serial port -> pipeline -> ROS topics and/or bag. Used by `run` and
//! `demo` alike (replay feeds the same pipeline from a bag instead of a port).
//!
//! Reconnect rule: when the port cannot be opened or a read fails (unplugged), the
//! session closes it, reports the link as disconnected, and retries with exponential
//! backoff (0.1 s doubling to `reconnect_max_backoff_s`) while `reconnect` is true. The
//! pipeline keeps its state: the gyro offset stays, the decoder drops the partial frame,
//! and the data gap (> 0.1 s) restarts the filter from the absolute sensors.

use crate::bag::BagError;
use crate::lifecycle::{Lifecycle, State as LcState, Work};
use crate::link::{LinkMonitor, LinkReport, LinkState};
use crate::metrics::{errors, Rmse};
use crate::params::Params;
use crate::pipeline::{Pipeline, PipelineConfig, PipelineStats};
use crate::recorder::Recorder;
use crate::ros::convert::{messages, MessageConfig, Messages};
use crate::ros::msgs::{DiagnosticArray, Header, QuaternionStamped, Time};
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
    #[error(transparent)]
    Calibration(crate::calib::CalibrationError),
    #[error("use_sim_time needs /clock from DDS: it cannot be used with --no-publish")]
    SimTimeWithoutRos,
    #[error("lifecycle: true needs the lifecycle_msgs services on DDS: it cannot be used with --no-publish")]
    LifecycleWithoutRos,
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
    /// The node's names (namespace, remaps); also used for the bag's topic names.
    pub ros: Option<RosConfig>,
    /// Open a DDS participant and publish (false: record only).
    pub publish: bool,
    pub record: Option<PathBuf>,
    /// Ground truth from a simulated source, by frame index.
    pub truth: Option<Receiver<TruthSample>>,
    /// Set by a simulated source when it has sent everything; the session then ends
    /// once the port has been quiet for `quiet`.
    pub source_done: Option<Arc<AtomicBool>>,
    pub quiet: Duration,
    /// A loaded calibration file (path, contents), applied over the parameters.
    pub calibration: Option<(PathBuf, crate::calib::Calibration)>,
}

#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub stats: PipelineStats,
    pub samples: u64,
    pub publish_failures: u64,
    /// (total, heading, inclination) RMSE in degrees against ground truth.
    pub rmse_deg: Option<(f64, f64, f64)>,
    pub scored: u64,
    pub reconnects: u64,
    /// The recording stopped on a write error (a full disk); publishing went on.
    pub record_error: Option<String>,
}

fn now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Name of the link status in `/diagnostics`.
pub const LINK_STATUS_NAME: &str = "trifuse: link";
/// Name of the recording's status in `/diagnostics` (sent only once it failed).
pub const RECORD_STATUS_NAME: &str = "trifuse: recording";

/// A failed recording (a write error: a full disk, a file-size limit): the robot needs the
/// topics, not the bag, so the session goes on publishing. The bag is closed as far as it
/// can be (every complete chunk is on disk; `trifuse bag recover` mends a torn end), the
/// error is logged (stderr and `/rosout`, ERROR level on `/diagnostics` each second).
fn recording_failed(
    rec: &mut Option<Recorder>,
    e: &dyn std::fmt::Display,
    node: &Option<RosNode>,
    failed: &mut Option<String>,
) {
    let Some(mut r) = rec.take() else {
        return;
    };
    let path = r.path().display().to_string();
    let closed = match r.abandon() {
        Ok(()) => "closed".to_string(),
        Err(c) => {
            format!("not closed cleanly ({c}); `trifuse bag recover` saves its complete chunks")
        }
    };
    let line = format!("recording to {path} failed: {e}; the bag is {closed}; publishing goes on");
    crate::logging::console(crate::logging::Level::Error, &line);
    if let Some(n) = node {
        n.log(true, &line);
    }
    *failed = Some(line);
}

fn link_message(r: &LinkReport, port: &str, stamp: Time) -> DiagnosticArray {
    let level = match r.state {
        LinkState::Ok => 0,
        LinkState::NoData => 1,
        LinkState::NoValidFrames | LinkState::Disconnected => 2,
    };
    crate::ros::convert::diagnostic_array(
        stamp,
        level,
        LINK_STATUS_NAME,
        &r.message,
        port,
        &r.values,
    )
}

/// An info line on the console (the `--log-level` and `--disable-stdout-logs` of
/// `--ros-args` apply: `logging`).
fn log(msg: &str) {
    crate::logging::console(crate::logging::Level::Info, msg);
}

pub fn run(mut cfg: SessionConfig) -> Result<Summary, SessionError> {
    let settings = cfg.params.settings();
    let reconnect = settings.link.reconnect;
    let use_sim_time = settings.ros.use_sim_time;
    if use_sim_time {
        match cfg.ros.as_mut() {
            Some(r) if cfg.publish => r.use_sim_time = true,
            _ => return Err(SessionError::SimTimeWithoutRos),
        }
    }
    if let Some(r) = cfg.ros.as_mut() {
        r.apply_params(&cfg.params);
    }
    // Managed node: nothing is opened, published or recorded until ~/change_state says
    // so (README "Managed node").
    let mut lifecycle = settings.ros.lifecycle.then(Lifecycle::default);
    if lifecycle.is_some() && (!cfg.publish || cfg.ros.is_none()) {
        return Err(SessionError::LifecycleWithoutRos);
    }
    let mut active = lifecycle.is_none();
    let mut calibrate_calls: Vec<crate::ros::node::ServiceCall> = Vec::new();
    let mut sim_now: Option<Time> = None;
    let mut waiting_logged = false;
    let max_backoff = Duration::from_secs_f64(settings.link.reconnect_max_backoff_s);
    let mut port = match SerialPort::open(&cfg.port, cfg.baud) {
        _ if lifecycle.is_some() => None,
        Ok(p) => Some(p),
        Err(e) if reconnect => {
            log(&format!("{e}; retrying (reconnect: true)"));
            None
        }
        Err(e) => return Err(e.into()),
    };
    let mut pcfg = PipelineConfig {
        line_byte_time_s: 10.0 / f64::from(cfg.baud.max(1)),
        ..cfg.params.pipeline_config()
    };
    if let Some((file, cal)) = &cfg.calibration {
        pcfg.apply_calibration(cal, file)
            .map_err(SessionError::Calibration)?;
    }
    let mut pipeline = Pipeline::new(pcfg);
    let mut msg_cfg = MessageConfig {
        hardware_id: cfg.port.clone(),
        ..MessageConfig::from_params(&cfg.params)
    };
    let namespace = cfg
        .ros
        .as_ref()
        .map_or("/".to_string(), |r| r.namespace.clone());
    let node = cfg
        .ros
        .as_ref()
        .filter(|_| cfg.publish)
        .map(RosNode::new)
        .transpose()?;
    let mut rec = cfg
        .record
        .as_ref()
        .map(|p| {
            Recorder::create(
                p,
                crate::recorder::Topics::remapped(
                    &namespace,
                    cfg.ros.as_ref().map_or(&[][..], |r| &r.remaps),
                ),
                cfg.truth.is_some(),
                &cfg.params,
                &cfg.port,
                cfg.baud,
            )
        })
        .transpose()?;
    // The calibration travels in the bag, so that replay applies it again.
    if let (Some(r), Some((_, cal))) = (rec.as_mut(), &cfg.calibration) {
        r.calibration(cal)?;
    }
    let mut truth_q: VecDeque<TruthSample> = VecDeque::new();
    let mut rmse = Rmse::default();
    let mut summary = Summary::default();
    let mut buf = vec![0u8; 4096];
    let mut last_data = Instant::now();
    let mut link = LinkMonitor::new();
    if port.is_none() && lifecycle.is_none() {
        link.disconnected(now_s());
    } else {
        link.connected();
    }
    // A link event goes to the console and to /rosout (WARN), where a robot's log
    // aggregation sees it.
    let link_event = |node: &Option<RosNode>, line: &str| {
        log(line);
        if let Some(n) = node {
            n.log(true, line);
        }
    };
    let mut ever_opened = port.is_some();
    let mut moving_logged = false;
    let mut record_failed: Option<String> = None;
    let mut next_link_report = Instant::now() + Duration::from_secs(1);
    let mut backoff = Duration::from_millis(100);
    let mut next_attempt = Instant::now() + backoff;
    let mut last_link_state = LinkState::Ok;
    let mut result = Ok(());

    while !signals::stop_requested() {
        // Services: ~/reset at once; ~/calibrate_gyro once its standstill window is done.
        // Parameter services: a remote set changes the message parameters (RUNTIME).
        // (Neither is recorded: replay of such a session is not byte-exact.)
        if let Some(node) = &node {
            let changed = node.serve_parameters(&mut cfg.params);
            if !changed.is_empty() {
                msg_cfg = MessageConfig {
                    hardware_id: cfg.port.clone(),
                    ..MessageConfig::from_params(&cfg.params)
                };
                for name in changed {
                    let v = cfg
                        .params
                        .get(&name)
                        .map(|v| v.to_string())
                        .unwrap_or_default();
                    let line = format!("parameter {name} set to {v}");
                    log(&line);
                    node.log(false, &line);
                }
            }
            for call in node.poll_services() {
                match call.service {
                    crate::ros::node::Service::Reset => {
                        pipeline.reset_filter();
                        log("~/reset: filter restarted");
                        node.log(false, "~/reset: filter restarted");
                        node.respond(call, true, "filter restarted".into());
                    }
                    crate::ros::node::Service::CalibrateGyro => {
                        if !pipeline.gyro_calibration_pending() {
                            pipeline.start_gyro_calibration();
                            log(
                                "~/calibrate_gyro: measuring the gyro offset; keep the board still",
                            );
                        }
                        calibrate_calls.push(call);
                    }
                }
            }
            if let Some(r) = pipeline.take_gyro_calibration() {
                let (ok, msg) = match r {
                    Ok(o) => (
                        true,
                        format!("gyro offset [{:.6}, {:.6}, {:.6}] rad/s", o.x, o.y, o.z),
                    ),
                    Err(e) => (false, e),
                };
                log(&format!("~/calibrate_gyro: {msg}"));
                node.log(!ok, &format!("~/calibrate_gyro: {msg}"));
                for call in calibrate_calls.drain(..) {
                    node.respond(call, ok, msg.clone());
                }
            }
        }
        if let (Some(n), Some(lc)) = (node.as_ref(), lifecycle.as_mut()) {
            let mut marker_err = None;
            let mut shutdown = false;
            let changes = n.serve_lifecycle(lc, |work| match work {
                Work::Configure => match SerialPort::open(&cfg.port, cfg.baud) {
                    Ok(p) => {
                        port = Some(p);
                        ever_opened = true;
                        link.connected();
                        Ok(format!("{} opened", cfg.port))
                    }
                    Err(e) => Err(e.to_string()),
                },
                Work::Activate => {
                    // Bytes read while inactive were dropped: the empty serial chunk
                    // marks the gap in the bag as a reconnect does, so replay drops the
                    // partial frame where the live session did.
                    if let Some(r) = rec.as_mut() {
                        let stamp = Time::from_secs_f64(now_s());
                        if let Err(e) = r.serial_chunk(&cfg.port, &[], stamp) {
                            marker_err = Some(e);
                        }
                    }
                    pipeline.reset_stream();
                    active = true;
                    Ok("publishing and recording".into())
                }
                Work::Deactivate => {
                    active = false;
                    Ok("publishing stopped; the port stays open".into())
                }
                Work::Cleanup => {
                    port = None;
                    Ok(format!("{} closed", cfg.port))
                }
                Work::Shutdown => {
                    active = false;
                    shutdown = true;
                    Ok("shutting down".into())
                }
            });
            for c in changes {
                let line = if c.label == "refused" {
                    format!("lifecycle: refused: {}", c.message)
                } else if c.ok {
                    format!(
                        "lifecycle: {}: {} -> {} ({})",
                        c.label,
                        c.from.label(),
                        c.to.label(),
                        c.message
                    )
                } else {
                    format!(
                        "lifecycle: {} failed, back to {}: {}",
                        c.label,
                        c.to.label(),
                        c.message
                    )
                };
                log(&line);
                n.log(!c.ok, &line);
            }
            if let Some(e) = marker_err {
                recording_failed(&mut rec, &e, &node, &mut record_failed);
            }
            if shutdown {
                break;
            }
        }
        // Once a second of host time: the link's own report, and the graph checked for
        // another node of this name (said once per such participant).
        if active && Instant::now() >= next_link_report {
            next_link_report += Duration::from_secs(1);
            for line in node.as_ref().map_or_else(Vec::new, |n| n.duplicate_names()) {
                link_event(&node, &line);
            }
            let t = now_s();
            let r = link.report(t, &pipeline.stats().decoder, cfg.baud, &cfg.port);
            if r.state != last_link_state && r.state != LinkState::Ok {
                log(&r.message);
                if let Some(node) = &node {
                    node.log(true, &r.message);
                }
            }
            last_link_state = r.state;
            let stamp = if use_sim_time {
                sim_now.unwrap_or_default()
            } else {
                Time::from_secs_f64(t)
            };
            let m = Messages {
                imu_raw: Default::default(),
                imu: None,
                mag: None,
                diagnostics: Some(link_message(&r, &cfg.port, stamp)),
                temperature: None,
                tf: None,
            };
            if let Some(node) = &node {
                node.publish_diagnostics(&m);
            }
            if let Some(reason) = &record_failed {
                let d = crate::ros::convert::diagnostic_array(
                    stamp,
                    2,
                    RECORD_STATUS_NAME,
                    reason,
                    &cfg.port,
                    &[],
                );
                if let Some(node) = &node {
                    node.publish_diagnostics(&Messages {
                        diagnostics: Some(d),
                        ..m.clone()
                    });
                }
            }
            if let Some(r) = rec.as_mut() {
                if let Err(e) = r.diagnostics(
                    m.diagnostics
                        .as_ref()
                        .unwrap_or(&DiagnosticArray::default()),
                    t,
                ) {
                    recording_failed(&mut rec, &e, &node, &mut record_failed);
                }
            }
        }
        let configured = lifecycle
            .as_ref()
            .is_none_or(|l| matches!(l.state(), LcState::Inactive | LcState::Active));
        let Some(p) = port.as_mut() else {
            if !configured {
                // Unconfigured: no port until configure.
                std::thread::sleep(Duration::from_millis(10));
            } else if Instant::now() >= next_attempt {
                match SerialPort::open(&cfg.port, cfg.baud) {
                    Ok(p) => {
                        let what = if ever_opened { "reconnected" } else { "opened" };
                        link_event(&node, &format!("{}: {what}", cfg.port));
                        ever_opened = true;
                        link.connected();
                        // An empty serial chunk in the bag marks the reconnect, so replay
                        // drops the partial frame where the live session did.
                        if let Some(r) = rec.as_mut() {
                            let stamp = Time::from_secs_f64(now_s());
                            if let Err(e) = r.serial_chunk(&cfg.port, &[], stamp) {
                                recording_failed(&mut rec, &e, &node, &mut record_failed);
                            }
                        }
                        pipeline.reset_stream();
                        backoff = Duration::from_millis(100);
                        port = Some(p);
                    }
                    Err(_) => {
                        backoff = (backoff * 2).min(max_backoff);
                        next_attempt = Instant::now() + backoff;
                    }
                }
            } else {
                std::thread::sleep(Duration::from_millis(10).min(next_attempt - Instant::now()));
            }
            continue;
        };
        let n = match p.read(&mut buf) {
            Ok(n) => n,
            Err(e) if reconnect => {
                link_event(&node, &format!("link lost: {e}; reconnecting"));
                port = None;
                link.disconnected(now_s());
                next_attempt = Instant::now() + backoff;
                continue;
            }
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
        if !active {
            // Inactive: the port is read so it does not fill, and the bytes dropped.
            continue;
        }
        if let Some(t) = node.as_ref().and_then(|n| n.poll_clock()) {
            sim_now = Some(t);
        }
        // The pipeline sees exactly what the bag stores, so replay reproduces it.
        let recv_stamp = if use_sim_time {
            match sim_now {
                Some(t) => t,
                None => {
                    // No time yet: nothing can be stamped, so nothing is published.
                    if !waiting_logged {
                        log("use_sim_time: waiting for /clock; data before it is not used");
                        waiting_logged = true;
                    }
                    continue;
                }
            }
        } else {
            Time::from_secs_f64(now_s())
        };
        let recv = recv_stamp.as_secs_f64();
        let chunk = &buf[..n];
        if let Some(r) = rec.as_mut() {
            if let Err(e) = r.serial_chunk(&cfg.port, chunk, recv_stamp) {
                recording_failed(&mut rec, &e, &node, &mut record_failed);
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
            recording_failed(&mut rec, &e, &node, &mut record_failed);
        }
        // The board moving during the start-up standstill: say it once, with what to do
        // (decision: imu/data waits for the offset rather than publishing an orientation
        // that drifts by an unknown offset; README "Failure behaviour").
        if !moving_logged && pipeline.stats().offset_windows_moved > 0 {
            moving_logged = true;
            link_event(
                &node,
                "the board moves: imu/data starts once it stands still for gyro_offset_window_s (measuring the gyro offset); hold it still, or set gyro_offset_rad_s (e.g. from `trifuse calibrate gyro`) to start at once",
            );
        }
    }
    // Close the port before finishing the bag; finish the bag whatever happened.
    drop(port);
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
    summary.reconnects = link.reconnects();
    summary.record_error = record_failed;
    Ok(summary)
}
