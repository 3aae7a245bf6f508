//! `trifuse filter`'s core (pure): another driver's `imu/data_raw` and `imu/mag` in,
//! `imu/data` out, as a drop-in for imu_filter_madgwick.
//!
//! Inputs are taken as REP-145 says they are: body frame (REP-103), angular velocity
//! rad/s, specific force m/s^2, field tesla. The time step is the difference of the
//! header stamps; a step that is not positive or longer than `pipeline::MAX_GAP_S`
//! restarts the filter from the next sample's accelerometer and newest field (as the
//! node does after a gap). No gyro offset is removed here (the Kalman filter estimates
//! its own bias). The output is the input message with `orientation` (body to ENU) and
//! `orientation_covariance`: the Kalman filter's own (about the ENU axes), or a diagonal
//! `orientation_stddev^2` for the complementary filter.

use super::msgs::{Imu, MagneticField};
use crate::fusion::Fusion;
use crate::pipeline::MAX_GAP_S;
use nalgebra::Vector3;

pub struct FilterStage {
    fusion: Fusion,
    orientation_var: f64,
    last_stamp_s: Option<f64>,
    initialised: bool,
    mag_t: Option<Vector3<f64>>,
    mag_new: bool,
    last_mag_s: Option<f64>,
    /// Restarts after a gap or a stamp going back.
    pub restarts: u64,
    /// Samples dropped: a specific force of zero length or not finite values.
    pub dropped: u64,
}

fn v3(v: &super::msgs::Vector3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

impl FilterStage {
    pub fn new(fusion: Fusion, orientation_stddev: f64) -> Self {
        FilterStage {
            fusion,
            orientation_var: orientation_stddev * orientation_stddev,
            last_stamp_s: None,
            initialised: false,
            mag_t: None,
            mag_new: false,
            last_mag_s: None,
            restarts: 0,
            dropped: 0,
        }
    }

    /// A magnetometer message: used with the next inertial sample.
    pub fn mag(&mut self, m: &MagneticField) {
        let b = v3(&m.magnetic_field);
        if b.iter().all(|x| x.is_finite()) && b.norm() > 0.0 {
            self.mag_t = Some(b);
            self.mag_new = true;
        }
    }

    /// An inertial message; `imu/data` once the filter has an orientation.
    pub fn imu(&mut self, raw: &Imu) -> Option<Imu> {
        let gyr = v3(&raw.angular_velocity);
        let acc = v3(&raw.linear_acceleration);
        if !gyr.iter().chain(acc.iter()).all(|x| x.is_finite()) || acc.norm() == 0.0 {
            self.dropped += 1;
            return None;
        }
        let t = raw.header.stamp.as_secs_f64();
        let dt = self.last_stamp_s.map(|l| t - l);
        self.last_stamp_s = Some(t);
        match dt {
            Some(dt) if self.initialised && dt > 0.0 && dt <= MAX_GAP_S => {
                self.fusion.update_imu(&gyr, &acc, dt, true);
                if self.mag_new {
                    if let Some(m) = self.mag_t {
                        let dt_mag = self.last_mag_s.map_or(dt, |l| (t - l).clamp(0.0, 1.0));
                        self.fusion.update_mag(&m, dt_mag, 0.0);
                        self.last_mag_s = Some(t);
                    }
                    self.mag_new = false;
                }
            }
            _ => {
                if self.initialised {
                    self.restarts += 1;
                    self.fusion.reset();
                }
                self.fusion.initialise(&acc, self.mag_t.as_ref());
                self.initialised = true;
                self.mag_new = false;
                self.last_mag_s = Some(t);
            }
        }
        let q = self.fusion.orientation()?;
        let v = self.orientation_var;
        let cov = match self.fusion.orientation_covariance() {
            Some(m) => std::array::from_fn(|i| m[(i / 3, i % 3)]),
            None => [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v],
        };
        Some(Imu {
            orientation: q.into(),
            orientation_covariance: cov,
            ..raw.clone()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::{Complementary, ComplementaryParams};
    use crate::ros::msgs::{Header, Time};
    use nalgebra::UnitQuaternion;

    fn msg(t: f64, q: &UnitQuaternion<f64>, w_world: Vector3<f64>) -> (Imu, MagneticField) {
        let header = Header {
            stamp: Time::from_secs_f64(t),
            frame_id: "other_imu".into(),
        };
        let inv = q.inverse();
        let imu = Imu {
            header: header.clone(),
            angular_velocity: (inv * w_world).into(),
            linear_acceleration: (inv * Vector3::new(0.0, 0.0, 9.81)).into(),
            ..Imu::default()
        };
        let mag = MagneticField {
            header,
            magnetic_field: (inv * Vector3::new(0.0, 2.0e-5, -4.3e-5)).into(),
            ..MagneticField::default()
        };
        (imu, mag)
    }

    /// Tilted 20/-10 deg and turning about the vertical at 20 deg/s for 20 s at 200 Hz:
    /// the output follows the true orientation, keeps the input's other fields, and a
    /// gap restarts it.
    #[test]
    fn follows_a_turning_tilted_body() {
        let mut s = FilterStage::new(
            Fusion::Complementary(Complementary::new(ComplementaryParams::default())),
            0.01,
        );
        let w = Vector3::new(0.0, 0.0, 20f64.to_radians());
        let mut worst: f64 = 0.0;
        let mut outputs = 0;
        for k in 0..4000 {
            // A 0.5 s gap at 10 s.
            let t = 100.0 + k as f64 / 200.0 + if k >= 2000 { 0.5 } else { 0.0 };
            let yaw = 0.3 + w.z * (t - 100.0);
            let q = UnitQuaternion::from_euler_angles(20f64.to_radians(), -10f64.to_radians(), yaw);
            let (imu, mag) = msg(t, &q, w);
            if k % 4 == 0 {
                s.mag(&mag);
            }
            let Some(out) = s.imu(&imu) else { continue };
            outputs += 1;
            assert_eq!(out.header.frame_id, "other_imu");
            assert_eq!(out.angular_velocity, imu.angular_velocity);
            assert_eq!(out.orientation_covariance[0], 1e-4);
            let o = &out.orientation;
            let est = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
            if k > 200 {
                worst = worst.max(est.angle_to(&q).to_degrees());
            }
        }
        assert_eq!(outputs, 4000);
        assert_eq!(s.restarts, 1);
        assert!(worst < 1.0, "worst error {worst} deg");
    }

    #[test]
    fn bad_samples_are_dropped() {
        let mut s = FilterStage::new(
            Fusion::Complementary(Complementary::new(ComplementaryParams::default())),
            0.01,
        );
        let mut imu = Imu::default();
        assert!(s.imu(&imu).is_none());
        imu.linear_acceleration.z = f64::NAN;
        assert!(s.imu(&imu).is_none());
        assert_eq!(s.dropped, 2);
    }
}
