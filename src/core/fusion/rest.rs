//! Rest detection on the variation of the signals, never on their size, so that a
//! gyro bias of any size is still seen at rest (VQF's detector, Laidig & Seel 2023,
//! with rms deviations over time instead of single samples, so a noisy gyro such as
//! the ADIS16350 still comes to rest).

use nalgebra::Vector3;

/// Time constant of the rest detector's means and rms deviations, s (VQF's
/// restFilterTau).
pub const REST_TAU_S: f64 = 0.5;
/// Time constant of the mean squared deviations, s: short, so a motion that begins ends
/// the rest within tens of ms (a bias learnt from the start of a turn is an error the
/// filter keeps), long enough to average the noise of a few samples at 100 Hz.
pub const REST_DEV_TAU_S: f64 = 0.05;
/// Residual rate (mean rate minus the bias estimate, per axis) that still counts as
/// rest beyond four standard deviations of the bias estimate, rad/s (VQF's biasClip,
/// 2 deg/s).
pub const REST_RATE_CLIP_RAD_S: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Default rms deviation thresholds and rest time (the Kalman filter's parameters
/// `rest_*` document them; the complementary filter uses them as they are).
pub const REST_GYR_RAD_S: f64 = 2.0 * std::f64::consts::PI / 180.0;
pub const REST_ACC_M_S2: f64 = 1.0;
pub const REST_TIME_S: f64 = 1.0;

/// Rest detection on the variation of the signals: means over [`REST_TAU_S`] (first
/// order, equal weights at the start) and the mean squared deviation of each sample
/// from them over [`REST_DEV_TAU_S`].
#[derive(Debug, Clone, Default)]
pub struct RestDetector {
    /// The mean rate, rad/s.
    pub gyr_mean: Vector3<f64>,
    acc_mean: Vector3<f64>,
    gyr_dev_ms: f64,
    acc_dev_ms: f64,
    n: u64,
}

impl RestDetector {
    /// One sample; returns the mean squared deviations of the rate and the force.
    pub fn push(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) -> (f64, f64) {
        self.n += 1;
        let k = (dt / (REST_TAU_S + dt)).max(1.0 / self.n as f64);
        self.gyr_mean += (gyr - self.gyr_mean) * k;
        self.acc_mean += (acc - self.acc_mean) * k;
        let kd = (dt / (REST_DEV_TAU_S + dt)).max(1.0 / self.n as f64);
        self.gyr_dev_ms += ((gyr - self.gyr_mean).norm_squared() - self.gyr_dev_ms) * kd;
        self.acc_dev_ms += ((acc - self.acc_mean).norm_squared() - self.acc_dev_ms) * kd;
        (self.gyr_dev_ms, self.acc_dev_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A still, noisy sensor with a 5 deg/s bias is at rest; a steady turn of the same
    /// rate about a horizontal axis is not (the force turns); a shaken one is not.
    #[test]
    fn variation_not_size() {
        let mut rng = crate::core::rng::Rng::new(3);
        let mut n = |s: f64| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * s;
        let bias = Vector3::new(5f64, -3.0, 4.0) * std::f64::consts::PI / 180.0;
        let g = Vector3::new(0.0, 0.0, 9.81);
        let (mut still, mut turn, mut shaken) = (
            RestDetector::default(),
            RestDetector::default(),
            RestDetector::default(),
        );
        let (mut a, mut b, mut c) = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0));
        let dt = 1.0 / 819.2;
        for k in 0..2000 {
            let t = k as f64 * dt;
            // ADIS16350 noise: 0.6 deg/s and 35 mg rms per axis.
            a = still.push(&(bias + n(0.6f64.to_radians())), &(g + n(0.343)), dt);
            let q = nalgebra::UnitQuaternion::from_scaled_axis(Vector3::x() * 0.5 * t);
            b = turn.push(&(Vector3::x() * 0.5), &(q.inverse() * g), dt);
            let shake = Vector3::x() * 3.0 * (2.0 * std::f64::consts::PI * 2.0 * t).sin();
            c = shaken.push(&bias, &(g + shake), dt);
        }
        let rest = |(gm, am): (f64, f64)| gm < REST_GYR_RAD_S.powi(2) && am < REST_ACC_M_S2.powi(2);
        assert!(rest(a), "still: {a:?}");
        assert!(!rest(b), "turning: {b:?}");
        assert!(!rest(c), "shaken: {c:?}");
        assert!((still.gyr_mean - bias).norm() < 0.2f64.to_radians());
    }
}
