//! Multiplicative extended Kalman filter (the seed's "next step"): orientation and gyro
//! bias, 6D (gyro + accelerometer) or 9D (+ magnetometer, heading only).
//!
//! State: body-to-ENU quaternion `q` and gyro bias `b`; the error state is a body-frame
//! rotation `dtheta` (R_true = R_est Exp(dtheta)) and `db`, covariance 6x6 (Markley,
//! "Attitude Error Representations for Kalman Filtering", JGCD 26(2), 2003).
//! - predict: `q <- q Exp((w - b) dt)`, `F = [[I - [w x] dt, -I dt], [0, I]]`,
//!   `Q = diag(Ng^2 dt, Nb^2 dt)`;
//! - accelerometer: the gravity direction `h = R^T e_z` against the normalised specific
//!   force, `H = [[h x], 0]`, gated by the norm of the force and the innovation;
//! - magnetometer, heading only: the yaw error of the horizontal field in the world
//!   frame, `H = [(R^T e_z)^T, 0]`, gated by field norm and dip angle with a time-out;
//! - rest: when the rate and the force stay still, `w - b = 0` as a measurement, which
//!   learns the bias at standstill (it is also observable in motion through the
//!   cross-covariances).
//!
//! Every noise is a density, so the discrete noises follow from dt and the filter
//! behaves the same at any rate.

use super::absolute::{heading_rad, tilt_rad, wrap_pi};
use nalgebra::{Matrix3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};

/// Parameters (independent of the sample rate: every noise is a density or a time
/// constant). Defaults: one set for every BROAD trial (docs/fusion.md has the scores and
/// how they were chosen).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanParams {
    /// Gyro noise density, rad/s/sqrt(Hz). Range (0, 1]. Default 0.004.
    pub gyr_noise_rad_s_sqrt_hz: f64,
    /// Gyro bias random walk, rad/s/sqrt(s): how fast the bias may wander. Range
    /// [0, 0.1]. Default 5e-5 (0.05 deg/s over 20 minutes).
    pub bias_walk_rad_s_sqrt_s: f64,
    /// Initial gyro bias uncertainty, rad/s. Range (0, 1]. Default 0.01 (0.6 deg/s).
    pub bias_init_rad_s: f64,
    /// Gravity-direction noise density of the (low-passed) accelerometer, rad*sqrt(s)
    /// (its ratio to the gyro noise is the tilt time constant, here 3 s). Range (0, 10].
    /// Default 0.012.
    pub acc_noise_rad_sqrt_s: f64,
    /// Largest deviation of |specific force| from g that is still used, m/s^2.
    /// Range (0, 100]. Default 2.0.
    pub acc_reject_m_s2: f64,
    /// Time constant of the world-frame low-pass of the specific force, s (0: off):
    /// accelerations of a translation average out, gravity stays (VQF's tauAcc).
    /// Range [0, 10]. Default 3.
    pub acc_lowpass_tau_s: f64,
    /// Heading noise density of the magnetometer, rad*sqrt(s) (time constant
    /// 0.15 / 0.004 = 37 s against the gyro). Range (0, 100]. Default 0.15.
    pub mag_noise_rad_sqrt_s: f64,
    /// Field norm change (fraction) and dip change (rad) from the reference that mark a
    /// disturbance. Defaults 0.06 and 0.0873 (5 deg); 0 disables either.
    pub mag_norm_tolerance: f64,
    pub mag_dip_tolerance_rad: f64,
    /// After this long rejecting, the field is taken as the new reference, s.
    /// Range (0, inf). Default 60 (VQF's magRejectionTime).
    pub mag_reject_timeout_s: f64,
    /// Magnetic declination (east positive), rad. Default 0.
    pub declination_rad: f64,
    /// Rest detection: rate below this (rad/s) and force within `rest_acc_m_s2` of g for
    /// `rest_time_s`. Defaults 0.035 (2 deg/s), 0.5, 1.0.
    pub rest_gyr_rad_s: f64,
    pub rest_acc_m_s2: f64,
    pub rest_time_s: f64,
    /// Keep heading and inclination apart: the accelerometer's correction has no part
    /// about the vertical, the magnetometer's only that part. Default true.
    pub decouple_heading: bool,
}

impl Default for KalmanParams {
    fn default() -> Self {
        KalmanParams {
            gyr_noise_rad_s_sqrt_hz: 0.004,
            bias_walk_rad_s_sqrt_s: 5e-5,
            bias_init_rad_s: 0.01,
            acc_noise_rad_sqrt_s: 0.012,
            acc_reject_m_s2: 2.0,
            acc_lowpass_tau_s: 3.0,
            mag_noise_rad_sqrt_s: 0.15,
            mag_norm_tolerance: 0.06,
            mag_dip_tolerance_rad: 5f64.to_radians(),
            mag_reject_timeout_s: 60.0,
            declination_rad: 0.0,
            rest_gyr_rad_s: 2f64.to_radians(),
            rest_acc_m_s2: 0.5,
            rest_time_s: 1.0,
            decouple_heading: true,
        }
    }
}

const G: f64 = 9.80665;
/// Gated-out time after which the tilt is taken from the accelerometer again, s.
const ACC_RECOVER_S: f64 = 1.0;

/// `Exp(v)` as a quaternion, cos(|v|/2) + sin(|v|/2) v/|v|: by its series for the small
/// angles of one sample (error below 1e-14 for |v| < 0.05 rad, 61 rad/s at 819 Hz; the
/// caller normalises), exactly beyond.
fn exp_half(v: &Vector3<f64>) -> nalgebra::Quaternion<f64> {
    let t2 = v.norm_squared();
    if t2 < 2.5e-3 {
        let c = 1.0 - t2 / 8.0 + t2 * t2 / 384.0;
        let s = 0.5 * (1.0 - t2 / 24.0 + t2 * t2 / 1920.0);
        nalgebra::Quaternion::new(c, s * v.x, s * v.y, s * v.z)
    } else {
        UnitQuaternion::from_scaled_axis(*v).into_inner()
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[derive(Debug, Clone)]
pub struct Kalman {
    p: KalmanParams,
    q: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    cov: Matrix6<f64>,
    initialised: bool,
    have_heading: bool,
    /// Field reference: norm T, and the sines bounding the accepted dip.
    mag_ref: Option<(f64, f64, f64)>,
    rejecting_s: f64,
    rest_s: f64,
    /// Time the accelerometer innovation has been gated out in a row, s.
    acc_gated_s: f64,
    /// Low-passed specific force in the world frame (`acc_lowpass_tau_s`).
    acc_lp_world: Option<Vector3<f64>>,
    /// Gyro-only strapdown orientation: the almost-inertial frame of that low-pass.
    q_gyro: UnitQuaternion<f64>,
    last_gyr: Vector3<f64>,
    /// Counters: accelerometer and magnetometer samples rejected.
    pub acc_rejected: u64,
    pub mag_rejected: u64,
}

impl Kalman {
    pub fn new(p: KalmanParams) -> Self {
        Kalman {
            p,
            q: UnitQuaternion::identity(),
            bias: Vector3::zeros(),
            cov: Matrix6::identity(),
            initialised: false,
            have_heading: false,
            mag_ref: None,
            rejecting_s: 0.0,
            rest_s: 0.0,
            acc_gated_s: 0.0,
            acc_lp_world: None,
            q_gyro: UnitQuaternion::identity(),
            last_gyr: Vector3::zeros(),
            acc_rejected: 0,
            mag_rejected: 0,
        }
    }

    pub fn reset(&mut self) {
        let bias = self.bias;
        *self = Self::new(self.p);
        self.bias = bias;
    }

    fn init_cov(&mut self) {
        let a = 5f64.to_radians().powi(2);
        let b = self.p.bias_init_rad_s.powi(2);
        // The heading gets the same small variance without a magnetometer: its value is
        // arbitrary then, and a large variance in an unobservable direction makes the
        // linearised filter "learn" it from tilt as the body turns (false observability).
        self.cov = Matrix6::from_diagonal(&Vector6::new(a, a, a, b, b, b));
    }

    /// Starts from the gravity and (9D) field vectors.
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        let (r, p) = tilt_rad(acc);
        let y = mag.map_or(0.0, |m| heading_rad(m, r, p, self.p.declination_rad));
        self.q = UnitQuaternion::from_euler_angles(r, p, y);
        self.have_heading = mag.is_some();
        self.initialised = true;
        self.init_cov();
        if let Some(m) = mag {
            self.mag_ref = Some(self.reference(m));
        }
    }

    fn correct(&mut self, dx: &Vector6<f64>) {
        // Corrections are small (gated): q Exp(dtheta) to second order, renormalised
        // (Markley 2003, the Gibbs-vector reset), without sin/cos.
        let h = 0.5 * Vector3::new(dx[0], dx[1], dx[2]);
        let dq = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(1.0, h.x, h.y, h.z));
        self.q *= dq;
        self.bias += Vector3::new(dx[3], dx[4], dx[5]);
    }

    /// Gyro + accelerometer step.
    pub fn update_imu(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) {
        if !self.initialised {
            self.initialise(acc, None);
            return;
        }
        let w = gyr - self.bias;
        self.last_gyr = *gyr;
        // Predict.
        self.q = UnitQuaternion::new_normalize(self.q.into_inner() * exp_half(&(w * dt)));
        self.predict_cov(&w, dt);

        // Rest: the rate is the bias.
        let still =
            w.norm() < self.p.rest_gyr_rad_s && (acc.norm() - G).abs() < self.p.rest_acc_m_s2;
        self.rest_s = if still { self.rest_s + dt } else { 0.0 };
        if self.rest_s >= self.p.rest_time_s && dt > 0.0 {
            // H = [0, I]: P H^T is the bias columns of P.
            let pht: SMatrix<f64, 6, 3> = self.cov.fixed_columns::<3>(3).into();
            let r = (self.p.gyr_noise_rad_s_sqrt_hz.powi(2) / dt) * Matrix3::identity();
            let s_mat = pht.fixed_rows::<3>(3) + r;
            self.update3(&(gyr - self.bias), &pht, &s_mat, f64::INFINITY, None);
        }

        // Accelerometer: gravity direction. Low-pass filtered in the world frame (the
        // specific force turned by the current estimate, as VQF does): accelerations of
        // a translation average out, gravity stays. tau = 0 uses the raw sample.
        let acc = if self.p.acc_lowpass_tau_s > 0.0 && dt > 0.0 {
            // The frame is the gyro's own strapdown integration (bias removed), not the
            // corrected estimate: corrections must not feed back through the filter.
            // Second order without sin/cos: this frame only has to hold still for a few
            // time constants, not to be exact.
            let h = w * (0.5 * dt);
            self.q_gyro = UnitQuaternion::new_normalize(
                self.q_gyro.into_inner() * nalgebra::Quaternion::new(1.0, h.x, h.y, h.z),
            );
            let aw = self.q_gyro * acc;
            let lp = match self.acc_lp_world {
                Some(lp) => lp + (aw - lp) * (dt / (self.p.acc_lowpass_tau_s + dt)),
                None => aw,
            };
            self.acc_lp_world = Some(lp);
            self.q_gyro.inverse_transform_vector(&lp)
        } else {
            *acc
        };
        let acc = &acc;
        let n = acc.norm();
        if n < 1e-6 || (n - G).abs() > self.p.acc_reject_m_s2 || dt <= 0.0 {
            self.acc_rejected += 1;
            return;
        }
        let hv = self.q.inverse_transform_vector(&Vector3::z());
        let resid = acc / n - hv;
        // H = [[h x], 0]: only the attitude columns of P enter.
        let s_hv = skew(&hv);
        // Row i of P_att [h x]^T is h x (row i of P_att): six cross products.
        let mut pht = SMatrix::<f64, 6, 3>::zeros();
        for i in 0..6 {
            let r = Vector3::new(self.cov[(i, 0)], self.cov[(i, 1)], self.cov[(i, 2)]);
            let c = hv.cross(&r);
            pht[(i, 0)] = c.x;
            pht[(i, 1)] = c.y;
            pht[(i, 2)] = c.z;
        }
        let s_mat = s_hv * pht.fixed_rows::<3>(0);
        let r = (self.p.acc_noise_rad_sqrt_s.powi(2) / dt) * Matrix3::identity();
        let vertical = self.p.decouple_heading.then_some(&hv);
        if self.update3(&resid, &pht, &(s_mat + r), 25.0, vertical) {
            self.acc_gated_s = 0.0;
        } else {
            self.acc_rejected += 1;
            self.acc_gated_s += dt;
            // A plausible force the state cannot explain for a whole second. Far off (more
            // than 60 deg: a start upside down) the linearised update cannot turn the
            // state, so the tilt is taken from the force (the heading kept); otherwise the
            // tilt covariance is opened by the innovation, so the data is trusted again.
            if self.acc_gated_s > ACC_RECOVER_S {
                if resid.norm() > 1.0 {
                    let (_, _, yaw) = self.q.euler_angles();
                    let (roll, pitch) = tilt_rad(acc);
                    self.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                    // The field's reference dip was measured with the wrong tilt:
                    // take it again from the next sample.
                    self.mag_ref = None;
                }
                let a = resid.norm_squared().max(5f64.to_radians().powi(2));
                self.cov[(0, 0)] += a;
                self.cov[(1, 1)] += a;
                self.acc_gated_s = 0.0;
            }
        }
    }

    /// `P <- F P F^T + Q` with `F = [[Phi, -I dt], [0, I]]`, `Phi = I - [w x] dt`, by
    /// blocks (`P = [[A, B], [B^T, C]]`): `B' = Phi B - C dt`,
    /// `A' = (Phi A - B^T dt) Phi^T - B' dt`, `C' = C`. `Phi X = X - dt (w x X)` is
    /// a cross product per column (benches/trifuse.rs, filter_9d).
    fn predict_cov(&mut self, w: &Vector3<f64>, dt: f64) {
        let a: Matrix3<f64> = self.cov.fixed_view::<3, 3>(0, 0).into();
        let b: Matrix3<f64> = self.cov.fixed_view::<3, 3>(0, 3).into();
        let c: Matrix3<f64> = self.cov.fixed_view::<3, 3>(3, 3).into();
        let wx = |m: &Matrix3<f64>| -> Matrix3<f64> {
            let col = |i: usize| -> Vector3<f64> { w.cross(&m.column(i).clone_owned()) };
            Matrix3::from_columns(&[col(0), col(1), col(2)])
        };
        let b2 = b - (wx(&b) + c) * dt;
        let m = a - (wx(&a) + b.transpose()) * dt;
        // M Phi^T = (Phi M^T)^T.
        let mt = m.transpose();
        let mut a2 = (mt - wx(&mt) * dt).transpose() - b2 * dt;
        let ng = self.p.gyr_noise_rad_s_sqrt_hz.powi(2) * dt;
        let nb = self.p.bias_walk_rad_s_sqrt_s.powi(2) * dt;
        a2 = (a2 + a2.transpose()) * 0.5;
        for i in 0..3 {
            a2[(i, i)] += ng;
        }
        self.cov.fixed_view_mut::<3, 3>(0, 0).copy_from(&a2);
        self.cov.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
        self.cov
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&b2.transpose());
        for i in 3..6 {
            self.cov[(i, i)] += nb;
        }
    }

    /// Update with a chi-square gate; false when gated out. The caller passes `P H^T`
    /// and `S = H P H^T + R` (each H here is sparse, so it forms them cheaply). The
    /// covariance update is `P - K (H P)`, symmetrised: in f64 it keeps P positive
    /// definite here at a third of the Joseph form's cost.
    fn update3(
        &mut self,
        resid: &Vector3<f64>,
        pht: &SMatrix<f64, 6, 3>,
        s: &Matrix3<f64>,
        gate: f64,
        vertical: Option<&Vector3<f64>>,
    ) -> bool {
        let Some(si) = s.try_inverse() else {
            return false;
        };
        if (resid.transpose() * si * resid)[0] > gate {
            return false;
        }
        let k = pht * si;
        let mut dx = k * resid;
        // Heading decoupling: the accelerometer carries no heading information, so the
        // part of its attitude correction about the vertical (which reaches it only
        // through the covariance's correlations, and carries every unmodelled
        // acceleration into the heading) is dropped.
        if let Some(v) = vertical {
            let a: Vector3<f64> = dx.fixed_rows::<3>(0).into();
            let a = a - v * a.dot(v);
            dx.fixed_rows_mut::<3>(0).copy_from(&a);
        }
        // P - K (P H^T)^T, which is symmetric: the upper triangle, mirrored.
        for i in 0..6 {
            for j in i..6 {
                let d = k[(i, 0)] * pht[(j, 0)] + k[(i, 1)] * pht[(j, 1)] + k[(i, 2)] * pht[(j, 2)];
                let v = self.cov[(i, j)] - d;
                self.cov[(i, j)] = v;
                self.cov[(j, i)] = v;
            }
        }
        self.correct(&dx);
        true
    }

    fn norm_dip(&self, mag: &Vector3<f64>) -> (f64, f64) {
        let mw = self.q * mag;
        (mag.norm(), (-mw.z).atan2(mw.xy().norm()))
    }

    /// The reference of `mag`: its norm and the sines of dip -+ the tolerance.
    fn reference(&self, mag: &Vector3<f64>) -> (f64, f64, f64) {
        use std::f64::consts::FRAC_PI_2;
        let (n, d) = self.norm_dip(mag);
        let t = self.p.mag_dip_tolerance_rad;
        (
            n,
            (d - t).max(-FRAC_PI_2).sin(),
            (d + t).min(FRAC_PI_2).sin(),
        )
    }

    /// Magnetometer step (heading only); `dt` since the previous magnetometer sample.
    pub fn update_mag(&mut self, mag: &Vector3<f64>, dt: f64) {
        if !self.initialised || mag.norm() < 1e-12 {
            return;
        }
        let mw = self.q * mag;
        let norm = mag.norm();
        let p = self.p;
        if let Some((rn, lo, hi)) = self.mag_ref {
            // The dip test on sines (monotonic on [-90, 90] deg): no atan2 per sample.
            let sin_dip = -mw.z / norm;
            let bad = (p.mag_norm_tolerance > 0.0
                && (norm / rn - 1.0).abs() > p.mag_norm_tolerance)
                || (p.mag_dip_tolerance_rad > 0.0 && !(lo..=hi).contains(&sin_dip));
            if bad {
                self.rejecting_s += dt.max(1e-6);
                if self.rejecting_s < p.mag_reject_timeout_s {
                    self.mag_rejected += 1;
                    return;
                }
                self.mag_ref = Some(self.reference(mag));
            }
        } else {
            self.mag_ref = Some(self.reference(mag));
        }
        self.rejecting_s = 0.0;
        // Yaw error (true - estimate) of the world frame: north should lie at 90 deg - D.
        let resid = wrap_pi(std::f64::consts::FRAC_PI_2 - p.declination_rad - mw.y.atan2(mw.x));
        if !self.have_heading {
            self.q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), resid) * self.q;
            self.have_heading = true;
            return;
        }
        // H = [(R^T e_z)^T, 0].
        let hz = self.q.inverse_transform_vector(&Vector3::z());
        let pht = self.cov.fixed_columns::<3>(0) * hz;
        let r = p.mag_noise_rad_sqrt_s.powi(2) / dt.max(1e-6);
        let s = hz.dot(&pht.fixed_rows::<3>(0)) + r;
        if resid * resid / s > 16.0 && self.rejecting_s == 0.0 && s < 0.01 {
            // A jump the covariance does not explain: count it, correct gently.
            self.mag_rejected += 1;
        }
        let k = pht / s;
        let mut dx = k * resid;
        // P - K H P = P - (P H^T)(P H^T)^T / s: an outer product, symmetric as computed.
        let p_new = self.cov - pht * pht.transpose() / s;
        // Heading only: the attitude correction is kept about the vertical alone.
        if self.p.decouple_heading {
            let a: Vector3<f64> = dx.fixed_rows::<3>(0).into();
            dx.fixed_rows_mut::<3>(0).copy_from(&(hz * a.dot(&hz)));
        }
        self.cov = p_new;
        self.correct(&dx);
    }

    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        self.initialised.then_some(self.q)
    }

    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// Orientation error covariance (body frame, rad^2).
    /// Covariance of the attitude error in the body frame, rad^2.
    pub fn orientation_covariance(&self) -> Matrix3<f64> {
        self.cov.fixed_view::<3, 3>(0, 0).into_owned()
    }

    /// The same about the world (ENU) axes, `R P R^T`: what `imu/data` reports.
    pub fn orientation_covariance_world(&self) -> Matrix3<f64> {
        let r = self.q.to_rotation_matrix();
        r.matrix() * self.orientation_covariance() * r.matrix().transpose()
    }

    pub fn mag_disturbed(&self) -> bool {
        self.rejecting_s > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Rng;

    fn run(bias: Vector3<f64>, drift: Vector3<f64>, seconds: f64) -> (Kalman, UnitQuaternion<f64>) {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let field = Vector3::new(0.0, 20e-6, -44e-6);
        let mut k = Kalman::new(KalmanParams::default());
        let mut r = Rng::new(4);
        let dt = 0.01;
        let n = |r: &mut Rng, s: f64| Vector3::new(r.normal(), r.normal(), r.normal()) * s;
        k.initialise(
            &(q.inverse() * Vector3::new(0.0, 0.0, G)),
            Some(&(q.inverse() * field)),
        );
        for i in 0..(seconds / dt) as usize {
            let b = bias + drift * (i as f64 * dt);
            k.update_imu(
                &(b + n(&mut r, 0.005)),
                &(q.inverse() * Vector3::new(0.0, 0.0, G) + n(&mut r, 0.05)),
                dt,
            );
            if i % 4 == 0 {
                k.update_mag(&(q.inverse() * field + n(&mut r, 1e-7)), 0.04);
            }
        }
        (k, q)
    }

    #[test]
    fn recovers_constant_and_drifting_bias_at_rest() {
        let bias = Vector3::new(0.01, -0.02, 0.015);
        let (k, q) = run(bias, Vector3::zeros(), 60.0);
        assert!((k.bias() - bias).norm() < 1e-3, "bias {:?}", k.bias());
        assert!(
            (k.orientation().unwrap().inverse() * q)
                .angle()
                .to_degrees()
                < 0.5
        );
        let drift = Vector3::new(1e-4, 0.0, -1e-4);
        let (k, _) = run(bias, drift, 60.0);
        // A drifting bias is followed with at most the steady-state lag of a first-order
        // tracker of time constant Ng/Nb (80 s with the defaults): |drift| Ng/Nb.
        let p = KalmanParams::default();
        let lag = drift.norm() * p.gyr_noise_rad_s_sqrt_hz / p.bias_walk_rad_s_sqrt_s;
        let err = (k.bias() - (bias + drift * 60.0)).norm();
        assert!(
            err < lag,
            "drifting bias {:?}: error {err} > lag {lag}",
            k.bias()
        );
        assert!(
            err < 0.4 * (drift * 60.0).norm() + 1e-3,
            "the drift was not followed"
        );
    }

    #[test]
    fn stationary_convergence_in_six_axis_up_orientations() {
        let field_w = Vector3::new(0.0, 20e-6, -44e-6);
        for (r, p) in [
            (0.0, 0.0),
            (180.0, 0.0),
            (90.0, 0.0),
            (-90.0, 0.0),
            (0.0, 89.0),
            (0.0, -89.0),
        ] {
            let q = UnitQuaternion::from_euler_angles(f64::to_radians(r), f64::to_radians(p), 0.7);
            let acc = q.inverse() * Vector3::new(0.0, 0.0, G);
            let mag = q.inverse() * field_w;
            let mut k = Kalman::new(KalmanParams::default());
            // Start from a wrong (level) attitude: converge from the measurements.
            k.initialise(&Vector3::new(0.0, 0.0, G), Some(&field_w));
            for i in 0..6000 {
                k.update_imu(&Vector3::zeros(), &acc, 0.01);
                if i % 4 == 0 {
                    k.update_mag(&mag, 0.04);
                }
            }
            let err = (k.orientation().unwrap().inverse() * q)
                .angle()
                .to_degrees();
            assert!(err < 1.0, "roll {r} pitch {p}: error {err} deg");
        }
    }
}
