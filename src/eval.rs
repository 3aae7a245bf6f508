//! `trifuse eval`: run a filter over trial files (BROAD format) and score it with the
//! BROAD metric (`metrics`), as ../shared/data/broad/README.md defines it: RMSE over
//! samples with `moving = 1` and ground truth; in 6D mode one constant heading offset per
//! trial (the circular mean of the signed heading error) is removed first.

use crate::fusion::{Complementary, ComplementaryParams, Fusion, Kalman, KalmanParams};
use crate::metrics::{errors, Rmse};
use crate::trial::Trial;
use nalgebra::{UnitQuaternion, Vector3};

/// Which filter to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterChoice {
    Complementary(ComplementaryParams),
    Kalman(KalmanParams),
}

/// Scores of one trial, degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialScore {
    pub name: String,
    pub total_deg: f64,
    pub heading_deg: f64,
    pub inclination_deg: f64,
    pub scored: u64,
    /// Per input sample: (t, total error deg) where scored, for the plot.
    pub error_over_time: Vec<(f64, f64)>,
}

/// Runs the filter; returns one estimate per input sample (body-to-ENU).
pub fn estimate(trial: &Trial, filter: FilterChoice, six_d: bool) -> Vec<UnitQuaternion<f64>> {
    let mut f = match filter {
        FilterChoice::Complementary(p) => Fusion::Complementary(Complementary::new(p)),
        FilterChoice::Kalman(p) => Fusion::Kalman(Box::new(Kalman::new(p))),
    };
    let mut out = Vec::with_capacity(trial.samples.len());
    let mut last_t = trial.samples.first().map_or(0.0, |s| s.t_s);
    for (i, s) in trial.samples.iter().enumerate() {
        if i == 0 {
            f.initialise(&s.acc_m_s2, (!six_d).then_some(&s.mag_t));
        } else {
            let dt = (s.t_s - last_t).clamp(0.0, 0.1);
            f.update_imu(&s.gyr_rad_s, &s.acc_m_s2, dt, true);
            if !six_d {
                f.update_mag(&s.mag_t, dt, 0.0);
            }
            f.record(s.t_s);
        }
        last_t = s.t_s;
        out.push(f.orientation().unwrap_or_else(UnitQuaternion::identity));
    }
    out
}

/// Scores estimates against the trial's ground truth.
pub fn score(trial: &Trial, est: &[UnitQuaternion<f64>], six_d: bool) -> TrialScore {
    let scored: Vec<(usize, UnitQuaternion<f64>)> = trial
        .samples
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.truth.filter(|_| s.moving).map(|t| (i, t)))
        .collect();
    // 6D: the heading is unobservable; remove the circular mean of the heading error.
    let offset = if six_d {
        let (mut sx, mut sy) = (0.0, 0.0);
        for (i, t) in &scored {
            let e = est[*i] * t.inverse();
            let (w, z) = if e.w < 0.0 { (-e.w, -e.k) } else { (e.w, e.k) };
            let h = 2.0 * z.atan2(w);
            sx += h.cos();
            sy += h.sin();
        }
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -sy.atan2(sx))
    } else {
        UnitQuaternion::identity()
    };
    let mut rmse = Rmse::default();
    let mut series = Vec::with_capacity(scored.len());
    for (i, t) in &scored {
        let e = errors(&(offset * est[*i]), t);
        rmse.push(e);
        series.push((trial.samples[*i].t_s, e.total_rad.to_degrees()));
    }
    let (total, heading, incl) = rmse.degrees().unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    TrialScore {
        name: trial.name.clone(),
        total_deg: total,
        heading_deg: heading,
        inclination_deg: incl,
        scored: rmse.count(),
        error_over_time: series,
    }
}

/// An SVG plot of the total error over time (hand-written: no plotting dependency).
pub fn svg_plot(s: &TrialScore) -> String {
    let (w, h, m) = (900.0, 320.0, 50.0);
    let t0 = s.error_over_time.first().map_or(0.0, |p| p.0);
    let t1 = s.error_over_time.last().map_or(1.0, |p| p.0).max(t0 + 1e-9);
    let ymax = s
        .error_over_time
        .iter()
        .map(|p| p.1)
        .fold(1.0, f64::max)
        .ceil();
    let x = |t: f64| m + (t - t0) / (t1 - t0) * (w - 2.0 * m);
    let y = |e: f64| h - m - e / ymax * (h - 2.0 * m);
    let step = (s.error_over_time.len() / 3000).max(1);
    let pts: Vec<String> = s
        .error_over_time
        .iter()
        .step_by(step)
        .map(|p| format!("{:.1},{:.1}", x(p.0), y(p.1)))
        .collect();
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{m}\" y=\"20\">{} total orientation error (RMSE {:.2} deg; heading {:.2}, inclination {:.2})</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"5\" y=\"{}\">{ymax} deg</text><text x=\"5\" y=\"{}\">0</text>\n\
         <text x=\"{m}\" y=\"{}\">{t0:.0} s</text><text x=\"{}\" y=\"{}\">{t1:.0} s</text>\n\
         <polyline fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"1\" points=\"{}\"/>\n</svg>\n",
        s.name,
        s.total_deg,
        s.heading_deg,
        s.inclination_deg,
        h - m,
        w - m,
        h - m,
        h - m,
        m + 4.0,
        h - m,
        h - m + 18.0,
        w - m - 30.0,
        h - m + 18.0,
        pts.join(" ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trial::TrialSample;

    fn still_trial(yaw_deg: f64) -> Trial {
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, yaw_deg.to_radians());
        let samples = (0..2000)
            .map(|k| TrialSample {
                t_s: k as f64 * 0.01,
                gyr_rad_s: Vector3::zeros(),
                acc_m_s2: q.inverse() * Vector3::new(0.0, 0.0, 9.81),
                mag_t: q.inverse() * Vector3::new(0.0, 20e-6, -40e-6),
                truth: Some(q),
                moving: true,
            })
            .collect();
        Trial {
            name: "still".into(),
            rate_hz: 100.0,
            samples,
        }
    }

    #[test]
    fn perfect_data_scores_zero_and_6d_removes_heading() {
        let t = still_trial(35.0);
        let f = FilterChoice::Complementary(ComplementaryParams::default());
        let s = score(&t, &estimate(&t, f, false), false);
        assert!(s.total_deg < 1e-6, "{s:?}");
        // 6D: no magnetometer, heading starts at 0 (35 deg off), removed as an offset.
        let e6 = estimate(&t, f, true);
        assert!(score(&t, &e6, false).heading_deg > 30.0);
        assert!(score(&t, &e6, true).total_deg < 1e-6);
        assert!(svg_plot(&s).starts_with("<svg"));
    }
}
