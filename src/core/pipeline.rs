//! The pipeline (pure, shared by the live port, the virtual board and replay):
//! bytes -> frames -> SI samples -> temperature compensation -> gyro offset -> filter.

use crate::core::board::{BoardModel, ImuSample, MagSample};
use crate::core::calib::{GyroOffsetEstimator, MagCalibration, OffsetResult, TempCoefficients};
use crate::core::clock::{ClockMapper, TimestampSource};
use crate::core::wire::{Decoder, Frame, Order, StatusFlags, NOMINAL_FRAME_RATE_HZ};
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

/// Averaging period of the published temperature, s of sample time (10 Hz): the
/// temperature changes slowly and one reading is 0.145 degC coarse.
pub const TEMPERATURE_PERIOD_S: f64 = 0.1;

/// Plausible magnetometer norms, T (Earth: 22..67 uT).
pub const MAG_MIN_T: f64 = 1e-6;
pub const MAG_MAX_T: f64 = 1e-3;

/// Longest gap (device time) the filter bridges: the filter driver's rule
/// (`fusion::driver`).
pub use crate::core::fusion::driver::MAX_GAP_S;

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
    fn push(&mut self, temp_c: f64, device_s: f64) -> Option<f64> {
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
        let dt = 1.0 / NOMINAL_FRAME_RATE_HZ;
        (device_s + dt - self.start_s >= TEMPERATURE_PERIOD_S - 0.5 * dt).then(|| {
            let mean = self.sum_c / f64::from(self.count);
            *self = TemperatureMean {
                sum_c: 0.0,
                count: 0,
                start_s: device_s + 1.0 / NOMINAL_FRAME_RATE_HZ,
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
    recal_result: Option<Result<Vector3<f64>, String>>,
    /// Device time of the last sample, s.
    last_device_s: f64,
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
                    NOMINAL_FRAME_RATE_HZ,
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
        let mut frames: [Option<(crate::core::wire::Decoded, usize)>; 64] = [None; 64];
        let mut rest = bytes;
        while !rest.is_empty() {
            // Feed in slices that cannot complete more than 64 frames.
            let take = rest.len().min(64 * crate::core::wire::WIRE_FRAME_LEN);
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
                let Some((d, behind)) = slot.take() else {
                    continue;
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
                if let Some(o) = self.process(d.seq, &d.frame, recv) {
                    out(&o);
                }
            }
        }
    }

    /// One in-order frame. `None` when the sample is implausible after scaling (not
    /// finite): it is counted and nothing is published for it.
    pub fn process(&mut self, seq: u64, frame: &Frame, receive_s: f64) -> Option<Output> {
        let advanced = self.last_seq.map_or(0, |l| seq.saturating_sub(l));
        self.last_seq = Some(seq);
        let time = self.clock.map(frame.sample_clock, advanced, receive_s);
        self.last_device_s = time.device_s;
        let (raw, gyr, acc) = self.corrected_imu(frame)?;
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
        let temperature_c = self.temperature.push(raw.temp_c, time.device_s);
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
                self.recal_result = Some(Err(format!(
                    "the board did not stand still for {:.1} s within {:.0} s; the offset in use is kept",
                    self.recal_window().0,
                    RECAL_TIMEOUT_S
                )));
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
            estimator: GyroOffsetEstimator::new(window_s, NOMINAL_FRAME_RATE_HZ, max_rms),
            deadline_s: start + window_s + RECAL_TIMEOUT_S,
        });
        self.recal_result = None;
    }

    /// A measurement asked for is underway.
    pub fn gyro_calibration_pending(&self) -> bool {
        self.recal.is_some()
    }

    /// The outcome of [`Self::start_gyro_calibration`], once: the new offset (rad/s) or
    /// why there is none.
    pub fn take_gyro_calibration(&mut self) -> Option<Result<Vector3<f64>, String>> {
        self.recal_result.take()
    }
}

#[cfg(test)]
mod tests {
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

    /// The default configuration with the filter `kind`.
    fn with_filter(kind: FilterKind) -> PipelineConfig {
        PipelineConfig {
            filter: FilterConfig {
                kind,
                ..FilterConfig::default()
            },
            ..PipelineConfig::default()
        }
    }

    use super::*;
    use crate::core::metrics::{errors, Rmse};
    use crate::core::wire::encode_frame;
    use crate::sim::{scenario, SensorModel, VirtualBoard};

    fn run_scenario(name: &str, cfg: PipelineConfig) -> (f64, u64, Pipeline) {
        let mut vb = VirtualBoard::new(
            scenario::by_name(name).unwrap(),
            SensorModel::default(),
            BoardModel::default(),
            42,
        );
        let mut p = Pipeline::new(cfg);
        let mut rmse = Rmse::default();
        let n = VirtualBoard::frames_for(vb.trajectory().duration_s());
        for _ in 0..n {
            let sf = vb.next_frame();
            let bytes = encode_frame(&sf.frame);
            p.push_bytes(&bytes, sf.t_s + 0.001, &mut |o| {
                if let Some(q) = o.orientation {
                    rmse.push(errors(&q, &sf.truth));
                }
            });
        }
        assert!(rmse.count() > n - 3000);
        (rmse.degrees().unwrap().0, n, p)
    }

    #[test]
    fn seed_tilt_scenario_beats_the_seed() {
        // The seed's prototype reached about 2 deg; the goal is 0.5 deg, for both filters
        // (session 4: complementary 0.42, Kalman 0.35).
        for filter in [FilterKind::Complementary, FilterKind::Kalman] {
            let cfg = with_filter(filter);
            let (total, n, p) = run_scenario("seed_tilt", cfg);
            eprintln!("seed_tilt {filter:?} RMSE {total:.3} deg");
            assert!(total < 0.5, "{filter:?}: RMSE {total} deg");
            assert_eq!(p.stats().decoder.frames_ok, n);
        }
    }

    /// Frames of the standstill scenario, with a hook to damage them.
    fn frames(n: u64, mut damage: impl FnMut(u64, &mut Frame)) -> Vec<(u64, Frame)> {
        let mut vb = VirtualBoard::new(
            scenario::by_name("standstill").unwrap(),
            SensorModel::default(),
            BoardModel::default(),
            9,
        );
        (0..n)
            .map(|k| {
                let mut f = vb.next_frame().frame;
                damage(k, &mut f);
                (k, f)
            })
            .collect()
    }

    fn run_frames(cfg: PipelineConfig, fs: &[(u64, Frame)]) -> (Pipeline, Vec<Output>) {
        let mut p = Pipeline::new(cfg);
        let outs = fs
            .iter()
            .filter_map(|(k, f)| p.process(*k, f, 100.0 + *k as f64 / 819.2))
            .collect();
        (p, outs)
    }

    fn all_finite(o: &Output) -> bool {
        let m = crate::ros::convert::messages(
            o,
            &crate::ros::convert::MessageConfig::from_params(&crate::params::Params::default()),
        );
        let imu_ok = |i: &crate::ros::msgs::Imu| {
            [
                i.orientation.x,
                i.orientation.y,
                i.orientation.z,
                i.orientation.w,
                i.angular_velocity.x,
                i.linear_acceleration.z,
            ]
            .iter()
            .all(|v| v.is_finite())
        };
        imu_ok(&m.imu_raw)
            && m.imu.as_ref().is_none_or(imu_ok)
            && m.mag
                .as_ref()
                .is_none_or(|g| g.magnetic_field.x.is_finite())
    }

    #[test]
    fn temperature_is_averaged_at_10_hz() {
        let fs = frames(8192, |_, _| {});
        let (_, outs) = run_frames(PipelineConfig::default(), &fs);
        let temps: Vec<(f64, f64)> = outs
            .iter()
            .filter_map(|o| o.temperature_c.map(|t| (o.time.device_s, t)))
            .collect();
        // 10 s of data: 100 periods (the last one may still be open).
        assert!(
            (99..=100).contains(&temps.len()),
            "{} temperatures",
            temps.len()
        );
        for w in temps.windows(2) {
            let dt = w[1].0 - w[0].0;
            assert!(
                (dt - TEMPERATURE_PERIOD_S).abs() < 1.5 / NOMINAL_FRAME_RATE_HZ,
                "{dt}"
            );
        }
        // The standstill scenario sits at its start temperature; the mean of the
        // readings lies within one LSB of it.
        let truth = scenario::Trajectory::new(scenario::by_name("standstill").unwrap())
            .state(5.0)
            .temp_c;
        for (_, t) in &temps {
            assert!(
                (t - truth).abs() < crate::core::board::adis16350::TEMP_C_PER_LSB,
                "{t} vs {truth}"
            );
        }
    }

    #[test]
    fn gyro_offset_is_measured_again_on_request() {
        // Standstill: a second measurement (as ~/calibrate_gyro asks) finishes after its
        // window and gives the same offset within noise; the filter keeps running.
        let fs = frames(8192, |_, _| {});
        let mut p = Pipeline::new(PipelineConfig::default());
        let mut first = None;
        let mut done_at = None;
        for (k, f) in &fs {
            let o = p.process(*k, f, 100.0 + *k as f64 / 819.2).unwrap();
            if *k == 4000 {
                first = p.gyro_offset();
                p.start_gyro_calibration();
                assert!(p.gyro_calibration_pending());
            }
            if *k > 4000 {
                assert!(o.orientation.is_some(), "the filter stopped at frame {k}");
            }
            if let Some(r) = p.take_gyro_calibration() {
                let new = r.expect("standstill offset");
                assert!((new - first.unwrap()).norm() < 0.002, "{new} vs {first:?}");
                done_at = Some(*k);
            }
        }
        // 2 s window = 1638 frames.
        let k = done_at.expect("the measurement never finished");
        assert!((5600..5700).contains(&k), "finished at frame {k}");
    }

    #[test]
    fn gyro_offset_request_fails_when_the_board_moves() {
        let mut vb = VirtualBoard::new(
            scenario::by_name("fast_rotation").unwrap(),
            SensorModel::default(),
            BoardModel::default(),
            2,
        );
        let mut p = Pipeline::new(PipelineConfig {
            gyro_offset: GyroOffsetMode::Stored(Vector3::zeros()),
            ..PipelineConfig::default()
        });
        let mut outcome = None;
        for k in 0..(16.0 * 819.2) as u64 {
            let sf = vb.next_frame();
            p.process(k, &sf.frame, 100.0 + sf.t_s);
            // Asked for after the 3 s rest at the start, while the board turns until 15 s.
            if k == 2900 {
                p.start_gyro_calibration();
            }
            if let Some(r) = p.take_gyro_calibration() {
                outcome = Some(r);
                break;
            }
        }
        let err = outcome.expect("no outcome within 16 s").unwrap_err();
        assert!(err.contains("did not stand still"), "{err}");
        assert_eq!(
            p.gyro_offset(),
            Some(Vector3::zeros()),
            "the old offset is kept"
        );
    }

    #[test]
    fn saturated_sensors_are_flagged_and_the_filter_holds() {
        use crate::core::board::adis16350::WORD_ND;
        // 2 s of clipped accelerometer z (a knock) after start-up.
        let fs = frames(8000, |k, f| {
            if (4000..5600).contains(&k) {
                f.accel_words[2] = WORD_ND | 0x1FFF;
            }
        });
        let (_, outs) = run_frames(PipelineConfig::default(), &fs);
        assert!(outs[4500].imu.saturated && !outs[3000].imu.saturated);
        assert!(outs.iter().all(all_finite));
        let report = outs[4000..5700]
            .iter()
            .find_map(|o| o.report.clone())
            .unwrap();
        assert!(report
            .values
            .iter()
            .any(|(k, v)| k == "saturated" && v == "true"));
        // The tilt stayed put through the clipped samples (gyro only, no accel correction).
        let truth = VirtualBoard::new(
            scenario::by_name("standstill").unwrap(),
            SensorModel::default(),
            BoardModel::default(),
            9,
        )
        .next_frame()
        .truth;
        let err = errors(&outs[5590].orientation.unwrap(), &truth)
            .inclination_rad
            .to_degrees();
        assert!(err < 1.0, "inclination error {err} deg while saturated");
    }

    #[test]
    fn non_finite_and_zero_fields_are_dropped_never_published() {
        // A chain whose sensitivity is 0 makes every field infinite after scaling.
        let mut cfg = PipelineConfig::default();
        cfg.board.mag_chain.sensitivity_mv_per_v_per_gauss = 0.0;
        let (p, outs) = run_frames(cfg, &frames(3000, |_, _| {}));
        assert!(outs.iter().all(|o| o.mag.is_none()) && outs.iter().all(all_finite));
        assert!(p.stats().implausible_mag > 80);
        // A dead bridge: SET and RESET read the same, so the field is zero.
        let (p, outs) = run_frames(
            PipelineConfig::default(),
            &frames(3000, |_, f| f.mag.reset = f.mag.set),
        );
        assert!(outs.iter().all(|o| o.mag.is_none()));
        assert!(p.stats().implausible_mag > 80 && p.stats().mag_samples == 0);
        assert!(
            outs.last().unwrap().orientation.is_some(),
            "tilt still estimated"
        );
        // Not finite after scaling: an absurd temperature coefficient overflows.
        let mut cfg = PipelineConfig::default();
        cfg.temp.gyr_rad_s_per_c.x = f64::MAX;
        let (p, outs) = run_frames(cfg, &frames(100, |_, f| f.temp_word = 0x8000 | 0x7FF));
        assert!(outs.is_empty() && p.stats().implausible_samples == 100);
    }

    /// A magnetometer that reads a field no place on Earth has (a wrong gain: 3 uT) for
    /// 5 s is taken as dead: withheld, and flagged in /diagnostics.
    #[test]
    fn a_dead_magnetometer_is_flagged_in_diagnostics() {
        let mut cfg = PipelineConfig::default();
        cfg.board.mag_chain.sensitivity_mv_per_v_per_gauss *= 15.0;
        let (_, outs) = run_frames(cfg, &frames(9000, |_, _| {}));
        assert!(outs.last().unwrap().mag_dead);
        let r = outs.iter().rev().find_map(|o| o.report.clone()).unwrap();
        assert!(
            r.values
                .iter()
                .any(|(k, v)| k == "magnetometer_dead" && v == "true"),
            "{:?}",
            r.values
        );
        assert!(r.message.contains("magnetometer dead"), "{}", r.message);
        // A healthy one is not, and adds no key.
        let (_, outs) = run_frames(PipelineConfig::default(), &frames(9000, |_, _| {}));
        let r = outs.iter().rev().find_map(|o| o.report.clone()).unwrap();
        assert!(!r.values.iter().any(|(k, _)| k == "magnetometer_dead"));
    }

    #[test]
    fn clock_jumps_keep_stamps_monotonic_and_the_filter_running() {
        let fs = frames(6000, |k, f| {
            if k >= 3000 {
                f.sample_clock = f.sample_clock.wrapping_sub(80_000_000); // board clock jumps back 43 s
            }
        });
        let (p, outs) = run_frames(PipelineConfig::default(), &fs);
        assert_eq!(p.stats().clock_jumps, 1);
        assert_eq!(p.stats().gap_restarts, 0, "a clock jump is not a data gap");
        assert!(outs
            .windows(2)
            .all(|w| w[1].time.stamp_s > w[0].time.stamp_s));
        assert!(outs.iter().all(|o| o.time.dt_s < 0.01));
        assert!(outs.iter().all(all_finite));
    }

    #[test]
    fn kalman_filter_runs_in_the_pipeline() {
        let cfg = with_filter(FilterKind::Kalman);
        let (total, _, _) = run_scenario("seed_tilt", cfg);
        eprintln!("seed_tilt kalman RMSE {total:.3} deg");
        // Measured 0.30 deg (0.21..0.40 over noise seeds 1-5); the goal is 0.5 deg
        // (docs/fusion.md).
        assert!(total < 0.5, "RMSE {total} deg");
    }

    /// The seed's test shaken (3 m/s^2, 2 Hz, 8 s): the Kalman filter keeps the bias out
    /// of it (`bias_acc_max_m_s2`); measured 0.45 deg, and 1.02 deg when the bias may
    /// learn the shaking.
    #[test]
    fn kalman_filter_is_not_taught_by_shaking() {
        let run = |bias_acc_max_m_s2: f64| {
            let cfg = PipelineConfig {
                filter: FilterConfig {
                    kind: FilterKind::Kalman,
                    kalman: crate::core::fusion::KalmanParams {
                        bias_acc_max_m_s2,
                        ..crate::core::fusion::KalmanParams::default()
                    },
                    ..FilterConfig::default()
                },
                ..PipelineConfig::default()
            };
            run_scenario("shaking", cfg).0
        };
        let (with, without) = (run(0.5), run(0.0));
        eprintln!("shaking: kalman {with:.3} deg, {without:.3} deg learning the bias");
        // Session 4 (rest detection on the variation): 0.43 deg with the rule, 0.52
        // without (session 3, rest on the size: 0.45 and 1.02).
        assert!(with < 0.5, "RMSE {with} deg");
        assert!(without > 1.1 * with, "{without} deg without the test");
    }

    /// With the Kalman filter, imu/data carries the filter's covariance (REP-145: known,
    /// so not a made-up diagonal): symmetric, positive, a fraction of a degree at rest.
    #[test]
    fn kalman_covariance_reaches_imu_data() {
        let cfg = with_filter(FilterKind::Kalman);
        let fs = frames(6000, |_, _| {});
        let (_, outs) = run_frames(cfg, &fs);
        let mc = crate::ros::convert::MessageConfig::from_params(&crate::params::Params::default());
        let last = outs.last().unwrap();
        let imu = crate::ros::convert::messages(last, &mc)
            .imu
            .expect("imu/data");
        let c = imu.orientation_covariance;
        let v = 0.01f64 * 0.01; // orientation_stddev^2, the default diagonal
        assert!(c[0] != v, "the default diagonal was published");
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            assert!((c[i * 3 + j] - c[j * 3 + i]).abs() < 1e-15);
        }
        // About the world axes: tilt (x, y) is known well after 7 s at rest; heading (z)
        // converges slower (magnetometer time constant 37 s) from its 5 deg start.
        let sd = |k: usize| c[k].sqrt().to_degrees();
        assert!(c[0] > 0.0 && c[4] > 0.0 && c[8] > 0.0);
        assert!(
            sd(0) < 1.0 && sd(4) < 1.0,
            "tilt stddev {} {} deg",
            sd(0),
            sd(4)
        );
        assert!(sd(8) < 5.0 && sd(8) > sd(0), "heading stddev {} deg", sd(8));
        // The complementary filter has none: the parameter's diagonal.
        let comp = with_filter(FilterKind::Complementary);
        let (_, outs) = run_frames(comp, &fs);
        let imu = crate::ros::convert::messages(outs.last().unwrap(), &mc)
            .imu
            .unwrap();
        assert_eq!(imu.orientation_covariance[0], v);
    }

    /// /diagnostics carries the Kalman filter's gyro estimates; with the complementary
    /// filter the report keeps its keys (and the recorded bags their bytes).
    #[test]
    fn diagnostics_carry_the_kalman_gyro_estimates() {
        let fs = frames(6000, |_, _| {});
        let key = |outs: &[Output], k: &str| -> Option<f64> {
            let r = outs.iter().rev().find_map(|o| o.report.clone())?;
            r.values.iter().find(|(n, _)| n == k)?.1.parse().ok()
        };
        let cfg = with_filter(FilterKind::Kalman);
        let (_, outs) = run_frames(cfg, &fs);
        // At rest after the start-up offset: the residual bias is small, the scale unmoved.
        let b = key(&outs, "filter_gyro_bias_z_rad_s").expect("bias in the report");
        assert!(b.abs() < 0.01, "residual bias {b} rad/s");
        let s = key(&outs, "filter_gyro_scale_x").expect("scale in the report");
        assert!(s.abs() <= 0.003, "scale {s}");
        let comp = with_filter(FilterKind::Complementary);
        let (_, outs) = run_frames(comp, &fs);
        assert!(key(&outs, "filter_gyro_bias_z_rad_s").is_none());
        assert!(key(&outs, "frames_ok").is_some());
    }

    #[test]
    fn iron_is_removed_by_the_calibration_parameters() {
        let (uncal, _, _) = run_scenario("iron", PipelineConfig::default());
        let iron = scenario::IRON;
        let soft = nalgebra::Matrix3::from_row_slice(&iron.soft);
        let cfg = PipelineConfig {
            mag_cal: MagCalibration {
                hard_iron_t: Vector3::from(iron.hard_t),
                soft_iron: soft.try_inverse().unwrap(),
            },
            ..PipelineConfig::default()
        };
        let (cal, _, _) = run_scenario("iron", cfg);
        let (clean, _, _) = run_scenario("seed_tilt", PipelineConfig::default());
        eprintln!(
            "iron: uncalibrated {uncal:.2} deg, calibrated {cal:.2} deg, no iron {clean:.2} deg"
        );
        assert!(uncal > 3.0 * clean, "iron should hurt: {uncal} vs {clean}");
        assert!(
            (cal - clean).abs() < 0.05,
            "calibrated {cal} vs clean {clean}"
        );
    }
}
