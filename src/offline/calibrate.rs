//! `trifuse calibrate`: calibration from recorded bags (seed section 2), written to a
//! calibration file the node reads (`calib::Calibration`).
//! - gyro: the standstill offset, mean of the temperature-compensated rate over the bag;
//! - temp: the temperature coefficients (seed eq. 1, 3), fitted over a ramp;
//! - mag: hard and soft iron, an ellipsoid fit over a recording turned through every
//!   orientation (`calib::mag_fit`).

use crate::bag::chunks::serial_chunks;
use crate::bag::reader::{BagReadError, BagReader};
use crate::core::calib::temperature::{fit, TempFit};
use crate::core::wire::Decoder;
use crate::params::Params;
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

/// A data frame, or `None` after taking the range a v2 board's reply reports (as the
/// pipeline does, so frames after a range change are scaled by the new range).
fn follow_range(
    board: &mut crate::core::board::BoardModel,
    e: crate::core::wire::Event,
) -> Option<crate::core::wire::Decoded> {
    match e {
        crate::core::wire::Event::Frame(d) => Some(d),
        crate::core::wire::Event::Reply(r) => {
            if let Some(g) = crate::core::wire::sens_avg_range_dps(r.config.sens_avg)
                .and_then(|d| crate::core::board::GyroRange::from_dps(i64::from(d)))
            {
                board.gyro_range = g;
            }
            None
        }
    }
}

/// Raw samples of a bag (every frame, before any calibration).
pub fn samples(bag: &Path, params: &Params) -> Result<Vec<RawSample>, CalibrateError> {
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let mut board = params.pipeline_config().board;
    let mut d = Decoder::new();
    let mut out = Vec::new();
    for c in serial_chunks(&reader, &msgs)? {
        for e in d.push(&c.data) {
            let Some(f) = follow_range(&mut board, e) else {
                continue;
            };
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
) -> Result<crate::core::calib::mag_fit::MagFit, CalibrateError> {
    use crate::core::wire::StatusFlags;
    let reader = BagReader::open(bag)?;
    let msgs = reader.messages(false)?;
    let mut board = params.pipeline_config().board;
    let mut d = Decoder::new();
    let mut last = None;
    let mut samples = Vec::new();
    for c in serial_chunks(&reader, &msgs)? {
        for e in d.push(&c.data) {
            let Some(f) = follow_range(&mut board, e) else {
                continue;
            };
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
    crate::core::calib::mag_fit::fit_ellipsoid(&samples).map_err(|e| CalibrateError::Unusable {
        file: bag.display().to_string(),
        reason: e.to_string(),
    })
}

/// Standstill gyro offset of a bag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroOffset {
    pub offset_rad_s: Vector3<f64>,
    /// Standard error of the mean, rad/s (white noise assumed).
    pub standard_error_rad_s: Vector3<f64>,
    pub samples: usize,
    /// The averaging time used, s: the end of the recording this long.
    pub window_s: f64,
    /// Length of the still recording, s.
    pub recording_s: f64,
    /// Where the gyro's Allan deviation is lowest (the largest of the three axes), s;
    /// `None` when a window was asked for.
    pub best_tau_s: Option<f64>,
}

/// Shortest averaging window `calibrate gyro --window` accepts, s.
pub const MIN_WINDOW_S: f64 = 1.0;

/// The standstill gyro offset (seed section 2): the mean of the last `window_s` of the
/// recording, or, without a window, of the last tau* seconds, where tau* minimises the
/// gyro's Allan deviation (the seed's 300 s). Averaging longer than tau* adds the bias's
/// own wander, not precision; the end of the recording is nearest to the use. When the
/// minimum is the curve's last point (the deviation still falls), the whole recording
/// is averaged.
pub fn gyro_offset(
    bag: &Path,
    params: &Params,
    window_s: Option<f64>,
) -> Result<GyroOffset, CalibrateError> {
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
    // The offset's error is the noise over sqrt(n): below 1 s (819 samples, 0.02 deg/s
    // with the ADIS16350's 0.6 deg/s) it is no calibration.
    if let Some(w) = window_s.filter(|w| !(w.is_finite() && *w >= MIN_WINDOW_S)) {
        return Err(unusable(format!(
            "--window {w}: average over at least {MIN_WINDOW_S} s (the offset's error is the gyro noise over the square root of the samples)"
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
    let limit = params.settings().gyro_offset_max_rms_rad_s;
    if rms.max() > limit {
        return Err(unusable(format!(
            "the board moved (gyro rms {:.3} deg/s above gyro_offset_max_rms_dps {:.3}); record it still",
            rms.max().to_degrees(),
            limit.to_degrees()
        )));
    }
    let tau0 = 1.0 / crate::core::wire::NOMINAL_FRAME_RATE_HZ;
    let (window, best_tau_s) = averaging_window(&g, tau0, window_s);
    let take = ((window / tau0).round() as usize).clamp(1, g.len());
    let last = &g[g.len() - take..];
    let k = take as f64;
    let offset = last.iter().sum::<Vector3<f64>>() / k;
    Ok(GyroOffset {
        offset_rad_s: offset,
        standard_error_rad_s: rms / k.sqrt(),
        samples: take,
        window_s: k * tau0,
        recording_s: n * tau0,
        best_tau_s,
    })
}

/// The averaging time for a gyro offset from still samples `g` (every `tau0_s`): the
/// asked-for window, or the tau that minimises the largest axis's Allan deviation, or
/// the whole recording when that minimum is the curve's last point (the curve ends at
/// half the recording, so the deviation was still falling). Returns (window s, tau*).
pub fn averaging_window(
    g: &[Vector3<f64>],
    tau0_s: f64,
    window_s: Option<f64>,
) -> (f64, Option<f64>) {
    let length_s = g.len() as f64 * tau0_s;
    if let Some(w) = window_s {
        return (w, None);
    }
    let best = (0..3)
        .filter_map(|i| {
            let x: Vec<f64> = g.iter().map(|v| v[i]).collect();
            crate::core::calib::allan::allan_deviation(&x, tau0_s, 10)
                .figures()
                .map(|f| f.best_tau_s)
        })
        .reduce(f64::max);
    match best {
        Some(t) if t < 0.4 * length_s => (t, best),
        _ => (length_s, best),
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Rng;

    #[test]
    fn the_averaging_time_is_the_allan_minimum_or_all_of_a_short_recording() {
        let tau0 = 0.01;
        let mut r = Rng::new(3);
        // White noise only: the deviation falls to the end, so all of it is averaged.
        let white: Vec<Vector3<f64>> = (0..20_000)
            .map(|_| Vector3::new(r.normal(), r.normal(), r.normal()) * 0.01)
            .collect();
        let (w, best) = averaging_window(&white, tau0, None);
        assert!(
            (w - 200.0).abs() < 1e-9 && best.unwrap() > 80.0,
            "{w} {best:?}"
        );
        // With a bias that wanders (random walk), the minimum is inside: that window.
        let mut b = 0.0;
        let walking: Vec<Vector3<f64>> = white
            .iter()
            .map(|v| {
                b += r.normal() * 2e-4;
                v.add_scalar(b)
            })
            .collect();
        let (w, best) = averaging_window(&walking, tau0, None);
        assert!(w < 60.0 && Some(w) == best, "{w} {best:?}");
        assert_eq!(averaging_window(&walking, tau0, Some(5.0)), (5.0, None));
    }
}
