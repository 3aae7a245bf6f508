//! The one run loop: a byte [`Source`] -> the pipeline -> [`Sink`]s, with service
//! [`Endpoint`]s acting on it. `run`, `demo` and `replay` are configurations of it
//! (`live.rs`, `replay.rs`); each part is a file implementing a trait, so a new source,
//! sink or endpoint (a second transport) needs no change here.
//!
//! One turn: the endpoints serve their requests; once a second of host time (while
//! active) the source's link report goes to the sinks; the source is read; new bytes go
//! to the sinks raw, then through the pipeline, and each output, converted to messages
//! once, to every sink. While inactive (a managed node) the bytes are read and dropped.
//!
//! A failing sink, wherever it fails (a sample, the raw bytes, a status, a stream
//! break, the end): it is removed from the run, closed (`Sink::fail`), and the failure
//! logged. Under [`OnSinkFailure::Drop`] (live runs: the robot needs the topics, not the
//! bag) it is reported on `/diagnostics` each second and in the report, and the run goes
//! on; under [`OnSinkFailure::Stop`] (replay) the run ends with the first error (every
//! other one is logged). No sink error is dropped.

use super::endpoint::{Control, Endpoint, Switches};
pub use super::report::RunReport;
use super::sink::{RecordedCdr, Sample, Sink, SinkError};
use super::source::{Event, Source, SourceError};
use super::stamp_clock::{host_now_s, StampClock};
use crate::core::device::Device;
use crate::core::link::LinkState;
use crate::core::pipeline::Pipeline;
use crate::edge::logging::{console, Level};
use crate::edge::signals;
use crate::iface::convert::{diagnostic_array, messages_into, MessageConfig, Messages};
use crate::iface::msgs::{DiagnosticArray, Time};
use crate::params::Params;
use std::time::{Duration, Instant};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Sink(#[from] SinkError),
}

/// What a failing sink does to the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnSinkFailure {
    /// The sink is closed and reported, the run goes on (live).
    Drop,
    /// The run ends with the error (replay).
    Stop,
}

/// Name of the link status in `/diagnostics`.
pub const LINK_STATUS_NAME: &str = "trifuse: link";
/// Name of the board's status (identity, configuration, commands) in `/diagnostics`.
pub const DEVICE_STATUS_NAME: &str = "trifuse: device";

/// The start-up standstill hint (README "Failure behaviour"): imu/data waits for the
/// offset rather than publishing an orientation that drifts by an unknown offset.
const MOVING_HINT: &str = "the board moves: imu/data starts once it stands still for gyro_offset_window_s (measuring the gyro offset); hold it still, or set gyro_offset_rad_s (e.g. from `trifuse calibrate gyro`) to start at once";

pub struct Options {
    pub on_sink_failure: OnSinkFailure,
    /// Say once when the board moves during the start-up standstill (live runs).
    pub standstill_hint: bool,
    /// Start inactive (a managed node, until its endpoint activates it).
    pub start_inactive: bool,
}

pub struct RunLoop<'a> {
    pub pipeline: Pipeline,
    /// The parameters (endpoints may change the run-time settable ones).
    pub params: Params,
    pub source: &'a mut dyn Source,
    pub sinks: Vec<Box<dyn Sink + 'a>>,
    pub endpoints: Vec<Box<dyn Endpoint + 'a>>,
    pub clock: Box<dyn StampClock + 'a>,
    pub options: Options,
    /// The board's command side: live runs talk to a v2 board; replay has none (the
    /// recorded replies still take effect in the pipeline).
    pub device: Option<Device>,
}

/// A sink the run goes on without, and the status it is reported under.
struct Failed {
    line: String,
    status_name: &'static str,
}

/// The sinks of a run, and those it went on without.
struct Sinks<'a> {
    list: Vec<Box<dyn Sink + 'a>>,
    on_failure: OnSinkFailure,
    failed: Vec<Failed>,
}

impl Sinks<'_> {
    /// Runs `f` on every sink; failures as `on_failure` says.
    fn each(
        &mut self,
        mut f: impl FnMut(&mut dyn Sink) -> Result<(), SinkError>,
    ) -> Result<(), RunError> {
        let errors: Vec<(usize, SinkError)> = self
            .list
            .iter_mut()
            .enumerate()
            .filter_map(|(i, s)| f(s.as_mut()).err().map(|e| (i, e)))
            .collect();
        self.failures(errors)
    }

    /// Removes every failed sink, closes it and logs why; under `Stop` the first error
    /// (by sink order) ends the run, the others are logged.
    fn failures(&mut self, errors: Vec<(usize, SinkError)>) -> Result<(), RunError> {
        let mut first = None;
        // Highest index first, so the indices of the others stay valid while removing.
        for (i, e) in errors.into_iter().rev() {
            let mut sink = self.list.remove(i);
            let (line, status_name) = sink.fail(&e);
            console(Level::Error, &line);
            self.log(true, &line);
            self.failed.push(Failed { line, status_name });
            first = Some(e);
        }
        match first {
            Some(e) if self.on_failure == OnSinkFailure::Stop => Err(e.into()),
            _ => Ok(()),
        }
    }

    fn log(&mut self, warn: bool, line: &str) {
        for s in &mut self.list {
            s.log(warn, line);
        }
    }
}

/// The loop's working state between turns.
struct Turn<'a> {
    msg_cfg: MessageConfig,
    switches: Switches,
    sinks: Sinks<'a>,
    next_report: Instant,
    last_link_state: LinkState,
    waiting_logged: bool,
    moving_logged: bool,
    samples: u64,
    /// Board restarts the pipeline had counted when the device last looked.
    restarts_seen: u64,
    /// Each sample's recorded messages in CDR, for the sinks that want bytes.
    cdr: RecordedCdr,
    /// Each sample's messages, rewritten in place (`messages_into`).
    msgs: Messages,
}

/// How often the endpoints' requests (services, parameters, lifecycle) are served: a
/// request waits at most this long (a service call over DDS takes milliseconds anyway).
const SERVE_PERIOD: Duration = Duration::from_millis(5);

impl<'a> RunLoop<'a> {
    pub fn run(mut self) -> Result<RunReport, RunError> {
        let start = Instant::now();
        let mut t = Turn {
            msg_cfg: self.message_config(),
            switches: Switches {
                active: !self.options.start_inactive,
                ..Switches::default()
            },
            sinks: Sinks {
                list: std::mem::take(&mut self.sinks),
                on_failure: self.options.on_sink_failure,
                failed: Vec::new(),
            },
            next_report: Instant::now() + Duration::from_secs(1),
            last_link_state: LinkState::Ok,
            waiting_logged: false,
            moving_logged: false,
            samples: 0,
            cdr: RecordedCdr::default(),
            msgs: Messages::default(),
            restarts_seen: 0,
        };
        let mut buf = Vec::with_capacity(4096);
        let mut notices = Vec::new();
        let mut result = Ok(());
        let mut next_serve = Instant::now();
        while !signals::stop_requested() {
            // Requests are looked at every SERVE_PERIOD, not every turn: each look polls
            // every server's reader (a system call each), eight per frame at 819.2
            // frames/s when done per turn (issue 26, docs/profile.md).
            let now = Instant::now();
            if now >= next_serve {
                next_serve = now + SERVE_PERIOD;
                if let Err(e) = self.serve(&mut t) {
                    result = Err(e);
                    break;
                }
            }
            if t.switches.shutdown {
                break;
            }
            if t.switches.active && Instant::now() >= t.next_report {
                t.next_report += Duration::from_secs(1);
                if let Err(e) = self.second(&mut t) {
                    result = Err(e);
                    break;
                }
            }
            if t.switches.active {
                if let Err(e) = self.send_commands(&mut t) {
                    result = Err(e);
                    break;
                }
            }
            let event = self.source.next(&mut buf, &mut notices);
            for line in notices.drain(..) {
                notice(&mut t, &line);
            }
            match event {
                Ok(Event::Bytes { stamp }) if t.switches.active => {
                    if let Err(e) = self.bytes(&mut t, &buf, stamp) {
                        result = Err(e);
                        break;
                    }
                }
                Ok(Event::Break { stamp }) => {
                    if let Some(d) = self.device.as_mut() {
                        d.reconnected();
                    }
                    let port = self.source.name();
                    let r = t.sinks.each(|s| s.stream_break(port, stamp));
                    self.pipeline.reset_stream();
                    if let Err(e) = r {
                        result = Err(e);
                        break;
                    }
                }
                // Inactive: the port is read so it does not fill, and the bytes dropped.
                Ok(Event::Bytes { .. }) | Ok(Event::Idle) => {}
                Ok(Event::End) => break,
                Err(e) => {
                    result = Err(RunError::Source(e));
                    break;
                }
            }
        }
        let process_s = start.elapsed().as_secs_f64();
        self.finish(t, result, process_s)
    }

    fn message_config(&self) -> MessageConfig {
        MessageConfig {
            hardware_id: self.source.name().to_string(),
            ..self.params.settings().output.message_config()
        }
    }

    /// The endpoints' requests, and what they switched.
    fn serve(&mut self, t: &mut Turn<'a>) -> Result<(), RunError> {
        if self.endpoints.is_empty() {
            return Ok(());
        }
        let mut ctl = Control {
            pipeline: &mut self.pipeline,
            params: &mut self.params,
            source: &mut *self.source,
            switches: &mut t.switches,
            device: self.device.as_mut(),
        };
        for e in &mut self.endpoints {
            e.serve(&mut ctl);
        }
        let done = ctl
            .device
            .as_deref_mut()
            .map(Device::take_done)
            .unwrap_or_default();
        if !done.is_empty() {
            for e in &mut self.endpoints {
                e.device_done(&mut ctl, &done);
            }
        }
        if let Some(r) = self.pipeline.take_gyro_calibration() {
            for e in &mut self.endpoints {
                e.gyro_calibration_done(&r);
            }
        }
        if std::mem::take(&mut t.switches.params_changed) {
            t.msg_cfg = self.message_config();
            let takes = self
                .device
                .as_ref()
                .is_some_and(|d| d.state() != crate::core::device::DeviceState::V1);
            if !takes {
                // No v2 board: the range is the host's scale (v1), applied at once.
                let range = self.params.settings().pipeline.board.gyro_range;
                self.pipeline.set_gyro_range(range);
            }
        }
        if std::mem::take(&mut t.switches.stream_break) {
            // The activation's mark in the bag (host time, as a reconnect's).
            let stamp = Time::from_secs_f64(host_now_s());
            let port = self.source.name();
            t.sinks.each(|s| s.stream_break(port, stamp))?;
        }
        Ok(())
    }

    /// The board's replies and the frames' protocol version to the device model, then the
    /// command it wants sent (a new one, or a retry), to the port and to the sinks (the
    /// bag records what was sent).
    fn send_commands(&mut self, t: &mut Turn<'a>) -> Result<(), RunError> {
        let replies = self.pipeline.take_replies();
        let Some(d) = self.device.as_mut() else {
            return Ok(());
        };
        let restarts = self.pipeline.stats().restarts;
        if restarts != t.restarts_seen {
            // The board restarted (its counter did): ask and set it again.
            t.restarts_seen = restarts;
            d.reconnected();
        }
        if let Some(v) = self.pipeline.protocol_version() {
            let before = d.state();
            d.frame_version(v);
            if d.state() != before && d.state() == crate::core::device::DeviceState::V1 {
                let line = d.summary();
                notice(t, &line);
                let values = d.report().2;
                t.sinks.each(|s| s.device(&values))?;
            }
        }
        let before = d.state();
        for r in &replies {
            d.on_reply(r);
        }
        if d.state() != before {
            let line = d.summary();
            notice(t, &line);
            let values = d.report().2;
            t.sinks.each(|s| s.device(&values))?;
        }
        let now = host_now_s();
        let Some(bytes) = d.poll(now) else {
            return Ok(());
        };
        if self.source.send(&bytes)? {
            let stamp = self.clock.now().unwrap_or_else(|| Time::from_secs_f64(now));
            let port = self.source.name();
            t.sinks.each(|s| s.sent(port, &bytes, stamp))?;
        }
        Ok(())
    }

    /// Once a second: the endpoints' warnings, the link's report, failed sinks' status.
    fn second(&mut self, t: &mut Turn<'a>) -> Result<(), RunError> {
        let lines: Vec<String> = self.endpoints.iter_mut().flat_map(|e| e.tick()).collect();
        for line in lines {
            notice(t, &line);
        }
        let host_s = host_now_s();
        let Some(r) = self
            .source
            .link_report(host_s, &self.pipeline.stats().decoder)
        else {
            return Ok(());
        };
        if r.state != t.last_link_state && r.state != LinkState::Ok {
            notice(t, &r.message);
        }
        t.last_link_state = r.state;
        let stamp = self.clock.status_stamp(host_s);
        let port = self.source.name();
        let level = match r.state {
            LinkState::Ok => 0,
            LinkState::NoData => 1,
            LinkState::NoValidFrames | LinkState::Disconnected => 2,
        };
        let link = diagnostic_array(stamp, level, LINK_STATUS_NAME, &r.message, port, &r.values);
        let device = self.device.as_ref().map(|d| {
            let (level, msg, values) = d.report();
            diagnostic_array(stamp, level, DEVICE_STATUS_NAME, &msg, port, &values)
        });
        let failed: Vec<DiagnosticArray> = t
            .sinks
            .failed
            .iter()
            .map(|f| diagnostic_array(stamp, 2, f.status_name, &f.line, port, &[]))
            .collect();
        t.sinks.each(|s| {
            s.status(&link, host_s, true)?;
            if let Some(d) = &device {
                s.status(d, host_s, true)?;
            }
            for d in &failed {
                s.status(d, host_s, false)?;
            }
            Ok(())
        })
    }

    /// New bytes: stamped, to the sinks raw, through the pipeline, each output to every
    /// sink.
    fn bytes(
        &mut self,
        t: &mut Turn<'a>,
        data: &[u8],
        stamp: Option<Time>,
    ) -> Result<(), RunError> {
        let stamp = match stamp.or_else(|| self.clock.now()) {
            Some(s) => s,
            None => {
                // No time yet (use_sim_time, no /clock): nothing can be stamped, so
                // nothing is used.
                if !t.waiting_logged {
                    console(
                        Level::Info,
                        "use_sim_time: waiting for /clock; data before it is not used",
                    );
                    t.waiting_logged = true;
                }
                return Ok(());
            }
        };
        let port = self.source.name();
        t.sinks.each(|s| s.bytes(port, data, stamp))?;
        let recv = stamp.as_secs_f64();
        let mut errors: Vec<(usize, SinkError)> = Vec::new();
        let (sinks, source, msg_cfg, samples, cdr, msgs) = (
            &mut t.sinks.list,
            &mut *self.source,
            &t.msg_cfg,
            &mut t.samples,
            &t.cdr,
            &mut t.msgs,
        );
        self.pipeline.push_bytes(data, recv, &mut |o| {
            messages_into(o, msg_cfg, msgs);
            let m = &*msgs;
            let truth = source.truth(o.seq, *samples);
            cdr.clear();
            let sample = Sample {
                output: o,
                messages: m,
                receive_s: recv,
                truth: truth.as_ref(),
                cdr,
            };
            for (i, s) in sinks.iter_mut().enumerate() {
                if errors.iter().any(|(j, _)| *j == i) {
                    continue;
                }
                if let Err(e) = s.sample(&sample) {
                    errors.push((i, e));
                }
            }
            *samples += 1;
        });
        t.sinks.failures(errors)?;
        if self.options.standstill_hint
            && !t.moving_logged
            && self.pipeline.stats().offset_windows_moved > 0
        {
            t.moving_logged = true;
            notice(t, MOVING_HINT);
        }
        Ok(())
    }

    /// Closes the source, then finishes every sink whatever happened (a source failure:
    /// the bag without its final counters).
    fn finish(
        self,
        mut t: Turn<'a>,
        mut result: Result<(), RunError>,
        process_s: f64,
    ) -> Result<RunReport, RunError> {
        self.source.close();
        let stats = self.pipeline.stats();
        let complete = !matches!(result, Err(RunError::Source(_)));
        let errors: Vec<(usize, SinkError)> = t
            .sinks
            .list
            .iter_mut()
            .enumerate()
            .filter_map(|(i, s)| s.finish(&stats, complete).err().map(|e| (i, e)))
            .collect();
        // A sink that cannot finish (its bag cannot be closed) fails the run, whatever
        // the policy: the user must know; every such failure is logged.
        let on_failure = std::mem::replace(&mut t.sinks.on_failure, OnSinkFailure::Stop);
        let finished = t.sinks.failures(errors);
        t.sinks.on_failure = on_failure;
        result = result.and(finished);
        result?;
        let mut report = RunReport {
            stats,
            samples: t.samples,
            reconnects: self.source.reconnects(),
            sink_failures: t.sinks.failed.iter().map(|f| f.line.clone()).collect(),
            gyro_offset_rad_s: self.pipeline.gyro_offset(),
            process_s,
            ..RunReport::default()
        };
        for s in &t.sinks.list {
            s.report(&mut report);
        }
        Ok(report)
    }
}

/// A line on the console (INFO) and in every sink's ROS log (WARN).
fn notice(t: &mut Turn<'_>, line: &str) {
    console(Level::Info, line);
    t.sinks.log(true, line);
}
