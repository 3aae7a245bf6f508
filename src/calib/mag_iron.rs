//! Hard- and soft-iron correction of the magnetometer: `b = S (m - h)`.

use nalgebra::{Matrix3, Vector3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagCalibration {
    /// Hard-iron offset, T, body frame.
    pub hard_iron_t: Vector3<f64>,
    /// Soft-iron correction matrix (identity = none).
    pub soft_iron: Matrix3<f64>,
}

impl Default for MagCalibration {
    fn default() -> Self {
        MagCalibration {
            hard_iron_t: Vector3::zeros(),
            soft_iron: Matrix3::identity(),
        }
    }
}

impl MagCalibration {
    pub fn apply(&self, m: &Vector3<f64>) -> Vector3<f64> {
        self.soft_iron * (m - self.hard_iron_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverts_iron_model() {
        let soft = Matrix3::new(1.1, 0.02, 0.0, 0.02, 0.95, 0.01, 0.0, 0.01, 1.03);
        let hard = Vector3::new(3e-6, -2e-6, 5e-6);
        let truth = Vector3::new(10e-6, 20e-6, -40e-6);
        let measured = soft * truth + hard;
        let cal = MagCalibration {
            hard_iron_t: hard,
            soft_iron: soft.try_inverse().unwrap(),
        };
        assert!((cal.apply(&measured) - truth).norm() < 1e-15);
    }
}
