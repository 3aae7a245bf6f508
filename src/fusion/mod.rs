//! Orientation filters (pure). One file per filter; parameters independent of the rate.

pub mod absolute;
pub mod complementary;
pub mod kalman;

pub use complementary::{Complementary, ComplementaryParams};
pub use kalman::{Kalman, KalmanParams};

use nalgebra::{UnitQuaternion, Vector3};

/// What every filter offers a driver loop (trial evaluation; the pipeline later).
pub trait OrientationFilter {
    /// Starts from averaged or first gravity and (9D) field vectors.
    fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>);
    /// One sample: gyro rad/s, specific force, optional field (same sample time `t_s`),
    /// `dt_s` since the previous sample.
    fn step(
        &mut self,
        gyr: &Vector3<f64>,
        acc: &Vector3<f64>,
        mag: Option<&Vector3<f64>>,
        t_s: f64,
        dt_s: f64,
    );
    /// Body-to-ENU orientation, once initialised.
    fn orientation(&self) -> Option<UnitQuaternion<f64>>;
}

impl OrientationFilter for Complementary {
    fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        Complementary::initialise(self, acc, mag)
    }
    fn step(
        &mut self,
        gyr: &Vector3<f64>,
        acc: &Vector3<f64>,
        mag: Option<&Vector3<f64>>,
        t_s: f64,
        dt_s: f64,
    ) {
        self.update_imu(gyr, acc, dt_s);
        if let Some(m) = mag {
            self.update_mag(m, dt_s, 0.0);
        }
        self.record(t_s);
    }
    fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        Complementary::orientation(self)
    }
}

impl OrientationFilter for Kalman {
    fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        Kalman::initialise(self, acc, mag)
    }
    fn step(
        &mut self,
        gyr: &Vector3<f64>,
        acc: &Vector3<f64>,
        mag: Option<&Vector3<f64>>,
        _t_s: f64,
        dt_s: f64,
    ) {
        self.update_imu(gyr, acc, dt_s);
        if let Some(m) = mag {
            self.update_mag(m, dt_s);
        }
    }
    fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        Kalman::orientation(self)
    }
}
