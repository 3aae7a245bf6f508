//! Gyro offset measured at standstill (seed section 2): the mean of the temperature-
//! compensated rate over an averaging time. The seed picks that time with the Allan
//! deviation (300 s for its part); at start-up a shorter window is the practical choice,
//! and the node can use a stored offset instead.
//!
//! Motion during the window would bias the mean, so the estimator also tracks the rate
//! variance and refuses the result when the board moved.

use nalgebra::Vector3;

/// Outcome of one averaging window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OffsetResult {
    /// Still collecting.
    Pending,
    /// Mean rate over the window, rad/s.
    Done(Vector3<f64>),
    /// The board moved during the window (largest per-axis rms about the mean, rad/s).
    Moved(f64),
}

#[derive(Debug, Clone)]
pub struct GyroOffsetEstimator {
    samples_needed: u64,
    max_rms_rad_s: f64,
    n: u64,
    sum: Vector3<f64>,
    sum_sq: Vector3<f64>,
}

impl GyroOffsetEstimator {
    /// `window_s` of samples at `rate_hz`; `max_rms_rad_s` bounds the rms about the mean.
    pub fn new(window_s: f64, rate_hz: f64, max_rms_rad_s: f64) -> Self {
        GyroOffsetEstimator {
            samples_needed: ((window_s * rate_hz).round() as u64).max(1),
            max_rms_rad_s,
            n: 0,
            sum: Vector3::zeros(),
            sum_sq: Vector3::zeros(),
        }
    }

    pub fn push(&mut self, gyr_rad_s: &Vector3<f64>) -> OffsetResult {
        self.n += 1;
        self.sum += gyr_rad_s;
        self.sum_sq += gyr_rad_s.component_mul(gyr_rad_s);
        if self.n < self.samples_needed {
            return OffsetResult::Pending;
        }
        let n = self.n as f64;
        let mean = self.sum / n;
        let var = self.sum_sq / n - mean.component_mul(&mean);
        let rms = var.map(|v| v.max(0.0).sqrt()).max();
        self.n = 0;
        self.sum = Vector3::zeros();
        self.sum_sq = Vector3::zeros();
        if rms > self.max_rms_rad_s {
            OffsetResult::Moved(rms)
        } else {
            OffsetResult::Done(mean)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::rng::Rng;

    #[test]
    fn finds_offset_in_noise_and_rejects_motion() {
        let mut r = Rng::new(3);
        let bias = Vector3::new(0.01, -0.02, 0.005);
        let mut e = GyroOffsetEstimator::new(2.0, 819.2, 0.05);
        let mut out = OffsetResult::Pending;
        while out == OffsetResult::Pending {
            let n = Vector3::new(r.normal(), r.normal(), r.normal()) * 0.0105;
            out = e.push(&(bias + n));
        }
        let OffsetResult::Done(m) = out else {
            panic!("{out:?}")
        };
        // Standard error: 0.0105 / sqrt(1638) = 2.6e-4 rad/s.
        assert!((m - bias).norm() < 1.5e-3, "{m:?}");
        let mut out = OffsetResult::Pending;
        let mut k: f64 = 0.0;
        while out == OffsetResult::Pending {
            k += 1.0;
            out = e.push(&Vector3::new((k * 0.01).sin(), 0.0, 0.0));
        }
        assert!(matches!(out, OffsetResult::Moved(_)));
    }
}
