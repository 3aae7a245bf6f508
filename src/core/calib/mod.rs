//! Calibration (pure): temperature drift, gyro offset at standstill, magnetometer iron.

pub mod allan;
pub mod file;
pub mod gyro_offset;
pub mod mag_fit;
pub mod mag_iron;
pub mod temperature;

pub use file::{Calibration, CalibrationError};
pub use gyro_offset::{GyroOffsetEstimator, OffsetResult};
pub use mag_iron::MagCalibration;
pub use temperature::TempCoefficients;
