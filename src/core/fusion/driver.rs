//! The one filter driver (pure): the rules for bad samples, gaps, time steps, restarts
//! and a dead magnetometer, written once. The pipeline (board), `trifuse filter` (another
//! driver's messages) and `trifuse eval` (trial files) all feed their samples through it.
//!
//! Rules:
//! - **Bad samples never reach the filter.** An inertial sample with a value that is not
//!   finite, a rate beyond [`GYR_MAX_RAD_S`] or a force beyond [`ACC_MAX_M_S2`] (unless
//!   the caller flagged the accelerometer as clipped: then its gyro part is used), or a
//!   force of exactly zero in every axis (a dead accelerometer; free fall is never
//!   exactly zero), is skipped and counted; the filter continues from its last good state, and the next
//!   good sample's time step spans the skipped ones (so ten NaN rows give the estimate of
//!   the trial with those rows removed). A field that is not finite, exactly zero or
//!   beyond [`MAG_MAX_T`] is dropped and counted; the inertial part of its sample is used.
//! - **Time steps** come from the caller's clock where it has one (the board's counter
//!   and device clock), else from the stamps. A step back in time is taken as zero.
//! - **A gap** (a step longer than [`MAX_STEP_S`]: lost frames, a stalled link, skipped
//!   rows) is bridged, not restarted: the gyro history is missing, so the rate across it
//!   is taken as the line between the last rate before and the first after (integrated
//!   in steps of at most [`BRIDGE_STEP_S`]), and the filter's attitude uncertainty grows
//!   by what that line may miss ([`gap_sigma_rad`]). The bias, the scale factors and the
//!   magnetic reference stay; the accelerometer and the magnetometer then correct the
//!   attitude as fast as the grown covariance lets them (the magnetometer once with its
//!   measured heading spread where that is below what the gap hid: `kalman::
//!   HEADING_SPREAD_TAU_S`). Only a gap whose attitude
//!   uncertainty exceeds [`GAP_LOST_RAD`] restarts the filter (from the next sample's
//!   accelerometer, the heading from the next field sample, bias and scale kept): the
//!   state is then really lost. A tilt the accelerometer proves wrong after a gap is
//!   taken from the force after a second of gated-out updates, as at any time
//!   (`kalman::ACC_RECOVER_S`).
//! - **A state that is not finite** is never returned: the filter restarts (counted).
//! - **A clipping gyro** (the board's flag, or else a large reading repeated exactly,
//!   [`GyroClip`]) opens the Kalman filter's attitude covariance by the rate times the
//!   step: the rotation beyond the range is unknown, and the absolute sensors correct it
//!   as soon as the clipping ends.
//! - **A dead magnetometer** ([`MagHealth`]): readings that stay exactly constant while
//!   the body turns, or a norm outside [`MAG_PLAUSIBLE_T`] for [`MAG_DEAD_S`], stop the
//!   field from reaching the filter (9D falls back to 6D, flagged) until the field is
//!   plausible again for as long.

use super::Fusion;
use nalgebra::{UnitQuaternion, Vector3};

/// Longest time step taken as one ordinary step, s; a longer one is a gap, bridged
/// (module header). 0.1 s: ten samples at 100 Hz, beyond any jitter of a working link.
pub const MAX_STEP_S: f64 = 0.1;
/// Longest integration step across a gap, s: the rate's line is followed closely, and
/// the covariance transition (second order in `w dt`) stays accurate up to 1000 deg/s.
pub const BRIDGE_STEP_S: f64 = 0.01;
/// Standard deviation of the mean rate over a gap beyond what the line between its ends
/// and their difference explain, rad/s per axis (2 deg/s: the rest threshold, a rate
/// change the gyro's noise hides). The model ([`gap_sigma_rad`]) was checked, not
/// tuned, against BROAD's reference: the line's attitude error over gaps of 0.1, 0.3 and
/// 1 s divided by the predicted sigma has an rms of 1.04, 0.94 and 1.41 (docs/fusion.md,
/// "Gaps"); with 10 deg/s it overstates short gaps (0.72), and the magnetometer then
/// pulls the heading too fast.
pub const GAP_RATE_SIGMA_RAD_S: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Attitude standard deviation beyond which a gap has lost the state, rad (30 deg):
/// beyond it the linearised filter's corrections no longer hold, so a restart from the
/// accelerometer is cheaper. At a steady rate this is a gap of 14 s; a rate that
/// changed by 90 deg/s across the gap reaches it after 1 s.
pub const GAP_LOST_RAD: f64 = 0.5;

/// How a gap of `gap_s` is integrated: steps of equal length, at most [`BRIDGE_STEP_S`],
/// each with the rate of the line from `from` to `to` at its middle: (rate, step s).
pub fn line_steps(
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    gap_s: f64,
) -> impl Iterator<Item = (Vector3<f64>, f64)> {
    let n = (gap_s / BRIDGE_STEP_S).ceil().max(1.0);
    let (from, to) = (*from, *to);
    (0..n as u32).map(move |k| (from.lerp(&to, (f64::from(k) + 0.5) / n), gap_s / n))
}

/// The attitude standard deviation a gap of `gap_s` adds, rad, per axis, when the rate
/// before it and after it differ by `rate_change_rad_s`: the line between them misses a
/// change that may have happened anywhere in the gap (uniform: variance `dw^2 / 12`),
/// plus [`GAP_RATE_SIGMA_RAD_S`], times the gap.
pub fn gap_sigma_rad(gap_s: f64, rate_change_rad_s: f64) -> f64 {
    (rate_change_rad_s.powi(2) / 12.0 + GAP_RATE_SIGMA_RAD_S.powi(2)).sqrt() * gap_s
}
/// Largest plausible rate, rad/s: twice the widest MEMS gyro range (+-2000 deg/s).
pub const GYR_MAX_RAD_S: f64 = 4000.0 * std::f64::consts::PI / 180.0;
/// Largest plausible specific force, m/s^2 (16 g, the widest common IMU range).
pub const ACC_MAX_M_S2: f64 = 16.0 * 9.80665;
/// Largest plausible field, T (1 mT = 10 G: beyond any magnetometer of this class; the
/// HMC1043 reads +-6 G).
pub const MAG_MAX_T: f64 = 1e-3;
/// Field norms a working magnetometer reads somewhere on Earth, with room for a
/// disturbed room, T (Earth: 22..67 uT).
pub const MAG_PLAUSIBLE_T: (f64, f64) = (5e-6, 500e-6);
/// How long a magnetometer must look dead (or alive again) before it is taken as such, s.
pub const MAG_DEAD_S: f64 = 5.0;
/// Rotation that must happen while the field stays exactly constant for it to count as
/// dead, rad (a real field reading changes as the body turns by this much).
pub const MAG_DEAD_TURN_RAD: f64 = 0.35;

/// Counters of the driver.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverStats {
    /// Inertial samples skipped: not finite or beyond the limits.
    pub bad_imu: u64,
    /// Field samples dropped: not finite, zero or beyond [`MAG_MAX_T`].
    pub bad_mag: u64,
    /// Restarts after a gap that lost the state ([`GAP_LOST_RAD`]).
    pub gap_restarts: u64,
    /// Gaps (steps longer than [`MAX_STEP_S`]) bridged.
    pub gaps_bridged: u64,
    /// Restarts because the filter's state was not finite.
    pub faults: u64,
    /// Field samples withheld from the filter because the magnetometer looked dead.
    pub mag_dead_samples: u64,
    /// Samples on which the gyro clipped.
    pub gyr_clipped: u64,
}

/// Detects a magnetometer that is dead: stuck at one reading while the body turns, or
/// reading a norm no field on Earth has, for [`MAG_DEAD_S`].
#[derive(Debug, Clone, Default)]
pub struct MagHealth {
    last: Option<Vector3<f64>>,
    /// Time the readings stayed exactly equal, s, and the rotation meanwhile, rad.
    stuck_s: f64,
    stuck_turn_rad: f64,
    /// Time the norm stayed implausible (positive) or plausible (negative), s.
    implausible_s: f64,
    plausible_s: f64,
    dead: bool,
}

impl MagHealth {
    /// The magnetometer is taken as dead.
    pub fn dead(&self) -> bool {
        self.dead
    }

    /// One field sample after `dt_s` during which the body turned by `turn_rad`.
    fn push(&mut self, mag_t: &Vector3<f64>, dt_s: f64, turn_rad: f64) {
        if self.last == Some(*mag_t) {
            self.stuck_s += dt_s;
            self.stuck_turn_rad += turn_rad;
        } else {
            self.stuck_s = 0.0;
            self.stuck_turn_rad = 0.0;
        }
        self.last = Some(*mag_t);
        let n = mag_t.norm();
        let plausible = (MAG_PLAUSIBLE_T.0..=MAG_PLAUSIBLE_T.1).contains(&n);
        if plausible {
            self.implausible_s = 0.0;
        } else {
            self.implausible_s += dt_s;
        }
        let stuck = self.stuck_s >= MAG_DEAD_S && self.stuck_turn_rad >= MAG_DEAD_TURN_RAD;
        if stuck || self.implausible_s >= MAG_DEAD_S {
            self.dead = true;
            self.plausible_s = 0.0;
        } else if self.dead && plausible && self.stuck_s == 0.0 {
            self.plausible_s += dt_s;
            if self.plausible_s >= MAG_DEAD_S {
                self.dead = false;
            }
        }
    }
}

/// One sample for [`FilterDriver::step`].
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Time of the sample, s (any origin; only differences are used).
    pub t_s: f64,
    /// Time step from the caller's clock, s; `None`: the difference of the stamps.
    pub dt_s: Option<f64>,
    /// Angular rate, rad/s, and specific force, m/s^2, body frame.
    pub gyr_rad_s: &'a Vector3<f64>,
    pub acc_m_s2: &'a Vector3<f64>,
    /// False when the accelerometer (or gyro) clipped: no accelerometer correction.
    pub trust_acc: bool,
    /// A new field sample, T, with its age against the inertial sample, s.
    pub mag: Option<(&'a Vector3<f64>, f64)>,
    /// The gyro clipped (the board's flag); `None`: detected here ([`GyroClip`]).
    pub gyr_clipped: Option<bool>,
}

/// Largest rate below which a repeated reading is not taken for clipping, rad/s
/// (100 deg/s: the smallest full scale of the gyros in question is 75 deg/s, and a slow
/// rate may repeat a quantised reading honestly).
pub const CLIP_MIN_RATE_RAD_S: f64 = 100.0 * std::f64::consts::PI / 180.0;

/// Detects a clipping gyro where the source has no flag: an axis that reads, on this
/// sample and the one before, exactly the largest magnitude it has ever read, beyond
/// [`CLIP_MIN_RATE_RAD_S`]. A clipped sensor reads its full scale and nothing above it;
/// a real fast rate does not stay on its own record value to the last bit.
#[derive(Debug, Clone, Default)]
pub struct GyroClip {
    max: Vector3<f64>,
    at_max: [bool; 3],
}

impl GyroClip {
    fn push(&mut self, g: &Vector3<f64>) -> bool {
        let mut clipped = false;
        for i in 0..3 {
            let a = g[i].abs();
            if a > self.max[i] {
                self.max[i] = a;
                self.at_max[i] = false;
                continue;
            }
            let at = a == self.max[i] && a >= CLIP_MIN_RATE_RAD_S;
            clipped |= at && self.at_max[i];
            self.at_max[i] = at;
        }
        clipped
    }
}

/// Runs a [`Fusion`] filter by the rules of the module header.
#[derive(Debug, Clone)]
pub struct FilterDriver {
    fusion: Fusion,
    initialised: bool,
    last_t_s: Option<f64>,
    /// The last good sample's rate, rad/s, and its ordinary time step, s (a gap's
    /// line starts there; the sample after a gap takes an ordinary step of its own).
    last_gyr: Vector3<f64>,
    last_dt_s: f64,
    /// Time of the last field sample, s (the magnetometer's own time step).
    last_mag_t_s: f64,
    mag_health: MagHealth,
    clip: GyroClip,
    pub stats: DriverStats,
}

fn finite(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// A field sample the filter may use (finite, not zero, not beyond [`MAG_MAX_T`]).
pub fn mag_ok(m: &Vector3<f64>) -> bool {
    let n = m.norm();
    finite(m) && n > 0.0 && n <= MAG_MAX_T
}

impl FilterDriver {
    pub fn new(fusion: Fusion) -> Self {
        FilterDriver {
            fusion,
            initialised: false,
            last_t_s: None,
            last_gyr: Vector3::zeros(),
            last_dt_s: 0.0,
            last_mag_t_s: 0.0,
            mag_health: MagHealth::default(),
            clip: GyroClip::default(),
            stats: DriverStats::default(),
        }
    }

    pub fn fusion(&self) -> &Fusion {
        &self.fusion
    }

    /// A driver around a filter that already runs (its last sample at `t_s`): the
    /// smoother's backward pass starts from the forward state.
    pub fn running(fusion: Fusion, t_s: f64) -> Self {
        FilterDriver {
            initialised: true,
            last_t_s: Some(t_s),
            last_mag_t_s: t_s,
            ..Self::new(fusion)
        }
    }

    /// The magnetometer is taken as dead and withheld (9D runs as 6D).
    pub fn mag_dead(&self) -> bool {
        self.mag_health.dead()
    }

    /// Restarts the filter (`~/reset`); the next sample starts it again.
    pub fn reset(&mut self) {
        self.fusion.reset();
    }

    /// Starts the filter from a gravity vector and (9D) a field, e.g. the means over a
    /// standstill window. Without it, the first good sample starts the filter.
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        self.fusion.initialise(acc, mag.filter(|m| mag_ok(m)));
        self.initialised = true;
    }

    /// A field sample seen while the filter does not run yet (the pipeline's standstill
    /// window): its time is the start of the next field step.
    pub fn note_mag(&mut self, t_s: f64) {
        self.last_mag_t_s = t_s;
    }

    /// One sample; the orientation (body to world) once the filter has one.
    pub fn step(&mut self, s: &Sample) -> Option<UnitQuaternion<f64>> {
        let (gyr, acc) = (s.gyr_rad_s, s.acc_m_s2);
        // A force beyond the limit from a sensor the caller knows clipped (the board's
        // flag) keeps its gyro part: the caller already withholds the accelerometer.
        if !(finite(gyr) && finite(acc) && s.t_s.is_finite())
            || gyr.norm() > GYR_MAX_RAD_S
            || (s.trust_acc && acc.norm() > ACC_MAX_M_S2)
            || *acc == Vector3::zeros()
        {
            self.stats.bad_imu += 1;
            return None;
        }
        let mag = match s.mag {
            Some((m, _)) if !mag_ok(m) => {
                self.stats.bad_mag += 1;
                None
            }
            m => m,
        };
        if !self.initialised {
            self.initialise(acc, mag.map(|(m, _)| m));
            self.last_t_s = Some(s.t_s);
            self.last_gyr = *gyr;
            if mag.is_some() {
                self.last_mag_t_s = s.t_s;
            }
            return self.checked();
        }
        let raw_dt = s
            .dt_s
            .unwrap_or_else(|| self.last_t_s.map_or(0.0, |l| s.t_s - l));
        self.last_t_s = Some(s.t_s);
        let dt = if raw_dt > MAX_STEP_S {
            // The sample after the gap takes an ordinary step; the line covers the rest.
            let step = if self.last_dt_s > 0.0 {
                self.last_dt_s
            } else {
                MAX_STEP_S.min(raw_dt)
            };
            let gap_s = raw_dt - step;
            let sigma = gap_sigma_rad(gap_s, (gyr - self.last_gyr).norm());
            if sigma > GAP_LOST_RAD {
                self.fusion.restart_after_gap(self.mag_health.dead());
                self.stats.gap_restarts += 1;
            } else {
                self.fusion.bridge(&self.last_gyr, gyr, gap_s, sigma);
                self.stats.gaps_bridged += 1;
            }
            step
        } else {
            let dt = raw_dt.max(0.0);
            if dt > 0.0 {
                self.last_dt_s = dt;
            }
            dt
        };
        self.last_gyr = *gyr;
        self.fusion.update_imu(gyr, acc, dt, s.trust_acc);
        let detected = self.clip.push(gyr);
        if s.gyr_clipped.unwrap_or(detected) {
            self.stats.gyr_clipped += 1;
            self.fusion.gyro_clipped(gyr, dt);
        }
        if let Some((m, age_s)) = mag {
            let dt_mag = (s.t_s - self.last_mag_t_s).clamp(0.0, 1.0);
            self.last_mag_t_s = s.t_s;
            self.mag_health.push(m, dt_mag, gyr.norm() * dt_mag);
            if self.mag_health.dead() {
                self.stats.mag_dead_samples += 1;
            } else {
                self.fusion.update_mag(m, dt_mag, age_s);
            }
        }
        self.fusion.record(s.t_s);
        self.checked()
    }

    /// The orientation, or a restart when it is not finite.
    fn checked(&mut self) -> Option<UnitQuaternion<f64>> {
        let q = self.fusion.orientation()?;
        if q.coords.iter().all(|v| v.is_finite()) {
            Some(q)
        } else {
            self.fusion.reset();
            self.stats.faults += 1;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::fusion::{Kalman, KalmanParams};

    /// (t s, gyro, force, field)
    type Row = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

    fn turning(n: usize) -> Vec<Row> {
        // A body turning about a tilted axis at 20 deg/s, 100 Hz, exact sensor values.
        let w = Vector3::new(0.1, 0.2, 0.3).normalize() * 20f64.to_radians();
        let g = Vector3::new(0.0, 0.0, 9.81);
        let b = Vector3::new(0.0, 20e-6, -40e-6);
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let q = UnitQuaternion::from_scaled_axis(w * t);
                (t, w, q.inverse() * g, q.inverse() * b)
            })
            .collect()
    }

    fn run(rows: &[Row]) -> (Vec<Option<UnitQuaternion<f64>>>, FilterDriver) {
        let mut d = FilterDriver::new(Fusion::Kalman(Box::new(Kalman::new(
            KalmanParams::default(),
        ))));
        let out = rows
            .iter()
            .map(|(t, g, a, m)| {
                d.step(&Sample {
                    t_s: *t,
                    dt_s: None,
                    gyr_rad_s: g,
                    acc_m_s2: a,
                    trust_acc: true,
                    mag: Some((m, 0.0)),
                    gyr_clipped: None,
                })
            })
            .collect();
        (out, d)
    }

    #[test]
    fn bad_rows_give_the_estimate_of_the_trial_without_them() {
        let clean = turning(3000);
        let bad_at: Vec<usize> = (0..10).map(|i| 500 + i * 211).collect();
        let mut damaged = clean.clone();
        for (j, i) in bad_at.iter().enumerate() {
            match j % 3 {
                0 => damaged[*i].1.x = f64::NAN,
                1 => damaged[*i].2.z = f64::INFINITY,
                _ => damaged[*i].1.y = 1e6,
            }
        }
        let removed: Vec<_> = clean
            .iter()
            .enumerate()
            .filter(|(i, _)| !bad_at.contains(i))
            .map(|(_, r)| *r)
            .collect();
        let (a, da) = run(&damaged);
        let (b, _) = run(&removed);
        assert_eq!(da.stats.bad_imu, 10);
        let a: Vec<_> = a.into_iter().flatten().collect();
        let b: Vec<_> = b.into_iter().flatten().collect();
        assert_eq!(a.len(), b.len());
        assert_eq!(a, b, "the skipped rows changed the estimate");
        assert!(a.iter().all(|q| q.coords.iter().all(|v| v.is_finite())));
    }

    #[test]
    fn a_zero_or_huge_field_is_dropped_and_counted() {
        let mut rows = turning(200);
        rows[50].3 = Vector3::zeros();
        rows[60].3 = Vector3::new(1.0, 0.0, 0.0);
        rows[70].3.x = f64::NAN;
        let (out, d) = run(&rows);
        assert_eq!(d.stats.bad_mag, 3);
        assert!(out.iter().all(Option::is_some));
    }

    /// The mean error after sample `from`, deg.
    fn mean_error_deg(out: &[Option<UnitQuaternion<f64>>], rows: &[Row], from: usize) -> f64 {
        let w = Vector3::new(0.1, 0.2, 0.3).normalize() * 20f64.to_radians();
        let errs: Vec<f64> = out
            .iter()
            .zip(rows)
            .skip(from)
            .map(|(q, r)| {
                let truth = UnitQuaternion::from_scaled_axis(w * r.0);
                q.unwrap().angle_to(&truth).to_degrees()
            })
            .collect();
        errs.iter().sum::<f64>() / errs.len() as f64
    }

    /// Rows `from..from + n` removed: a gap of `n` samples.
    fn without(rows: &[Row], from: usize, n: usize) -> Vec<Row> {
        rows.iter()
            .enumerate()
            .filter(|(i, _)| !(from..from + n).contains(i))
            .map(|(_, r)| *r)
            .collect()
    }

    #[test]
    fn a_gap_is_bridged_a_lost_state_restarts_and_a_step_back_is_zero() {
        let rows = turning(3000);
        // 0.5 s missing while turning at 20 deg/s: bridged, the estimate stays on.
        let gapped = without(&rows, 1000, 50);
        let (out, d) = run(&gapped);
        assert_eq!((d.stats.gaps_bridged, d.stats.gap_restarts), (1, 0));
        let after = mean_error_deg(&out, &gapped, 1000);
        assert!(after < 0.1, "error after the gap {after} deg");
        // 15 s missing: 0.52 rad of attitude uncertainty, the state is lost.
        let (_, d) = run(&without(&rows, 1000, 1500));
        assert_eq!((d.stats.gaps_bridged, d.stats.gap_restarts), (0, 1));
        // A step back in time is a step of zero, not a gap.
        let mut back = rows.clone();
        back[200].0 = back[199].0 - 0.05;
        let (out, d) = run(&back);
        assert_eq!((d.stats.gaps_bridged, d.stats.gap_restarts), (0, 0));
        assert!(out.iter().all(Option::is_some));
    }

    /// A gap keeps the bias the filter learnt: bridging 1 s costs less than starting
    /// again, which throws the bias away with the attitude in 6D.
    #[test]
    fn a_bridged_gap_keeps_what_the_filter_learnt() {
        let bias = Vector3::new(0.01, -0.02, 0.015);
        let rows: Vec<Row> = turning(6000)
            .into_iter()
            .map(|(t, g, a, m)| (t, g + bias, a, m))
            .collect();
        let gapped = without(&rows, 3000, 100);
        let six_d = |rows: &[Row], restart_at: Option<usize>| {
            let mut d = FilterDriver::new(Fusion::Kalman(Box::new(Kalman::new(
                KalmanParams::default(),
            ))));
            let out: Vec<_> = rows
                .iter()
                .enumerate()
                .map(|(i, (t, g, a, _))| {
                    if restart_at == Some(i) {
                        d.reset();
                    }
                    d.step(&Sample {
                        t_s: *t,
                        dt_s: None,
                        gyr_rad_s: g,
                        acc_m_s2: a,
                        trust_acc: true,
                        mag: None,
                        gyr_clipped: None,
                    })
                })
                .collect();
            out
        };
        let bridged = six_d(&gapped, None);
        let restarted = six_d(&gapped, Some(3000));
        // 6D: the heading is the gyro's alone, so a restart loses it.
        let (b, r) = (
            mean_error_deg(&bridged, &gapped, 3000),
            mean_error_deg(&restarted, &gapped, 3000),
        );
        let before = mean_error_deg(&bridged[..3000], &gapped[..3000], 2000);
        assert!(
            b < r && b < before + 1.0,
            "before the gap {before} deg; after it bridged {b} deg, restarted {r} deg"
        );
    }

    #[test]
    fn a_clipped_gyro_is_found_and_a_fast_quantised_one_is_not() {
        let lsb = 0.001065; // BROAD's gyro quantum, rad/s
        let mut c = GyroClip::default();
        // A fast turn, quantised, with its peak repeated once: not clipping.
        let fast: Vec<f64> = (0..400)
            .map(|k| ((6.0 * (k as f64 * 0.01).sin()) / lsb).round() * lsb)
            .collect();
        let n = fast
            .iter()
            .filter(|&&x| c.push(&Vector3::new(x, 0.1, -0.2)))
            .count();
        assert!(n <= 2, "{n} false detections");
        // The same turn clipped at 300 deg/s: every sample on the plateau after the first.
        let clip = 300f64.to_radians();
        let mut c = GyroClip::default();
        let n = fast
            .iter()
            .filter(|&&x| c.push(&Vector3::new(x.clamp(-clip, clip), 0.1, -0.2)))
            .count();
        assert!(n > 50, "{n} detections");
    }

    /// A gap that loses the state while the magnetometer is dead: the restart keeps the
    /// heading held before it, since no field will give one (it used to start at yaw 0);
    /// with a live field the heading comes from the field again.
    #[test]
    fn a_restart_with_a_dead_magnetometer_keeps_the_heading() {
        let mut rows = turning(1500);
        let stuck = rows[0].3;
        let live_field: Vec<_> = rows.iter().map(|r| r.3).collect();
        // Stuck for the first 10 s, then 30 s lost: the stamps jump.
        for r in rows.iter_mut().take(1000) {
            r.3 = stuck;
        }
        for r in rows.iter_mut().skip(1000) {
            r.0 += 30.0;
        }
        let yaw = |q: &Option<UnitQuaternion<f64>>| q.unwrap().euler_angles().2;
        let (out, d) = run(&rows);
        // Dead after 5 s of turning with one reading (alive again 5 s after the gap).
        assert!(d.stats.mag_dead_samples > 400, "{:?}", d.stats);
        assert_eq!(d.stats.gap_restarts, 1);
        let before = yaw(&out[999]);
        assert!(
            before.abs() > 0.3,
            "a heading far from 0 before the gap: {before}"
        );
        assert!((yaw(&out[1000]) - before).abs() < 1e-9);
        // The same with the field alive throughout: the restart takes the field's.
        for (r, m) in rows.iter_mut().zip(&live_field) {
            r.3 = *m;
        }
        let (out, d) = run(&rows);
        assert_eq!(d.stats.mag_dead_samples, 0);
        assert_eq!(d.stats.gap_restarts, 1);
        let truth = UnitQuaternion::from_scaled_axis(rows[1000].1 * (rows[1000].0 - 30.0));
        let err = out[1000].unwrap().angle_to(&truth).to_degrees();
        assert!(err < 1.0, "restart from the live field: {err} deg");
    }

    #[test]
    fn a_stuck_magnetometer_is_found_while_turning_and_a_live_one_is_not() {
        let mut rows = turning(3000);
        let (_, live) = run(&rows);
        assert!(!live.mag_dead());
        assert_eq!(live.stats.mag_dead_samples, 0);
        let stuck = rows[0].3;
        for r in rows.iter_mut() {
            r.3 = stuck;
        }
        let (_, dead) = run(&rows);
        assert!(dead.mag_dead());
        // 30 s of samples, dead after 5 s of turning.
        assert!(dead.stats.mag_dead_samples > 2000, "{:?}", dead.stats);
        // A field far from Earth's (a broken scale) is dead too, a real one alive again.
        let mut h = MagHealth::default();
        for k in 0..600 {
            h.push(&Vector3::new(0.0, 2e-6 + 1e-9 * k as f64, 0.0), 0.01, 0.0);
        }
        assert!(h.dead());
        for k in 0..600 {
            h.push(
                &Vector3::new(0.0, 20e-6, -40e-6 + 1e-9 * k as f64),
                0.01,
                0.0,
            );
        }
        assert!(!h.dead());
    }
}
