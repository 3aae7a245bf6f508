//! Diagnostics (pure): once per second of sample time, a report of the link, the
//! calibration and the filter, built from the pipeline's outputs and counters. Driven by
//! samples, so a live session and its replay produce the same reports.

use crate::core::output::{Output, Phase, PipelineStats};

pub use crate::core::output::{Level, Report};

/// Period of the reports, s of sample time.
pub const PERIOD_S: f64 = 1.0;

#[derive(Debug, Clone, Default)]
pub struct Diagnostics {
    period_start_s: Option<f64>,
    frames: u64,
    last_stamp_s: Option<f64>,
    jitter_sum_sq: f64,
    jitter_n: u64,
    last_stats: PipelineStats,
}

impl Diagnostics {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one output; returns a report when a period closed.
    pub fn push(&mut self, o: &Output, stats: &PipelineStats) -> Option<Report> {
        let mag_disturbed = o.mag_disturbed;
        self.frames += 1;
        if let Some(prev) = self.last_stamp_s {
            // Jitter: stamp step minus device step, i.e. what the clock mapping added.
            let e = (o.time.stamp_s - prev) - o.time.dt_s;
            self.jitter_sum_sq += e * e;
            self.jitter_n += 1;
        }
        self.last_stamp_s = Some(o.time.stamp_s);
        let start = *self.period_start_s.get_or_insert(o.time.device_s);
        let span = o.time.device_s - start;
        if span < PERIOD_S {
            return None;
        }
        let d = stats.decoder;
        let p = self.last_stats.decoder;
        let new_crc = d.crc_errors + d.framing_errors - p.crc_errors - p.framing_errors;
        let new_lost = d.lost_frames - p.lost_frames;
        let rate = self.frames as f64 / span;
        let jitter_us = if self.jitter_n > 0 {
            (self.jitter_sum_sq / self.jitter_n as f64).sqrt() * 1e6
        } else {
            0.0
        };
        let mut level = Level::Ok;
        let mut msgs = Vec::new();
        if new_crc > 0 || new_lost > 0 {
            level = level.max(Level::Warn);
            msgs.push(format!(
                "link errors: {new_crc} bad frames, {new_lost} lost in the last period"
            ));
        }
        if o.phase == Phase::Calibrating {
            level = level.max(Level::Warn);
            msgs.push("measuring gyro offset: keep the board still".to_string());
        }
        if mag_disturbed {
            level = level.max(Level::Warn);
            msgs.push("magnetic disturbance: heading from the gyro only".to_string());
        }
        if o.mag_dead {
            level = level.max(Level::Warn);
            msgs.push(
                "magnetometer dead (stuck while turning, or no Earth field): withheld, heading from the gyro only"
                    .to_string(),
            );
        }
        let p2 = &self.last_stats;
        let new_bad_data = stats.implausible_samples + stats.implausible_mag + stats.filter_faults
            - p2.implausible_samples
            - p2.implausible_mag
            - p2.filter_faults;
        let new_jumps =
            stats.clock_jumps + stats.host_clock_jumps - p2.clock_jumps - p2.host_clock_jumps;
        if new_bad_data > 0 {
            level = level.max(Level::Warn);
            msgs.push(format!(
                "{new_bad_data} implausible samples dropped in the last period"
            ));
        }
        if new_jumps > 0 {
            level = level.max(Level::Warn);
            msgs.push(format!(
                "{new_jumps} clock jumps absorbed in the last period"
            ));
        }
        if o.imu.saturated || o.imu.alarm {
            level = level.max(Level::Warn);
            msgs.push("sensor saturated or alarm".to_string());
        }
        let message = if msgs.is_empty() {
            "ok".to_string()
        } else {
            msgs.join("; ")
        };
        let f = |x: f64| format!("{x:.6}");
        let bias = |i: usize| {
            o.gyro_offset_rad_s
                .map_or("unknown".to_string(), |b| f(b[i]))
        };
        let values = vec![
            (
                "link",
                if new_crc + new_lost == 0 {
                    "ok"
                } else {
                    "errors"
                }
                .to_string(),
            ),
            ("frame_rate_hz", format!("{rate:.2}")),
            ("frames_ok", d.frames_ok.to_string()),
            ("crc_errors", d.crc_errors.to_string()),
            ("framing_errors", d.framing_errors.to_string()),
            ("lost_frames", d.lost_frames.to_string()),
            ("skipped_bytes", d.skipped_bytes.to_string()),
            ("stamp_jitter_us", format!("{jitter_us:.3}")),
            (
                "calibration",
                if o.phase == Phase::Running {
                    "gyro offset known"
                } else {
                    "measuring gyro offset"
                }
                .to_string(),
            ),
            ("gyro_bias_x_rad_s", bias(0)),
            ("gyro_bias_y_rad_s", bias(1)),
            ("gyro_bias_z_rad_s", bias(2)),
            ("magnetic_disturbance", mag_disturbed.to_string()),
            ("temperature_c", format!("{:.2}", o.imu.temp_c)),
            (
                "filter",
                if o.orientation.is_some() {
                    "running"
                } else {
                    "not initialised"
                }
                .to_string(),
            ),
            ("filter_restarts", stats.gap_restarts.to_string()),
            ("filter_faults", stats.filter_faults.to_string()),
            ("implausible_samples", stats.implausible_samples.to_string()),
            ("implausible_mag", stats.implausible_mag.to_string()),
            ("device_clock_jumps", stats.clock_jumps.to_string()),
            ("host_clock_jumps", stats.host_clock_jumps.to_string()),
            ("saturated", o.imu.saturated.to_string()),
        ];
        let mut values: Vec<(String, String)> = values
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        // Extra keys only while true, so the recorded bags keep their bytes.
        if o.mag_dead {
            values.push(("magnetometer_dead".to_string(), "true".to_string()));
        }
        // The Kalman filter's own estimates (absent with the complementary filter, so
        // the bags recorded with it keep their bytes).
        if let Some((b, sc)) = o.filter_gyro {
            for (i, a) in ["x", "y", "z"].iter().enumerate() {
                values.push((format!("filter_gyro_bias_{a}_rad_s"), f(b[i])));
            }
            for (i, a) in ["x", "y", "z"].iter().enumerate() {
                values.push((format!("filter_gyro_scale_{a}"), f(sc[i])));
            }
        }
        self.period_start_s = Some(o.time.device_s);
        self.frames = 0;
        self.jitter_sum_sq = 0.0;
        self.jitter_n = 0;
        self.last_stats = *stats;
        Some(Report {
            stamp_s: o.time.stamp_s,
            level,
            message,
            values,
        })
    }
}
