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
        self.frames += 1;
        self.jitter(o);
        let start = *self.period_start_s.get_or_insert(o.time.device_s);
        let span = o.time.device_s - start;
        if span < PERIOD_S {
            return None;
        }
        let fig = self.period(stats, span);
        let (level, message) = status(o, &fig);
        let values = values(o, stats, &fig);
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

    /// Jitter: stamp step minus device step, i.e. what the clock mapping added.
    fn jitter(&mut self, o: &Output) {
        if let Some(prev) = self.last_stamp_s {
            let e = (o.time.stamp_s - prev) - o.time.dt_s;
            self.jitter_sum_sq += e * e;
            self.jitter_n += 1;
        }
        self.last_stamp_s = Some(o.time.stamp_s);
    }

    /// What happened in the period that closes now (`span_s` long).
    fn period(&self, stats: &PipelineStats, span_s: f64) -> Period {
        let d = stats.decoder;
        let p = &self.last_stats;
        Period {
            bad_frames: d.crc_errors + d.framing_errors
                - p.decoder.crc_errors
                - p.decoder.framing_errors,
            lost_frames: d.lost_frames - p.decoder.lost_frames,
            rate_hz: self.frames as f64 / span_s,
            jitter_us: if self.jitter_n > 0 {
                (self.jitter_sum_sq / self.jitter_n as f64).sqrt() * 1e6
            } else {
                0.0
            },
            bad_data: stats.implausible_samples + stats.implausible_mag + stats.filter_faults
                - p.implausible_samples
                - p.implausible_mag
                - p.filter_faults,
            clock_jumps: stats.clock_jumps + stats.host_clock_jumps
                - p.clock_jumps
                - p.host_clock_jumps,
        }
    }
}

/// The counts of one period.
struct Period {
    /// CRC and framing errors.
    bad_frames: u64,
    lost_frames: u64,
    rate_hz: f64,
    /// RMS of the stamp steps minus the device steps, us.
    jitter_us: f64,
    /// Implausible samples and fields, filter faults.
    bad_data: u64,
    /// Device and host clock jumps.
    clock_jumps: u64,
}

/// The report's level and message: the worst of what is wrong, each said.
fn status(o: &Output, fig: &Period) -> (Level, String) {
    let mut level = Level::Ok;
    let mut msgs = Vec::new();
    let mut warn = |m: String| {
        level = level.max(Level::Warn);
        msgs.push(m);
    };
    if fig.bad_frames > 0 || fig.lost_frames > 0 {
        warn(format!(
            "link errors: {} bad frames, {} lost in the last period",
            fig.bad_frames, fig.lost_frames
        ));
    }
    if o.phase == Phase::Calibrating {
        warn("measuring gyro offset: keep the board still".to_string());
    }
    if o.mag_disturbed {
        warn("magnetic disturbance: heading from the gyro only".to_string());
    }
    if o.mag_dead {
        warn(
            "magnetometer dead (stuck while turning, or no Earth field): withheld, heading from the gyro only"
                .to_string(),
        );
    }
    if fig.bad_data > 0 {
        warn(format!(
            "{} implausible samples dropped in the last period",
            fig.bad_data
        ));
    }
    if fig.clock_jumps > 0 {
        warn(format!(
            "{} clock jumps absorbed in the last period",
            fig.clock_jumps
        ));
    }
    if o.imu.saturated || o.imu.alarm {
        warn("sensor saturated or alarm".to_string());
    }
    let message = if msgs.is_empty() {
        "ok".to_string()
    } else {
        msgs.join("; ")
    };
    (level, message)
}

/// The report's key-value pairs; their order and keys are part of the recorded bags.
fn values(o: &Output, stats: &PipelineStats, fig: &Period) -> Vec<(String, String)> {
    let d = stats.decoder;
    let f = |x: f64| format!("{x:.6}");
    let bias = |i: usize| {
        o.gyro_offset_rad_s
            .map_or("unknown".to_string(), |b| f(b[i]))
    };
    let link_ok = fig.bad_frames + fig.lost_frames == 0;
    let values = vec![
        ("link", if link_ok { "ok" } else { "errors" }.to_string()),
        ("frame_rate_hz", format!("{:.2}", fig.rate_hz)),
        ("frames_ok", d.frames_ok.to_string()),
        ("crc_errors", d.crc_errors.to_string()),
        ("framing_errors", d.framing_errors.to_string()),
        ("lost_frames", d.lost_frames.to_string()),
        ("skipped_bytes", d.skipped_bytes.to_string()),
        ("stamp_jitter_us", format!("{:.3}", fig.jitter_us)),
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
        ("magnetic_disturbance", o.mag_disturbed.to_string()),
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
    // The Kalman filter's own estimates (absent with the complementary filter, so the
    // bags recorded with it keep their bytes).
    if let Some((b, sc)) = o.filter_gyro {
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            values.push((format!("filter_gyro_bias_{a}_rad_s"), f(b[i])));
        }
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            values.push((format!("filter_gyro_scale_{a}"), f(sc[i])));
        }
    }
    values
}
