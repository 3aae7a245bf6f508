//! `trifuse eval`: run a filter over trial files (BROAD format) and score it with the
//! BROAD metric (`metrics`), as ../shared/data/broad/README.md defines it: RMSE over
//! samples with `moving = 1` and ground truth; in 6D mode one constant heading offset per
//! trial (the circular mean of the signed heading error) is removed first.

use crate::core::fusion::driver::DriverStats;
use crate::core::fusion::{FilterDriver, Fusion, Sample};
use crate::core::metrics::{errors, Rmse};
use crate::offline::trial::Trial;
use nalgebra::{UnitQuaternion, Vector3};

/// Scores of one trial, degrees; `None` where the trial has no scored sample (no ground
/// truth while moving).
#[derive(Debug, Clone, PartialEq)]
pub struct TrialScore {
    pub name: String,
    pub total_deg: Option<f64>,
    pub heading_deg: Option<f64>,
    pub inclination_deg: Option<f64>,
    pub scored: u64,
    /// Per input sample: (t, total error deg) where scored, for the plot.
    pub error_over_time: Vec<(f64, f64)>,
}

/// A filter's run over a trial.
#[derive(Debug, Clone)]
pub struct Estimate {
    /// One estimate per input sample (body-to-ENU); a skipped sample holds the last one.
    pub orientation: Vec<UnitQuaternion<f64>>,
    /// The driver's counters (skipped samples, restarts, withheld field samples).
    pub stats: DriverStats,
    /// The magnetometer was taken as dead at the end (9D ran as 6D).
    pub mag_dead: bool,
}

/// Runs the filter through the one driver (`fusion::driver`: bad samples, gaps, time
/// steps from the stamps); the first good sample starts it.
pub fn run(trial: &Trial, fusion: Fusion, six_d: bool) -> Estimate {
    let mut d = FilterDriver::new(fusion);
    let mut out = Vec::with_capacity(trial.samples.len());
    let mut last = UnitQuaternion::identity();
    for s in &trial.samples {
        let q = d.step(&Sample {
            t_s: s.t_s,
            dt_s: None,
            gyr_rad_s: &s.gyr_rad_s,
            acc_m_s2: &s.acc_m_s2,
            trust_acc: true,
            mag: (!six_d).then_some((&s.mag_t, 0.0)),
            gyr_clipped: None,
        });
        if let Some(q) = q {
            last = q;
        }
        out.push(last);
    }
    Estimate {
        orientation: out,
        stats: d.stats,
        mag_dead: d.mag_dead(),
    }
}

/// The offline smoother's run (`fusion::smoother`: forward and backward Kalman
/// filters, combined) over the trial: it uses the future too.
pub fn run_offline(trial: &Trial, p: crate::core::fusion::KalmanParams, six_d: bool) -> Estimate {
    use crate::core::fusion::smoother::{SmoothInput, Smoother};
    let mut sm = Smoother::new(p);
    let mut smoothed = Vec::with_capacity(trial.samples.len());
    for s in &trial.samples {
        smoothed.extend(sm.push(SmoothInput {
            t_s: s.t_s,
            gyr_rad_s: s.gyr_rad_s,
            acc_m_s2: s.acc_m_s2,
            mag_t: (!six_d).then_some((s.mag_t, 0.0)),
        }));
    }
    let (stats, mag_dead) = (sm.stats(), sm.mag_dead());
    smoothed.extend(sm.finish());
    let mut last = UnitQuaternion::identity();
    let orientation = smoothed
        .into_iter()
        .map(|o| {
            if let Some(o) = o {
                last = o.orientation;
            }
            last
        })
        .collect();
    Estimate {
        orientation,
        stats,
        mag_dead,
    }
}

/// [`run`]'s estimates alone.
pub fn estimate(trial: &Trial, fusion: Fusion, six_d: bool) -> Vec<UnitQuaternion<f64>> {
    run(trial, fusion, six_d).orientation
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
    let d = rmse.degrees().filter(|d| d.0.is_finite());
    TrialScore {
        name: trial.name.clone(),
        total_deg: d.map(|d| d.0),
        heading_deg: d.map(|d| d.1),
        inclination_deg: d.map(|d| d.2),
        scored: rmse.count(),
        error_over_time: series,
    }
}

/// What a trial's data says about itself, beyond its scores: the driver's counters and
/// the consistency of its header.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialReport {
    pub score: TrialScore,
    pub stats: DriverStats,
    pub mag_dead: bool,
    /// The rate the `t_s` column shows (median step), Hz.
    pub stamp_rate_hz: Option<f64>,
    /// The header's rate, Hz.
    pub header_rate_hz: f64,
}

impl TrialReport {
    /// Runs and scores `trial`.
    pub fn new(trial: &Trial, fusion: Fusion, six_d: bool) -> Self {
        Self::from_estimate(trial, &run(trial, fusion, six_d), six_d)
    }

    /// Scores an estimate of `trial` ([`run`]).
    pub fn from_estimate(trial: &Trial, e: &Estimate, six_d: bool) -> Self {
        TrialReport {
            score: score(trial, &e.orientation, six_d),
            stats: e.stats,
            mag_dead: e.mag_dead,
            stamp_rate_hz: stamp_rate_hz(trial),
            header_rate_hz: trial.rate_hz,
        }
    }

    /// Warnings a user must see (each names the trial and what is wrong).
    pub fn warnings(&self) -> Vec<String> {
        let n = &self.score.name;
        let mut w = Vec::new();
        if self.score.scored == 0 {
            w.push(format!(
                "{n}: no sample to score (no ground truth while moving): no score"
            ));
        }
        if let Some(r) = self.stamp_rate_hz {
            if (r - self.header_rate_hz).abs() > 0.02 * self.header_rate_hz {
                w.push(format!(
                    "{n}: the header says {:.3} Hz but the t_s column steps at {r:.3} Hz (the stamps are used)",
                    self.header_rate_hz
                ));
            }
        }
        if self.stats.bad_imu > 0 {
            w.push(format!(
                "{n}: {} inertial samples skipped (not finite or beyond the sensor limits)",
                self.stats.bad_imu
            ));
        }
        if self.stats.bad_mag > 0 {
            w.push(format!(
                "{n}: {} field samples dropped (not finite, zero or beyond 1 mT)",
                self.stats.bad_mag
            ));
        }
        if self.mag_dead || self.stats.mag_dead_samples > 0 {
            w.push(format!(
                "{n}: the magnetometer looks dead (stuck, zero or far from any Earth field); {} field samples withheld, 9D ran as 6D",
                self.stats.mag_dead_samples
            ));
        }
        w
    }

    /// True when the trial could not be scored.
    pub fn unscored(&self) -> bool {
        self.score.total_deg.is_none()
    }
}

/// The rate the stamps show: 1 / the median step, Hz.
fn stamp_rate_hz(trial: &Trial) -> Option<f64> {
    let mut d: Vec<f64> = trial
        .samples
        .windows(2)
        .map(|w| w[1].t_s - w[0].t_s)
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    Some(1.0 / *m)
}

/// A JSON number, or `null` where there is none (JSON has no NaN).
fn json_num(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite())
        .map_or("null".into(), |v| format!("{v:.4}"))
}

/// The mean total RMSE over the trials that have one.
pub fn mean_total_deg(reports: &[TrialReport]) -> Option<f64> {
    let v: Vec<f64> = reports.iter().filter_map(|r| r.score.total_deg).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// `trifuse eval --json`: one object, valid JSON in every case (null where there is no
/// number).
pub fn report_json(filter: &str, six_d: bool, reports: &[TrialReport]) -> String {
    let trials: Vec<String> = reports
        .iter()
        .map(|r| {
            let s = &r.score;
            format!(
                "{{\"name\":{:?},\"total_deg\":{},\"heading_deg\":{},\"inclination_deg\":{},\"scored\":{},\"skipped_imu\":{},\"skipped_mag\":{},\"gaps_bridged\":{},\"gap_restarts\":{},\"mag_dead\":{},\"warnings\":[{}]}}",
                s.name,
                json_num(s.total_deg),
                json_num(s.heading_deg),
                json_num(s.inclination_deg),
                s.scored,
                r.stats.bad_imu,
                r.stats.bad_mag,
                r.stats.gaps_bridged,
                r.stats.gap_restarts,
                r.mag_dead,
                r.warnings()
                    .iter()
                    .map(|w| format!("{w:?}"))
                    .collect::<Vec<_>>()
                    .join(",")
            )
        })
        .collect();
    format!(
        "{{\"filter\":{filter:?},\"six_d\":{six_d},\"trials\":[{}],\"mean_total_deg\":{}}}",
        trials.join(","),
        json_num(mean_total_deg(reports))
    )
}

/// `trifuse eval`'s table (markdown).
pub fn report_table(reports: &[TrialReport]) -> String {
    let num = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    let mut t = String::from(
        "| trial | total (deg) | heading (deg) | inclination (deg) | samples |\n|---|---|---|---|---|\n",
    );
    for r in reports {
        let s = &r.score;
        t += &format!(
            "| {} | {} | {} | {} | {} |\n",
            s.name,
            num(s.total_deg),
            num(s.heading_deg),
            num(s.inclination_deg),
            s.scored
        );
    }
    t += &format!("| **mean** | **{}** | | | |", num(mean_total_deg(reports)));
    t
}

/// An SVG plot of the total error over time (hand-written: no plotting dependency).
pub fn svg_plot(s: &TrialScore) -> String {
    let num = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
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
         <text x=\"{m}\" y=\"20\">{} total orientation error (RMSE {} deg; heading {}, inclination {})</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"5\" y=\"{}\">{ymax} deg</text><text x=\"5\" y=\"{}\">0</text>\n\
         <text x=\"{m}\" y=\"{}\">{t0:.0} s</text><text x=\"{}\" y=\"{}\">{t1:.0} s</text>\n\
         <polyline fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"1\" points=\"{}\"/>\n</svg>\n",
        s.name,
        num(s.total_deg),
        num(s.heading_deg),
        num(s.inclination_deg),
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
    use crate::core::fusion::{Complementary, ComplementaryParams};
    use crate::offline::trial::TrialSample;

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
        let f = || Fusion::Complementary(Complementary::new(ComplementaryParams::default()));
        let s = score(&t, &estimate(&t, f(), false), false);
        assert!(s.total_deg.unwrap() < 1e-6, "{s:?}");
        // 6D: no magnetometer, heading starts at 0 (35 deg off), removed as an offset.
        let e6 = estimate(&t, f(), true);
        assert!(score(&t, &e6, false).heading_deg.unwrap() > 30.0);
        assert!(score(&t, &e6, true).total_deg.unwrap() < 1e-6);
        assert!(svg_plot(&s).starts_with("<svg"));
    }
}
