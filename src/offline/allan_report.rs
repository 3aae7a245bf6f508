//! `trifuse allan`: the Allan deviation of each gyro and accelerometer axis of a still
//! recording, the read-offs in the units engineers quote (deg/sqrt(h), deg/h; m/s/sqrt(h),
//! mg), the averaging time for the gyro offset, and the log-log plots.

use crate::core::calib::allan::{allan_deviation, svg_loglog, AllanCurve};
use nalgebra::Vector3;

/// Cluster sizes per decade of tau.
const PER_DECADE: usize = 10;
/// Standard gravity, m/s^2 (for mg).
const G_M_S2: f64 = 9.80665;
/// A minimum below this is motion, not the bias: no averaging time to give, s.
const MIN_BEST_TAU_S: f64 = 1.0;

pub struct AllanReport {
    pub rate_hz: f64,
    pub samples: usize,
    /// Per axis x, y, z; rad/s.
    pub gyro: [AllanCurve; 3],
    /// Per axis x, y, z; m/s^2.
    pub accel: [AllanCurve; 3],
}

/// What the gyro curves say about the offset's averaging time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Averaging {
    /// Average for about this long, s (the recording allows up to `limit_s`).
    Seconds { best_s: f64, limit_s: f64 },
    /// The minimum lies below a second: the recording is not at rest.
    Moving { best_s: f64 },
    /// No curve has a minimum (too short).
    Unknown,
}

impl AllanReport {
    pub fn compute(rate_hz: f64, gyr_rad_s: &[Vector3<f64>], acc_m_s2: &[Vector3<f64>]) -> Self {
        let tau0 = 1.0 / rate_hz;
        let axis = |v: &[Vector3<f64>], i: usize| -> AllanCurve {
            let x: Vec<f64> = v.iter().map(|s| s[i]).collect();
            allan_deviation(&x, tau0, PER_DECADE)
        };
        AllanReport {
            rate_hz,
            samples: gyr_rad_s.len(),
            gyro: [0, 1, 2].map(|i| axis(gyr_rad_s, i)),
            accel: [0, 1, 2].map(|i| axis(acc_m_s2, i)),
        }
    }

    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / self.rate_hz
    }

    /// The markdown table of the read-offs.
    pub fn table(&self) -> String {
        let mut s = String::from(
            "| axis | random walk | bias instability | best averaging time |\n|---|---|---|---|\n",
        );
        for (i, c) in self.gyro.iter().enumerate() {
            if let Some(f) = c.figures() {
                // rad/s*sqrt(s) -> deg/sqrt(h); rad/s -> deg/h.
                s += &format!(
                    "| gyro {} | {:.4} deg/sqrt(h) | {:.2} deg/h | {:.1} s |\n",
                    ["x", "y", "z"][i],
                    f.random_walk.to_degrees() * 60.0,
                    f.bias_instability.to_degrees() * 3600.0,
                    f.best_tau_s
                );
            }
        }
        for (i, c) in self.accel.iter().enumerate() {
            if let Some(f) = c.figures() {
                // m/s^2*sqrt(s) -> m/s/sqrt(h); m/s^2 -> mg.
                s += &format!(
                    "| accel {} | {:.4} m/s/sqrt(h) | {:.3} mg | {:.1} s |\n",
                    ["x", "y", "z"][i],
                    f.random_walk * 60.0,
                    f.bias_instability / (G_M_S2 * 1e-3),
                    f.best_tau_s
                );
            }
        }
        s.pop();
        s
    }

    /// The gyro offset's averaging time: the longest of the axes' best.
    pub fn averaging(&self) -> Averaging {
        match self
            .gyro
            .iter()
            .filter_map(|c| c.figures())
            .map(|f| f.best_tau_s)
            .reduce(f64::max)
        {
            None => Averaging::Unknown,
            Some(best_s) if best_s < MIN_BEST_TAU_S => Averaging::Moving { best_s },
            // The curve ends at half the recording.
            Some(best_s) => Averaging::Seconds {
                best_s,
                limit_s: self.duration_s() / 2.0,
            },
        }
    }

    /// The two log-log plots: (gyro in deg/s, accelerometer in m/s^2), SVG text.
    pub fn svgs(&self, what: &str) -> (String, String) {
        let deg: Vec<AllanCurve> = self
            .gyro
            .iter()
            .map(|c| AllanCurve {
                points: c.points.iter().map(|(t, d)| (*t, d.to_degrees())).collect(),
            })
            .collect();
        let gyro = svg_loglog(
            &format!("Allan deviation, gyro ({what})"),
            "deg/s",
            &[("x", &deg[0]), ("y", &deg[1]), ("z", &deg[2])],
        );
        let a = &self.accel;
        let accel = svg_loglog(
            &format!("Allan deviation, accelerometer ({what})"),
            "m/s^2",
            &[("x", &a[0]), ("y", &a[1]), ("z", &a[2])],
        );
        (gyro, accel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Rng;

    /// White rate noise: the deviation falls as tau^-1/2 all the way, so the best
    /// averaging time is at the curve's end (half the recording) and the random walk is
    /// the noise density.
    #[test]
    fn white_noise_reads_off_its_density() {
        let rate_hz = 100.0;
        let sigma = 0.01; // rad/s per sample
        let mut rng = Rng::new(5);
        let n = 60_000;
        let g: Vec<Vector3<f64>> = (0..n)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sigma)
            .collect();
        let r = AllanReport::compute(rate_hz, &g, &g);
        let f = r.gyro[0].figures().unwrap();
        let expected = sigma / rate_hz.sqrt(); // rad/s*sqrt(s)
        assert!((f.random_walk / expected - 1.0).abs() < 0.1, "{f:?}");
        match r.averaging() {
            Averaging::Seconds { best_s, limit_s } => {
                assert!(best_s > 0.3 * limit_s, "{best_s} {limit_s}")
            }
            other => panic!("{other:?}"),
        }
        assert!(r.table().lines().count() == 2 + 6, "{}", r.table());
        let (gs, _) = r.svgs("test");
        assert!(gs.starts_with("<svg") || gs.contains("<svg"), "{gs}");
    }
}
