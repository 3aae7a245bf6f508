//! Multiplicative extended Kalman filter (the seed's "next step"): orientation, gyro bias
//! and gyro scale factors, 6D (gyro + accelerometer) or 9D (+ magnetometer, heading only).
//!
//! State: body-to-ENU quaternion `q`, gyro bias `b` and scale-factor errors `s` (the rate
//! is `(1 + s) (gyr - b)` per axis); the error state is a body-frame rotation `dtheta`
//! (R_true = R_est Exp(dtheta)), `db` and `ds`, covariance 9x9 (Markley, "Attitude Error
//! Representations for Kalman Filtering", JGCD 26(2), 2003).
//! - predict, every sample: `q <- q Exp(w dt)`,
//!   `F = [[I - [w x] dt, -I dt, diag(gyr - b) dt], [0, I, 0], [0, 0, I]]`,
//!   `Q = diag(Ng^2 dt, Nb^2 dt, 0)`;
//! - accelerometer: the gravity direction `h = R^T e_z` against the normalised specific
//!   force (low-passed in the world frame), `H = [[h x], 0, 0]`, gated by the norm of
//!   the force and the innovation; its correction keeps no part about the vertical;
//! - magnetometer, heading only: the yaw error of the horizontal field in the world
//!   frame, `H = [(R^T e_z)^T, 0, 0]`, turned forward by its latency, and used as
//!   `fusion::mag_gate` decides (field norm and dip against a reference that follows
//!   the field, a candidate for a new field, a time-out);
//! - rest: when the rate and the force stay still, the mean of `gyr - b` is a
//!   measurement of `db` (the bias is also observable in motion through the
//!   cross-covariances, and so are the scale factors, once the rate changes);
//! - the measurement updates run at most at 100 Hz ([`MEAS_PERIOD_S`]).
//!
//! Every noise is a density, so the discrete noises follow from dt and the filter
//! behaves the same at any rate.

use super::absolute::{heading_rad, tilt_rad, wrap_pi};
use super::mag_gate::{MagGate, MagGateParams, MagUse};
use super::rest::{RestDetector, REST_RATE_CLIP_RAD_S};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Error-state covariance: attitude, gyro bias, gyro scale factor (3 each).
type Cov = SMatrix<f64, 9, 9>;
/// An error-state vector (attitude, bias, scale).
type ErrorState = SVector<f64, 9>;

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
    /// Largest deviation of |specific force| from g that is still used, m/s^2. A
    /// low-passed force that stays outside for [`ACC_NORM_RECOVER_TAUS`] low-pass time
    /// constants is used all the same (its direction, through the innovation gate).
    /// Range (0, 100]. Default 2.0.
    pub acc_reject_m_s2: f64,
    /// The accelerometer corrects the gyro bias (and the scale) only while the rms
    /// deviation of the specific force (the whole vector, in the world frame) from its
    /// low-passed value over the last second ([`FORCE_RMS_TAU_S`]) stays below this,
    /// m/s^2: shaking, walking and swinging pass the low-pass as a small tilt error,
    /// which the bias would learn and keep (virtual board, 3 m/s^2 shaking: 0.52 -> 0.43
    /// deg, session 4). Session 8 measures the vector instead of |f| - g (the smartphone
    /// datasets, 6D: docs/fusion.md, "6D"), beyond the accelerometer's own noise: the
    /// mean square seen while at rest is subtracted (the ADIS16350's 3-axis noise, 0.59
    /// m/s^2, would otherwise exceed the threshold; the seed scenario 0.47 -> 0.35 deg).
    /// The value stays 0.5, chosen in session 3. 0 switches the test off. Range [0, 100].
    /// Default 0.5.
    pub bias_acc_max_m_s2: f64,
    /// Time constant of the world-frame low-pass of the specific force, s (0: off):
    /// accelerations of a translation average out, gravity stays (VQF's tauAcc).
    /// Range [0, 10]. Default 3.
    pub acc_lowpass_tau_s: f64,
    /// Heading noise density of the magnetometer, rad*sqrt(s) (time constant
    /// 0.15 / 0.004 = 37 s against the gyro). Range (0, 100]. Default 0.15.
    pub mag_noise_rad_sqrt_s: f64,
    /// Field norm change (fraction) and dip change (rad) from the reference that mark a
    /// disturbance (`fusion::mag_gate`). Defaults 0.1 and 0.1745 (10 deg), VQF's
    /// magNormTh and magDipTh; 0 disables either.
    pub mag_norm_tolerance: f64,
    pub mag_dip_tolerance_rad: f64,
    /// Time constant with which the reference norm and dip follow the accepted field, s
    /// (0: the reference stays the first field). Range [0, inf). Default 10 (VQF uses
    /// 20; on BROAD 10 is 0.04 deg better, and the neighbourhood is flat).
    pub mag_ref_tau_s: f64,
    /// Rotation time a new field must keep its norm and dip before it becomes the
    /// reference, s (`fusion::mag_gate`). Range (0, inf). Default 20 (VQF's magNewTime).
    pub mag_new_time_s: f64,
    /// Longest time a disturbed field is left out, s; after it the field is used with
    /// its noise doubled, unless its norm is one no place on Earth has
    /// (`mag_gate::EARTH_FIELD_T`). The time is a budget that starts spent and is
    /// earned by undisturbed time at twice the rate, as VQF's (`fusion::mag_gate`).
    /// Range (0, inf). Default 60 (VQF's magMaxRejectionTime).
    pub mag_reject_timeout_s: f64,
    /// Magnetic declination (east positive), rad. Default 0.
    pub declination_rad: f64,
    /// Rest detection, on the variation of the signals and never on their size, so that
    /// any gyro bias is still found at rest: the rms deviation of the rate from its own
    /// `fusion::rest::REST_TAU_S` mean stays below this, rad/s. Range [0, 1]. Default 0.035 (2 deg/s,
    /// VQF's restThGyr; about twice the ADIS16350's 3-axis output noise of
    /// sqrt(3) * 0.6 deg/s).
    pub rest_gyr_rad_s: f64,
    /// The same for the specific force, m/s^2. Range [0, 10]. Default 1.0: about twice the
    /// ADIS16350's 3-axis noise (sqrt(3) * 35 mg = 0.59 m/s^2); VQF's 0.5 would never
    /// see this board at rest.
    pub rest_acc_m_s2: f64,
    /// Time both must stay below their thresholds before the rate is taken as the bias,
    /// s. Range (0, 600]. Default 1.0 (two time constants of the detector's mean).
    /// Besides, the mean rate minus the bias estimate must stay within
    /// `fusion::rest::REST_RATE_CLIP_RAD_S` plus four standard deviations of the bias estimate per
    /// axis: a slow, perfectly steady turn is not rest, while a large bias whose
    /// uncertainty the filter still carries is found.
    pub rest_time_s: f64,
    /// Keep heading and inclination apart: the accelerometer's correction has no part
    /// about the vertical, the magnetometer's only that part. Default true.
    pub decouple_heading: bool,
    /// Largest gyro scale-factor error the filter estimates, per axis (fraction; it is
    /// also the prior standard deviation of that error). 0 switches scale estimation
    /// off. Range [0, 0.1]. Default 0 (off, session 8): on the smartphone and robot
    /// datasets the estimate, even restricted to what is observable
    /// ([`SCALE_OBS_RATE_RAD_S`], [`SCALE_SLEW_S`], [`SCALE_TAU_S`]; learnt from the
    /// accelerometer only), makes single trials worse than with it off (up to 0.7 deg
    /// on BROAD, 0.34 on the phones, session 10), the safety criterion issue 27 sets;
    /// leaving one dataset out would pick 0.003, on BROAD's 9D gain alone, the others
    /// barely move (docs/fusion.md, "Scale"). For a gyro with a known scale-factor error
    /// and fast rotation about its axes (BROAD's hand-turned trials, 0.003: 9D 1.96 ->
    /// 1.66 deg) it can be switched on.
    pub gyr_scale_max: f64,
}

impl Default for KalmanParams {
    fn default() -> Self {
        KalmanParams {
            gyr_noise_rad_s_sqrt_hz: 0.004,
            bias_walk_rad_s_sqrt_s: 5e-5,
            bias_init_rad_s: 0.01,
            acc_noise_rad_sqrt_s: 0.012,
            acc_reject_m_s2: 2.0,
            bias_acc_max_m_s2: 0.5,
            acc_lowpass_tau_s: 3.0,
            mag_noise_rad_sqrt_s: 0.15,
            mag_norm_tolerance: 0.1,
            mag_dip_tolerance_rad: 10f64.to_radians(),
            mag_reject_timeout_s: 60.0,
            mag_ref_tau_s: 10.0,
            mag_new_time_s: 20.0,
            declination_rad: 0.0,
            rest_gyr_rad_s: super::rest::REST_GYR_RAD_S,
            rest_acc_m_s2: super::rest::REST_ACC_M_S2,
            rest_time_s: super::rest::REST_TIME_S,
            decouple_heading: true,
            gyr_scale_max: 0.0,
        }
    }
}

impl KalmanParams {
    /// How long the low-passed force may stay outside `acc_reject_m_s2` before it is
    /// used anyway, s ([`ACC_NORM_RECOVER_TAUS`]; without a low-pass, [`ACC_RECOVER_S`]).
    fn acc_norm_recover_s(&self) -> f64 {
        (ACC_NORM_RECOVER_TAUS * self.acc_lowpass_tau_s).max(ACC_RECOVER_S)
    }

    fn mag_gate(&self) -> MagGateParams {
        MagGateParams {
            norm_tolerance: self.mag_norm_tolerance,
            dip_tolerance_rad: self.mag_dip_tolerance_rad,
            ref_tau_s: self.mag_ref_tau_s,
            new_time_s: self.mag_new_time_s,
            reject_timeout_s: self.mag_reject_timeout_s,
        }
    }
}

const G: f64 = 9.80665;
/// Measurement updates (rest, accelerometer, magnetometer) run at most every this long,
/// s (100 Hz). The specific force is low-passed over seconds and the heading corrects
/// over tens of seconds, so a faster update adds cost, not information; the gyro still
/// predicts every sample. Each update's noise follows from the time it covers, so the
/// filter stays independent of the sample rate.
pub const MEAS_PERIOD_S: f64 = 0.01;
/// Standard deviation of the unknown rate beyond a clipped reading, as a fraction of
/// the reading (a rate beyond the range by about half the range). Chosen on BROAD with
/// the gyro clipped at 300 deg/s (`scripts/make_variants.py sat300`), the one variant
/// this addresses; mean 6D / 9D RMSE against the fraction: 0 26.3 / 26.9, 0.22 24.0 /
/// 24.6, 0.32 21.9 / 23.0, **0.5 21.2 / 21.5**, 0.71 24.1 / 21.8, 1 26.1 / 23.7 deg
/// (VQF 25.7 / 27.3). Clean data never clips, so nothing else depends on it.
pub const CLIP_RATE_SIGMA: f64 = 0.5;
/// Attitude uncertainty a gap adds beyond which the force's world-frame low-pass starts
/// again, rad (5 deg: about the tilt error of one raw force sample in motion, 0.1 g of
/// acceleration; below it the low-passed force, kept across the gap, is still the
/// better measurement of the vertical, and it turns to the true one within its 3 s).
pub const GAP_LOWPASS_RESTART_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// Time constant of the spread of the field's heading innovations, s (VQF's
/// magNewTime: the time a field must hold before the gate takes it as the reference).
/// The spread, the mean square of the heading innovation of each field sample used, is
/// what one field sample tells of the heading here: about a degree in a clean field,
/// tens of degrees in a robot cell or beside a phone's magnet. It sizes the one heading
/// update after a bridged gap (`update_mag`); it is trusted after this long.
pub const HEADING_SPREAD_TAU_S: f64 = 20.0;
/// The scale factor of a body axis is learnt only while the rms rate about that axis
/// over [`SCALE_OBS_TAU_S`] exceeds this, rad/s (60 deg/s): slower, a scale error of
/// 0.3 % is a rate error under 0.18 deg/s, below what tells it from the bias and from
/// the absolute sensors' own errors, so the estimate would learn those instead (issue
/// 27: on the phones' data the unrestricted estimate ran away).
pub const SCALE_OBS_RATE_RAD_S: f64 = 60.0 * std::f64::consts::PI / 180.0;
/// Time constant of that rms rate, s.
pub const SCALE_OBS_TAU_S: f64 = 1.0;
/// Shortest time in which a scale estimate may cross its whole range (`gyr_scale_max`),
/// s: a bound on how fast it moves, so one misleading stretch cannot carry it far.
pub const SCALE_SLEW_S: f64 = 10.0;
/// Time constant with which the scale estimate falls back towards 0 (a scale of 1), and
/// its variance towards the prior, s: with no rotation to observe it for minutes, the
/// filter stops trusting what it learnt (a sensor's scale factor drifts with
/// temperature over such times).
pub const SCALE_TAU_S: f64 = 600.0;
/// Time constant of the rms deviation of the specific force (`bias_acc_max_m_s2`), s.
pub const FORCE_RMS_TAU_S: f64 = 1.0;
/// Gated-out time after which the tilt is taken from the accelerometer again, s.
const ACC_RECOVER_S: f64 = 1.0;
/// Time, in world-frame low-pass time constants (`acc_lowpass_tau_s`), for which the
/// low-passed force may stay outside `acc_reject_m_s2` before its direction is used
/// anyway. A translation's acceleration has left the low-pass by then (e^-2: 14 % of a
/// step remains), and a horizontal one must exceed 6.6 m/s^2 for that long to move its
/// norm 2 m/s^2 off g, which nothing on legs or wheels sustains; what stays outside is
/// a low-pass averaging a force in a wrong frame: an estimate tilted 40 deg while the
/// body spins (a phone in a running hand, 2 g and 300 deg/s, stayed 42 deg off for the
/// whole trial, its force always rejected; session 10).
pub const ACC_NORM_RECOVER_TAUS: f64 = 2.0;
/// Time, in low-pass time constants, for which the world-frame low-pass of the force
/// turns with each correction after a restart or a recovery from a tilt the force
/// proved wrong (session 20). Its samples were turned into the world frame by an
/// attitude then known to be wrong; left where they are, they pull the estimate after
/// their own error: a restart during BROAD's fast translation (15, 1 s of rows removed
/// at 85 s) left the tilt 40 to 70 deg off for 20 s, in 6D too (the trial's score 1.61
/// deg without the gap, 49.7 with it; 6.4 with the low-pass turned, 3.7 with the start's
/// tilt variance of `Kalman::restart_at_yaw` as well). After two time constants the
/// low-pass holds 14 % of them (e^-2), and from then on corrections leave it, as they
/// do in normal running, where turning it always cost BROAD 9D 1.96 -> 2.16 deg
/// (session 10). The first start is not a restart: it comes from a standstill window
/// in the node, and turning there moved the phones' trials both ways (session 20).
pub const LP_TURN_TAUS: f64 = 2.0;

/// What a measurement update may teach besides the attitude.
#[derive(Debug, Clone, Copy)]
struct Learn {
    /// The gyro bias.
    bias: bool,
    /// The scale factors, by at most this much per axis in this update; `None`: not.
    scale_step: Option<f64>,
}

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

/// The filter's mutable estimation state, apart from its parameters (as VQF keeps its
/// `State` apart from `Params` and `Coefficients`): what [`Kalman::reset`] clears and
/// [`Kalman::reversed`] turns round.
#[derive(Debug, Clone)]
struct State {
    q: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    /// Gyro scale-factor error per axis: the rate is `(1 + scale) (gyr - bias)`.
    scale: Vector3<f64>,
    cov: Cov,
    initialised: bool,
    /// The heading the next start takes where no field gives one, rad: the one held
    /// before a gap that lost the state (`Fusion::restart_after_gap`), else 0.
    start_yaw_rad: f64,
    /// Horizontal attitude variance the next start adds to the usual (5 deg)^2, rad^2:
    /// after a restart in motion, what the acceleration in the one force sample that
    /// start takes its tilt from may tilt it by ([`Kalman::restart_at_yaw`]).
    start_tilt_var: f64,
    have_heading: bool,
    /// Mean square heading innovation of the field samples used, rad^2, and the time it
    /// covers, s ([`HEADING_SPREAD_TAU_S`]).
    heading_spread_ms: f64,
    heading_spread_s: f64,
    /// A gap hid more rotation than one field sample's heading error: the next field
    /// sample used corrects the heading with that error as its noise, once.
    heading_after_gap: bool,
    /// The larger horizontal attitude variance (world frame) before the last gap, rad^2.
    tilt_var_before_gap: f64,
    /// Magnetic disturbance detection (reference field, candidate, time-out).
    mag_gate: MagGate,
    /// Time the rest conditions have held in a row, s.
    rest_s: f64,
    /// The rest detector's state (variation, not size).
    rest: RestDetector,
    /// Sum and count of the gyro samples since the last rest update.
    rest_gyr_sum: Vector3<f64>,
    rest_gyr_n: u32,
    /// Time since the last accelerometer and magnetometer update, s.
    acc_due_s: f64,
    mag_due_s: f64,
    /// Time the accelerometer innovation has been gated out in a row, s.
    acc_gated_s: f64,
    /// Time the low-passed force's norm has been outside `acc_reject_m_s2`, s.
    acc_norm_out_s: f64,
    /// Low-passed specific force in the world frame (`acc_lowpass_tau_s`).
    acc_lp_world: Option<Vector3<f64>>,
    /// Samples in that low-pass since its start (its equal-weight start).
    acc_lp_n: u64,
    /// Time left during which the low-pass turns with each correction, s
    /// ([`LP_TURN_TAUS`]).
    lp_turn_s: f64,
    /// Mean square deviation of the specific force from its world-frame low-pass over
    /// [`FORCE_RMS_TAU_S`], (m/s^2)^2.
    force_dev_ms: f64,
    /// The same mean square while at rest: the accelerometer's own noise, which the
    /// shaking test leaves out (`bias_acc_max_m_s2`).
    force_noise_ms: f64,
    /// `w - b` of the last gyro sample, rad/s (the gate's "turning" test, and the
    /// magnetometer's latency).
    w_rad_s: Vector3<f64>,
    /// Mean square rate per body axis over [`SCALE_OBS_TAU_S`], (rad/s)^2: where the
    /// scale factor is observable.
    scale_obs_ms: Vector3<f64>,
    /// Counters: accelerometer and magnetometer samples rejected.
    acc_rejected: u64,
    mag_rejected: u64,
}

impl State {
    /// Before the first sample: identity attitude, no bias, no scale error.
    fn new(p: &KalmanParams) -> Self {
        State {
            q: UnitQuaternion::identity(),
            bias: Vector3::zeros(),
            scale: Vector3::zeros(),
            cov: Cov::identity(),
            initialised: false,
            start_yaw_rad: 0.0,
            start_tilt_var: 0.0,
            have_heading: false,
            heading_spread_ms: 0.0,
            heading_spread_s: 0.0,
            heading_after_gap: false,
            tilt_var_before_gap: 0.0,
            mag_gate: MagGate::new(p.mag_gate()),
            rest_s: 0.0,
            rest: RestDetector::default(),
            rest_gyr_sum: Vector3::zeros(),
            rest_gyr_n: 0,
            acc_due_s: 0.0,
            mag_due_s: 0.0,
            acc_gated_s: 0.0,
            acc_norm_out_s: 0.0,
            acc_lp_world: None,
            acc_lp_n: 0,
            lp_turn_s: 0.0,
            force_dev_ms: 0.0,
            force_noise_ms: 0.0,
            w_rad_s: Vector3::zeros(),
            scale_obs_ms: Vector3::zeros(),
            acc_rejected: 0,
            mag_rejected: 0,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Kalman {
    p: KalmanParams,
    state: State,
}

impl Kalman {
    pub fn new(p: KalmanParams) -> Self {
        Kalman {
            p,
            state: State::new(&p),
        }
    }

    /// Starts again, keeping the gyro's bias and scale estimates (they outlive a restart).
    pub fn reset(&mut self) {
        let (bias, scale) = (self.state.bias, self.state.scale);
        self.state = State::new(&self.p);
        self.state.bias = bias;
        self.state.scale = scale;
    }

    /// [`Self::reset`], the next start taking `yaw_rad` as its heading until a field
    /// gives one (`Fusion::restart_after_gap` chooses it).
    ///
    /// A restart comes in motion (a gap that lost the state), so the force's spread
    /// about its low-pass, which describes the motion and not the lost attitude, is
    /// kept: it tells how far the one force sample the next start takes its tilt from
    /// may be off. An acceleration of mean square `a2` (the vector, beyond the sensor's
    /// noise at rest) tilts the measured vertical by `a2 / (3 g^2)` per horizontal axis
    /// (isotropic, small angles), which the start adds to its tilt variance; a
    /// confident start from a sample 40 deg off gated out the force that would have
    /// corrected it (BROAD 15, a restart at 85 s: 9D 12.7 -> 10.2 deg, 6D 6.4 -> 3.7, on
    /// top of [`LP_TURN_TAUS`]). The low-pass then turns with the corrections.
    pub fn restart_at_yaw(&mut self, yaw_rad: f64) {
        let (dev, noise) = (self.state.force_dev_ms, self.state.force_noise_ms);
        self.reset();
        let s = &mut self.state;
        s.start_yaw_rad = yaw_rad;
        s.force_dev_ms = dev;
        s.force_noise_ms = noise;
        s.start_tilt_var = (dev - noise).max(0.0) / (3.0 * G * G);
        s.lp_turn_s = LP_TURN_TAUS * self.p.acc_lowpass_tau_s;
    }

    /// True once a field has given the heading (9D); false in 6D.
    pub fn has_field_heading(&self) -> bool {
        self.state.have_heading
    }

    fn init_cov(&mut self) {
        let a = 5f64.to_radians().powi(2);
        let b = self.p.bias_init_rad_s.powi(2);
        // The heading gets the same small variance without a magnetometer: its value is
        // arbitrary then, and a large variance in an unobservable direction makes the
        // linearised filter "learn" it from tilt as the body turns (false observability).
        let s = self.p.gyr_scale_max.powi(2);
        self.state.cov =
            Cov::from_diagonal(&ErrorState::from_column_slice(&[a, a, a, b, b, b, s, s, s]));
    }

    /// Starts from the gravity and (9D) field vectors.
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        let (r, p) = tilt_rad(acc);
        let y = mag.map_or(self.state.start_yaw_rad, |m| {
            heading_rad(m, r, p, self.p.declination_rad)
        });
        let s = &mut self.state;
        s.q = UnitQuaternion::from_euler_angles(r, p, y);
        s.have_heading = mag.is_some();
        s.initialised = true;
        s.acc_lp_world = None;
        s.acc_lp_n = 0;
        self.init_cov();
        let v = std::mem::take(&mut self.state.start_tilt_var);
        if v > 0.0 {
            // Horizontal only (I - h h^T, h the vertical in the body frame): the
            // heading keeps the small variance `init_cov` gives it.
            let h = self.state.q.inverse_transform_vector(&Vector3::z());
            let mut a: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(0, 0).into();
            a += (Matrix3::identity() - h * h.transpose()) * v;
            self.state.cov.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
        }
        if let Some(m) = mag {
            let (n, sd) = self.norm_sin_dip(m);
            self.state.mag_gate.set_reference(n, sd);
        }
    }

    fn correct(&mut self, dx: &ErrorState) {
        let s = &mut self.state;
        // Corrections are small (gated): q Exp(dtheta) to second order, renormalised
        // (Markley 2003, the Gibbs-vector reset), without sin/cos.
        let h = 0.5 * Vector3::new(dx[0], dx[1], dx[2]);
        let dq = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(1.0, h.x, h.y, h.z));
        let q_old = s.q;
        s.q *= dq;
        // While a persistently rejected force is used anyway (`acc_update`), the
        // low-passed force turns with each correction: it was averaged in a frame now
        // known to be wrong, and left where it is it would drag the estimate after its
        // own error (the running phone's trial, 6D: 43 deg with its force always
        // rejected, 55 with the force used but the low-pass left, 13 with both).
        // So it does for a while after a restart or a recovery ([`LP_TURN_TAUS`]).
        // Otherwise it stays, as tuned since session 2 (turned always: BROAD 9D 1.96 ->
        // 2.16 deg, the phones 6D better by up to 1.2 deg).
        if s.acc_norm_out_s >= self.p.acc_norm_recover_s() || s.lp_turn_s > 0.0 {
            if let Some(lp) = s.acc_lp_world.as_mut() {
                *lp = s.q * q_old.inverse_transform_vector(lp);
            }
        }
        s.bias += Vector3::new(dx[3], dx[4], dx[5]);
        // The scale factor is held within its bound by projecting the estimate back
        // (the "estimate projection" of constrained Kalman filtering, D. Simon, IET
        // Control Theory Appl. 4(8), 2010): the correlated errors of the low-passed
        // force make an unconstrained estimate wander far past any real gyro's error.
        let m = self.p.gyr_scale_max;
        s.scale = (s.scale + Vector3::new(dx[6], dx[7], dx[8])).map(|v| v.clamp(-m, m));
    }

    /// Gyro + accelerometer step: the gyro predicts every sample; the rest and
    /// accelerometer updates run once per [`MEAS_PERIOD_S`].
    pub fn update_imu(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) {
        if !self.state.initialised {
            self.initialise(acc, None);
            return;
        }
        self.state.lp_turn_s = (self.state.lp_turn_s - dt).max(0.0);
        self.predict(gyr, dt);
        self.track_rest(gyr, acc, dt);
        self.state.acc_due_s += dt;
        let due = self.state.acc_due_s >= MEAS_PERIOD_S;
        if due {
            self.rest_update(dt);
        }
        self.track_force_rms(acc, dt);
        // The low-pass runs every sample (the update only samples it).
        let acc = self.lowpass_acc(acc, dt);
        if !due {
            return;
        }
        let dt = std::mem::take(&mut self.state.acc_due_s);
        self.acc_update(&acc, dt);
    }

    /// Bridges a gap of `gap_s` (`fusion::driver`): predicts along the line of rates
    /// from `gyr_from` to `gyr_to` in steps of at most `driver::BRIDGE_STEP_S`, grows
    /// the attitude covariance by `sigma_rad^2` per axis (what the line may miss), and
    /// forgets what the gap hid: the rest detector's history (the body may have moved)
    /// and, once the attitude is uncertain beyond [`GAP_LOWPASS_RESTART_RAD`], the
    /// world-frame low-pass of the force (kept in a frame now wrong, it would hold the
    /// tilt at the bridged estimate for its time constant). Bias, scale factors and the
    /// magnetic reference stay.
    pub fn bridge(
        &mut self,
        gyr_from: &Vector3<f64>,
        gyr_to: &Vector3<f64>,
        gap_s: f64,
        sigma_rad: f64,
    ) {
        if !self.state.initialised || gap_s <= 0.0 {
            return;
        }
        self.state.tilt_var_before_gap = self.tilt_var_world();
        for (w, h) in super::driver::line_steps(gyr_from, gyr_to, gap_s) {
            self.predict(&w, h);
        }
        let s = &mut self.state;
        for i in 0..3 {
            s.cov[(i, i)] += sigma_rad * sigma_rad;
        }
        s.rest = RestDetector::default();
        s.rest_s = 0.0;
        s.rest_gyr_sum = Vector3::zeros();
        s.rest_gyr_n = 0;
        // Only a gap that hid more than the field tells in one sample: below that the
        // bridged heading is the better one, and the field's slow correction stays.
        s.heading_after_gap = s.have_heading
            && s.heading_spread_s >= HEADING_SPREAD_TAU_S
            && sigma_rad * sigma_rad > s.heading_spread_ms;
        if sigma_rad > GAP_LOWPASS_RESTART_RAD {
            s.acc_lp_world = None;
            s.acc_lp_n = 0;
        }
    }

    /// Predict with the corrected rate `(1 + s) (gyr - b)`: the attitude by strapdown,
    /// then the covariance; the rate is kept for the magnetometer.
    fn predict(&mut self, gyr: &Vector3<f64>, dt: f64) {
        let s = &mut self.state;
        let wm = gyr - s.bias;
        let w = wm + wm.component_mul(&s.scale);
        s.q = UnitQuaternion::new_normalize(s.q.into_inner() * exp_half(&(w * dt)));
        self.predict_cov(&w, &wm, dt);
        self.state.w_rad_s = w;
        if self.p.gyr_scale_max > 0.0 {
            self.scale_fallback(&w, dt);
        }
    }

    /// The scale estimate falls back towards 0 with [`SCALE_TAU_S`] (its variance towards
    /// the prior, its correlations shrink alike), and the rate per axis is tracked for
    /// [`Self::scale_unobservable`].
    fn scale_fallback(&mut self, w: &Vector3<f64>, dt: f64) {
        let s = &mut self.state;
        let k = dt / (SCALE_OBS_TAU_S + dt);
        s.scale_obs_ms += (w.component_mul(w) - s.scale_obs_ms) * k;
        let f = dt / SCALE_TAU_S;
        s.scale *= 1.0 - f;
        let prior = self.p.gyr_scale_max.powi(2);
        for i in 6..9 {
            // Its correlations with attitude and bias shrink alike.
            for j in 0..6 {
                s.cov[(i, j)] *= 1.0 - f;
                s.cov[(j, i)] = s.cov[(i, j)];
            }
            s.cov[(i, i)] += (prior - s.cov[(i, i)]) * 2.0 * f;
        }
    }

    /// Per body axis: its scale factor is not learnt now (too slow a rotation about it,
    /// or the caller's reference does not agree).
    fn scale_unobservable(&self, reference_agrees: bool) -> [bool; 3] {
        let lim = SCALE_OBS_RATE_RAD_S * SCALE_OBS_RATE_RAD_S;
        let o = &self.state.scale_obs_ms;
        [0, 1, 2].map(|i| !reference_agrees || self.p.gyr_scale_max <= 0.0 || o[i] < lim)
    }

    /// Rest detection: while the rate and the force have stayed still for
    /// `rest_time_s`, the gyro samples are summed for [`Self::rest_update`].
    fn track_rest(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) {
        let (gyr_ms, acc_ms) = self.state.rest.push(gyr, acc, dt);
        let still = gyr_ms < self.p.rest_gyr_rad_s.powi(2)
            && acc_ms < self.p.rest_acc_m_s2.powi(2)
            && self.rest_rate_near_bias();
        let s = &mut self.state;
        s.rest_s = if still { s.rest_s + dt } else { 0.0 };
        if s.rest_s >= self.p.rest_time_s && dt > 0.0 {
            // The mean rate over the update period is the measurement.
            s.rest_gyr_sum += gyr;
            s.rest_gyr_n += 1;
        } else {
            s.rest_gyr_sum = Vector3::zeros();
            s.rest_gyr_n = 0;
        }
    }

    /// The detector's mean rate is within the clip plus four standard deviations of the
    /// bias estimate on every axis: a slow steady turn is not rest, an uncertain bias is.
    fn rest_rate_near_bias(&self) -> bool {
        let s = &self.state;
        (0..3).all(|i| {
            let clip = REST_RATE_CLIP_RAD_S + 4.0 * s.cov[(3 + i, 3 + i)].max(0.0).sqrt();
            (s.rest.gyr_mean[i] - s.bias[i]).abs() < clip
        })
    }

    /// Rest update (when samples were summed): at rest the rate is the bias, so the
    /// mean rate over the period measures the bias directly.
    fn rest_update(&mut self, dt: f64) {
        let s = &mut self.state;
        if s.rest_gyr_n == 0 {
            return;
        }
        let n = f64::from(s.rest_gyr_n);
        let mean = s.rest_gyr_sum / n;
        let period = dt * n;
        s.rest_gyr_sum = Vector3::zeros();
        s.rest_gyr_n = 0;
        // H = [0, I, 0]: P H^T is the bias columns of P.
        let pht: SMatrix<f64, 9, 3> = s.cov.fixed_columns::<3>(3).into();
        let r = (self.p.gyr_noise_rad_s_sqrt_hz.powi(2) / period) * Matrix3::identity();
        let s_mat = pht.fixed_rows::<3>(3) + r;
        let resid = mean - s.bias;
        // At rest nothing turns: the scale is not observed.
        let learn = Learn {
            bias: true,
            scale_step: None,
        };
        self.update3(&resid, &pht, &s_mat, f64::INFINITY, None, learn);
    }

    /// The mean square deviation of the specific force from its world-frame low-pass,
    /// which tells shaking (no bias learning from the accelerometer, `bias_acc_max_m_s2`).
    fn track_force_rms(&mut self, acc: &Vector3<f64>, dt: f64) {
        let s = &mut self.state;
        // The whole vector, not its norm: a swinging arm or a walk accelerates across
        // gravity as much as along it, and only the norm test let that through (a phone
        // swung by the hand, 6D: 35.5 -> 7.6 deg; docs/fusion.md, "6D").
        let force_dev = match s.acc_lp_world {
            Some(lp) => (s.q * acc - lp).norm(),
            None => acc.norm() - G,
        };
        let k = dt / (FORCE_RMS_TAU_S + dt);
        s.force_dev_ms += (force_dev * force_dev - s.force_dev_ms) * k;
        if s.rest_s >= self.p.rest_time_s {
            s.force_noise_ms += (force_dev * force_dev - s.force_noise_ms) * k;
        }
    }

    /// The specific force low-passed in the world frame, back in the body frame: the
    /// gravity direction the accelerometer update measures (tau = 0: the raw sample).
    ///
    /// The world frame is the one of the current estimate (turned by it): the
    /// accelerations of a translation average out, gravity stays. Which world frame was
    /// measured (docs/fusion.md, step 6): the corrected estimate beats the gyro's own
    /// strapdown frame (VQF's choice) on BROAD (9D 1.91 against 2.04 deg, 6D 2.29
    /// against 2.37), since the strapdown frame drifts with every error of the bias
    /// estimate and the low-pass turns that drift into a tilt error of tau times the
    /// drift. The first samples are averaged with equal weights (gain 1/n until it falls
    /// below dt/tau), so the start does not keep one noisy sample for several time
    /// constants.
    fn lowpass_acc(&mut self, acc: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        if self.p.acc_lowpass_tau_s > 0.0 && dt > 0.0 {
            let s = &mut self.state;
            let aw = s.q * acc;
            s.acc_lp_n += 1;
            let k = (dt / (self.p.acc_lowpass_tau_s + dt)).max(1.0 / s.acc_lp_n as f64);
            let lp = match s.acc_lp_world {
                Some(lp) => lp + (aw - lp) * k,
                None => aw,
            };
            s.acc_lp_world = Some(lp);
            s.q.inverse_transform_vector(&lp)
        } else {
            *acc
        }
    }

    /// Accelerometer update over `dt`: the direction of the (low-passed) force against
    /// the estimated gravity direction, gated by the force's norm and the innovation.
    fn acc_update(&mut self, acc: &Vector3<f64>, dt: f64) {
        let n = acc.norm();
        if n < 1e-6 || dt <= 0.0 {
            self.state.acc_rejected += 1;
            return;
        }
        let norm_off = (n - G).abs() > self.p.acc_reject_m_s2;
        if norm_off {
            self.state.acc_norm_out_s += dt;
            if self.state.acc_norm_out_s < self.p.acc_norm_recover_s() {
                self.state.acc_rejected += 1;
                return;
            }
            // The tilt is known wrong: the field's dip cannot be judged against it.
            self.state.mag_gate.clear_reference();
        } else {
            if self.state.acc_norm_out_s >= self.p.acc_norm_recover_s() {
                // The tilt has been corrected by the persistent force: the field's
                // reference dip was measured with the tilt before; take it again.
                self.state.mag_gate.clear_reference();
            }
            self.state.acc_norm_out_s = 0.0;
        }
        let hv = self.state.q.inverse_transform_vector(&Vector3::z());
        let resid = acc / n - hv;
        // H = [[h x], 0]: only the attitude columns of P enter.
        let s_hv = skew(&hv);
        let pht = self.acc_pht(&hv);
        let s_mat = s_hv * pht.fixed_rows::<3>(0);
        let r = (self.p.acc_noise_rad_sqrt_s.powi(2) / dt) * Matrix3::identity();
        let vertical = self.p.decouple_heading.then_some(&hv);
        let shaken = self.p.bias_acc_max_m_s2 > 0.0
            && self.state.force_dev_ms - self.state.force_noise_ms
                > self.p.bias_acc_max_m_s2 * self.p.bias_acc_max_m_s2;
        let learn = Learn {
            bias: !shaken && !norm_off,
            scale_step: Some(self.p.gyr_scale_max * dt / SCALE_SLEW_S),
        };
        if self.update3(&resid, &pht, &(s_mat + r), 25.0, vertical, learn) {
            self.state.acc_gated_s = 0.0;
        } else {
            self.acc_gated_out(&resid, acc, dt);
        }
    }

    /// `P H^T` of the accelerometer's `H = [[h x], 0, 0]`, without the product: row i
    /// of P_att [h x]^T is h x (row i of P_att), nine cross products.
    fn acc_pht(&self, hv: &Vector3<f64>) -> SMatrix<f64, 9, 3> {
        let cov = &self.state.cov;
        let mut pht = SMatrix::<f64, 9, 3>::zeros();
        for i in 0..9 {
            let r = Vector3::new(cov[(i, 0)], cov[(i, 1)], cov[(i, 2)]);
            let c = hv.cross(&r);
            pht[(i, 0)] = c.x;
            pht[(i, 1)] = c.y;
            pht[(i, 2)] = c.z;
        }
        pht
    }

    /// An accelerometer update gated out: after [`ACC_RECOVER_S`] of them in a row the
    /// filter stops waiting for its own state to explain the force.
    fn acc_gated_out(&mut self, resid: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) {
        self.state.acc_rejected += 1;
        self.state.acc_gated_s += dt;
        // A plausible force the state cannot explain for a whole second. Far off (more
        // than 60 deg: a start upside down) the linearised update cannot turn the
        // state, so the tilt is taken from the force (the heading kept); otherwise the
        // tilt covariance is opened by the innovation, so the data is trusted again.
        if self.state.acc_gated_s > ACC_RECOVER_S {
            let s = &mut self.state;
            if resid.norm() > 1.0 {
                let (_, _, yaw) = s.q.euler_angles();
                let (roll, pitch) = tilt_rad(acc);
                s.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                // The field's reference dip was measured with the wrong tilt:
                // take it again from the next sample.
                s.mag_gate.clear_reference();
                // The low-passed force is in the old estimate's frame: restart it.
                s.acc_lp_world = None;
                s.acc_lp_n = 0;
            }
            let a = resid.norm_squared().max(5f64.to_radians().powi(2));
            s.lp_turn_s = LP_TURN_TAUS * self.p.acc_lowpass_tau_s;
            s.cov[(0, 0)] += a;
            s.cov[(1, 1)] += a;
            s.acc_gated_s = 0.0;
        }
    }

    /// `P <- F P F^T + Q` with `F = [[Phi, -I dt, W dt], [0, I, 0], [0, 0, I]]`,
    /// `Phi = I - [w x] dt + ([w x] dt)^2 / 2` (Exp(-[w x] dt) to second order),
    /// `W = diag(gyr - b)`, by blocks
    /// (`P = [[A, B, C], [B^T, D, E], [C^T, E^T, G]]`):
    /// `B' = Phi B - D dt + W E^T dt`, `C' = Phi C - E dt + W G dt`,
    /// `A' = (Phi A - B^T dt + W C^T dt) Phi^T - B' dt + C' W dt`; D, E, G stay.
    /// `Phi X = X - dt (w x X) + dt^2/2 (w x (w x X))`: cross products per column
    /// (benches/trifuse.rs).
    fn predict_cov(&mut self, w: &Vector3<f64>, wm: &Vector3<f64>, dt: f64) {
        let a: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(0, 0).into();
        let b: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(0, 3).into();
        let c: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(0, 6).into();
        let d: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(3, 3).into();
        let e: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(3, 6).into();
        let g: Matrix3<f64> = self.state.cov.fixed_view::<3, 3>(6, 6).into();
        let wx = |m: &Matrix3<f64>| -> Matrix3<f64> {
            let col = |i: usize| -> Vector3<f64> { w.cross(&m.column(i).clone_owned()) };
            Matrix3::from_columns(&[col(0), col(1), col(2)])
        };
        // W X scales the rows of X.
        let wrows = |m: &Matrix3<f64>| -> Matrix3<f64> {
            let mut r = *m;
            for i in 0..3 {
                for j in 0..3 {
                    r[(i, j)] *= wm[i];
                }
            }
            r
        };
        // Phi to second order: at BROAD's rates turned down to 95 Hz the first order
        // cost 6D 2.07 -> 2.52 deg, at 285.7 Hz 1.71 -> 1.76 (docs/fusion.md, step 11).
        let phi = |m: &Matrix3<f64>| -> Matrix3<f64> {
            let wm1 = wx(m);
            m - wm1 * dt + wx(&wm1) * (0.5 * dt * dt)
        };
        let b2 = phi(&b) - (d - wrows(&e.transpose())) * dt;
        let c2 = phi(&c) - (e - wrows(&g)) * dt;
        let m = phi(&a) - (b.transpose() - wrows(&c.transpose())) * dt;
        // M Phi^T = (Phi M^T)^T; C' W = (W C'^T)^T.
        let mut a2 =
            phi(&m.transpose()).transpose() - (b2 - wrows(&c2.transpose()).transpose()) * dt;
        let ng = self.p.gyr_noise_rad_s_sqrt_hz.powi(2) * dt;
        let nb = self.p.bias_walk_rad_s_sqrt_s.powi(2) * dt;
        a2 = (a2 + a2.transpose()) * 0.5;
        for i in 0..3 {
            a2[(i, i)] += ng;
        }
        self.state.cov.fixed_view_mut::<3, 3>(0, 0).copy_from(&a2);
        self.state.cov.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
        self.state
            .cov
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&b2.transpose());
        self.state.cov.fixed_view_mut::<3, 3>(0, 6).copy_from(&c2);
        self.state
            .cov
            .fixed_view_mut::<3, 3>(6, 0)
            .copy_from(&c2.transpose());
        for i in 3..6 {
            self.state.cov[(i, i)] += nb;
        }
    }

    /// Update with a chi-square gate; false when gated out. The caller passes `P H^T`
    /// and `S = H P H^T + R` (each H here is sparse, so it forms them cheaply). The
    /// covariance update is `P - K (H P)`, symmetrised: in f64 it keeps P positive
    /// definite here at a third of the Joseph form's cost.
    fn update3(
        &mut self,
        resid: &Vector3<f64>,
        pht: &SMatrix<f64, 9, 3>,
        s: &Matrix3<f64>,
        gate: f64,
        vertical: Option<&Vector3<f64>>,
        learn: Learn,
    ) -> bool {
        let Learn {
            bias: learn_bias,
            scale_step,
        } = learn;
        let Some(si) = s.try_inverse() else {
            return false;
        };
        // The scale is learnt only from updates that say so (`scale_step`: the largest
        // step per axis now), and only about axes that turn fast enough.
        // Shaken (`learn_bias` false), the force does not agree with the model either.
        let fixed = self.scale_unobservable(scale_step.is_some() && learn_bias);
        if (resid.transpose() * si * resid)[0] > gate {
            return false;
        }
        let k = pht * si;
        let mut dx = k * resid;
        // Heading decoupling: the accelerometer carries no heading information, so the
        // part of its attitude correction about the vertical (which reaches it only
        // through the covariance's correlations, and carries every unmodelled
        // acceleration into the heading) is dropped; so is the part of its bias
        // correction about the vertical, which is the heading's drift rate (virtual
        // board, 8 s of shaking: 1.50 -> 1.02 deg; BROAD 6D 1.81 -> 1.76 deg). That
        // component is learnt at rest, from the magnetometer, and from the accelerometer
        // once the body has turned it away from the vertical.
        if let Some(v) = vertical {
            let a: Vector3<f64> = dx.fixed_rows::<3>(0).into();
            dx.fixed_rows_mut::<3>(0).copy_from(&(a - v * a.dot(v)));
            let b: Vector3<f64> = dx.fixed_rows::<3>(3).into();
            dx.fixed_rows_mut::<3>(3).copy_from(&(b - v * b.dot(v)));
        }
        if !learn_bias {
            dx.fixed_rows_mut::<3>(3).fill(0.0);
        }
        let step = scale_step.unwrap_or(0.0);
        for (i, f) in fixed.iter().enumerate() {
            dx[6 + i] = if *f {
                0.0
            } else {
                dx[6 + i].clamp(-step, step)
            };
        }
        // P - K (P H^T)^T, which is symmetric: the upper triangle, mirrored. A scale
        // factor held fixed is a "consider" state (Schmidt): its gain is zero, so its own
        // block gains no information, while its correlations update as usual.
        let fixed_at = |i: usize| i >= 6 && fixed[i - 6];
        for i in 0..9 {
            for j in i..9 {
                if fixed_at(i) && fixed_at(j) {
                    continue;
                }
                let d = k[(i, 0)] * pht[(j, 0)] + k[(i, 1)] * pht[(j, 1)] + k[(i, 2)] * pht[(j, 2)];
                let v = self.state.cov[(i, j)] - d;
                self.state.cov[(i, j)] = v;
                self.state.cov[(j, i)] = v;
            }
        }
        self.correct(&dx);
        true
    }

    /// Norm and sine of the dip of `mag` (the dip below the horizontal, positive down).
    fn norm_sin_dip(&self, mag: &Vector3<f64>) -> (f64, f64) {
        let mw = self.state.q * mag;
        let n = mag.norm();
        (n, -mw.z / n)
    }

    /// Magnetometer step (heading only); `dt` since the previous magnetometer sample,
    /// `age_s` the sample's age against the last gyro sample (its acquisition latency).
    pub fn update_mag(&mut self, mag: &Vector3<f64>, dt: f64, age_s: f64) {
        if !self.state.initialised || mag.norm() < 1e-12 {
            return;
        }
        self.state.mag_due_s += dt;
        if self.state.mag_due_s < MEAS_PERIOD_S {
            return;
        }
        let dt = std::mem::take(&mut self.state.mag_due_s);
        // The field is fixed in the world, so in the body it turns by -w over the age:
        // first order is enough for the few ms of the board's SET/RESET cycle.
        let mag = &(mag - self.state.w_rad_s.cross(mag) * age_s);
        let mw = self.state.q * mag;
        let norm = mag.norm();
        let p = self.p;
        let scale =
            match self
                .state
                .mag_gate
                .step(norm, -mw.z / norm, self.state.w_rad_s.norm(), dt)
            {
                MagUse::Reject => {
                    self.state.mag_rejected += 1;
                    return;
                }
                MagUse::Use(f) => f,
            };
        // The heading was taken from a disturbed field's one sample: take it again.
        if self.state.mag_gate.take_replaced_provisional() {
            self.state.have_heading = false;
        }
        // Yaw error (true - estimate) of the world frame: north should lie at 90 deg - D.
        let resid = wrap_pi(std::f64::consts::FRAC_PI_2 - p.declination_rad - mw.y.atan2(mw.x));
        if !self.state.have_heading {
            self.state.q =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), resid) * self.state.q;
            self.state.have_heading = true;
            return;
        }
        // H = [(R^T e_z)^T, 0].
        let hz = self.state.q.inverse_transform_vector(&Vector3::z());
        let pht: SVector<f64, 9> = self.state.cov.fixed_columns::<3>(0) * hz;
        let r = self.heading_noise(mag, resid, (scale * p.mag_noise_rad_sqrt_s).powi(2), dt);
        let s = hz.dot(&pht.fixed_rows::<3>(0)) + r;
        let k = pht / s;
        let mut dx = k * resid;
        // P - K H P = P - (P H^T)(P H^T)^T / s: an outer product, symmetric as computed.
        let mut p_new = self.state.cov - pht * pht.transpose() / s;
        // Neither the bias nor the scale is learnt from the field: both are consider
        // states (Schmidt) here, their block of P unchanged, their correlations with
        // the attitude updated. An indoor field is off by degrees from place to place,
        // and a heading that starts from a disturbed field is tens of degrees off, so
        // every heading innovation the field gives is partly the environment's; taught
        // to the bias it becomes a false vertical drift rate that turns the heading for
        // as long as the field is then rejected (a phone texting by a magnet: 102 deg
        // against 47 without). VQF's bias estimate, too, comes from rest and the
        // inclination correction only (Laidig & Seel 2023). The vertical bias is learnt
        // at rest, and from the accelerometer once the body has turned that axis away
        // from the vertical. Session 10, 9D, every dataset of docs/fusion.md: BROAD 2.00
        // -> 1.96, the phones 9.92 -> 10.15 / 18.88 -> 16.24 / 18.86 -> 17.86, the robot
        // arm's boards 7.72 -> 7.74 / 7.31 -> 6.58 / 6.33 -> 6.30 deg.
        dx.fixed_rows_mut::<6>(3).fill(0.0);
        p_new
            .fixed_view_mut::<6, 6>(3, 3)
            .copy_from(&self.state.cov.fixed_view::<6, 6>(3, 3));
        // Heading only: the attitude correction is kept about the vertical alone.
        if self.p.decouple_heading {
            let a: Vector3<f64> = dx.fixed_rows::<3>(0).into();
            dx.fixed_rows_mut::<3>(0).copy_from(&(hz * a.dot(&hz)));
        }
        self.state.cov = p_new;
        self.correct(&dx);
    }

    /// The heading update's noise, rad^2, for a field sample with innovation `resid_rad`
    /// covering `dt`: the density's (`density2` / dt), or once after a gap the field's
    /// own spread ([`Self::heading_after_gap_noise`]). Every other sample feeds the
    /// spread (equal weights until it covers [`HEADING_SPREAD_TAU_S`]).
    fn heading_noise(&mut self, mag: &Vector3<f64>, resid_rad: f64, density2: f64, dt: f64) -> f64 {
        let r_density = density2 / dt.max(1e-6);
        if let Some(r_once) = self.heading_after_gap_noise(mag) {
            self.state.heading_after_gap = false;
            return r_once.min(r_density);
        }
        let st = &mut self.state;
        st.heading_spread_s += dt;
        let k = (dt / (HEADING_SPREAD_TAU_S + dt)).max(dt / st.heading_spread_s);
        st.heading_spread_ms += (resid_rad * resid_rad - st.heading_spread_ms) * k;
        r_density
    }

    /// The noise of the one heading update after a bridged gap, rad^2: the field's
    /// heading spread ([`HEADING_SPREAD_TAU_S`]) plus what the tilt's uncertainty adds.
    /// A tilt error `e` turns the tilt-compensated field's heading by about
    /// `e tan(dip)` (2.5 e at BROAD's 68 deg), so the update waits until the
    /// accelerometer has brought that part down to no more than the spread, or to what
    /// it was before the gap. In a model with the field's error as a state of its own
    /// (a slow noise of that spread), the first look after the gap splits the
    /// innovation between the hidden rotation and the field's error in proportion to
    /// their variances, which this gain does; later samples tell mostly the field's
    /// slow error, as `mag_noise_rad_sqrt_s` has it. `None`: no gap pending, or the
    /// tilt still too uncertain.
    fn heading_after_gap_noise(&self, mag: &Vector3<f64>) -> Option<f64> {
        if !self.state.heading_after_gap {
            return None;
        }
        let sin2_dip = self.norm_sin_dip(mag).1.powi(2).min(1.0);
        let tan2_dip = sin2_dip / (1.0 - sin2_dip).max(1e-9);
        let from_tilt = tan2_dip * self.tilt_var_world();
        let own = self.state.heading_spread_ms;
        let usual = tan2_dip * self.state.tilt_var_before_gap;
        (from_tilt <= own.max(usual)).then_some(own + from_tilt)
    }

    /// The larger of the two horizontal attitude variances in the world frame (the
    /// tilt's), rad^2.
    fn tilt_var_world(&self) -> f64 {
        let pw = self.orientation_covariance_world();
        pw[(0, 0)].max(pw[(1, 1)])
    }

    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        self.state.initialised.then_some(self.state.q)
    }

    pub fn bias(&self) -> Vector3<f64> {
        self.state.bias
    }

    /// The gyro clipped on this sample: the true rate is beyond `gyr` by an unknown
    /// amount, so the attitude grows uncertain by [`CLIP_RATE_SIGMA`] of the rate times
    /// the step, per axis; the accelerometer and magnetometer then correct the attitude
    /// quickly when the clipping ends.
    pub fn gyro_clipped(&mut self, gyr: &Vector3<f64>, dt: f64) {
        for i in 0..3 {
            self.state.cov[(i, i)] += (CLIP_RATE_SIGMA * gyr[i] * dt).powi(2);
        }
    }

    /// This filter for the same data backwards in time (the smoother's backward pass):
    /// the rate of reversed time is `-gyr`, so its bias is `-bias`, and the covariance
    /// blocks that pair the bias with the attitude or the scale change sign. Everything
    /// else (orientation, scale, the field reference) carries over.
    pub fn reversed(&self) -> Kalman {
        let mut k = self.clone();
        k.state.bias = -k.state.bias;
        for i in 0..9 {
            for j in 3..6 {
                if !(3..6).contains(&i) {
                    k.state.cov[(i, j)] = -k.state.cov[(i, j)];
                    k.state.cov[(j, i)] = -k.state.cov[(j, i)];
                }
            }
        }
        k.state.w_rad_s = -k.state.w_rad_s;
        k.state.rest = RestDetector::default();
        k.state.rest_s = 0.0;
        k.state.rest_gyr_sum = Vector3::zeros();
        k.state.rest_gyr_n = 0;
        k
    }

    /// Estimated gyro scale-factor error per axis (fraction).
    pub fn gyr_scale(&self) -> Vector3<f64> {
        self.state.scale
    }

    /// Orientation error covariance (body frame, rad^2).
    /// Covariance of the attitude error in the body frame, rad^2.
    pub fn orientation_covariance(&self) -> Matrix3<f64> {
        self.state.cov.fixed_view::<3, 3>(0, 0).into_owned()
    }

    /// The same about the world (ENU) axes, `R P R^T`: what `imu/data` reports.
    pub fn orientation_covariance_world(&self) -> Matrix3<f64> {
        let r = self.state.q.to_rotation_matrix();
        r.matrix() * self.orientation_covariance() * r.matrix().transpose()
    }

    pub fn mag_disturbed(&self) -> bool {
        self.state.mag_gate.disturbed()
    }

    /// Accelerometer updates rejected (by the force's norm or the innovation gate).
    pub fn acc_rejected(&self) -> u64 {
        self.state.acc_rejected
    }

    /// Magnetometer samples rejected by the disturbance gate.
    pub fn mag_rejected(&self) -> u64 {
        self.state.mag_rejected
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::rng::Rng;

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
                k.update_mag(&(q.inverse() * field + n(&mut r, 1e-7)), 0.04, 0.0);
            }
        }
        (k, q)
    }

    /// Without a field, a restart after a gap that lost the state keeps the heading
    /// held before it (yaw 0 would be the first sample's reference); a plain reset
    /// (`~/reset`) still starts at yaw 0. The tilt comes from the next force sample.
    #[test]
    fn a_restart_without_a_field_keeps_the_heading() {
        let g = Vector3::new(0.0, 0.0, G);
        let start = |k: &mut Kalman| {
            k.initialise(&g, None);
            // 1 rad about the vertical in 10 s.
            for _ in 0..1000 {
                k.update_imu(&Vector3::new(0.0, 0.0, 0.1), &g, 0.01);
            }
            assert!((k.orientation().unwrap().euler_angles().2 - 1.0).abs() < 1e-6);
        };
        let tilted = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.0);
        let mut k = Kalman::new(KalmanParams::default());
        start(&mut k);
        let mut f = super::super::Fusion::Kalman(Box::new(k));
        f.restart_after_gap(false);
        let super::super::Fusion::Kalman(mut k) = f else {
            unreachable!()
        };
        assert!(k.orientation().is_none(), "the state is lost");
        k.update_imu(&Vector3::zeros(), &(tilted.inverse() * g), 0.01);
        let (r, p, y) = k.orientation().unwrap().euler_angles();
        assert!((y - 1.0).abs() < 1e-6, "heading kept: {y} rad");
        assert!(
            (r - 0.2).abs() < 1e-6 && (p + 0.1).abs() < 1e-6,
            "tilt {r} {p}"
        );
        let mut k = Kalman::new(KalmanParams::default());
        start(&mut k);
        k.reset();
        k.update_imu(&Vector3::zeros(), &g, 0.01);
        assert!(k.orientation().unwrap().euler_angles().2.abs() < 1e-9);
    }

    /// A restart in motion (a gap that lost the state): the next start opens its tilt
    /// variance by what the force's spread may tilt one sample, not its heading's, and
    /// its low-pass turns with the corrections for two time constants. (A synthetic
    /// spin with shaking recovers either way; the failure this prevents is on real data:
    /// `tests/offline_eval.rs`, `a_restart_in_fast_motion_recovers_its_tilt`.)
    #[test]
    fn a_restart_in_motion_starts_with_the_tilt_its_force_allows() {
        let dt = 1.0 / 200.0;
        let g = Vector3::new(0.0, 0.0, G);
        let mut k = Kalman::new(KalmanParams::default());
        k.initialise(&g, None);
        // 10 s shaken by 4 m/s^2 rms across gravity, level and still.
        for i in 0..2000 {
            let t = f64::from(i) * dt;
            let a = Vector3::new((7.0 * t).sin(), (5.3 * t).cos(), 0.0) * 4.0 * 2f64.sqrt();
            k.update_imu(&Vector3::zeros(), &(g + a), dt);
        }
        let dev = k.state.force_dev_ms;
        assert!(dev > 10.0, "mean square deviation {dev}");
        k.restart_at_yaw(0.3);
        k.update_imu(&Vector3::zeros(), &g, dt);
        let p = k.state.cov.fixed_view::<3, 3>(0, 0).clone_owned();
        let start = 5f64.to_radians().powi(2);
        let want = start + (dev - k.state.force_noise_ms) / (3.0 * G * G);
        assert!(
            (p[(0, 0)] - want).abs() < 1e-3 * want,
            "{} {want}",
            p[(0, 0)]
        );
        assert!(
            (p[(1, 1)] - want).abs() < 1e-3 * want,
            "{} {want}",
            p[(1, 1)]
        );
        assert!(
            (p[(2, 2)] - start).abs() < 1e-3 * start,
            "heading {} {start}",
            p[(2, 2)]
        );
        assert!((k.orientation().unwrap().euler_angles().2 - 0.3).abs() < 1e-9);
        let turn = LP_TURN_TAUS * k.p.acc_lowpass_tau_s;
        // The sample that started it did not run the filter yet.
        assert!((k.state.lp_turn_s - turn).abs() < 1e-9);
        // `~/reset` and the first start: no extra tilt variance, no turning.
        k.reset();
        k.update_imu(&Vector3::zeros(), &g, dt);
        assert!((k.state.cov[(0, 0)] - start).abs() < 1e-3 * start);
        assert_eq!(k.state.lp_turn_s, 0.0);
    }

    /// A level body turning about the vertical at 10 deg/s for 30 s, then a 1 s gap
    /// in which it turned 10 deg more than the bridge's line; the field's heading noise
    /// per sample is `field_noise_rad` (white). Returns the filter just after the
    /// bridge, and the heading error 5 s later, deg.
    fn gap_run(field_noise_rad: f64) -> (Kalman, f64) {
        let field = Vector3::new(0.0, 20e-6, -44e-6);
        let w = 10f64.to_radians();
        let dt = 0.01;
        let mut k = Kalman::new(KalmanParams::default());
        let mut r = Rng::new(7);
        let yaw_at = |t: f64| {
            if t < 30.0 {
                w * t
            } else {
                w * t + 10f64.to_radians()
            }
        };
        let sample = |k: &mut Kalman, r: &mut Rng, t: f64, i: usize| {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_at(t));
            k.update_imu(
                &Vector3::new(0.0, 0.0, w),
                &(q.inverse() * Vector3::new(0.0, 0.0, G)),
                dt,
            );
            if i.is_multiple_of(4) {
                let turn = UnitQuaternion::from_axis_angle(
                    &Vector3::z_axis(),
                    r.normal() * field_noise_rad,
                );
                k.update_mag(&(q.inverse() * (turn * field)), 0.04, 0.0);
            }
        };
        k.initialise(&Vector3::new(0.0, 0.0, G), Some(&field));
        for i in 1..3000 {
            sample(&mut k, &mut r, i as f64 * dt, i);
        }
        let gyr = Vector3::new(0.0, 0.0, w);
        k.bridge(&gyr, &gyr, 1.0, 10f64.to_radians());
        let after_bridge = k.clone();
        for i in 3100..3600 {
            sample(&mut k, &mut r, i as f64 * dt, i);
        }
        let truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_at(35.99));
        (after_bridge, k.state.q.angle_to(&truth).to_degrees())
    }

    /// In a clean field the first field sample after a gap takes back the rotation the
    /// gap hid (the density alone would take 37 s); in a field whose heading scatters
    /// by more than the gap hid, the heading is left to the slow correction.
    #[test]
    fn a_gap_heading_is_taken_back_where_the_field_is_clean() {
        let (k, err_deg) = gap_run(0.2f64.to_radians());
        assert!(k.state.heading_after_gap);
        assert!(
            err_deg < 1.0,
            "heading error 5 s after the gap {err_deg} deg"
        );
        let (k, err_deg) = gap_run(20f64.to_radians());
        assert!(
            !k.state.heading_after_gap && k.state.heading_spread_ms.sqrt() > 10f64.to_radians(),
            "spread {} deg",
            k.state.heading_spread_ms.sqrt().to_degrees()
        );
        assert!(
            err_deg > 3.0,
            "a scattered field corrected the gap at once: {err_deg} deg"
        );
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

    /// Still, level, heading 0.7 rad; a magnet adds 30 uT from 10 s to 20 s. Returns the
    /// largest heading error, deg, and the filter.
    fn magnet_run(p: KalmanParams) -> (f64, Kalman) {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7);
        let field = Vector3::new(0.0, 20e-6, -44e-6);
        let magnet = Vector3::new(25e-6, -10e-6, 12e-6);
        let acc = q.inverse() * Vector3::new(0.0, 0.0, G);
        let mut k = Kalman::new(p);
        k.initialise(&acc, Some(&(q.inverse() * field)));
        let mut worst: f64 = 0.0;
        for i in 0..4000 {
            k.update_imu(&Vector3::zeros(), &acc, 0.01);
            let t = i as f64 * 0.01;
            let disturbed = (10.0..20.0).contains(&t);
            if i % 4 == 0 {
                let b = field + if disturbed { magnet } else { Vector3::zeros() };
                k.update_mag(&(q.inverse() * b), 0.04, 0.0);
            }
            if disturbed && t > 10.2 && p.mag_norm_tolerance > 0.0 {
                assert!(k.mag_disturbed(), "the magnet at {t} s was not detected");
            }
            let e = (k.orientation().unwrap().inverse() * q)
                .angle()
                .to_degrees();
            worst = worst.max(e);
        }
        (worst, k)
    }

    #[test]
    fn a_magnet_is_rejected_without_a_heading_jump() {
        let (worst, k) = magnet_run(KalmanParams::default());
        // The first 0.1 s of the magnet pass before the low-passed norm leaves the
        // tolerance: a small step, against many degrees without the gate.
        assert!(worst < 0.5, "heading moved by {worst} deg");
        assert!(
            !k.mag_disturbed(),
            "the field after the magnet is not used again"
        );
        assert!(k.mag_rejected() > 200);
        let (ungated, _) = magnet_run(KalmanParams {
            mag_norm_tolerance: 0.0,
            mag_dip_tolerance_rad: 0.0,
            ..KalmanParams::default()
        });
        assert!(
            ungated > 10.0 * worst,
            "without the gate {ungated} deg, with {worst}"
        );
    }

    /// Swings about the vertical (+-460 deg, up to 140 deg/s: a scale error is then not a
    /// constant bias), tilted by about 57 deg and nodding, with a gyro whose scale factors
    /// are off by `scale`; returns the filter and the RMS error over the second half, deg.
    /// The body's y axis turns at 80 deg/s rms, beyond `SCALE_OBS_RATE_RAD_S`, and its
    /// error tilts the body: the accelerometer sees it.
    fn scaled_gyro_run(p: KalmanParams, scale: Vector3<f64>) -> (Kalman, f64) {
        let field = Vector3::new(0.0, 20e-6, -44e-6);
        let g = Vector3::new(0.0, 0.0, G);
        let dt = 0.01;
        let att = |t: f64| {
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 8.0 * (0.3 * t).sin())
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 1.0 + 0.3 * (0.5 * t).sin())
        };
        let mut k = Kalman::new(p);
        k.initialise(
            &(att(0.0).inverse() * g),
            Some(&(att(0.0).inverse() * field)),
        );
        let (mut se, mut n) = (0.0, 0.0);
        for i in 1..(240.0 / dt) as usize {
            let t = i as f64 * dt;
            let (q0, q1) = (att(t - dt), att(t));
            let w = (q0.inverse() * q1).scaled_axis() / dt;
            k.update_imu(
                &w.component_div(&(Vector3::repeat(1.0) + scale)),
                &(q1.inverse() * g),
                dt,
            );
            if i % 4 == 0 {
                k.update_mag(&(q1.inverse() * field), 4.0 * dt, 0.0);
            }
            if t > 120.0 {
                se += (k.orientation().unwrap().inverse() * q1).angle().powi(2);
                n += 1.0;
            }
        }
        (k, (se / n).sqrt().to_degrees())
    }

    #[test]
    fn a_gyro_scale_error_is_estimated_where_observable() {
        let scale = Vector3::new(0.0, -0.002, 0.002);
        // Scale estimation is off by default (docs/fusion.md, "Scale"): switched on.
        let on = KalmanParams {
            gyr_scale_max: 0.003,
            ..KalmanParams::default()
        };
        let (k, err) = scaled_gyro_run(on, scale);
        let (_, err_off) = scaled_gyro_run(
            KalmanParams {
                gyr_scale_max: 0.0,
                ..KalmanParams::default()
            },
            scale,
        );
        let est = k.gyr_scale();
        // y turns fast and tilts the body: learnt, slowly (from the accelerometer alone,
        // bounded in speed; measured: 14 % of the error in 240 s, the error 0.32 against
        // 0.37 deg). z (0.9 rad/s rms) stays under the observability threshold.
        assert!(
            est.y < 0.1 * scale.y && est.y > 1.5 * scale.y,
            "scale {est:?} against {scale:?}"
        );
        assert!(est.x.abs() < 5e-4, "scale {est:?}: the exact axis moved");
        // A gyro without scale error: the estimate stays small and costs nothing.
        let (k0, err0) = scaled_gyro_run(on, Vector3::zeros());
        let (_, err0_off) = scaled_gyro_run(KalmanParams::default(), Vector3::zeros());
        assert!(k0.gyr_scale().amax() < 3e-4, "{:?}", k0.gyr_scale());
        assert!(
            err0 < err0_off + 0.05,
            "{err0} deg with the scale, {err0_off} without"
        );
        assert!(
            err < err_off,
            "error {err} deg, {err_off} without the scale"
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
                    k.update_mag(&mag, 0.04, 0.0);
                }
            }
            let err = (k.orientation().unwrap().inverse() * q)
                .angle()
                .to_degrees();
            assert!(err < 1.0, "roll {r} pitch {p}: error {err} deg");
        }
    }
}
