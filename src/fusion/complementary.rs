//! The seed's complementary filter (Skula, Fig. 9), kept as the baseline.
//!
//! Each Euler angle is propagated with the gyro and pulled toward the absolute angle:
//! `angle -= k * (angle - absolute)`. The gain is not a parameter itself because it
//! depends on the sample rate; it is derived from a time constant: `k = dt / (tau + dt)`.
//! Gyro rates are turned into Euler-angle rates with the ZYX kinematics, so the filter is
//! right at tilts of 45 deg (it is singular at pitch +-90 deg, as Euler angles are).

use super::absolute::{heading_rad, tilt_rad, wrap_pi};
use nalgebra::{UnitQuaternion, Vector3};

/// Parameters (independent of the sample rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplementaryParams {
    /// Time constant of the tilt correction toward the accelerometer, s.
    /// Range (0, 1000]. Default 2.0. Larger: less accelerometer noise and shaking, slower
    /// recovery from gyro drift.
    pub tilt_tau_s: f64,
    /// Time constant of the heading correction toward the magnetometer, s.
    /// Range (0, 1000]. Default 4.0.
    pub heading_tau_s: f64,
    /// Magnetic declination (east positive), rad. Range [-pi, pi]. Default 0.
    pub declination_rad: f64,
}

impl Default for ComplementaryParams {
    fn default() -> Self {
        ComplementaryParams {
            tilt_tau_s: 2.0,
            heading_tau_s: 4.0,
            declination_rad: 0.0,
        }
    }
}

/// Filter state: ZYX Euler angles of body-to-ENU, rad.
#[derive(Debug, Clone)]
pub struct Complementary {
    params: ComplementaryParams,
    roll: f64,
    pitch: f64,
    yaw: f64,
    initialised: bool,
    have_heading: bool,
}

impl Complementary {
    pub fn new(params: ComplementaryParams) -> Self {
        Complementary {
            params,
            roll: 0.0,
            pitch: 0.0,
            yaw: 0.0,
            initialised: false,
            have_heading: false,
        }
    }

    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }

    /// Starts from averaged absolute vectors (e.g. over the standstill window), which
    /// beats starting from one noisy sample.
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        (self.roll, self.pitch) = tilt_rad(acc);
        self.initialised = true;
        if let Some(m) = mag {
            self.yaw = heading_rad(m, self.roll, self.pitch, self.params.declination_rad);
            self.have_heading = true;
        }
    }

    /// Gyro + accelerometer step. `gyr_rad_s` bias-free body rate, `acc` specific force.
    pub fn update_imu(&mut self, gyr_rad_s: &Vector3<f64>, acc: &Vector3<f64>, dt_s: f64) {
        let (ar, ap) = tilt_rad(acc);
        if !self.initialised {
            (self.roll, self.pitch) = (ar, ap);
            self.initialised = true;
            return;
        }
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let cp = if cp.abs() < 1e-6 {
            1e-6f64.copysign(cp)
        } else {
            cp
        };
        let (p, q, r) = (gyr_rad_s.x, gyr_rad_s.y, gyr_rad_s.z);
        self.roll += (p + (sr * q + cr * r) * sp / cp) * dt_s;
        self.pitch += (cr * q - sr * r) * dt_s;
        self.yaw += (sr * q + cr * r) / cp * dt_s;
        let k = dt_s / (self.params.tilt_tau_s + dt_s);
        self.roll -= k * wrap_pi(self.roll - ar);
        self.pitch -= k * (self.pitch - ap);
        self.roll = wrap_pi(self.roll);
        self.yaw = wrap_pi(self.yaw);
    }

    /// Magnetometer step; `dt_s` is the time since the previous magnetometer sample.
    pub fn update_mag(&mut self, mag: &Vector3<f64>, dt_s: f64) {
        if !self.initialised {
            return;
        }
        let h = heading_rad(mag, self.roll, self.pitch, self.params.declination_rad);
        if !self.have_heading {
            self.yaw = h;
            self.have_heading = true;
            return;
        }
        let k = dt_s / (self.params.heading_tau_s + dt_s);
        self.yaw = wrap_pi(self.yaw - k * wrap_pi(self.yaw - h));
    }

    /// Current body-to-ENU orientation, once initialised.
    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        self.initialised
            .then(|| UnitQuaternion::from_euler_angles(self.roll, self.pitch, self.yaw))
    }

    /// True once a magnetometer sample has set the heading.
    pub fn has_heading(&self) -> bool {
        self.have_heading
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_to_static_tilt_and_heading() {
        let (y, p, r) = (40f64.to_radians(), -25f64.to_radians(), 15f64.to_radians());
        let q = UnitQuaternion::from_euler_angles(r, p, y);
        let acc = q.inverse() * Vector3::new(0.0, 0.0, 9.81);
        let mag = q.inverse() * Vector3::new(0.0, 20e-6, -44e-6);
        let mut f = Complementary::new(ComplementaryParams::default());
        // Start wrong: first sample seen is level, then the true one.
        f.update_imu(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 9.81), 0.01);
        f.update_mag(&Vector3::new(0.0, 20e-6, -44e-6), 0.04);
        for k in 0..4000 {
            f.update_imu(&Vector3::zeros(), &acc, 0.01);
            if k % 4 == 0 {
                f.update_mag(&mag, 0.04);
            }
        }
        let err = (f.orientation().unwrap().inverse() * q)
            .angle()
            .to_degrees();
        assert!(err < 0.01, "error {err} deg");
    }
}
