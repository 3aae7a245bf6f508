//! `trifuse calibrate`: calibration from recorded bags (seed section 2), written to a
//! calibration file the node reads (`calib::Calibration`).
//! - gyro: the standstill offset, mean of the temperature-compensated rate over the bag;
//! - temp: the temperature coefficients (seed eq. 1, 3), fitted over a ramp;
//! - mag: hard and soft iron, an ellipsoid fit over a recording turned through every
//!   orientation (`calib::mag_fit`).

use crate::bag_read::{BagReadError, BagReader};
use crate::calib::temperature::{fit, TempFit};
use crate::params::Params;
use crate::replay::serial_chunks;
use crate::wire::Decoder;
use nalgebra::Vector3;
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum CalibrateError {
    #[error(transparent)]
    Read(#[from] BagReadError),
    #[error("{file}: {reason}")]
    Unusable { file: String, reason: String },
}

/// One raw sample: (temperature degC, gyro rad/s, accel m/s^2), body frame.
pub type RawSample = (f64, Vector3<f64>, Vector3<f64>);

/// Raw samples of a bag (every frame, before any calibration).
pub fn samples(bag: &Path, params: &Params) -> Result<Vec<RawSample>, CalibrateError> {
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let board = params.pipeline_config().board;
    let mut d = Decoder::new();
    let mut out = Vec::new();
    for c in serial_chunks(&reader, &msgs)? {
        for f in d.push(&c.data) {
            let s = board.imu(&f.frame);
            out.push((s.temp_c, s.gyr_rad_s, s.acc_m_s2));
        }
    }
    Ok(out)
}

/// Hard- and soft-iron fit of a bag's magnetometer samples (uncalibrated, body frame).
pub fn magnetometer(
    bag: &Path,
    params: &Params,
) -> Result<crate::calib::mag_fit::MagFit, CalibrateError> {
    use crate::wire::StatusFlags;
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let board = params.pipeline_config().board;
    let mut d = Decoder::new();
    let mut last = None;
    let mut samples = Vec::new();
    for c in serial_chunks(&reader, &msgs)? {
        for f in d.push(&c.data) {
            let fr = &f.frame;
            if fr.status.has(StatusFlags::MAG_VALID) && last != Some(fr.mag_counter) {
                last = Some(fr.mag_counter);
                let m = board.mag(fr).mag_t;
                if m.iter().all(|x| x.is_finite()) && m.norm() > 1e-6 {
                    samples.push(m);
                }
            }
        }
    }
    crate::calib::mag_fit::fit_ellipsoid(&samples).map_err(|reason| CalibrateError::Unusable {
        file: bag.display().to_string(),
        reason,
    })
}

/// Standstill gyro offset of a bag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroOffset {
    pub offset_rad_s: Vector3<f64>,
    /// Standard error of the mean, rad/s (white noise assumed).
    pub standard_error_rad_s: Vector3<f64>,
    pub samples: usize,
}

pub fn gyro_offset(bag: &Path, params: &Params) -> Result<GyroOffset, CalibrateError> {
    let s = samples(bag, params)?;
    let unusable = |reason: String| CalibrateError::Unusable {
        file: bag.display().to_string(),
        reason,
    };
    if s.len() < 100 {
        return Err(unusable(format!(
            "only {} samples; record a standstill of some seconds",
            s.len()
        )));
    }
    let temp = params.pipeline_config().temp;
    let g: Vec<Vector3<f64>> = s.iter().map(|(t, g, a)| temp.apply(g, a, *t).0).collect();
    let n = g.len() as f64;
    let mean = g.iter().sum::<Vector3<f64>>() / n;
    let var = g
        .iter()
        .map(|x| (x - mean).component_mul(&(x - mean)))
        .sum::<Vector3<f64>>()
        / n;
    let rms = var.map(f64::sqrt);
    let limit = params.double("gyro_offset_max_rms_dps").to_radians();
    if rms.max() > limit {
        return Err(unusable(format!(
            "the board moved (gyro rms {:.3} deg/s above gyro_offset_max_rms_dps {:.3}); record it still",
            rms.max().to_degrees(),
            limit.to_degrees()
        )));
    }
    Ok(GyroOffset {
        offset_rad_s: mean,
        standard_error_rad_s: rms / n.sqrt(),
        samples: g.len(),
    })
}

pub fn temperature(bag: &Path, params: &Params) -> Result<TempFit, CalibrateError> {
    let s = samples(bag, params)?;
    fit(&s).ok_or_else(|| CalibrateError::Unusable {
        file: bag.display().to_string(),
        reason:
            "temperature spans less than 2 degC (or too few samples): record a warm-up or cool-down"
                .into(),
    })
}
