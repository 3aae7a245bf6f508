//! Overlapping Allan deviation (pure), the seed's tool for choosing the gyro-offset
//! averaging time (section 2: its minimum lay at 300 s).
//!
//! For a rate signal `w` sampled every `tau0`, with the integrated angle
//! `theta_k = tau0 * sum_{j<k} w_j` and a cluster of `m` samples (`tau = m tau0`):
//! `AVAR(tau) = sum_{k=0}^{N-2m} (theta_{k+2m} - 2 theta_{k+m} + theta_k)^2
//!              / (2 tau^2 (N - 2m + 1))`
//! (IEEE Std 952-1997, annex C; the overlapping estimator uses every start k). Cluster
//! sizes are spaced logarithmically, `per_decade` to a decade, up to N/2 (beyond that
//! fewer than two clusters fit).
//! Read-offs (IEEE 952 / Freescale AN5087): the angle (velocity) random walk is the
//! `tau^-1/2` line at tau = 1 s; the bias instability is the minimum of the deviation
//! divided by sqrt(2 ln 2 / pi) = 0.664; the best averaging time is where that minimum is.

/// One Allan deviation curve.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanCurve {
    /// (tau s, deviation in the signal's unit).
    pub points: Vec<(f64, f64)>,
}

/// The read-offs of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanFigures {
    /// Random walk coefficient N: deviation of the -1/2 slope at tau = 1 s, unit*sqrt(s).
    pub random_walk: f64,
    /// Bias instability B = min deviation / 0.664, signal unit.
    pub bias_instability: f64,
    /// tau of the minimum deviation, s: the averaging time that gives the best offset.
    pub best_tau_s: f64,
    pub min_deviation: f64,
}

/// sqrt(2 ln 2 / pi): the flicker floor of the Allan deviation relative to B.
pub const FLICKER_FLOOR: f64 = 0.664;

/// Overlapping Allan deviation of `rate` sampled every `tau0_s`.
pub fn allan_deviation(rate: &[f64], tau0_s: f64, per_decade: usize) -> AllanCurve {
    let n = rate.len();
    let mut theta = Vec::with_capacity(n + 1);
    theta.push(0.0);
    let mut acc = 0.0;
    for w in rate {
        acc += w * tau0_s;
        theta.push(acc);
    }
    let n_theta = theta.len();
    let mut ms: Vec<usize> = Vec::new();
    let mut k = 0.0;
    loop {
        let m = 10f64.powf(k / per_decade.max(1) as f64).round() as usize;
        if 2 * m >= n_theta {
            break;
        }
        if ms.last() != Some(&m) {
            ms.push(m);
        }
        k += 1.0;
    }
    let points = ms
        .into_iter()
        .map(|m| {
            let tau = m as f64 * tau0_s;
            let terms = n_theta - 2 * m;
            let sum: f64 = (0..terms)
                .map(|i| {
                    let d = theta[i + 2 * m] - 2.0 * theta[i + m] + theta[i];
                    d * d
                })
                .sum();
            (tau, (sum / (2.0 * tau * tau * terms as f64)).sqrt())
        })
        .collect();
    AllanCurve { points }
}

impl AllanCurve {
    /// Read-offs; `None` with fewer than three points.
    pub fn figures(&self) -> Option<AllanFigures> {
        let p = &self.points;
        if p.len() < 3 {
            return None;
        }
        let (best_tau_s, min_deviation) = p.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1))?;
        // The -1/2 line through the point whose local slope is closest to -1/2, among
        // the points before the minimum (white noise dominates at short tau).
        let slope = |i: usize| (p[i + 1].1.ln() - p[i].1.ln()) / (p[i + 1].0.ln() - p[i].0.ln());
        let last = p.iter().position(|q| q.0 == best_tau_s).unwrap_or(0).max(1);
        let i = (0..last.min(p.len() - 1))
            .min_by(|&a, &b| (slope(a) + 0.5).abs().total_cmp(&(slope(b) + 0.5).abs()))
            .unwrap_or(0);
        Some(AllanFigures {
            random_walk: p[i].1 * p[i].0.sqrt(),
            bias_instability: min_deviation / FLICKER_FLOOR,
            best_tau_s,
            min_deviation,
        })
    }
}

/// A log-log SVG of several curves (hand-written: no plotting dependency).
pub fn svg_loglog(title: &str, unit: &str, curves: &[(&str, &AllanCurve)]) -> String {
    let (w, h, m) = (720.0, 480.0, 60.0);
    let all = curves.iter().flat_map(|(_, c)| c.points.iter());
    let (mut tx0, mut tx1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (t, d) in all {
        if *d > 0.0 {
            tx0 = tx0.min(t.log10());
            tx1 = tx1.max(t.log10());
            y0 = y0.min(d.log10());
            y1 = y1.max(d.log10());
        }
    }
    let (tx0, tx1) = (tx0.floor(), tx1.ceil().max(tx0.floor() + 1.0));
    let (y0, y1) = (y0.floor(), y1.ceil().max(y0.floor() + 1.0));
    let x = |t: f64| m + (t.log10() - tx0) / (tx1 - tx0) * (w - 2.0 * m);
    let y = |d: f64| h - m - (d.log10() - y0) / (y1 - y0) * (h - 2.0 * m);
    let colours = [
        "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
    ];
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{m}\" y=\"24\">{title}</text>\n"
    );
    // Decade grid and labels.
    for e in tx0 as i32..=tx1 as i32 {
        let px = x(10f64.powi(e));
        s += &format!(
            "<line x1=\"{px:.1}\" y1=\"{m}\" x2=\"{px:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{:.1}\" y=\"{:.1}\">1e{e} s</text>\n",
            h - m,
            px - 14.0,
            h - m + 18.0
        );
    }
    for e in y0 as i32..=y1 as i32 {
        let py = y(10f64.powi(e));
        s += &format!(
            "<line x1=\"{m}\" y1=\"{py:.1}\" x2=\"{:.1}\" y2=\"{py:.1}\" stroke=\"#ddd\"/><text x=\"4\" y=\"{:.1}\">1e{e}</text>\n",
            w - m,
            py + 4.0
        );
    }
    s += &format!(
        "<text x=\"4\" y=\"{:.1}\">{unit}</text>\n<text x=\"{:.1}\" y=\"{:.1}\">tau</text>\n",
        m - 10.0,
        w / 2.0,
        h - 12.0
    );
    for (k, (name, c)) in curves.iter().enumerate() {
        let col = colours[k % colours.len()];
        let pts: Vec<String> = c
            .points
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|p| format!("{:.1},{:.1}", x(p.0), y(p.1)))
            .collect();
        s += &format!(
            "<polyline fill=\"none\" stroke=\"{col}\" stroke-width=\"1.5\" points=\"{}\"/>\n<text x=\"{:.1}\" y=\"{:.1}\" fill=\"{col}\">{name}</text>\n",
            pts.join(" "),
            w - m - 60.0,
            m + 16.0 * (k as f64 + 1.0)
        );
    }
    s + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::rng::Rng;

    /// White rate noise of density q: AVAR = q^2 / tau, so the deviation falls with
    /// slope -1/2 and the random walk read-off is q (IEEE 952).
    #[test]
    fn white_noise_has_slope_minus_half_and_gives_its_density() {
        let (tau0, q) = (0.01f64, 0.02);
        let sigma = q / tau0.sqrt();
        let mut rng = Rng::new(3);
        let w: Vec<f64> = (0..200_000).map(|_| rng.normal() * sigma).collect();
        let c = allan_deviation(&w, tau0, 10);
        let record_s = w.len() as f64 * tau0;
        for p in c.points.iter().filter(|p| p.0 <= 50.0) {
            let expect = q / p.0.sqrt();
            // Three times the estimate's relative error, 1/sqrt(2 (T/tau - 1)) (IEEE 952
            // for non-overlapping clusters; the overlapping estimate is better).
            let tol = 3.0 / (2.0 * (record_s / p.0 - 1.0)).sqrt();
            assert!(
                (p.1 / expect - 1.0).abs() < tol,
                "tau {} dev {} vs {expect}",
                p.0,
                p.1
            );
        }
        let (a, b) = (c.points[2], c.points[c.points.len() / 2]);
        let slope = (b.1.ln() - a.1.ln()) / (b.0.ln() - a.0.ln());
        assert!((slope + 0.5).abs() < 0.03, "slope {slope}");
        let f = c.figures().unwrap();
        assert!(
            (f.random_walk / q - 1.0).abs() < 0.05,
            "N {} vs {q}",
            f.random_walk
        );
    }

    /// White noise plus a random walk of the rate (a drifting bias): the deviation has
    /// a minimum, where the two cross; the offset should be averaged for that long.
    #[test]
    fn a_drifting_bias_gives_a_minimum() {
        let (tau0, q, k) = (0.01f64, 0.02, 2e-3);
        let mut rng = Rng::new(8);
        let mut b = 0.0;
        let w: Vec<f64> = (0..300_000)
            .map(|_| {
                b += rng.normal() * k * tau0.sqrt();
                b + rng.normal() * q / tau0.sqrt()
            })
            .collect();
        let f = allan_deviation(&w, tau0, 10).figures().unwrap();
        // AVAR = q^2/tau + k^2 tau/3: minimum at tau = sqrt(3) q / k = 17 s.
        let expect = 3f64.sqrt() * q / k;
        assert!(
            f.best_tau_s > expect / 3.0 && f.best_tau_s < expect * 3.0,
            "best tau {}",
            f.best_tau_s
        );
        let svg = svg_loglog(
            "t",
            "rad/s",
            &[("x", &allan_deviation(&w[..10_000], tau0, 5))],
        );
        assert!(svg.starts_with("<svg") && svg.contains("polyline"));
    }
}
