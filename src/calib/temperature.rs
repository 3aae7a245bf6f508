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
