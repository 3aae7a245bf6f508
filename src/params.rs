//! Node parameters: the declared table (name, type, default, range, meaning) and the
//! loader for ROS 2 parameter files (`node_name: {ros__parameters: {...}}`, `/**`).
//!
//! Rules (as rclcpp applies them): the `/**` section applies first, then the section
//! named after the node (`trifuse`, `/trifuse` or `/<ns>/trifuse`) overrides it; other
//! nodes' sections are ignored. Inside our sections an unknown name, a wrong type or
//! an out-of-range value is refused with the file, the key and the reason. An integer
//! is accepted where a double is declared (YAML writes `2` for `2.0`).

use crate::core::board::{BoardModel, GyroRange, MagChain};
use crate::core::calib::{MagCalibration, TempCoefficients};
use crate::core::clock::TimestampSource;
use crate::core::fusion::ComplementaryParams;
use crate::core::fusion::{FilterConfig, FilterKind};
use crate::core::pipeline::{GyroOffsetMode, PipelineConfig};
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A parameter value (the ROS 2 parameter types this node uses).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Double(f64),
    Str(String),
    DoubleArray(Vec<f64>),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Double(d) => write!(f, "{d}"),
            Value::Str(s) => write!(f, "{s:?}"),
            Value::DoubleArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// Declared type and constraint of a parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    Bool,
    Int {
        min: i64,
        max: i64,
        allowed: &'static [i64],
    },
    Double {
        min: f64,
        max: f64,
    },
    Str {
        allowed: &'static [&'static str],
    },
    /// Doubles; `lens` lists the accepted lengths; each element within [min, max].
    DoubleArray {
        lens: &'static [usize],
        min: f64,
        max: f64,
    },
}

/// One declared parameter.
#[derive(Debug, Clone)]
pub struct Spec {
    pub name: &'static str,
    pub kind: Kind,
    pub default: Value,
    pub description: &'static str,
    /// A remote set may change it while the node runs (`ros::param_services`): only the
    /// parameters that shape the published messages. The others configure the port, the
    /// pipeline or the filter, built once at start-up; their descriptors say read_only.
    pub runtime: bool,
}

impl Spec {
    /// Settable while running.
    fn at_runtime(self) -> Self {
        Spec {
            runtime: true,
            ..self
        }
    }
}

fn d(name: &'static str, min: f64, max: f64, default: f64, description: &'static str) -> Spec {
    Spec {
        name,
        kind: Kind::Double { min, max },
        default: Value::Double(default),
        description,
        runtime: false,
    }
}
fn arr(
    name: &'static str,
    lens: &'static [usize],
    lim: f64,
    default: Vec<f64>,
    description: &'static str,
) -> Spec {
    Spec {
        name,
        kind: Kind::DoubleArray {
            lens,
            min: -lim,
            max: lim,
        },
        default: Value::DoubleArray(default),
        description,
        runtime: false,
    }
}

/// Every parameter of the node. `config/trifuse.yaml` lists the same set with defaults.
pub fn specs() -> Vec<Spec> {
    let g = crate::core::board::adis16350::default_gyr_temp_coeff();
    let a = crate::core::board::adis16350::default_acc_temp_coeff();
    let chain = MagChain::default();
    // The filters' and the pipeline's defaults are written once, where their structs
    // document them (VQF-style: meaning, unit, range, default); the table takes them.
    // (Not from `PipelineConfig::default()`: its board model parses the axis map, and the
    // table is read on every set.)
    let (k, c) = (
        crate::core::fusion::KalmanParams::default(),
        ComplementaryParams::default(),
    );
    let standstill_window_s = crate::core::pipeline::STANDSTILL_WINDOW_S;
    vec![
        Spec { name: "frame_id", kind: Kind::Str { allowed: &[] }, default: Value::Str("imu_link".into()),
            description: "frame_id of every published message (REP-145 default imu_link)", runtime: true },
        Spec { name: "world_frame", kind: Kind::Str { allowed: &["enu", "ned"] }, default: Value::Str("enu".into()),
            description: "world frame of imu/data: enu (REP-103, body x forward y left z up) or ned (body forward-right-down; vectors (x, -y, -z))", runtime: true },
        arr("mounting_rpy_deg", &[3], 360.0, vec![0.0; 3],
            "board-to-body mounting rotation, roll pitch yaw about fixed x y z (URDF rpy), deg; published vectors and orientation are the body's").at_runtime(),
        Spec { name: "service_mapping", kind: Kind::Str { allowed: &["enhanced", "cyclone"] }, default: Value::Str("enhanced".into()),
            description: "request/reply mapping of ~/calibrate_gyro and ~/reset: enhanced (rmw_fastrtps clients, ROS 2's default) or cyclone (rmw_cyclonedds clients)", runtime: false },
        Spec { name: "transport", kind: Kind::Str { allowed: &["auto", "dds", "zenoh"] }, default: Value::Str("auto".into()),
            description: "the middleware: dds, zenoh (rmw_zenoh's mapping; a build with the zenoh feature), or auto: zenoh when RMW_IMPLEMENTATION=rmw_zenoh_cpp, else dds; --transport overrides it", runtime: false },
        Spec { name: "publish_tf", kind: Kind::Bool, default: Value::Bool(false),
            description: "broadcast the orientation on /tf as fixed_frame -> frame_id (rotation only), at 102.4 Hz", runtime: false },
        Spec { name: "fixed_frame", kind: Kind::Str { allowed: &[] }, default: Value::Str("odom".into()),
            description: "parent frame of the /tf transform (as imu_filter_madgwick's fixed_frame)", runtime: false },
        Spec { name: "filter", kind: Kind::Str { allowed: &FilterKind::NAMES }, default: Value::Str("kalman".into()),
            description: "orientation filter: kalman (MEKF with gyro bias, optional gyro scale; BROAD 9D 1.96 / 6D 2.42 deg against VQF's 2.36 / 2.43, docs/fusion.md) or complementary (the seed's, Fig. 9, on quaternions; BROAD 2.27 / 2.38 deg)", runtime: false },
        Spec { name: "timestamp_source", kind: Kind::Str { allowed: &["device", "receive"] }, default: Value::Str("device".into()),
            description: "stamps from the board's sample clock mapped to host time (device) or the host receive time (receive)", runtime: false },
        Spec { name: "use_sim_time", kind: Kind::Bool, default: Value::Bool(false),
            description: "take time from /clock (rosgraph_msgs/Clock) instead of the system clock", runtime: false },
        Spec { name: "calibration_file", kind: Kind::Str { allowed: &[] }, default: Value::Str(String::new()),
            description: "calibration file written by `trifuse calibrate` (its values replace the parameters); empty: none", runtime: false },
        Spec { name: "bag_compression", kind: Kind::Str { allowed: &crate::bag::writer::Compression::NAMES }, default: Value::Str("zstd".into()),
            description: "chunk compression of recorded bags: zstd level 1 (smallest), lz4 (faster, 14 % larger) or none (fastest; docs/profile.md)", runtime: false },
        Spec { name: "port", kind: Kind::Str { allowed: &[] }, default: Value::Str("/dev/trifuse".into()),
            description: "serial device of the board (`trifuse run`, `trifuse_node`); /dev/trifuse is the link config/99-trifuse.rules makes; `run --port` overrides it", runtime: false },
        Spec { name: "baud", kind: Kind::Int { min: 9600, max: 4_000_000, allowed: &[9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600] }, default: Value::Int(460_800),
            description: "UART baud rate; the firmware sends at 460800 (firmware/PROTOCOL.md); `run --baud` overrides it", runtime: false },
        Spec { name: "record", kind: Kind::Str { allowed: &[] }, default: Value::Str(String::new()),
            description: "record a bag while running: a .mcap file, else a rosbag2 directory; empty: no recording; `run --record` overrides it", runtime: false },
        Spec { name: "max_bag_size", kind: Kind::Int { min: 0, max: i64::MAX, allowed: &[] }, default: Value::Int(0),
            description: "split a recorded bag directory into NAME_0.mcap, NAME_1.mcap, ... when a file reaches this many bytes (as ros2 bag record --max-bag-size); 0: no limit", runtime: false },
        Spec { name: "max_bag_duration", kind: Kind::Int { min: 0, max: 365 * 86_400, allowed: &[] }, default: Value::Int(0),
            description: "split a recorded bag directory when a file spans this many seconds of receive time (as ros2 bag record --max-bag-duration); 0: no limit", runtime: false },
        Spec { name: "no_publish", kind: Kind::Bool, default: Value::Bool(false),
            description: "record only: open no DDS participant; `run --no-publish` overrides it", runtime: false },
        Spec { name: "foxglove_port", kind: Kind::Int { min: 0, max: 65535, allowed: &[] }, default: Value::Int(0),
            description: "serve a live view to Foxglove (WebSocket, foxglove.sdk.v1) on 127.0.0.1 at this port (Foxglove's is 8765); 0: off; `--foxglove ADDR:PORT` overrides it (another interface only when asked)", runtime: false },
        Spec { name: "lifecycle", kind: Kind::Bool, default: Value::Bool(false),
            description: "managed node: start unconfigured and follow lifecycle_msgs ~/change_state (configure opens the port, activate publishes and records, deactivate stops, cleanup closes the port, shutdown exits)", runtime: false },
        Spec { name: "reconnect", kind: Kind::Bool, default: Value::Bool(true),
            description: "keep retrying when the port is missing at start or is lost (unplugged)", runtime: false },
        d("reconnect_max_backoff_s", 0.05, 60.0, 2.0, "longest wait between reconnect attempts, s (starts at 0.1 s, doubling)"),
        Spec { name: "gyro_range_dps", kind: Kind::Int { min: 75, max: 300, allowed: &[75, 150, 300] }, default: Value::Int(300),
            description: "ADIS16350 gyro range set in SENS_AVG, deg/s: 75, 150 or 300; a v2 board is set to it at connect and on a run-time set (the board's answer decides the set)", runtime: true },
        Spec { name: "device_commands", kind: Kind::Bool, default: Value::Bool(true),
            description: "talk to a protocol v2 board: set it to output_rate_hz, gyro_range_dps, sensor_filter_taps and mag_rate_hz at connect and after every reconnect, and serve ~/self_test and ~/gyro_autonull; false: leave the board as it is", runtime: false },
        d("output_rate_hz", 0.8, 819.2, crate::core::wire::NOMINAL_FRAME_RATE_HZ,
            "board sample rate, frames/s, set in SMPL_PRD on a v2 board: the nearest of 1638.4/(N+1) and 52.85/(N+1) (100 gives 102.4); firmware/PROTOCOL.md").at_runtime(),
        Spec { name: "sensor_filter_taps", kind: Kind::Int { min: 1, max: 64, allowed: &[1, 2, 4, 8, 16, 32, 64] }, default: Value::Int(4),
            description: "ADIS16350 FIR filter taps set in SENS_AVG on a v2 board: 1..64, powers of 2 (4 is the part's default, f-3dB = rate/12; more taps, more delay: (taps+1)/2 samples)", runtime: true },
        d("mag_rate_hz", 2.0, 30.0, 27.3,
            "magnetometer sample rate on a v2 board, Hz: the nearest of 2.7, 3.3, 13.7, 27.3 (AD7706 at 50, 60, 250, 500 Hz; slower is less noisy)").at_runtime(),
        d("gyro_offset_window_s", 0.1, 3600.0, standstill_window_s,
            "standstill averaging time for the start-up gyro offset, s (the seed's Allan minimum is 300 s)"),
        d("gyro_offset_max_rms_dps", 0.01, 100.0, crate::core::pipeline::STANDSTILL_MAX_RMS_DPS,
            "largest gyro rms about the mean that still counts as standstill, deg/s"),
        arr("gyro_offset_rad_s", &[0, 3], 1.0, vec![],
            "stored gyro offset, rad/s, body x y z; empty: measure at standstill on start-up"),
        arr("gyro_temp_coeff_rad_s_per_c", &[3], 0.1, vec![g.x, g.y, g.z],
            "gyro drift per degC from 25 degC, rad/s/degC, body x y z (seed eq. 1)"),
        arr("accel_temp_coeff_m_s2_per_c", &[3], 1.0, vec![a.x, a.y, a.z],
            "accelerometer drift per degC from 25 degC, m/s^2/degC, body x y z (seed eq. 3)"),
        arr("mag_hard_iron_t", &[3], 1e-3, vec![0.0; 3], "hard-iron offset removed from the field, T, body x y z"),
        arr("mag_soft_iron", &[9], 10.0, vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            "soft-iron correction matrix, row-major 3x3, applied after the hard-iron offset"),
        d("mag_adc_vref_v", 1.0, 3.5, chain.vref_v, "AD7706 reference voltage, V"),
        Spec { name: "mag_adc_pga_gain", kind: Kind::Int { min: 1, max: 128, allowed: &[1, 2, 4, 8, 16, 32, 64, 128] },
            default: Value::Int(chain.pga_gain as i64), description: "AD7706 PGA gain", runtime: false },
        d("mag_inamp_gain", 1.0, 10000.0, chain.inamp_gain, "instrumentation-amplifier gain before the ADC"),
        d("mag_bridge_supply_v", 1.0, 12.0, chain.bridge_supply_v, "HMC1043 bridge supply, V"),
        d("mag_sensitivity_mv_per_v_per_gauss", 0.1, 10.0, chain.sensitivity_mv_per_v_per_gauss,
            "HMC1043 bridge sensitivity, mV per V of supply per gauss"),
        d("complementary_tilt_tau_s", 0.01, 1000.0, c.tilt_tau_s,
            "complementary filter: time constant of the tilt correction, s (gain k = dt/(tau+dt))"),
        d("complementary_heading_tau_s", 0.01, 1000.0, c.heading_tau_s,
            "complementary filter: time constant of the heading correction, s"),
        d("complementary_acc_reject_m_s2", 0.01, 100.0, c.acc_reject_m_s2,
            "complementary filter: largest deviation of |specific force| from g still used for tilt, m/s^2"),
        d("magnetic_declination_rad", -std::f64::consts::PI, std::f64::consts::PI, c.declination_rad,
            "magnetic declination, east positive, rad (0: heading relative to magnetic north)"),
        d("mag_latency_s", 0.0, 0.5, crate::core::pipeline::MAG_LATENCY_S,
            "age of a magnetometer sample when its frame arrives, s (the firmware's mid-cycle: 16 frames)"),
        d("mag_norm_tolerance", 0.0, 10.0, c.mag_norm_tolerance,
            "magnetic disturbance gate: largest relative change of the field norm (0 = off)"),
        d("mag_dip_tolerance_deg", 0.0, 90.0, c.mag_dip_tolerance_rad.to_degrees(),
            "magnetic disturbance gate: largest change of the dip angle, deg (0 = off)"),
        d("mag_reject_timeout_s", 0.001, 3600.0, c.mag_reject_timeout_s,
            "complementary filter: longest time a disturbed field is left out, s (a budget that starts spent and is earned by undisturbed time); after it the field is used at half the gain, unless no place on Earth has its norm"),
        d("kalman_gyr_noise_rad_s_sqrt_hz", 1e-6, 1.0, k.gyr_noise_rad_s_sqrt_hz,
            "Kalman filter: gyro noise density, rad/s/sqrt(Hz)"),
        d("kalman_bias_walk_rad_s_sqrt_s", 0.0, 0.1, k.bias_walk_rad_s_sqrt_s,
            "Kalman filter: gyro bias random walk, rad/s/sqrt(s) (how fast the bias may wander)"),
        d("kalman_bias_init_rad_s", 1e-6, 1.0, k.bias_init_rad_s,
            "Kalman filter: initial gyro bias uncertainty, rad/s"),
        d("kalman_acc_noise_rad_sqrt_s", 1e-6, 10.0, k.acc_noise_rad_sqrt_s,
            "Kalman filter: gravity-direction noise density of the low-passed accelerometer, rad*sqrt(s) (tilt time constant = this / gyro noise)"),
        d("kalman_acc_reject_m_s2", 0.01, 100.0, k.acc_reject_m_s2,
            "Kalman filter: largest deviation of |specific force| from g still used, m/s^2"),
        d("kalman_bias_acc_max_m_s2", 0.0, 100.0, k.bias_acc_max_m_s2,
            "Kalman filter: the accelerometer corrects the gyro bias only while the rms deviation of the specific force from its low-pass (the vector, world frame) over 1 s, beyond its rms at rest, stays below this, m/s^2 (0 = always)"),
        d("kalman_acc_lowpass_tau_s", 0.0, 10.0, k.acc_lowpass_tau_s,
            "Kalman filter: time constant of the specific force's low-pass in the world frame, s (0 = off)"),
        d("kalman_mag_noise_rad_sqrt_s", 1e-6, 100.0, k.mag_noise_rad_sqrt_s,
            "Kalman filter: heading noise density of the magnetometer, rad*sqrt(s)"),
        d("kalman_mag_norm_tolerance", 0.0, 10.0, k.mag_norm_tolerance,
            "Kalman filter: magnetic disturbance gate, largest relative change of the field norm (0 = off)"),
        d("kalman_mag_dip_tolerance_deg", 0.0, 90.0, k.mag_dip_tolerance_rad.to_degrees(),
            "Kalman filter: magnetic disturbance gate, largest change of the dip angle, deg (0 = off)"),
        d("kalman_mag_reject_timeout_s", 0.001, 1e6, k.mag_reject_timeout_s,
            "Kalman filter: longest time a disturbed field is left out, s (a budget that starts spent and is earned by undisturbed time); after it the field is used with its noise doubled, unless no place on Earth has its norm"),
        d("kalman_mag_new_time_s", 0.001, 1e6, k.mag_new_time_s,
            "Kalman filter: rotation time a new field must keep its norm and dip before it becomes the reference, s"),
        d("kalman_mag_ref_tau_s", 0.0, 1e6, k.mag_ref_tau_s,
            "Kalman filter: time constant with which the field's reference norm and dip follow the accepted field, s (0 = the first field stays the reference)"),
        d("kalman_rest_gyr_dps", 0.0, 100.0, k.rest_gyr_rad_s.to_degrees(),
            "Kalman filter: rest detection, largest rms deviation of the rate from its 0.5 s mean, deg/s (variation, not size: any bias is found at rest)"),
        d("kalman_rest_acc_m_s2", 0.0, 10.0, k.rest_acc_m_s2,
            "Kalman filter: rest detection, largest rms deviation of the specific force from its 0.5 s mean, m/s^2"),
        d("kalman_rest_time_s", 0.01, 600.0, k.rest_time_s,
            "Kalman filter: rest detection, time the board must stay still, s"),
        d("kalman_gyr_scale_max", 0.0, 0.1, k.gyr_scale_max,
            "Kalman filter: largest gyro scale-factor error estimated per axis, fraction (also its prior standard deviation; 0 = no scale estimation)"),
        Spec { name: "kalman_decouple_heading", kind: Kind::Bool, default: Value::Bool(true),
            description: "Kalman filter: the accelerometer corrects no heading and the magnetometer nothing but the heading", runtime: false },
        d("angular_velocity_stddev", 0.0, 10.0, 0.0105, "gyro noise for angular_velocity_covariance, rad/s (0.6 deg/s)").at_runtime(),
        d("linear_acceleration_stddev", 0.0, 100.0, 0.343, "accelerometer noise for linear_acceleration_covariance, m/s^2 (35 mg)").at_runtime(),
        d("magnetic_field_stddev", 0.0, 1e-3, 2e-8, "magnetometer noise for magnetic_field_covariance, T").at_runtime(),
        d("orientation_stddev", 0.0, 3.2, 0.01, "orientation uncertainty for orientation_covariance, rad").at_runtime(),
    ]
}

/// Why a parameter file or value was refused.
#[derive(Debug, Error)]
pub enum ParamError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: not valid YAML: {source}")]
    Yaml {
        file: PathBuf,
        source: serde_yaml::Error,
    },
    #[error("{file}: {reason}")]
    Layout { file: PathBuf, reason: String },
    #[error("{file}: parameter '{key}': {reason}")]
    Value {
        file: PathBuf,
        key: String,
        reason: Box<ValueError>,
    },
}

/// Validated parameter values, every declared name present.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    values: BTreeMap<&'static str, Value>,
    /// `qos_overrides.<topic>.publisher.<policy>` (rclcpp's names; `ros::qos`), checked.
    qos: BTreeMap<String, Value>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            values: specs().into_iter().map(|s| (s.name, s.default)).collect(),
            qos: BTreeMap::new(),
        }
    }
}

/// Why a value is refused for a parameter (the message a file, `-p` or a remote set
/// gets back).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ValueError {
    #[error("unknown parameter")]
    Unknown,
    #[error("{value} is not one of {allowed}")]
    NotAllowed { value: String, allowed: String },
    #[error("{value} is outside [{min}, {max}]")]
    OutOfRange {
        value: String,
        min: String,
        max: String,
    },
    #[error("has {got} elements, expected {expected}")]
    Length { got: usize, expected: String },
    #[error("element {value} is outside [{min}, {max}]")]
    ElementOutOfRange { value: f64, min: f64, max: f64 },
    #[error("wrong type: expected {expected}, got {got}")]
    Type {
        expected: &'static str,
        got: &'static str,
    },
    #[error("{0} is out of range for a double (|x| < 1.8e308)")]
    DoubleOverflow(String),
    #[error("array element {0} is not a number")]
    NotANumber(String),
    #[error("no value")]
    Missing,
    #[error("unsupported value {0} (nested maps are not parameters)")]
    Unsupported(String),
    #[error(transparent)]
    SoftIron(#[from] crate::core::calib::mag_iron::SoftIronError),
    #[error(transparent)]
    QosOverride(#[from] QosOverrideError),
}

fn out_of_range(
    value: impl fmt::Display,
    min: impl fmt::Display,
    max: impl fmt::Display,
) -> ValueError {
    ValueError::OutOfRange {
        value: value.to_string(),
        min: min.to_string(),
        max: max.to_string(),
    }
}

fn check(spec: &Spec, v: &Value) -> Result<Value, ValueError> {
    match (&spec.kind, v) {
        (Kind::Bool, Value::Bool(_)) => Ok(v.clone()),
        (Kind::Int { min, max, allowed }, Value::Int(i)) => {
            if !allowed.is_empty() && !allowed.contains(i) {
                Err(ValueError::NotAllowed {
                    value: i.to_string(),
                    allowed: format!("{allowed:?}"),
                })
            } else if i < min || i > max {
                Err(out_of_range(i, min, max))
            } else {
                Ok(v.clone())
            }
        }
        (Kind::Double { min, max }, Value::Double(_) | Value::Int(_)) => {
            let x = as_f64(v);
            if !x.is_finite() || x < *min || x > *max {
                Err(out_of_range(x, min, max))
            } else {
                Ok(Value::Double(x))
            }
        }
        (Kind::Str { allowed }, Value::Str(s)) => {
            if !allowed.is_empty() && !allowed.contains(&s.as_str()) {
                Err(ValueError::NotAllowed {
                    value: format!("{s:?}"),
                    allowed: format!("{allowed:?}"),
                })
            } else {
                Ok(v.clone())
            }
        }
        (Kind::DoubleArray { lens, min, max }, Value::DoubleArray(xs)) => {
            if !lens.contains(&xs.len()) {
                Err(ValueError::Length {
                    got: xs.len(),
                    expected: lens
                        .iter()
                        .map(|l| l.to_string())
                        .collect::<Vec<_>>()
                        .join(" or "),
                })
            } else if let Some(x) = xs
                .iter()
                .find(|x| !x.is_finite() || **x < *min || **x > *max)
            {
                Err(ValueError::ElementOutOfRange {
                    value: *x,
                    min: *min,
                    max: *max,
                })
            } else {
                Ok(v.clone())
            }
        }
        (kind, v) => Err(ValueError::Type {
            expected: kind_name(kind),
            got: value_type(v),
        }),
    }
}

fn as_f64(v: &Value) -> f64 {
    match v {
        Value::Double(x) => *x,
        Value::Int(i) => *i as f64,
        _ => f64::NAN,
    }
}

fn kind_name(k: &Kind) -> &'static str {
    match k {
        Kind::Bool => "bool",
        Kind::Int { .. } => "integer",
        Kind::Double { .. } => "double",
        Kind::Str { .. } => "string",
        Kind::DoubleArray { .. } => "double array",
    }
}
fn value_type(v: &Value) -> &'static str {
    match v {
        Value::Bool(_) => "bool",
        Value::Int(_) => "integer",
        Value::Double(_) => "double",
        Value::Str(_) => "string",
        Value::DoubleArray(_) => "array",
    }
}

fn from_yaml(y: &serde_yaml::Value) -> Result<Value, ValueError> {
    use serde_yaml::Value as Y;
    Ok(match y {
        Y::Bool(b) => Value::Bool(*b),
        Y::Number(n) if n.is_i64() => Value::Int(n.as_i64().unwrap_or_default()),
        Y::Number(n) => Value::Double(n.as_f64().unwrap_or(f64::NAN)),
        // YAML leaves a number too large for a double (1e400) as a string: say so.
        Y::String(s)
            if s.trim().parse::<f64>().is_ok_and(|x| x.is_infinite())
                && s.trim().bytes().any(|b| b.is_ascii_digit()) =>
        {
            return Err(ValueError::DoubleOverflow(s.clone()));
        }
        Y::String(s) => Value::Str(s.clone()),
        Y::Sequence(items) => Value::DoubleArray(
            items
                .iter()
                .map(|i| match i {
                    Y::Number(n) => n
                        .as_f64()
                        .ok_or_else(|| ValueError::NotANumber(format!("{n:?}"))),
                    other => Err(ValueError::NotANumber(format!("{other:?}"))),
                })
                .collect::<Result<_, _>>()?,
        ),
        Y::Null => return Err(ValueError::Missing),
        other => return Err(ValueError::Unsupported(format!("{other:?}"))),
    })
}

/// Why a `qos_overrides.` parameter was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum QosOverrideError {
    #[error("expected qos_overrides.<topic>.publisher.<policy>")]
    Shape,
    #[error("'{0}': this node only publishes these topics (expected '.publisher.')")]
    NotPublisher(String),
    #[error("topic '{0}' must be the fully resolved name (starting with '/')")]
    Relative(String),
    #[error("policy '{0}' cannot be overridden here (reliability, durability, history or depth)")]
    Policy(String),
    #[error("depth {0} is outside [1, 100000]")]
    DepthRange(i64),
    #[error("depth must be an integer, got {0}")]
    DepthType(String),
    #[error("{value} is not one of {allowed:?}")]
    Keyword {
        value: String,
        allowed: &'static [&'static str],
    },
}

/// Parses and checks `qos_overrides.<topic>.publisher.<policy>` with its value (a
/// string, or an integer for `depth`); what it means is `iface::qos`.
pub fn parse_qos_override(
    name: &str,
    value: &Value,
) -> Result<crate::iface::qos::Override, QosOverrideError> {
    use crate::iface::qos::{Override, Policy, PREFIX};
    let rest = name.strip_prefix(PREFIX).ok_or(QosOverrideError::Shape)?;
    let (head, policy_name) = rest.rsplit_once('.').ok_or(QosOverrideError::Shape)?;
    let (topic, entity) = head.rsplit_once('.').ok_or(QosOverrideError::Shape)?;
    if entity != "publisher" {
        return Err(QosOverrideError::NotPublisher(entity.into()));
    }
    if !topic.starts_with('/') {
        return Err(QosOverrideError::Relative(topic.into()));
    }
    let (_, policy, allowed) = Policy::ALL
        .iter()
        .find(|(n, _, _)| *n == policy_name)
        .ok_or_else(|| QosOverrideError::Policy(policy_name.into()))?;
    let value = match (policy, value) {
        (Policy::Depth, Value::Int(d)) if (1..=100_000).contains(d) => d.to_string(),
        (Policy::Depth, Value::Int(d)) => return Err(QosOverrideError::DepthRange(*d)),
        (Policy::Depth, v) => return Err(QosOverrideError::DepthType(v.to_string())),
        (_, Value::Str(s)) if allowed.contains(&s.as_str()) => s.clone(),
        (_, v) => {
            return Err(QosOverrideError::Keyword {
                value: v.to_string(),
                allowed,
            })
        }
    };
    Ok(Override {
        topic: topic.to_string(),
        policy: *policy,
        value,
    })
}

impl Params {
    /// Sets one parameter by name (from a file, `-p name:=value` or a remote set).
    pub fn set(&mut self, name: &str, v: &Value) -> Result<(), ValueError> {
        if name.starts_with(crate::iface::qos::PREFIX) {
            parse_qos_override(name, v)?;
            self.qos.insert(name.to_string(), v.clone());
            return Ok(());
        }
        let spec = specs()
            .into_iter()
            .find(|s| s.name == name)
            .ok_or(ValueError::Unknown)?;
        let checked = check(&spec, v)?;
        // The same check as the calibration file's key (a singular matrix drops every
        // field sample).
        if let (Value::DoubleArray(m), "mag_soft_iron") = (&checked, spec.name) {
            crate::core::calib::mag_iron::check_soft_iron(m)?;
        }
        self.values.insert(spec.name, checked);
        Ok(())
    }

    /// Chooses the filter (`trifuse eval --filter`), checked as the `filter` parameter.
    pub fn set_filter(&mut self, name: &str) -> Result<(), ValueError> {
        self.set("filter", &Value::Str(name.to_string()))
    }

    /// The QoS override parameters, parsed (each was checked when it was set).
    pub fn qos_overrides(&self) -> Vec<crate::iface::qos::Override> {
        self.qos
            .iter()
            .filter_map(|(k, v)| parse_qos_override(k, v).ok())
            .collect()
    }
    /// Sets one parameter from a YAML value (`-p name:=value`).
    pub fn set_yaml(&mut self, name: &str, v: &serde_yaml::Value) -> Result<(), ValueError> {
        let v = from_yaml(v)?;
        self.set(name, &v)
    }

    pub fn get(&self, name: &str) -> Option<&Value> {
        self.values.get(name)
    }

    /// Applies a parameter file's sections for node `node_name` in namespace `ns`.
    pub fn load_file(&mut self, file: &Path, node_name: &str, ns: &str) -> Result<(), ParamError> {
        let text = std::fs::read_to_string(file).map_err(|source| ParamError::Read {
            file: file.into(),
            source,
        })?;
        self.load_str(&text, file, node_name, ns)
    }

    pub fn load_str(
        &mut self,
        text: &str,
        file: &Path,
        node_name: &str,
        ns: &str,
    ) -> Result<(), ParamError> {
        let layout = |reason: String| ParamError::Layout {
            file: file.into(),
            reason,
        };
        let doc: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|source| ParamError::Yaml {
                file: file.into(),
                source,
            })?;
        let serde_yaml::Value::Mapping(top) = doc else {
            return Err(layout(
                "top level must map node names to {ros__parameters: ...}".into(),
            ));
        };
        let ns = ns.trim_end_matches('/');
        let full = format!("{ns}/{node_name}");
        let names = [
            "/**".to_string(),
            node_name.to_string(),
            full.clone(),
            full.trim_start_matches('/').to_string(),
        ];
        // /** first, then the node's own sections, as rclcpp orders them.
        let mut matched = false;
        for wanted in names
            .iter()
            .enumerate()
            .filter(|(i, n)| *i == 0 || !names[..*i].contains(n))
            .map(|(_, n)| n)
        {
            for (k, section) in &top {
                let Some(k) = k.as_str() else {
                    return Err(layout(format!("section name {k:?} is not a string")));
                };
                if k != wanted {
                    continue;
                }
                matched = true;
                let params = section
                    .get("ros__parameters")
                    .ok_or_else(|| layout(format!("section '{k}' has no ros__parameters")))?;
                let serde_yaml::Value::Mapping(params) = params else {
                    return Err(layout(format!("'{k}.ros__parameters' must be a map")));
                };
                for (pk, pv) in params {
                    let key = pk.as_str().unwrap_or_default().to_string();
                    let err = |reason: ValueError| ParamError::Value {
                        file: file.into(),
                        key: key.clone(),
                        reason: Box::new(reason),
                    };
                    let v = from_yaml(pv).map_err(err)?;
                    self.set(&key, &v).map_err(err)?;
                }
            }
        }
        if !matched {
            return Err(layout(format!(
                "no section for this node: expected '/**', '{node_name}' or '{full}'"
            )));
        }
        Ok(())
    }

    /// A parameter file (`trifuse: ros__parameters:`) holding every value, exactly
    /// (floats are written in shortest round-trip form). Stored in bags for replay.
    pub fn to_yaml(&self) -> String {
        use serde_yaml::{Mapping, Value as Y};
        let mut m = Mapping::new();
        let qos = self.qos.iter().map(|(k, v)| (k.as_str(), v));
        for (k, v) in self.values.iter().map(|(k, v)| (*k, v)).chain(qos) {
            let y = match v {
                Value::Bool(b) => Y::Bool(*b),
                Value::Int(i) => Y::Number((*i).into()),
                Value::Double(x) => Y::Number((*x).into()),
                Value::Str(s) => Y::String(s.clone()),
                Value::DoubleArray(xs) => {
                    Y::Sequence(xs.iter().map(|x| Y::Number((*x).into())).collect())
                }
            };
            m.insert(Y::String(k.into()), y);
        }
        let mut inner = Mapping::new();
        inner.insert(Y::String("ros__parameters".into()), Y::Mapping(m));
        let mut top = Mapping::new();
        top.insert(Y::String("trifuse".into()), Y::Mapping(inner));
        serde_yaml::to_string(&Y::Mapping(top)).unwrap_or_default()
    }

    /// The value of a declared parameter. Every declared parameter always has one (the
    /// defaults fill what a file leaves out), so a miss, or a value of another kind, is
    /// a name or type in this loader that does not match `specs()`: a bug here, never
    /// user input, and `settings_read_declared_names_of_their_kind` finds it.
    fn declared(&self, name: &str, kind: &str) -> &Value {
        match self.values.get(name) {
            Some(v) => v,
            None => panic!("params: {name:?} is read as {kind} but not declared in specs()"),
        }
    }
    fn mismatch(name: &str, kind: &str) -> ! {
        panic!("params: {name:?} is read as {kind} but declared as another kind in specs()")
    }
    fn f(&self, name: &str) -> f64 {
        match self.declared(name, "a double") {
            v @ (Value::Double(_) | Value::Int(_)) => as_f64(v),
            _ => Self::mismatch(name, "a double"),
        }
    }
    fn v3(&self, name: &str) -> Vector3<f64> {
        match self.declared(name, "a 3-vector") {
            Value::DoubleArray(v) if v.len() == 3 => Vector3::new(v[0], v[1], v[2]),
            Value::DoubleArray(_) => Vector3::zeros(),
            _ => Self::mismatch(name, "a 3-vector"),
        }
    }
    fn str(&self, name: &str) -> &str {
        match self.declared(name, "a string") {
            Value::Str(s) => s,
            _ => Self::mismatch(name, "a string"),
        }
    }
    fn doubles(&self, name: &str) -> &[f64] {
        match self.declared(name, "a double array") {
            Value::DoubleArray(v) => v,
            _ => Self::mismatch(name, "a double array"),
        }
    }
    fn bool(&self, name: &str) -> bool {
        match self.declared(name, "a bool") {
            Value::Bool(b) => *b,
            _ => Self::mismatch(name, "a bool"),
        }
    }
    fn int(&self, name: &str) -> i64 {
        match self.declared(name, "an integer") {
            Value::Int(i) => *i,
            _ => Self::mismatch(name, "an integer"),
        }
    }

    /// The parameters as typed settings, nested by concern. Everything outside this
    /// loader reads these, never a parameter by its name (the parameter services, which
    /// address parameters by name for remote clients, aside).
    pub fn settings(&self) -> Settings {
        let rpy = self.doubles("mounting_rpy_deg");
        let rpy = |i: usize| rpy.get(i).copied().unwrap_or(0.0);
        let path = |name: &str| {
            let v = self.str(name);
            (!v.is_empty()).then(|| std::path::PathBuf::from(v))
        };
        Settings {
            link: LinkSettings {
                port: self.str("port").to_string(),
                baud: u32::try_from(self.int("baud")).unwrap_or(crate::core::wire::BAUD_RATE),
                reconnect: self.bool("reconnect"),
                reconnect_max_backoff_s: self.f("reconnect_max_backoff_s"),
            },
            pipeline: self.pipeline_config(),
            output: OutputSettings {
                frame_id: self.str("frame_id").to_string(),
                angular_velocity_stddev: self.f("angular_velocity_stddev"),
                linear_acceleration_stddev: self.f("linear_acceleration_stddev"),
                magnetic_field_stddev: self.f("magnetic_field_stddev"),
                orientation_stddev: self.f("orientation_stddev"),
                tf_parent: self
                    .bool("publish_tf")
                    .then(|| self.str("fixed_frame").to_string()),
                mounting_rpy_deg: [rpy(0), rpy(1), rpy(2)],
                world_ned: self.str("world_frame") == "ned",
                fixed_frame: self.str("fixed_frame").to_string(),
                foxglove_port: u16::try_from(self.int("foxglove_port")).unwrap_or(0),
            },
            record: RecordSettings {
                path: path("record"),
                compression: crate::bag::writer::Compression::from_name(
                    self.str("bag_compression"),
                )
                .expect("bag_compression is checked against Compression::NAMES when set"),
                split: crate::bag::writer::Split {
                    max_bytes: u64::try_from(self.int("max_bag_size")).unwrap_or(0),
                    max_duration_ns: u64::try_from(self.int("max_bag_duration"))
                        .unwrap_or(0)
                        .saturating_mul(1_000_000_000),
                },
                no_publish: self.bool("no_publish"),
            },
            ros: RosSettings {
                use_sim_time: self.bool("use_sim_time"),
                lifecycle: self.bool("lifecycle"),
                publish_tf: self.bool("publish_tf"),
                service_mapping_cyclone: self.str("service_mapping") == "cyclone",
                transport: self.str("transport").to_string(),
                qos_overrides: self.qos_overrides(),
            },
            calibration_file: path("calibration_file"),
            gyro_offset_max_rms_rad_s: self.f("gyro_offset_max_rms_dps").to_radians(),
            device: self.device_config(),
            device_commands: self.bool("device_commands"),
        }
    }

    /// The configuration a v2 board is set to: `output_rate_hz`, `gyro_range_dps`,
    /// `sensor_filter_taps`, `mag_rate_hz` as register values.
    pub fn device_config(&self) -> crate::core::wire::DeviceConfig {
        use crate::core::wire as w;
        let taps = self.int("sensor_filter_taps").max(1) as u64;
        crate::core::wire::DeviceConfig {
            smpl_prd: w::smpl_prd_for_rate(self.f("output_rate_hz")),
            sens_avg: w::sens_avg(
                u16::try_from(self.int("gyro_range_dps")).unwrap_or(300),
                taps.trailing_zeros() as u8,
            ),
            mag_rate: w::mag_rate_code(self.f("mag_rate_hz")),
        }
    }

    /// The filter concern: which filter, and both filters' parameters.
    pub fn filter_config(&self) -> FilterConfig {
        FilterConfig {
            kind: FilterKind::from_name(self.str("filter"))
                .expect("filter is checked against FilterKind::NAMES when set"),
            complementary: ComplementaryParams {
                tilt_tau_s: self.f("complementary_tilt_tau_s"),
                heading_tau_s: self.f("complementary_heading_tau_s"),
                declination_rad: self.f("magnetic_declination_rad"),
                acc_reject_m_s2: self.f("complementary_acc_reject_m_s2"),
                mag_norm_tolerance: self.f("mag_norm_tolerance"),
                mag_dip_tolerance_rad: self.f("mag_dip_tolerance_deg").to_radians(),
                mag_reject_timeout_s: self.f("mag_reject_timeout_s"),
            },
            kalman: crate::core::fusion::KalmanParams {
                gyr_noise_rad_s_sqrt_hz: self.f("kalman_gyr_noise_rad_s_sqrt_hz"),
                bias_walk_rad_s_sqrt_s: self.f("kalman_bias_walk_rad_s_sqrt_s"),
                bias_init_rad_s: self.f("kalman_bias_init_rad_s"),
                acc_noise_rad_sqrt_s: self.f("kalman_acc_noise_rad_sqrt_s"),
                acc_reject_m_s2: self.f("kalman_acc_reject_m_s2"),
                bias_acc_max_m_s2: self.f("kalman_bias_acc_max_m_s2"),
                acc_lowpass_tau_s: self.f("kalman_acc_lowpass_tau_s"),
                mag_noise_rad_sqrt_s: self.f("kalman_mag_noise_rad_sqrt_s"),
                mag_norm_tolerance: self.f("kalman_mag_norm_tolerance"),
                mag_dip_tolerance_rad: self.f("kalman_mag_dip_tolerance_deg").to_radians(),
                mag_reject_timeout_s: self.f("kalman_mag_reject_timeout_s"),
                mag_ref_tau_s: self.f("kalman_mag_ref_tau_s"),
                mag_new_time_s: self.f("kalman_mag_new_time_s"),
                declination_rad: self.f("magnetic_declination_rad"),
                rest_gyr_rad_s: self.f("kalman_rest_gyr_dps").to_radians(),
                rest_acc_m_s2: self.f("kalman_rest_acc_m_s2"),
                rest_time_s: self.f("kalman_rest_time_s"),
                decouple_heading: self.bool("kalman_decouple_heading"),
                gyr_scale_max: self.f("kalman_gyr_scale_max"),
            },
        }
    }

    /// The pipeline configuration these parameters describe.
    pub fn pipeline_config(&self) -> PipelineConfig {
        let soft = match self.values.get("mag_soft_iron") {
            Some(Value::DoubleArray(v)) if v.len() == 9 => Matrix3::from_row_slice(v),
            _ => Matrix3::identity(),
        };
        let gyro_offset = match self.values.get("gyro_offset_rad_s") {
            Some(Value::DoubleArray(v)) if v.len() == 3 => {
                GyroOffsetMode::Stored(Vector3::new(v[0], v[1], v[2]))
            }
            _ => GyroOffsetMode::Standstill {
                window_s: self.f("gyro_offset_window_s"),
                max_rms_rad_s: self.f("gyro_offset_max_rms_dps").to_radians(),
            },
        };
        let range = match self.values.get("gyro_range_dps") {
            Some(Value::Int(i)) => GyroRange::from_dps(*i).unwrap_or_default(),
            _ => GyroRange::default(),
        };
        PipelineConfig {
            board: BoardModel {
                gyro_range: range,
                mag_chain: MagChain {
                    vref_v: self.f("mag_adc_vref_v"),
                    pga_gain: self.f("mag_adc_pga_gain"),
                    inamp_gain: self.f("mag_inamp_gain"),
                    bridge_supply_v: self.f("mag_bridge_supply_v"),
                    sensitivity_mv_per_v_per_gauss: self.f("mag_sensitivity_mv_per_v_per_gauss"),
                },
                ..BoardModel::default()
            },
            temp: TempCoefficients {
                gyr_rad_s_per_c: self.v3("gyro_temp_coeff_rad_s_per_c"),
                acc_m_s2_per_c: self.v3("accel_temp_coeff_m_s2_per_c"),
            },
            mag_cal: MagCalibration {
                hard_iron_t: self.v3("mag_hard_iron_t"),
                soft_iron: soft,
            },
            gyro_offset,
            filter: self.filter_config(),
            line_byte_time_s: 10.0 / f64::from(crate::core::wire::BAUD_RATE),
            mag_latency_s: self.f("mag_latency_s"),
            frame_rate_hz: crate::core::wire::smpl_prd_rate_hz(self.device_config().smpl_prd),
            timestamp_source: if self.str("timestamp_source") == "receive" {
                TimestampSource::Receive
            } else {
                TimestampSource::Device
            },
        }
    }
}

/// The typed settings (`Params::settings`), nested by concern. Meaning, unit, range and
/// default of each are in the parameter table (`specs`), where its name is.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub link: LinkSettings,
    /// The pipeline, with the filter concern nested where the pipeline runs it:
    /// `pipeline.filter` (`FilterConfig`: the `filter` choice, `complementary_*`,
    /// `kalman_*`; also `Params::filter_config` for `trifuse filter`).
    pub pipeline: PipelineConfig,
    pub output: OutputSettings,
    pub record: RecordSettings,
    pub ros: RosSettings,
    /// `calibration_file`; `None` when empty.
    pub calibration_file: Option<std::path::PathBuf>,
    /// `gyro_offset_max_rms_dps` in rad/s (also in `pipeline.gyro_offset` while the
    /// offset is measured at standstill; `calibrate gyro` reads it here).
    pub gyro_offset_max_rms_rad_s: f64,
    /// The registers a v2 board is set to (`Params::device_config`).
    pub device: crate::core::wire::DeviceConfig,
    /// `device_commands`: talk to a v2 board.
    pub device_commands: bool,
}

/// The serial link: `port`, `baud`, `reconnect`, `reconnect_max_backoff_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSettings {
    pub port: String,
    pub baud: u32,
    pub reconnect: bool,
    pub reconnect_max_backoff_s: f64,
}

/// The published messages: `frame_id`, the `*_stddev`, `publish_tf` + `fixed_frame`,
/// `mounting_rpy_deg`, `world_frame`.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSettings {
    pub frame_id: String,
    pub angular_velocity_stddev: f64,
    pub linear_acceleration_stddev: f64,
    pub magnetic_field_stddev: f64,
    pub orientation_stddev: f64,
    /// The `/tf` parent frame when `publish_tf`.
    pub tf_parent: Option<String>,
    pub mounting_rpy_deg: [f64; 3],
    /// `world_frame: ned`.
    pub world_ned: bool,
    /// `fixed_frame`, whether or not `/tf` is published (the live view's pose).
    pub fixed_frame: String,
    /// `foxglove_port`: the live view on loopback; 0 = off.
    pub foxglove_port: u16,
}

impl OutputSettings {
    /// What the conversion to messages needs (`hardware_id` is the source's: empty here).
    pub fn message_config(&self) -> crate::iface::convert::MessageConfig {
        let rad = |i: usize| self.mounting_rpy_deg[i].to_radians();
        crate::iface::convert::MessageConfig {
            frame_id: self.frame_id.clone(),
            angular_velocity_stddev: self.angular_velocity_stddev,
            linear_acceleration_stddev: self.linear_acceleration_stddev,
            magnetic_field_stddev: self.magnetic_field_stddev,
            orientation_stddev: self.orientation_stddev,
            hardware_id: String::new(),
            tf_parent: self.tf_parent.clone(),
            frames: crate::iface::convert::OutputFrames::new(
                [rad(0), rad(1), rad(2)],
                self.world_ned,
            ),
        }
    }
}

/// Recording: `record` (`None` when empty), `bag_compression`, `max_bag_size` and
/// `max_bag_duration`, `no_publish`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSettings {
    pub path: Option<std::path::PathBuf>,
    pub compression: crate::bag::writer::Compression,
    pub split: crate::bag::writer::Split,
    pub no_publish: bool,
}

/// The node on the graph: `use_sim_time`, `lifecycle`, `publish_tf`, `service_mapping`,
/// the `qos_overrides.` parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RosSettings {
    pub use_sim_time: bool,
    pub lifecycle: bool,
    pub publish_tf: bool,
    pub service_mapping_cyclone: bool,
    /// `auto`, `dds` or `zenoh` (`app::middleware::Transport::select`).
    pub transport: String,
    pub qos_overrides: Vec<crate::iface::qos::Override>,
}

#[cfg(test)]
mod tests {
    /// Every name the loader reads is declared, with the kind it is read as: building
    /// the settings from the defaults and from the shipped file reads each of them.
    #[test]
    fn settings_read_declared_names_of_their_kind() {
        let d = Params::default().settings();
        assert_eq!(d.link.baud, 460_800);
        assert!(d.link.reconnect);
        assert_eq!(d.output.frame_id, "imu_link");
        assert!(!d.output.world_ned && d.output.tf_parent.is_none());
        assert_eq!(d.record.path, None);
        assert_eq!(d.record.compression, crate::bag::writer::Compression::Zstd);
        assert!(!d.ros.lifecycle && !d.ros.use_sim_time && !d.ros.service_mapping_cyclone);
        assert_eq!(d.calibration_file, None);
        assert_eq!(d.pipeline, Params::default().pipeline_config());
        let mut p = Params::default();
        p.load_str(
            include_str!("../config/trifuse.yaml"),
            Path::new("config/trifuse.yaml"),
            "trifuse",
            "/",
        )
        .unwrap();
        assert_eq!(p.settings(), d, "the shipped file holds the defaults");
        p.load_str(
            "/**:\n  ros__parameters:\n    publish_tf: true\n    fixed_frame: map\n    world_frame: ned\n    record: x.mcap\n    lifecycle: true\n",
            Path::new("p.yaml"),
            "trifuse",
            "/",
        )
        .unwrap();
        let s = p.settings();
        assert_eq!(s.output.tf_parent.as_deref(), Some("map"));
        assert!(s.output.world_ned && s.ros.lifecycle && s.ros.publish_tf);
        assert_eq!(s.record.path, Some(std::path::PathBuf::from("x.mcap")));
    }

    /// The README documents every parameter (a row of its parameter table).
    #[test]
    fn readme_documents_every_parameter() {
        let readme = include_str!("../README.md");
        for s in specs() {
            assert!(
                readme.contains(&format!("| `{}` |", s.name)),
                "README.md has no row for parameter {}",
                s.name
            );
        }
    }

    use super::*;

    fn load(text: &str) -> Result<Params, ParamError> {
        let mut p = Params::default();
        p.load_str(text, Path::new("test.yaml"), "trifuse", "/")?;
        Ok(p)
    }

    /// Each default is written once, in the struct that documents it; the table takes it
    /// from there. Loading the table's defaults gives those structs back exactly (so no
    /// default is lost or changed on its way through a parameter, units included).
    #[test]
    fn the_tables_defaults_are_the_structs_defaults() {
        let mut from_table = Params::default().pipeline_config();
        let structs = PipelineConfig::default();
        // The line time comes from the port's baud, not a parameter.
        from_table.line_byte_time_s = structs.line_byte_time_s;
        assert_eq!(from_table, structs);
        assert_eq!(
            from_table.filter.kalman,
            crate::core::fusion::KalmanParams::default()
        );
        assert_eq!(
            from_table.filter.complementary,
            ComplementaryParams::default()
        );
    }

    #[test]
    fn shipped_config_matches_declarations() {
        let text = include_str!("../config/trifuse.yaml");
        let p = load(text).unwrap();
        assert_eq!(
            p,
            Params::default(),
            "config/trifuse.yaml must list the defaults"
        );
        // And it names every declared parameter, so it documents all of them. An empty
        // list default is shown in a comment: rcl cannot type `[]` (it comes out NOT_SET),
        // and every value of a file ROS tools load must be typed.
        for s in specs() {
            let line = match &s.default {
                Value::DoubleArray(v) if v.is_empty() => format!("    # {}: [", s.name),
                _ => format!("    {}:", s.name),
            };
            assert!(text.contains(&line), "config/trifuse.yaml lacks {line:?}");
        }
        let values = text.lines().filter(|l| !l.trim_start().starts_with('#'));
        assert!(
            values.clone().all(|l| !l.contains("[]")),
            "rcl cannot type an empty list"
        );
    }

    #[test]
    fn a_singular_soft_iron_and_an_overflowing_number_are_refused() {
        for m in ["[0, 0, 0, 0, 0, 0, 0, 0, 0]", "[1, 0, 0, 1, 0, 0, 0, 0, 1]"] {
            let e = load(&format!(
                "trifuse:\n  ros__parameters:\n    mag_soft_iron: {m}\n"
            ))
            .unwrap_err()
            .to_string();
            assert!(e.contains("mag_soft_iron") && e.contains("singular"), "{e}");
        }
        let e = load("trifuse:\n  ros__parameters:\n    orientation_stddev: 1e400\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("out of range for a double"), "{e}");
    }

    #[test]
    fn node_section_overrides_wildcard() {
        let p = load("/**:\n  ros__parameters:\n    frame_id: a\ntrifuse:\n  ros__parameters:\n    frame_id: b\nother:\n  ros__parameters:\n    junk: 1\n").unwrap();
        assert_eq!(p.str("frame_id"), "b");
    }

    #[test]
    fn refuses_unknown_wrong_type_and_range_with_key() {
        let e = load("trifuse:\n  ros__parameters:\n    frame_idd: x\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("test.yaml") && e.contains("frame_idd") && e.contains("unknown"),
            "{e}"
        );
        let e = load("trifuse:\n  ros__parameters:\n    complementary_tilt_tau_s: fast\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("complementary_tilt_tau_s") && e.contains("wrong type"),
            "{e}"
        );
        let e = load("trifuse:\n  ros__parameters:\n    gyro_range_dps: 200\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("gyro_range_dps") && e.contains("not one of"),
            "{e}"
        );
        let e = load("trifuse:\n  ros__parameters:\n    mag_soft_iron: [1, 2]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected 9"), "{e}");
        let e = load("trifuse: [1\n").unwrap_err().to_string();
        assert!(e.contains("not valid YAML"), "{e}");
        let e = load("someone_else:\n  ros__parameters: {}\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no section for this node"), "{e}");
    }

    #[test]
    fn yaml_roundtrip_is_exact() {
        let mut p = Params::default();
        p.set("complementary_tilt_tau_s", &Value::Double(0.1 + 0.2))
            .unwrap();
        p.set(
            "gyro_offset_rad_s",
            &Value::DoubleArray(vec![1e-3 / 3.0, -2.0e-7, 0.0]),
        )
        .unwrap();
        let q = load(&p.to_yaml()).unwrap();
        assert_eq!(p, q);
    }

    #[test]
    fn int_accepted_for_double() {
        let p = load("/**:\n  ros__parameters:\n    complementary_tilt_tau_s: 3\n").unwrap();
        assert_eq!(p.f("complementary_tilt_tau_s"), 3.0);
    }

    fn qos(name: &str, v: Value) -> Result<crate::iface::qos::Override, QosOverrideError> {
        parse_qos_override(name, &v)
    }

    #[test]
    fn qos_overrides_parse_and_bad_ones_say_why() {
        let o = qos("qos_overrides./imu/data.publisher.depth", Value::Int(3)).unwrap();
        assert_eq!(o.topic, "/imu/data");
        assert_eq!(o.policy, crate::iface::qos::Policy::Depth);
        assert_eq!(o.value, "3");
        for (name, v, why) in [
            (
                "qos_overrides./imu/data.publisher.reliability",
                Value::Str("sometimes".into()),
                "not one of",
            ),
            (
                "qos_overrides./imu/data.publisher.depth",
                Value::Int(0),
                "outside",
            ),
            (
                "qos_overrides./imu/data.publisher.depth",
                Value::Str("5".into()),
                "integer",
            ),
            (
                "qos_overrides./imu/data.subscription.depth",
                Value::Int(5),
                "only publishes",
            ),
            (
                "qos_overrides.imu/data.publisher.depth",
                Value::Int(5),
                "fully resolved",
            ),
            (
                "qos_overrides./imu/data.publisher.deadline",
                Value::Int(5),
                "cannot be overridden",
            ),
            ("qos_overrides.depth", Value::Int(5), "expected"),
        ] {
            let e = qos(name, v).unwrap_err().to_string();
            assert!(e.contains(why), "{name}: {e}");
        }
    }
}
