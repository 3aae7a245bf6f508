//! The pipeline (pure, shared by the live port, the virtual board and replay):
//! bytes -> frames -> SI samples -> temperature compensation -> gyro offset -> filter.

use crate::core::board::{BoardModel, ImuSample, MagSample};
use crate::core::calib::{GyroOffsetEstimator, MagCalibration, OffsetResult, TempCoefficients};
use crate::core::clock::{ClockMapper, TimestampSource};
use crate::core::wire::{
    sens_avg_range_dps, Decoder, Event, Frame, Order, Reply, ReplyResult, StatusFlags,
    NOMINAL_FRAME_RATE_HZ,
};
use nalgebra::Vector3;

/// How the gyro offset is obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GyroOffsetMode {
    /// Average over a standstill window at start-up.
    Standstill {
        /// Averaging time, s.
        window_s: f64,
        /// Largest rate rms about the mean that still counts as standstill, rad/s.
        max_rms_rad_s: f64,
    },
    /// A stored offset, rad/s, body frame.
    Stored(Vector3<f64>),
}

/// Default standstill averaging time for the start-up gyro offset, s (parameter
/// `gyro_offset_window_s`, 0.1..3600): long enough to average the ADIS16350's
/// 0.6 deg/s rms noise to 0.01 deg/s, short enough not to keep a robot waiting; the
/// seed's Allan minimum (300 s) is the limit for a stored offset (`trifuse calibrate`).
pub const STANDSTILL_WINDOW_S: f64 = 2.0;
/// Default largest gyro rms about the mean that still counts as standstill, deg/s
/// (parameter `gyro_offset_max_rms_dps`, 0.01..100): five times the ADIS16350's noise.
pub const STANDSTILL_MAX_RMS_DPS: f64 = 3.0;

/// Default age of a magnetometer sample when its frame arrives, s (parameter
/// `mag_latency_s`, 0..0.5): the firmware's mid-cycle, `MAG_LATENCY_FRAMES` frames.
pub const MAG_LATENCY_S: f64 = crate::core::board::hmc1043::MAG_LATENCY_FRAMES as f64
    / crate::core::wire::NOMINAL_FRAME_RATE_HZ;

/// Everything the pipeline needs; built from the parameter file by `params`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineConfig {
    pub board: BoardModel,
    pub temp: TempCoefficients,
    pub mag_cal: MagCalibration,
    pub gyro_offset: GyroOffsetMode,
    /// Which filter runs and its parameters.
    pub filter: FilterConfig,
    pub timestamp_source: TimestampSource,
    /// Time one byte takes on the line, s (10 bits at the baud rate).
    pub line_byte_time_s: f64,
    /// Age of a magnetometer sample when its frame arrives, s (the acquisition latency).
    pub mag_latency_s: f64,
    /// Frames per second the board sends (SMPL_PRD): sizes the standstill windows.
    pub frame_rate_hz: f64,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            board: BoardModel::default(),
            temp: TempCoefficients {
                gyr_rad_s_per_c: crate::core::board::adis16350::default_gyr_temp_coeff(),
                acc_m_s2_per_c: crate::core::board::adis16350::default_acc_temp_coeff(),
            },
            mag_cal: MagCalibration::default(),
            gyro_offset: GyroOffsetMode::Standstill {
                window_s: STANDSTILL_WINDOW_S,
                max_rms_rad_s: STANDSTILL_MAX_RMS_DPS.to_radians(),
            },
            filter: FilterConfig::default(),
            timestamp_source: TimestampSource::Device,
            line_byte_time_s: 10.0 / f64::from(crate::core::wire::BAUD_RATE),
            mag_latency_s: MAG_LATENCY_S,
            frame_rate_hz: NOMINAL_FRAME_RATE_HZ,
        }
    }
}

impl PipelineConfig {
    /// Overrides the parts a calibration file sets (`trifuse calibrate`), each checked.
    pub fn apply_calibration(
        &mut self,
        cal: &crate::core::calib::Calibration,
        file: &std::path::Path,
    ) -> Result<(), crate::core::calib::CalibrationError> {
        let v = cal.checked(file)?;
        if let Some(o) = v.gyro_offset_rad_s {
            self.gyro_offset = GyroOffsetMode::Stored(o);
        }
        if let Some(c) = v.gyro_temp_coeff_rad_s_per_c {
            self.temp.gyr_rad_s_per_c = c;
        }
        if let Some(c) = v.accel_temp_coeff_m_s2_per_c {
            self.temp.acc_m_s2_per_c = c;
        }
        if let Some(h) = v.mag_hard_iron_t {
            self.mag_cal.hard_iron_t = h;
        }
        if let Some(m) = v.mag_soft_iron {
            self.mag_cal.soft_iron = m;
        }
        Ok(())
    }
}

pub use crate::core::fusion::{FilterConfig, FilterKind};

pub use crate::core::output::{Output, Phase, PipelineStats};

/// How long a requested gyro offset measurement may wait for standstill beyond its
/// window, s of sample time.
pub const RECAL_TIMEOUT_S: f64 = 10.0;

/// Why a gyro offset measurement asked for while running (`~/calibrate_gyro`) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecalibrationError {
    #[error("the board did not stand still for {window_s:.1} s within {timeout_s:.0} s; the offset in use is kept")]
    Moved { window_s: f64, timeout_s: f64 },
}

/// Averaging period of the published temperature, s of sample time (10 Hz): the
/// temperature changes slowly and one reading is 0.145 degC coarse.
pub const TEMPERATURE_PERIOD_S: f64 = 0.1;

/// Plausible magnetometer norms, T (Earth: 22..67 uT).
pub const MAG_MIN_T: f64 = 1e-6;
pub const MAG_MAX_T: f64 = 1e-3;

/// Longest time step (device time) the filter takes as one step; a longer one is a gap,
/// bridged: the filter driver's rule (`fusion::driver`).
pub use crate::core::fusion::driver::MAX_STEP_S;

/// Sums of the specific force and the field over the start-up standstill: their
/// directions give the initial attitude (the sum serves as well as the mean).
#[derive(Debug, Clone, Copy, Default)]
struct StartupAttitude {
    acc_sum_m_s2: Vector3<f64>,
    mag_sum_t: Vector3<f64>,
    mag_count: u32,
}

impl StartupAttitude {
    fn add(&mut self, acc_m_s2: &Vector3<f64>, mag: Option<&MagSample>) {
        self.acc_sum_m_s2 += acc_m_s2;
        if let Some(m) = mag {
            self.mag_sum_t += m.mag_t;
            self.mag_count += 1;
        }
    }

    /// The mean field, if any arrived.
    fn mag_mean_t(&self) -> Option<Vector3<f64>> {
        (self.mag_count > 0).then(|| self.mag_sum_t / f64::from(self.mag_count))
    }
}

/// The temperature averaged over periods of `TEMPERATURE_PERIOD_S` of device time.
#[derive(Debug, Clone, Copy)]
struct TemperatureMean {
    sum_c: f64,
    count: u32,
    /// Device time the period started, s (NaN before the first sample).
    start_s: f64,
}

impl TemperatureMean {
    fn new() -> Self {
        TemperatureMean {
            sum_c: 0.0,
            count: 0,
            start_s: f64::NAN,
        }
    }

    /// Adds one reading; the period's mean once it is complete.
    fn push(&mut self, temp_c: f64, device_s: f64, rate_hz: f64) -> Option<f64> {
        // A clock that went back (a restart) begins a new period.
        if !self.start_s.is_finite() || device_s < self.start_s {
            *self = TemperatureMean {
                sum_c: 0.0,
                count: 0,
                start_s: device_s,
            };
        }
        self.sum_c += temp_c;
        self.count += 1;
        // The samples so far cover [start, now + one frame); half a frame of slack.
        let dt = 1.0 / rate_hz;
        (device_s + dt - self.start_s >= TEMPERATURE_PERIOD_S - 0.5 * dt).then(|| {
            let mean = self.sum_c / f64::from(self.count);
            *self = TemperatureMean {
                sum_c: 0.0,
                count: 0,
                start_s: device_s + dt,
            };
            mean
        })
    }
}

/// A gyro offset measurement asked for while running.
struct Recalibration {
    estimator: GyroOffsetEstimator,
    /// Device time it must finish by, s.
    deadline_s: f64,
}

pub struct Pipeline {
    cfg: PipelineConfig,
    decoder: Decoder,
    clock: ClockMapper,
    offset_est: Option<GyroOffsetEstimator>,
    gyro_offset: Option<Vector3<f64>>,
    /// The filter, run by the one driver (gaps, restarts, bad samples: `fusion::driver`).
    driver: crate::core::fusion::FilterDriver,
    last_mag_counter: Option<u8>,
    /// Accelerometer and field over the standstill window, for the initial attitude.
    startup: StartupAttitude,
    diagnostics: crate::core::diagnostics::Diagnostics,
    last_seq: Option<u64>,
    stats: PipelineStats,
    /// The mean temperature published every `TEMPERATURE_PERIOD_S`.
    temperature: TemperatureMean,
    /// A gyro offset measurement asked for while running (`~/calibrate_gyro`). The old
    /// offset stays in use.
    recal: Option<Recalibration>,
    recal_result: Option<Result<Vector3<f64>, RecalibrationError>>,
    /// Device time of the last sample, s.
    last_device_s: f64,
    /// A v2 board's replies since the last [`Self::take_replies`], in stream order.
    replies: Vec<Reply>,
    /// Protocol version of the last data frame.
    version: Option<u8>,
    /// Standstill for `~/gyro_autonull`, on the variation of the signals (the filters'
    /// detector and thresholds), whichever filter runs.
    rest: crate::core::fusion::rest::RestDetector,
    /// Device time since which the signals have been still, s.
    still_since_s: Option<f64>,
}

impl Pipeline {
    pub fn new(cfg: PipelineConfig) -> Self {
        let (offset_est, gyro_offset) = match cfg.gyro_offset {
            GyroOffsetMode::Standstill {
                window_s,
                max_rms_rad_s,
            } => (
                Some(GyroOffsetEstimator::new(
                    window_s,
                    cfg.frame_rate_hz,
                    max_rms_rad_s,
                )),
                None,
            ),
            GyroOffsetMode::Stored(o) => (None, Some(o)),
        };
        Pipeline {
            decoder: Decoder::new(),
            clock: ClockMapper::new(cfg.timestamp_source, 500.0),
            offset_est,
            gyro_offset,
            driver: crate::core::fusion::FilterDriver::new(cfg.filter.build()),
            last_mag_counter: None,
            startup: StartupAttitude::default(),
            diagnostics: crate::core::diagnostics::Diagnostics::new(),
            last_seq: None,
            stats: PipelineStats::default(),
            temperature: TemperatureMean::new(),
            recal: None,
            recal_result: None,
            last_device_s: 0.0,
            replies: Vec::new(),
            version: None,
            rest: Default::default(),
            still_since_s: None,
            cfg,
        }
    }

    pub fn config(&self) -> &PipelineConfig {
        &self.cfg
    }

    pub fn stats(&self) -> PipelineStats {
        PipelineStats {
            decoder: self.decoder.stats(),
            clock_jumps: self.clock.clock_jumps(),
            host_clock_jumps: self.clock.host_jumps(),
            gap_restarts: self.driver.stats.gap_restarts,
            gaps_bridged: self.driver.stats.gaps_bridged,
            filter_faults: self.driver.stats.faults,
            ..self.stats
        }
    }

    /// Current gyro offset, rad/s, once known.
    pub fn gyro_offset(&self) -> Option<Vector3<f64>> {
        self.gyro_offset
    }

    /// Feeds bytes read at host time `receive_s`; calls `out` for each new sample.
    pub fn push_bytes(&mut self, bytes: &[u8], receive_s: f64, out: &mut impl FnMut(&Output)) {
        // Decoded frames borrow the decoder; collect them first (at most a few per read).
        // Each frame's last byte arrived before the read returned, by the line time of
        // the bytes behind it in this read: its receive time is corrected by that, so a
        // burst of frames in one read does not collapse onto one stamp.
        let byte_s = self.cfg.line_byte_time_s;
        let mut frames: [Option<(Event, usize)>; 64] = std::array::from_fn(|_| None);
        let mut rest = bytes;
        while !rest.is_empty() {
            // Feed in slices that cannot complete more than 64 events: the first may
            // end with the slice's first byte (its start carried from before), each other
            // takes at least a reply's wire length.
            let take = rest.len().min(63 * crate::core::wire::REPLY_WIRE_LEN + 1);
            let (now, later) = rest.split_at(take);
            rest = later;
            let mut n = 0;
            let mut it = self.decoder.push(now);
            while let Some(d) = it.next() {
                frames[n] = Some((d, it.remaining() + later.len()));
                n += 1;
            }
            drop(it);
            for slot in frames.iter_mut().take(n) {
                let Some((event, behind)) = slot.take() else {
                    continue;
                };
                let d = match event {
                    Event::Frame(d) => d,
                    Event::Reply(r) => {
                        self.on_reply(*r);
                        continue;
                    }
                };
                let recv = receive_s - behind as f64 * byte_s;
                match d.order {
                    Order::Stale => {
                        self.stats.stale_frames += 1;
                        continue;
                    }
                    Order::Restart => {
                        self.stats.restarts += 1;
                        self.clock.reset();
                        self.last_mag_counter = None;
                    }
                    _ => {}
                }
                self.version = Some(d.frame.version);
                if d.frame.status.has(StatusFlags::BUSY) {
                    // A self-test or auto-null: not measurements; the filter sees a gap.
                    self.stats.busy_frames += 1;
                    continue;
                }
                if let Some(o) = self.process(d.seq, &d.frame, recv) {
                    out(&o);
                }
            }
        }
    }

    /// A reply takes effect before the frames behind it: the range it reports scales them.
    fn on_reply(&mut self, r: Reply) {
        if r.result == ReplyResult::Ack || r.result == ReplyResult::Busy {
            if let Some(range) = sens_avg_range_dps(r.config.sens_avg)
                .and_then(|d| crate::core::board::GyroRange::from_dps(i64::from(d)))
            {
                self.cfg.board.gyro_range = range;
            }
            // Standstill windows are sized by the rate in force: a window under way
            // starts again at the new rate.
            let rate = crate::core::wire::smpl_prd_rate_hz(r.config.smpl_prd);
            if rate != self.cfg.frame_rate_hz {
                self.cfg.frame_rate_hz = rate;
                if self.gyro_offset.is_none() && self.offset_est.is_some() {
                    if let GyroOffsetMode::Standstill {
                        window_s,
                        max_rms_rad_s,
                    } = self.cfg.gyro_offset
                    {
                        self.offset_est =
                            Some(GyroOffsetEstimator::new(window_s, rate, max_rms_rad_s));
                        self.startup = StartupAttitude::default();
                    }
                }
                if self.recal.is_some() {
                    self.start_gyro_calibration();
                }
            }
        }
        self.replies.push(r);
    }

    /// Protocol version of the last data frame (1, or 2 for a board that takes commands).
    pub fn protocol_version(&self) -> Option<u8> {
        self.version
    }

    /// The gyro range that scales the frames from now on (a v1 board's run-time set).
    pub fn set_gyro_range(&mut self, range: crate::core::board::GyroRange) {
        self.cfg.board.gyro_range = range;
    }

    /// The board has stood still for the rest time (`fusion::rest::REST_TIME_S`).
    pub fn at_rest(&self) -> bool {
        self.still_since_s
            .is_some_and(|t| self.last_device_s - t >= crate::core::fusion::rest::REST_TIME_S)
    }

    /// The replies decoded since the last call, in stream order (for the device
    /// commander, which matches them to its commands).
    pub fn take_replies(&mut self) -> Vec<Reply> {
        std::mem::take(&mut self.replies)
    }

    /// One in-order frame. `None` when the sample is implausible after scaling (not
    /// finite): it is counted and nothing is published for it.
    pub fn process(&mut self, seq: u64, frame: &Frame, receive_s: f64) -> Option<Output> {
        let advanced = self.last_seq.map_or(0, |l| seq.saturating_sub(l));
        self.last_seq = Some(seq);
        let time = self.clock.map(frame.sample_clock, advanced, receive_s);
        self.last_device_s = time.device_s;
        let (raw, gyr, acc) = self.corrected_imu(frame)?;
        {
            use crate::core::fusion::rest::{REST_ACC_M_S2, REST_GYR_RAD_S};
            let (g, a) = self.rest.push(&gyr, &acc, 1.0 / self.cfg.frame_rate_hz);
            let still = g < REST_GYR_RAD_S.powi(2) && a < REST_ACC_M_S2.powi(2);
            self.still_since_s = match (still, self.still_since_s) {
                (true, Some(t)) => Some(t),
                (true, None) => Some(time.device_s),
                (false, _) => None,
            };
        }
        let mag = self.new_mag(frame);
        self.startup_offset(&gyr, &acc, mag.as_ref());
        self.recalibration(&gyr, time.device_s);
        let imu = ImuSample {
            gyr_rad_s: gyr - self.gyro_offset.unwrap_or_else(Vector3::zeros),
            acc_m_s2: acc,
            ..raw
        };
        let phase = if self.gyro_offset.is_some() {
            Phase::Running
        } else {
            Phase::Calibrating
        };
        let orientation = self.fuse(phase, &time, &imu, mag.as_ref());
        let temperature_c =
            self.temperature
                .push(raw.temp_c, time.device_s, self.cfg.frame_rate_hz);
        let mut out = Output {
            seq,
            time,
            frame: *frame,
            imu,
            mag,
            orientation,
            phase,
            gyro_offset_rad_s: self.gyro_offset,
            mag_disturbed: self.driver.fusion().mag_disturbed(),
            mag_dead: self.driver.mag_dead(),
            orientation_cov: orientation.and(self.driver.fusion().orientation_covariance()),
            filter_gyro: orientation.and(self.driver.fusion().gyro_estimates()),
            report: None,
            temperature_c,
        };
        let stats = self.stats();
        out.report = self.diagnostics.push(&out, &stats);
        Some(out)
    }

    /// The frame's gyro and accelerometer in SI, temperature drift removed: (raw sample,
    /// gyro rad/s, specific force m/s^2); `None` (counted) when not finite.
    fn corrected_imu(&mut self, frame: &Frame) -> Option<(ImuSample, Vector3<f64>, Vector3<f64>)> {
        let raw = self.cfg.board.imu(frame);
        let (gyr, acc) = self
            .cfg
            .temp
            .apply(&raw.gyr_rad_s, &raw.acc_m_s2, raw.temp_c);
        if !(gyr.iter().chain(acc.iter()).all(|v| v.is_finite()) && raw.temp_c.is_finite()) {
            self.stats.implausible_samples += 1;
            return None;
        }
        Some((raw, gyr, acc))
    }

    /// The frame's field if it is a new one, iron removed; a reading no Earth field can
    /// give is counted and dropped.
    fn new_mag(&mut self, frame: &Frame) -> Option<MagSample> {
        let new_mag = frame.status.has(StatusFlags::MAG_VALID)
            && self.last_mag_counter != Some(frame.mag_counter);
        if !new_mag {
            return None;
        }
        self.last_mag_counter = Some(frame.mag_counter);
        let m = self.cfg.board.mag(frame);
        let m = MagSample {
            mag_t: self.cfg.mag_cal.apply(&m.mag_t),
            ..m
        };
        // Earth's field is 22..67 uT; outside 1 uT..1 mT the reading is broken (zero
        // field: a dead bridge or ADC; huge or not finite: bad scaling).
        let n = m.mag_t.norm();
        if n.is_finite() && (MAG_MIN_T..=MAG_MAX_T).contains(&n) {
            self.stats.mag_samples += 1;
            Some(m)
        } else {
            self.stats.implausible_mag += 1;
            None
        }
    }

    /// The start-up standstill: the gyro offset, then the filter's initial attitude.
    fn startup_offset(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, mag: Option<&MagSample>) {
        if self.gyro_offset.is_some() {
            return;
        }
        let Some(est) = self.offset_est.as_mut() else {
            return;
        };
        self.startup.add(acc, mag);
        match est.push(gyr) {
            OffsetResult::Done(o) => {
                self.gyro_offset = Some(o);
                let m = self.startup.mag_mean_t();
                self.driver
                    .initialise(&self.startup.acc_sum_m_s2, m.as_ref());
            }
            OffsetResult::Moved(_) => {
                self.stats.offset_windows_moved += 1;
                self.startup = StartupAttitude::default();
            }
            OffsetResult::Pending => {}
        }
    }

    /// A measurement asked for while running (`~/calibrate_gyro`): its outcome.
    fn recalibration(&mut self, gyr: &Vector3<f64>, device_s: f64) {
        let Some(r) = self.recal.as_mut() else {
            return;
        };
        match r.estimator.push(gyr) {
            OffsetResult::Done(o) => {
                self.gyro_offset = Some(o);
                self.recal_result = Some(Ok(o));
                self.recal = None;
            }
            _ if device_s > r.deadline_s => {
                self.recal_result = Some(Err(RecalibrationError::Moved {
                    window_s: self.recal_window().0,
                    timeout_s: RECAL_TIMEOUT_S,
                }));
                self.recal = None;
            }
            _ => {}
        }
    }

    /// The filter's step once the offset is known; before, only the field's arrival is
    /// noted (the dead-magnetometer watch).
    fn fuse(
        &mut self,
        phase: Phase,
        time: &crate::core::clock::SampleTime,
        imu: &ImuSample,
        mag: Option<&MagSample>,
    ) -> Option<nalgebra::UnitQuaternion<f64>> {
        if phase != Phase::Running {
            if mag.is_some() {
                self.driver.note_mag(time.device_s);
            }
            return None;
        }
        // The device clock's step; a clipped accelerometer or gyro: no accelerometer
        // correction with it.
        self.driver.step(&crate::core::fusion::Sample {
            t_s: time.device_s,
            dt_s: Some(time.dt_s),
            gyr_rad_s: &imu.gyr_rad_s,
            acc_m_s2: &imu.acc_m_s2,
            trust_acc: !imu.saturated,
            mag: mag.map(|m| (&m.mag_t, self.cfg.mag_latency_s)),
            // The board flags a clipped word; no guessing from repeated readings.
            gyr_clipped: Some(imu.saturated),
        })
    }

    /// After a reconnect: drop the partial frame; counters and filter state stay.
    pub fn reset_stream(&mut self) {
        self.decoder.reset_stream();
        // The protocol is learnt again from the next frame (another board may answer).
        self.version = None;
    }

    /// Restart the filter (the gyro offset is kept).
    pub fn reset_filter(&mut self) {
        self.driver.reset();
    }

    fn recal_window(&self) -> (f64, f64) {
        match self.cfg.gyro_offset {
            GyroOffsetMode::Standstill {
                window_s,
                max_rms_rad_s,
            } => (window_s, max_rms_rad_s),
            // A stored offset: measure with the default window and threshold.
            GyroOffsetMode::Stored(_) => (STANDSTILL_WINDOW_S, STANDSTILL_MAX_RMS_DPS.to_radians()),
        }
    }

    /// Measures the gyro offset again from the next standstill window (the
    /// `~/calibrate_gyro` service). The current offset stays in use until the new one is
    /// known; [`Self::take_gyro_calibration`] gives the outcome.
    pub fn start_gyro_calibration(&mut self) {
        let (window_s, max_rms) = self.recal_window();
        let start = self.last_device_s;
        self.recal = Some(Recalibration {
            estimator: GyroOffsetEstimator::new(window_s, self.cfg.frame_rate_hz, max_rms),
            deadline_s: start + window_s + RECAL_TIMEOUT_S,
        });
        self.recal_result = None;
    }

    /// A measurement asked for is underway, or its outcome has not been taken yet. A
    /// new measurement must not start then: it would drop an outcome its callers still
    /// wait for (a request that arrives in the turn the window ends).
    pub fn gyro_calibration_pending(&self) -> bool {
        self.recal.is_some() || self.recal_result.is_some()
    }

    /// The outcome of [`Self::start_gyro_calibration`], once: the new offset (rad/s) or
    /// why there is none.
    pub fn take_gyro_calibration(&mut self) -> Option<Result<Vector3<f64>, RecalibrationError>> {
        self.recal_result.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_file_overrides_what_it_sets() {
        let mut c = crate::core::calib::Calibration::new();
        c.gyro_offset_rad_s = Some(vec![0.001, -0.002, 0.003]);
        c.mag_soft_iron = Some(vec![1.0, 0.0, 0.0, 0.0, 1.1, 0.0, 0.0, 0.0, 0.9]);
        let mut cfg = PipelineConfig::default();
        let before = cfg;
        cfg.apply_calibration(&c, std::path::Path::new("c.yaml"))
            .unwrap();
        assert_eq!(
            cfg.gyro_offset,
            GyroOffsetMode::Stored(Vector3::new(0.001, -0.002, 0.003))
        );
        assert!((cfg.mag_cal.soft_iron[(1, 1)] - 1.1).abs() < 1e-15);
        assert_eq!(cfg.mag_cal.hard_iron_t, before.mag_cal.hard_iron_t);
        assert_eq!(cfg.temp, before.temp);
        c.mag_soft_iron = Some(vec![0.0; 9]);
        let e = cfg
            .apply_calibration(&c, std::path::Path::new("c.yaml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mag_soft_iron") && e.contains("c.yaml"), "{e}");
    }
}
