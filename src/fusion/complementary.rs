//! The seed's complementary filter (Skula, Fig. 9), kept as the baseline.
//!
//! Each Euler angle is propagated with the gyro and pulled toward the absolute angle:
//! `angle -= k * (angle - absolute)`. The gain is not a parameter itself because it
//! depends on the sample rate; it is derived from a time constant: `k = dt / (tau + dt)`.
//! Gyro rates are turned into Euler-angle rates with the ZYX kinematics, so the filter is
//! right at tilts of 45 deg (it is singular at pitch +-90 deg, as Euler angles are).
//!
//! Start-up: right after a (re)start from a single sample, the gain is `max(k, 1/n)` for
//! the n-th correction, so the first corrections average the absolute angles with equal
//! weights instead of trusting one noisy sample (no extra parameter: it hands over to
//! `k` by itself once `1/n < k`).

use super::absolute::{heading_rad, tilt_rad, wrap_pi};
use nalgebra::{UnitQuaternion, Vector3};

/// Attitudes remembered for late magnetometer samples: 0.3 s at 819.2 Hz.
const HISTORY_LEN: usize = 256;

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
    /// Magnetic disturbance gate (not in the seed): a field whose norm differs from the
    /// reference by more than this fraction is not used for heading. Range [0, 10];
    /// 0 disables the gate. Default 0.1.
    pub mag_norm_tolerance: f64,
    /// Gate on the dip angle: largest difference from the reference, rad. Range [0, pi];
    /// 0 disables. Default 0.0873 (5 deg).
    pub mag_dip_tolerance_rad: f64,
    /// After this long with every sample rejected, the field is taken as the new
    /// reference (the board moved to another place), s. Range (0, 3600]. Default 30.
    pub mag_reject_timeout_s: f64,
}

impl Default for ComplementaryParams {
    fn default() -> Self {
        ComplementaryParams {
            tilt_tau_s: 2.0,
            heading_tau_s: 4.0,
            declination_rad: 0.0,
            mag_norm_tolerance: 0.1,
            mag_dip_tolerance_rad: 5f64.to_radians(),
            mag_reject_timeout_s: 30.0,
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
    /// Corrections since the tilt / heading were (re)started from one sample.
    tilt_n: u32,
    heading_n: u32,
    /// Recent attitudes: (device time s, roll, pitch, yaw).
    history: std::collections::VecDeque<(f64, f64, f64, f64)>,
    /// Reference field norm (T or any unit) and dip angle (rad), from the first heading.
    mag_ref: Option<(f64, f64)>,
    /// Time since the last accepted magnetometer sample while rejecting, s.
    rejecting_s: f64,
    rejected: u64,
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
            tilt_n: u32::MAX,
            heading_n: u32::MAX,
            history: std::collections::VecDeque::with_capacity(HISTORY_LEN),
            mag_ref: None,
            rejecting_s: 0.0,
            rejected: 0,
        }
    }

    /// Back to uninitialised. The magnetic reference is kept: the place did not change.
    pub fn reset(&mut self) {
        let (mag_ref, rejected) = (self.mag_ref, self.rejected);
        *self = Self::new(self.params);
        self.mag_ref = mag_ref;
        self.rejected = rejected;
    }

    /// Norm and dip angle of a field at the given tilt.
    fn norm_dip(&self, mag: &Vector3<f64>, roll: f64, pitch: f64) -> (f64, f64) {
        let level = nalgebra::Rotation3::from_euler_angles(roll, pitch, 0.0) * mag;
        (mag.norm(), (-level.z).atan2(level.xy().norm()))
    }

    /// Magnetometer samples rejected as disturbed so far.
    pub fn mag_rejected(&self) -> u64 {
        self.rejected
    }

    /// True while the last magnetometer sample was rejected.
    pub fn mag_disturbed(&self) -> bool {
        self.rejecting_s > 0.0
    }

    /// Starts from averaged absolute vectors (e.g. over the standstill window), which
    /// beats starting from one noisy sample.
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        (self.roll, self.pitch) = tilt_rad(acc);
        self.initialised = true;
        if let Some(m) = mag {
            self.yaw = heading_rad(m, self.roll, self.pitch, self.params.declination_rad);
            self.have_heading = true;
            self.mag_ref = Some(self.norm_dip(m, self.roll, self.pitch));
        }
    }

    /// Gyro-only step (the accelerometer is not trusted for this sample).
    pub fn propagate(&mut self, gyr_rad_s: &Vector3<f64>, dt_s: f64) {
        if !self.initialised {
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
        self.roll = wrap_pi(self.roll + (p + (sr * q + cr * r) * sp / cp) * dt_s);
        self.pitch += (cr * q - sr * r) * dt_s;
        self.yaw = wrap_pi(self.yaw + (sr * q + cr * r) / cp * dt_s);
    }

    /// Gyro + accelerometer step. `gyr_rad_s` bias-free body rate, `acc` specific force.
    pub fn update_imu(&mut self, gyr_rad_s: &Vector3<f64>, acc: &Vector3<f64>, dt_s: f64) {
        let (ar, ap) = tilt_rad(acc);
        if !self.initialised {
            (self.roll, self.pitch) = (ar, ap);
            self.initialised = true;
            self.tilt_n = 1;
            return;
        }
        self.propagate(gyr_rad_s, dt_s);
        self.tilt_n = self.tilt_n.saturating_add(1);
        let k = (dt_s / (self.params.tilt_tau_s + dt_s)).max(1.0 / f64::from(self.tilt_n));
        self.roll = wrap_pi(self.roll - k * wrap_pi(self.roll - ar));
        self.pitch -= k * (self.pitch - ap);
    }

    /// Remembers the attitude at device time `t_s` (call once per sample), so a late
    /// magnetometer sample can be compared with the attitude it was measured at.
    pub fn record(&mut self, t_s: f64) {
        if self.history.len() == HISTORY_LEN {
            self.history.pop_front();
        }
        self.history
            .push_back((t_s, self.roll, self.pitch, self.yaw));
    }

    /// Roll, pitch, yaw at `age_s` before the newest recorded sample (the current state
    /// when the history does not reach back that far).
    fn attitude_ago(&self, age_s: f64) -> (f64, f64, f64) {
        let Some(&(now, ..)) = self.history.back() else {
            return (self.roll, self.pitch, self.yaw);
        };
        let want = now - age_s;
        match self.history.iter().rev().find(|h| h.0 <= want) {
            Some(&(_, r, p, y)) if age_s > 0.0 => (r, p, y),
            _ => (self.roll, self.pitch, self.yaw),
        }
    }

    /// Magnetometer step; `dt_s` is the time since the previous magnetometer sample,
    /// `age_s` how old the sample is (the board's acquisition latency). The heading
    /// error is measured against the attitude of that time and corrected now, so a
    /// late sample does not drag the heading while the board turns.
    pub fn update_mag(&mut self, mag: &Vector3<f64>, dt_s: f64, age_s: f64) {
        if !self.initialised {
            return;
        }
        let (roll_then, pitch_then, yaw_then) = self.attitude_ago(age_s);
        let (norm, dip) = self.norm_dip(mag, roll_then, pitch_then);
        let p = self.params;
        if let Some((rn, rd)) = self.mag_ref {
            let bad_norm =
                p.mag_norm_tolerance > 0.0 && (norm / rn - 1.0).abs() > p.mag_norm_tolerance;
            let bad_dip =
                p.mag_dip_tolerance_rad > 0.0 && (dip - rd).abs() > p.mag_dip_tolerance_rad;
            if bad_norm || bad_dip {
                self.rejecting_s += dt_s.max(1e-6);
                if self.rejecting_s < p.mag_reject_timeout_s {
                    self.rejected += 1;
                    return;
                }
                // Rejected for too long: this is the field here now.
                self.mag_ref = Some((norm, dip));
            }
        } else {
            self.mag_ref = Some((norm, dip));
        }
        self.rejecting_s = 0.0;
        let h = heading_rad(mag, roll_then, pitch_then, self.params.declination_rad);
        if !self.have_heading {
            self.yaw = wrap_pi(h + (self.yaw - yaw_then));
            self.have_heading = true;
            self.heading_n = 1;
            return;
        }
        self.heading_n = self.heading_n.saturating_add(1);
        let k = (dt_s / (self.params.heading_tau_s + dt_s)).max(1.0 / f64::from(self.heading_n));
        self.yaw = wrap_pi(self.yaw - k * wrap_pi(yaw_then - h));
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
        let mut f = Complementary::new(ComplementaryParams {
            mag_norm_tolerance: 0.0,
            mag_dip_tolerance_rad: 0.0,
            ..Default::default()
        });
        // Start wrong: first sample seen is level, then the true one.
        f.update_imu(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 9.81), 0.01);
        f.update_mag(&Vector3::new(0.0, 20e-6, -44e-6), 0.04, 0.0);
        for k in 0..4000 {
            f.update_imu(&Vector3::zeros(), &acc, 0.01);
            if k % 4 == 0 {
                f.update_mag(&mag, 0.04, 0.0);
            }
        }
        let err = (f.orientation().unwrap().inverse() * q)
            .angle()
            .to_degrees();
        assert!(err < 0.01, "error {err} deg");
    }

    #[test]
    fn disturbed_field_is_rejected_then_adopted_after_timeout() {
        let field = Vector3::new(0.0, 20e-6, -44e-6);
        let g = Vector3::new(0.0, 0.0, 9.81);
        let mut f = Complementary::new(ComplementaryParams {
            mag_reject_timeout_s: 5.0,
            ..Default::default()
        });
        f.initialise(&g, Some(&field));
        let magnet = field + Vector3::new(25e-6, 0.0, 0.0);
        for _ in 0..100 {
            f.update_imu(&Vector3::zeros(), &g, 0.01);
            f.update_mag(&magnet, 0.04, 0.0);
        }
        // 4 s of a magnet: every sample rejected, heading untouched.
        assert_eq!(f.mag_rejected(), 100);
        let (_, _, yaw) = f.orientation().unwrap().euler_angles();
        assert!(yaw.abs() < 1e-9, "heading moved: {yaw}");
        assert!(f.mag_disturbed());
        for _ in 0..100 {
            f.update_mag(&magnet, 0.04, 0.0);
        }
        // After the 5 s time-out the new field is adopted.
        assert!(f.mag_rejected() < 200 && !f.mag_disturbed());
    }
}
