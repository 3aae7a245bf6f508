//! Board model: raw frame -> SI sample in the REP-103 body frame.
//!
//! The only place where sensor scale factors and the axis mapping are applied.

pub mod adis16350;
mod axes;
pub mod hmc1043;

pub use adis16350::GyroRange;
pub use axes::{AxesError, AxisMap, MAPPING_YAML};
pub use hmc1043::MagChain;

use crate::core::wire::{Frame, StatusFlags};
use nalgebra::Vector3;

/// One inertial sample in SI units, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Angular rate, rad/s.
    pub gyr_rad_s: Vector3<f64>,
    /// Specific force (+g up at rest), m/s^2.
    pub acc_m_s2: Vector3<f64>,
    /// ADIS16350 temperature, degC.
    pub temp_c: f64,
    /// Any gyro or accelerometer axis at the end of its range.
    pub saturated: bool,
    /// The ADIS16350 flagged an alarm (EA bit or DIAG_STAT non-zero).
    pub alarm: bool,
}

/// One magnetometer sample, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagSample {
    /// Magnetic flux density, tesla.
    pub mag_t: Vector3<f64>,
    /// Bridge offset removed by SET/RESET, V at the bridge (diagnostic).
    pub offset_v: Vector3<f64>,
}

/// Static description of the board: ranges, analogue chain, axis mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardModel {
    pub gyro_range: GyroRange,
    pub mag_chain: MagChain,
    pub axes: AxisMap,
}

impl Default for BoardModel {
    fn default() -> Self {
        BoardModel {
            gyro_range: GyroRange::default(),
            mag_chain: MagChain::default(),
            axes: AxisMap::builtin(),
        }
    }
}

impl BoardModel {
    /// Inertial part of a frame.
    pub fn imu(&self, f: &Frame) -> ImuSample {
        use adis16350::*;
        let g = f.gyro_words.map(|w| gyro_rad_s(w, self.gyro_range));
        let a = f.accel_words.map(accel_m_s2);
        let words = f.gyro_words.iter().chain(&f.accel_words);
        let saturated = words.clone().any(|&w| data14(w).abs() >= DATA14_MAX);
        let alarm = f.status.has(StatusFlags::ADIS_ALARM)
            || f.diag_stat != 0
            || words.chain([&f.temp_word]).any(|&w| w & WORD_EA != 0);
        ImuSample {
            gyr_rad_s: self.axes.imu(Vector3::from(g)),
            acc_m_s2: self.axes.imu(Vector3::from(a)),
            temp_c: temp_c(f.temp_word),
            saturated,
            alarm,
        }
    }

    /// Magnetometer part of a frame (whether it is new is the pipeline's business).
    pub fn mag(&self, f: &Frame) -> MagSample {
        let mut b = [0.0; 3];
        let mut os = [0.0; 3];
        for i in 0..3 {
            (b[i], os[i]) = self
                .mag_chain
                .field_and_offset(f.mag.set[i], f.mag.reset[i]);
        }
        MagSample {
            mag_t: self.axes.mag(Vector3::from(b)),
            offset_v: Vector3::from(os),
        }
    }
}
