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

/// Why a soft-iron matrix is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SoftIronError {
    #[error("has {0} values, expected 9 (row-major 3x3)")]
    Length(usize),
    #[error("not finite or singular (|det| < 1e-6): it would flatten the field")]
    Singular,
}

/// Checks a soft-iron matrix (row-major 3x3): finite and invertible. The one check for
/// the `mag_soft_iron` parameter and the calibration file's key; the reason when not.
pub fn check_soft_iron(m: &[f64]) -> Result<nalgebra::Matrix3<f64>, SoftIronError> {
    if m.len() != 9 {
        return Err(SoftIronError::Length(m.len()));
    }
    let s = nalgebra::Matrix3::from_row_slice(m);
    // |det| below 1e-6: a matrix that maps the field onto a plane or a line (all zeros is
    // the extreme): every sample would lose its heading.
    if !s.iter().all(|x| x.is_finite()) || s.determinant().abs() < 1e-6 {
        return Err(SoftIronError::Singular);
    }
    Ok(s)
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
