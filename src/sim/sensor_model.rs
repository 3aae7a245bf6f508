//! Sensor error model of the virtual board.
//!
//! Values tagged [U] in ../shared/docs/board.md are plausible defaults, not datasheet
//! facts. The temperature coefficients follow the form of the seed's eq. (1) (gyro) and
//! eq. (3) (accelerometer): error = c * (T - 25 degC). The seed's numeric coefficients are
//! not available here, so the defaults below are our assumption; they are the same
//! numbers `config/trifuse.yaml` ships as the board's calibration.

use nalgebra::Vector3;

/// Error model of one board. All figures per axis, sensor (board) frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    /// Gyro white noise, rad/s rms per sample (ADIS16350: 0.60 deg/s rms at +-300 [U]).
    pub gyr_noise_rad_s: f64,
    /// Gyro constant bias, rad/s.
    pub gyr_bias_rad_s: Vector3<f64>,
    /// Gyro bias random walk, rad/s per sqrt(s).
    pub gyr_bias_walk_rad_s_sqrt_s: f64,
    /// Gyro temperature drift, rad/s per degC (seed eq. 1 form).
    pub gyr_temp_coeff_rad_s_per_c: Vector3<f64>,
    /// Accelerometer white noise, m/s^2 rms per sample (35 mg [U]).
    pub acc_noise_m_s2: f64,
    /// Accelerometer residual bias after factory calibration, m/s^2.
    pub acc_bias_m_s2: Vector3<f64>,
    /// Accelerometer temperature drift, m/s^2 per degC (seed eq. 3 form).
    pub acc_temp_coeff_m_s2_per_c: Vector3<f64>,
    /// Earth field in the world frame (ENU), T. Default: Brno, 49 uT, inclination 65 deg.
    pub earth_field_world_t: Vector3<f64>,
    /// Hard-iron field added in the sensor frame, T.
    pub hard_iron_t: Vector3<f64>,
    /// Soft-iron matrix applied to the field in the sensor frame (identity = none).
    pub soft_iron: nalgebra::Matrix3<f64>,
    /// Bridge + amplifier offset at 25 degC, V at the bridge (+-0.5 mV/V typ. at 5 V [U]).
    pub mag_offset_v: Vector3<f64>,
    /// Offset temperature drift, V per degC (cancelled by SET/RESET).
    pub mag_offset_temp_v_per_c: Vector3<f64>,
    /// Field noise per reading, T rms.
    pub mag_noise_t: f64,
    /// Device clock error, parts per million (positive = board clock fast).
    pub clock_ppm: f64,
}

impl Default for SensorModel {
    fn default() -> Self {
        let dps = 1f64.to_radians();
        let mg = 9.80665e-3;
        let incl = 65f64.to_radians();
        SensorModel {
            gyr_noise_rad_s: 0.6 * dps,
            gyr_bias_rad_s: Vector3::new(0.4, -0.3, 0.25) * dps,
            gyr_bias_walk_rad_s_sqrt_s: 0.0005 * dps,
            gyr_temp_coeff_rad_s_per_c: default_gyr_temp_coeff(),
            acc_noise_m_s2: 35.0 * mg,
            acc_bias_m_s2: Vector3::new(2.0, -1.5, 2.5) * mg,
            acc_temp_coeff_m_s2_per_c: default_acc_temp_coeff(),
            earth_field_world_t: Vector3::new(0.0, incl.cos(), -incl.sin()) * 49e-6,
            hard_iron_t: Vector3::zeros(),
            soft_iron: nalgebra::Matrix3::identity(),
            mag_offset_v: Vector3::new(1.5e-3, -2.0e-3, 0.8e-3),
            mag_offset_temp_v_per_c: Vector3::new(2.5e-6, -1.5e-6, 2.0e-6),
            mag_noise_t: 20e-9,
            clock_ppm: 0.0,
        }
    }
}

// The board's characterised temperature coefficients (`board::adis16350`); the virtual
// board drifts by them, and the pipeline's defaults remove them.
pub use crate::core::board::adis16350::{default_acc_temp_coeff, default_gyr_temp_coeff};
