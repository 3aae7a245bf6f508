//! What the pipeline gives its sinks (pure data): one processed sample ([`Output`]), the
//! start-up [`Phase`], the counters ([`PipelineStats`]) and the once-a-second diagnostics
//! [`Report`]. Its own module so that `pipeline` (which makes them) and `diagnostics`
//! (which reads outputs and makes reports) depend on it and not on each other.

use crate::core::board::{ImuSample, MagSample};
use crate::core::clock::SampleTime;
use crate::core::wire::{DecoderStats, Frame};
use nalgebra::{UnitQuaternion, Vector3};

/// Where the pipeline is in its start-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Averaging the gyro offset; no orientation yet.
    Calibrating,
    /// Publishing orientation.
    Running,
}

/// One processed sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Unwrapped frame counter.
    pub seq: u64,
    pub time: SampleTime,
    /// The raw frame.
    pub frame: Frame,
    /// Compensated inertial sample (gyro offset and temperature drift removed).
    pub imu: ImuSample,
    /// A new, calibrated magnetometer sample, if this frame completed one.
    pub mag: Option<MagSample>,
    /// Body-to-ENU orientation, once running.
    pub orientation: Option<UnitQuaternion<f64>>,
    /// Its error covariance about the ENU axes, rad^2, from the filter (Kalman); `None`:
    /// `orientation_stddev` is published.
    pub orientation_cov: Option<nalgebra::Matrix3<f64>>,
    /// The filter's own gyro estimates (Kalman): residual bias rad/s, scale errors.
    pub filter_gyro: Option<(Vector3<f64>, Vector3<f64>)>,
    pub phase: Phase,
    /// Gyro offset in use, rad/s, once known.
    pub gyro_offset_rad_s: Option<Vector3<f64>>,
    /// The filter is rejecting the magnetometer as disturbed.
    pub mag_disturbed: bool,
    /// The filter driver takes the magnetometer as dead and withholds it
    /// (`fusion::driver`: stuck while turning, or implausible for 5 s).
    pub mag_dead: bool,
    /// A diagnostics report, once per second of sample time.
    pub report: Option<Report>,
    /// Mean ADIS16350 temperature over the last [`crate::core::pipeline::TEMPERATURE_PERIOD_S`], degC, once per
    /// period (the `imu/temperature` topic).
    pub temperature_c: Option<f64>,
}

/// Counters beyond the decoder's.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PipelineStats {
    pub decoder: DecoderStats,
    /// Frames dropped as duplicates or late.
    pub stale_frames: u64,
    /// Board restarts seen (counter restarted).
    pub restarts: u64,
    /// Magnetometer samples used.
    pub mag_samples: u64,
    /// Standstill windows refused because the board moved.
    pub offset_windows_moved: u64,
    /// Filter restarts after a gap in the data that lost the state
    /// ([`crate::core::fusion::driver::GAP_LOST_RAD`]).
    pub gap_restarts: u64,
    /// Gaps in the data (steps longer than [`crate::core::pipeline::MAX_STEP_S`]) the
    /// filter bridged.
    pub gaps_bridged: u64,
    /// Samples dropped because a value was not finite after scaling.
    pub implausible_samples: u64,
    /// Magnetometer samples dropped: zero, huge or not finite.
    pub implausible_mag: u64,
    /// Filter restarts because its state was not finite.
    pub filter_faults: u64,
    /// Device clock steps that disagreed with the frame counter.
    pub clock_jumps: u64,
    /// Host clock steps of more than 1 s.
    pub host_clock_jumps: u64,
    /// Frames a v2 board marked `BUSY` (self-test, auto-null): not fused.
    pub busy_frames: u64,
}

/// Severity, as diagnostic_msgs/DiagnosticStatus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
}

/// One report.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Stamp of the sample that closed the period, s.
    pub stamp_s: f64,
    pub level: Level,
    pub message: String,
    pub values: Vec<(String, String)>,
}
