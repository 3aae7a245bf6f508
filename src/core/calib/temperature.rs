//! Temperature-drift compensation, linear in (T - 25 degC): seed eq. (1) for the gyro,
//! eq. (3) for the accelerometer. The coefficients come from the parameter file (or, in
//! a later step, a fitted calibration file).

use nalgebra::Vector3;

/// Reference temperature of the ADIS16350 factory calibration, degC.
pub const REFERENCE_TEMP_C: f64 = 25.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempCoefficients {
    /// Gyro drift, rad/s per degC, body frame.
    pub gyr_rad_s_per_c: Vector3<f64>,
    /// Accelerometer drift, m/s^2 per degC, body frame.
    pub acc_m_s2_per_c: Vector3<f64>,
}

impl TempCoefficients {
    pub fn zero() -> Self {
        TempCoefficients {
            gyr_rad_s_per_c: Vector3::zeros(),
            acc_m_s2_per_c: Vector3::zeros(),
        }
    }

    /// Removes the drift from one gyro and one accelerometer reading.
    pub fn apply(
        &self,
        gyr: &Vector3<f64>,
        acc: &Vector3<f64>,
        temp_c: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let dt = temp_c - REFERENCE_TEMP_C;
        (
            gyr - self.gyr_rad_s_per_c * dt,
            acc - self.acc_m_s2_per_c * dt,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_linear_drift() {
        let c = TempCoefficients {
            gyr_rad_s_per_c: Vector3::new(0.001, -0.002, 0.0),
            acc_m_s2_per_c: Vector3::new(0.0, 0.0, 0.01),
        };
        let (g, a) = c.apply(
            &Vector3::new(0.01, -0.02, 0.0),
            &Vector3::new(0.0, 0.0, 9.91),
            35.0,
        );
        assert!(g.norm() < 1e-15);
        assert!((a.z - 9.81).abs() < 1e-12);
        let (g, _) = c.apply(&Vector3::new(0.5, 0.5, 0.5), &Vector3::zeros(), 25.0);
        assert_eq!(g, Vector3::new(0.5, 0.5, 0.5));
    }
}

/// Least-squares fit of seed eq. (1) and (3) from a still recording over a temperature
/// ramp: per axis `y = offset + c * (T - 25)`. Returns the coefficients (and the
/// offsets at 25 degC), or `None` when the temperature span is too small (< 2 degC) to
/// tell drift from noise.
pub fn fit(samples: &[(f64, Vector3<f64>, Vector3<f64>)]) -> Option<TempFit> {
    let n = samples.len() as f64;
    if samples.len() < 100 {
        return None;
    }
    let (tmin, tmax) = samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (t, _, _)| {
            (a.min(*t), b.max(*t))
        });
    if tmax - tmin < 2.0 {
        return None;
    }
    let mean_x = samples.iter().map(|s| s.0 - REFERENCE_TEMP_C).sum::<f64>() / n;
    let mean_g = samples.iter().map(|s| s.1).sum::<Vector3<f64>>() / n;
    let mean_a = samples.iter().map(|s| s.2).sum::<Vector3<f64>>() / n;
    let (mut sxx, mut sxg, mut sxa) = (0.0, Vector3::zeros(), Vector3::zeros());
    for (t, g, a) in samples {
        let dx = t - REFERENCE_TEMP_C - mean_x;
        sxx += dx * dx;
        sxg += (g - mean_g) * dx;
        sxa += (a - mean_a) * dx;
    }
    let cg = sxg / sxx;
    let ca = sxa / sxx;
    // Residual rms of the gyro fit, per axis.
    let mut res = Vector3::zeros();
    for (t, g, _) in samples {
        let pred = mean_g + cg * (t - REFERENCE_TEMP_C - mean_x);
        res += (g - pred).component_mul(&(g - pred));
    }
    Some(TempFit {
        coefficients: TempCoefficients {
            gyr_rad_s_per_c: cg,
            acc_m_s2_per_c: ca,
        },
        gyr_offset_25c_rad_s: mean_g - cg * mean_x,
        acc_at_25c_m_s2: mean_a - ca * mean_x,
        gyr_residual_rms_rad_s: (res / n).map(f64::sqrt),
        span_c: (tmin, tmax),
    })
}

/// Result of [`fit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempFit {
    pub coefficients: TempCoefficients,
    /// Gyro offset at 25 degC, rad/s.
    pub gyr_offset_25c_rad_s: Vector3<f64>,
    /// Accelerometer reading at 25 degC (gravity + bias), m/s^2.
    pub acc_at_25c_m_s2: Vector3<f64>,
    pub gyr_residual_rms_rad_s: Vector3<f64>,
    /// Temperature range covered, degC.
    pub span_c: (f64, f64),
}

#[cfg(test)]
mod fit_tests {
    use super::*;
    use crate::core::rng::Rng;

    #[test]
    fn recovers_coefficients_from_a_noisy_ramp() {
        let mut r = Rng::new(8);
        let cg = Vector3::new(0.002, -0.001, 0.0015);
        let ca = Vector3::new(0.05, -0.03, 0.02);
        let samples: Vec<_> = (0..20_000)
            .map(|k| {
                let t = 15.0 + 30.0 * k as f64 / 20_000.0;
                let n = |s: f64, r: &mut Rng| Vector3::new(r.normal(), r.normal(), r.normal()) * s;
                let g = Vector3::new(0.01, 0.0, -0.02) + cg * (t - 25.0) + n(0.01, &mut r);
                let a = Vector3::new(0.0, 0.0, 9.81) + ca * (t - 25.0) + n(0.3, &mut r);
                (t, g, a)
            })
            .collect();
        let f = fit(&samples).unwrap();
        assert!(
            (f.coefficients.gyr_rad_s_per_c - cg).norm() < 2e-5,
            "{:?}",
            f.coefficients
        );
        assert!((f.coefficients.acc_m_s2_per_c - ca).norm() < 1e-3);
        assert!((f.gyr_offset_25c_rad_s - Vector3::new(0.01, 0.0, -0.02)).norm() < 3e-4);
        assert!(
            fit(&samples[..500]).is_none(),
            "0.75 degC span must be refused"
        );
    }
}
