//! The seed's complementary filter (Skula, Fig. 9), on quaternions.
//!
//! The seed propagates each Euler angle with the gyro and pulls it toward the absolute
//! angle: `angle -= k * (angle - absolute)`. Here the same two corrections act on a
//! body-to-ENU quaternion, so nothing is singular at pitch +-90 deg (the Euler form
//! failed with 87 to 119 deg on BROAD trials that pass it):
//! - propagate: `q <- q Exp(w dt)`;
//! - tilt: the rotation (about a horizontal world axis) that takes the measured gravity
//!   direction onto the vertical is the tilt's `absolute - angle`; `k` times it is
//!   applied, `q <- Exp(k theta) q`. Heading is not touched by it;
//! - heading: the tilt-compensated heading of the field (seed eq. 4, 5) against the
//!   estimate's, about the world vertical, `q <- Exp(k_h dpsi e_z) q`.
//!
//! The gain is not a parameter itself because it depends on the sample rate; it is
//! derived from a time constant: `k = dt / (tau + dt)`.
//!
//! Additions to the seed, each a rule the seed states elsewhere or a guard:
//! - the gyro offset is measured at every standstill (the seed measures it at
//!   standstill once): `fusion::rest` finds rest by the variation of rate and force, and
//!   the offset follows the mean rate with [`BIAS_TAU_S`]. Before the first rest any
//!   mean rate within [`FIRST_REST_CLIP_RAD_S`] counts (a MEMS gyro's bias over
//!   temperature), after it one within `fusion::rest::REST_RATE_CLIP_RAD_S` of the
//!   offset, so a slow steady turn is not taken for an offset;
//! - the accelerometer is not used for tilt while |f| is far from g (`acc_reject_m_s2`);
//! - the magnetometer passes the same disturbance gate as the Kalman filter's
//!   (`fusion::mag_gate`, after VQF: norm and dip against a reference that follows the
//!   field, a candidate field, a time-out after which the field counts half).
//!
//! Start-up: right after a (re)start from a single sample, the gain is `max(k, 1/n)` for
//! the n-th correction, so the first corrections average the absolute angles with equal
//! weights instead of trusting one noisy sample (no extra parameter: it hands over to
//! `k` by itself once `1/n < k`).

use super::absolute::{heading_rad, tilt_rad, wrap_pi};
use super::mag_gate::{MagGate, MagGateParams, MagUse};
use super::rest::{RestDetector, REST_ACC_M_S2, REST_GYR_RAD_S, REST_RATE_CLIP_RAD_S, REST_TIME_S};
use nalgebra::{UnitQuaternion, Vector3};

/// Time constant with which the gyro offset follows the mean rate at rest, s (the
/// board's start-up standstill window is 2 s).
pub const BIAS_TAU_S: f64 = 2.0;
/// Largest mean rate taken as an offset before the first rest, rad/s (10 deg/s: the
/// ADIS16350's bias moves 0.1 deg/s per degC, so 40 degC from calibration plus its
/// initial offset).
pub const FIRST_REST_CLIP_RAD_S: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Time constant and rotation time of the magnetic gate's reference and candidate,
/// s (VQF's magRefTau... and magNewTime, as the Kalman filter's defaults).
const MAG_REF_TAU_S: f64 = 10.0;
/// Time constant of the world-frame low-pass of the specific force, s (VQF's tauAcc).
pub const ACC_LP_TAU_S: f64 = 3.0;
const MAG_NEW_TIME_S: f64 = 20.0;

/// Standard gravity, m/s^2.
const G_M_S2: f64 = 9.80665;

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
    /// Accelerometer gate (not in the seed): a specific force whose norm differs from g
    /// by more than this is not used for tilt, m/s^2 (an acceleration of the body, not
    /// gravity). Range (0, 100]. Default 2.0, as the Kalman filter's: a 0.2 g
    /// acceleration would tilt the absolute angle by 11 deg.
    pub acc_reject_m_s2: f64,
    /// Magnetic disturbance gate (not in the seed; `fusion::mag_gate`): a field whose
    /// norm differs from the reference by more than this fraction is not used for
    /// heading. Range [0, 10]; 0 disables the test. Default 0.1 (VQF's magNormTh).
    pub mag_norm_tolerance: f64,
    /// Gate on the dip angle: largest difference from the reference, rad. Range
    /// [0, pi/2]; 0 disables. Default 0.1745 (10 deg, VQF's magDipTh).
    pub mag_dip_tolerance_rad: f64,
    /// Longest time a disturbed field is left out, s; after it the field is used at half
    /// the gain, unless its norm is one no place on Earth has. A budget that starts
    /// spent and is earned by undisturbed time (`fusion::mag_gate`). Range (0, 3600].
    /// Default 60 (VQF's magMaxRejectionTime).
    pub mag_reject_timeout_s: f64,
}

impl Default for ComplementaryParams {
    fn default() -> Self {
        ComplementaryParams {
            tilt_tau_s: 2.0,
            heading_tau_s: 4.0,
            declination_rad: 0.0,
            acc_reject_m_s2: 2.0,
            mag_norm_tolerance: 0.1,
            mag_dip_tolerance_rad: 10f64.to_radians(),
            mag_reject_timeout_s: 60.0,
        }
    }
}

/// Filter state: the body-to-ENU orientation.
#[derive(Debug, Clone)]
pub struct Complementary {
    params: ComplementaryParams,
    q: UnitQuaternion<f64>,
    initialised: bool,
    have_heading: bool,
    /// Corrections since the tilt / heading were (re)started from one sample.
    tilt_n: u32,
    heading_n: u32,
    /// Recent orientations: (device time s, body-to-ENU).
    history: std::collections::VecDeque<(f64, UnitQuaternion<f64>)>,
    /// The gyro offset measured at rest, rad/s, and whether a rest has been seen.
    bias: Vector3<f64>,
    rested: bool,
    rest: RestDetector,
    rest_s: f64,
    /// The specific force low-passed in the world frame, and its sample count.
    acc_lp_world: Option<Vector3<f64>>,
    acc_lp_n: u32,
    /// The body's rate of the last sample, rad/s (the magnetic gate's "turning" test).
    rate_rad_s: f64,
    mag_gate: MagGate,
    rejected: u64,
    /// The heading a start without a field takes, rad: the one held before a gap that
    /// lost the state (`Fusion::restart_after_gap`), else 0.
    start_yaw_rad: f64,
}

impl Complementary {
    pub fn new(params: ComplementaryParams) -> Self {
        Complementary {
            params,
            q: UnitQuaternion::identity(),
            initialised: false,
            have_heading: false,
            tilt_n: u32::MAX,
            heading_n: u32::MAX,
            history: std::collections::VecDeque::with_capacity(HISTORY_LEN),
            bias: Vector3::zeros(),
            rested: false,
            rest: RestDetector::default(),
            rest_s: 0.0,
            acc_lp_world: None,
            acc_lp_n: 0,
            rate_rad_s: 0.0,
            mag_gate: MagGate::new(MagGateParams {
                norm_tolerance: params.mag_norm_tolerance,
                dip_tolerance_rad: params.mag_dip_tolerance_rad,
                ref_tau_s: MAG_REF_TAU_S,
                new_time_s: MAG_NEW_TIME_S,
                reject_timeout_s: params.mag_reject_timeout_s,
            }),
            rejected: 0,
            start_yaw_rad: 0.0,
        }
    }

    /// Back to uninitialised. The gyro offset and the magnetic reference are kept: the
    /// sensor and the place did not change.
    pub fn reset(&mut self) {
        let old = std::mem::replace(self, Self::new(self.params));
        self.bias = old.bias;
        self.rested = old.rested;
        self.mag_gate = old.mag_gate;
        self.rejected = old.rejected;
    }

    /// [`Self::reset`], the next start taking `yaw_rad` as its heading until a field
    /// gives one (`Fusion::restart_after_gap` chooses it).
    pub fn restart_at_yaw(&mut self, yaw_rad: f64) {
        self.reset();
        self.start_yaw_rad = yaw_rad;
    }

    /// True once a field has given the heading (9D); false in 6D.
    pub fn has_field_heading(&self) -> bool {
        self.have_heading
    }

    /// The gyro offset measured at rest, rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// Norm and sine of the dip (below the horizontal) of a field seen at `q`.
    fn norm_sin_dip(mag: &Vector3<f64>, q: &UnitQuaternion<f64>) -> (f64, f64) {
        let n = mag.norm();
        (n, -(q * mag).z / n)
    }

    /// Magnetometer samples rejected as disturbed so far.
    pub fn mag_rejected(&self) -> u64 {
        self.rejected
    }

    /// True while the last magnetometer sample was rejected.
    pub fn mag_disturbed(&self) -> bool {
        self.mag_gate.disturbed()
    }

    /// Starts from averaged absolute vectors (e.g. over the standstill window), which
    /// beats starting from one noisy sample.
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        let (roll, pitch) = tilt_rad(acc);
        let yaw = mag.map_or(self.start_yaw_rad, |m| {
            heading_rad(m, roll, pitch, self.params.declination_rad)
        });
        self.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        self.initialised = true;
        if let Some(m) = mag {
            self.have_heading = true;
            let (n, sd) = Self::norm_sin_dip(m, &self.q);
            self.mag_gate.set_reference(n, sd);
        }
    }

    /// Gyro-only step (the accelerometer is not trusted for this sample).
    pub fn propagate(&mut self, gyr_rad_s: &Vector3<f64>, dt_s: f64) {
        if !self.initialised {
            return;
        }
        let w = gyr_rad_s - self.bias;
        self.rate_rad_s = w.norm();
        self.q *= UnitQuaternion::from_scaled_axis(w * dt_s);
    }

    /// Bridges a gap of `gap_s` (`fusion::driver`): the gyro along the line of rates
    /// from `gyr_from` to `gyr_to`; the rest detector forgets the gap, and the
    /// force's low-pass starts again once the attitude is uncertain beyond
    /// `kalman::GAP_LOWPASS_RESTART_RAD` (`sigma_rad`, this filter has no covariance).
    pub fn bridge(
        &mut self,
        gyr_from: &Vector3<f64>,
        gyr_to: &Vector3<f64>,
        gap_s: f64,
        sigma_rad: f64,
    ) {
        if !self.initialised || gap_s <= 0.0 {
            return;
        }
        for (w, h) in super::driver::line_steps(gyr_from, gyr_to, gap_s) {
            self.propagate(&w, h);
        }
        self.rest = RestDetector::default();
        self.rest_s = 0.0;
        if sigma_rad > super::kalman::GAP_LOWPASS_RESTART_RAD {
            self.acc_lp_world = None;
            self.acc_lp_n = 0;
        }
    }

    /// The seed's standstill offset, at every standstill (module header).
    fn learn_offset(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) {
        let (gm, am) = self.rest.push(gyr, acc, dt);
        let clip = if self.rested {
            REST_RATE_CLIP_RAD_S
        } else {
            FIRST_REST_CLIP_RAD_S
        };
        let still = gm < REST_GYR_RAD_S * REST_GYR_RAD_S
            && am < REST_ACC_M_S2 * REST_ACC_M_S2
            && (self.rest.gyr_mean - self.bias).amax() < clip;
        self.rest_s = if still { self.rest_s + dt } else { 0.0 };
        if self.rest_s >= REST_TIME_S {
            if !self.rested {
                // The first rest: the mean so far is the offset (an equal-weight start).
                self.bias = self.rest.gyr_mean;
                self.rested = true;
            }
            self.bias += (gyr - self.bias) * (dt / (BIAS_TAU_S + dt));
        }
    }

    /// Gyro + accelerometer step. `gyr_rad_s` bias-free body rate, `acc` specific force.
    pub fn update_imu(&mut self, gyr_rad_s: &Vector3<f64>, acc: &Vector3<f64>, dt_s: f64) {
        if !self.initialised {
            let (roll, pitch) = tilt_rad(acc);
            self.q = UnitQuaternion::from_euler_angles(roll, pitch, self.start_yaw_rad);
            self.initialised = true;
            self.tilt_n = 1;
            return;
        }
        self.learn_offset(gyr_rad_s, acc, dt_s);
        self.propagate(gyr_rad_s, dt_s);
        // The force low-passed in the world frame: a translation's accelerations average
        // out, gravity stays (VQF's tauAcc; an equal-weight start).
        let aw = self.q * acc;
        self.acc_lp_n = self.acc_lp_n.saturating_add(1);
        let k_lp = (dt_s / (ACC_LP_TAU_S + dt_s)).max(1.0 / f64::from(self.acc_lp_n));
        let lp = self.acc_lp_world.map_or(aw, |lp| lp + (aw - lp) * k_lp);
        self.acc_lp_world = Some(lp);
        let acc = &self.q.inverse_transform_vector(&lp);
        let n = acc.norm();
        // A force far from g is mostly acceleration, not gravity: no tilt from it.
        if n < 1e-9 || (n - G_M_S2).abs() > self.params.acc_reject_m_s2 {
            return;
        }
        self.tilt_n = self.tilt_n.saturating_add(1);
        let k = (dt_s / (self.params.tilt_tau_s + dt_s)).max(1.0 / f64::from(self.tilt_n));
        // The measured "up" in the world frame, and the rotation taking it onto e_z:
        // the tilt's (absolute - estimate) as a rotation vector (horizontal axis).
        let up = self.q * (acc / n);
        let axis = up.cross(&Vector3::z());
        let s = axis.norm();
        if s > 1e-12 {
            let angle = s.atan2(up.z);
            let c = UnitQuaternion::from_scaled_axis(axis * (k * angle / s));
            self.q = c * self.q;
        }
    }

    /// Remembers the attitude at device time `t_s` (call once per sample), so a late
    /// magnetometer sample can be compared with the attitude it was measured at.
    pub fn record(&mut self, t_s: f64) {
        if self.history.len() == HISTORY_LEN {
            self.history.pop_front();
        }
        self.history.push_back((t_s, self.q));
    }

    /// The orientation `age_s` before the newest recorded sample (the current one when
    /// the history does not reach back that far).
    fn orientation_ago(&self, age_s: f64) -> UnitQuaternion<f64> {
        let Some(&(now, _)) = self.history.back() else {
            return self.q;
        };
        let want = now - age_s;
        match self.history.iter().rev().find(|h| h.0 <= want) {
            Some(&(_, q)) if age_s > 0.0 => q,
            _ => self.q,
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
        let then = self.orientation_ago(age_s);
        let (norm, sin_dip) = Self::norm_sin_dip(mag, &then);
        let p = self.params;
        // The heading gain is fast (4 s), so a sample outside the tolerances is left out
        // even while the gate's low-passed field is still inside them.
        let raw_ok = self.mag_gate.raw_inside(norm, sin_dip);
        let weight = match self.mag_gate.step(norm, sin_dip, self.rate_rad_s, dt_s) {
            // f > 1: the time-out has passed; the field is used at reduced weight.
            MagUse::Use(f) if raw_ok || f > 1.0 => 1.0 / (f * f),
            _ => {
                self.rejected += 1;
                return;
            }
        };
        // The heading's (absolute - estimate) at the sample's time: the field in the
        // world frame of `then` should point to magnetic north, 90 deg - declination
        // from east. Tilt-compensated by construction (the field is turned by the whole
        // orientation), as seed eq. 4, 5 compensate it by roll and pitch.
        let w = then * mag;
        if w.xy().norm() < 1e-12 {
            return;
        }
        let err = wrap_pi(std::f64::consts::FRAC_PI_2 - p.declination_rad - w.y.atan2(w.x));
        let turn = |a: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
        if !self.have_heading {
            self.q = turn(err) * self.q;
            self.have_heading = true;
            self.heading_n = 1;
            return;
        }
        self.heading_n = self.heading_n.saturating_add(1);
        let k = (dt_s / (self.params.heading_tau_s + dt_s)).max(1.0 / f64::from(self.heading_n));
        self.q = turn(k * weight * err) * self.q;
    }

    /// Current body-to-ENU orientation, once initialised.
    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        self.initialised.then_some(self.q)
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
    fn disturbed_field_is_rejected_then_used_after_timeout() {
        let field = Vector3::new(0.0, 20e-6, -44e-6);
        let g = Vector3::new(0.0, 0.0, 9.81);
        let mut f = Complementary::new(ComplementaryParams {
            mag_reject_timeout_s: 5.0,
            ..Default::default()
        });
        f.initialise(&g, Some(&field));
        let magnet = field + Vector3::new(25e-6, 0.0, 0.0);
        let yaw = |f: &Complementary| f.orientation().unwrap().euler_angles().2.to_degrees();
        // 3 s undisturbed earn the 5 s time-out (it starts spent: `mag_gate`).
        for _ in 0..75 {
            f.update_imu(&Vector3::zeros(), &g, 0.04);
            f.update_mag(&field, 0.04, 0.0);
        }
        for _ in 0..100 {
            f.update_imu(&Vector3::zeros(), &g, 0.04);
            f.update_mag(&magnet, 0.04, 0.0);
        }
        // 4 s of a magnet: rejected (the gate's low-pass lets the first samples by),
        // the heading held within 2 deg although the magnet says 51 deg (measured 1.0).
        assert!(f.mag_rejected() >= 95, "{}", f.mag_rejected());
        assert!(yaw(&f).abs() < 2.0, "heading moved: {} deg", yaw(&f));
        assert!(f.mag_disturbed());
        for _ in 0..200 {
            f.update_imu(&Vector3::zeros(), &g, 0.04);
            f.update_mag(&magnet, 0.04, 0.0);
        }
        // After the 5 s time-out the field is used (at half the gain): the heading
        // turns toward it.
        assert!(yaw(&f).abs() > 5.0, "heading {} deg", yaw(&f));
    }
}
