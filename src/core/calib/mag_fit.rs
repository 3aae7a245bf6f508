//! Hard- and soft-iron calibration of the magnetometer by an ellipsoid fit (pure).
//!
//! A magnetometer turned through every orientation in a constant field measures points
//! on an ellipsoid `(m - h)^T A (m - h) = 1` (hard iron `h`, soft iron and scale in the
//! symmetric positive definite `A`). We fit the general quadric
//! `a x^2 + b y^2 + c z^2 + 2d xy + 2e xz + 2f yz + 2g x + 2h y + 2i z = 1` by linear
//! least squares (an algebraic fit, as in Li and Griffiths, "Least squares ellipsoid
//! specific fitting", GMP 2004, without their ellipsoid constraint: we check the result
//! is an ellipsoid instead), take `h = -Q^-1 [g h i]`, and correct with the symmetric
//! square root: `S = R sqrt(A)`, so `S (m - h)` lies on a sphere of radius `R`, the
//! ellipsoid's geometric-mean radius (the field keeps its size, in tesla).
//! The fit works in microtesla for conditioning. An ellipsoid fixes `S` only up to a
//! rotation; the symmetric choice adds none.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagFit {
    /// Hard-iron offset, T, body frame.
    pub hard_iron_t: Vector3<f64>,
    /// Soft-iron correction, applied as `S (m - h)`.
    pub soft_iron: Matrix3<f64>,
    /// Radius of the corrected sphere, T.
    pub radius_t: f64,
    /// RMS of `|S (m - h)| / R - 1` over the samples (0.01 = 1 %).
    pub residual_rms: f64,
    /// Coverage: the smallest standard deviation of the samples about their centroid,
    /// over their mean distance from the origin (a full sphere: 1/sqrt(3) = 0.58; a
    /// board standing still: about 0).
    pub coverage: f64,
    pub samples: usize,
}

/// Fewest samples for a fit.
pub const MIN_SAMPLES: usize = 50;

/// Why no ellipsoid fits the samples.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{0} magnetometer samples; need at least {MIN_SAMPLES}")]
    TooFew(usize),
    #[error("the samples cover too few orientations (coverage {0:.3}, need 0.15; a full turn-around gives 0.58): turn the board through all of them")]
    Coverage(f64),
    #[error("the fitted surface is not an ellipsoid (too few orientations, or a disturbed field)")]
    NotAnEllipsoid,
    #[error("the fit is singular: the samples do not span an ellipsoid")]
    Singular,
    #[error("the fitted quadric is degenerate (no centre)")]
    NoCentre,
}

pub fn fit_ellipsoid(samples_t: &[Vector3<f64>]) -> Result<MagFit, FitError> {
    if samples_t.len() < MIN_SAMPLES {
        return Err(FitError::TooFew(samples_t.len()));
    }
    let pts: Vec<Vector3<f64>> = samples_t.iter().map(|m| m * 1e6).collect();
    // Coverage: the narrowest spread of the samples against the field's size.
    let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let scatter = pts.iter().fold(Matrix3::zeros(), |s, p| {
        let d = p - mean;
        s + d * d.transpose()
    }) / pts.len() as f64;
    let size = pts.iter().map(|p| p.norm()).sum::<f64>() / pts.len() as f64;
    let coverage = scatter.symmetric_eigenvalues().min().max(0.0).sqrt() / size.max(1e-9);
    if coverage < 0.15 {
        return Err(FitError::Coverage(coverage));
    }
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    let mut atb = SVector::<f64, 9>::zeros();
    for p in &pts {
        let (x, y, z) = (p.x, p.y, p.z);
        let row = SVector::<f64, 9>::from_column_slice(&[
            x * x,
            y * y,
            z * z,
            2.0 * x * y,
            2.0 * x * z,
            2.0 * y * z,
            2.0 * x,
            2.0 * y,
            2.0 * z,
        ]);
        ata += row * row.transpose();
        atb += row;
    }
    let v = ata.lu().solve(&atb).ok_or(FitError::Singular)?;
    let q = Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]);
    let g = Vector3::new(v[6], v[7], v[8]);
    let qi = q.try_inverse().ok_or(FitError::NoCentre)?;
    let h = -qi * g;
    let k = 1.0 + h.dot(&(q * h));
    let a = q / k;
    let eig = a.symmetric_eigen();
    if eig.eigenvalues.iter().any(|l| *l <= 0.0) || k <= 0.0 {
        return Err(FitError::NotAnEllipsoid);
    }
    let sqrt_a = eig.eigenvectors
        * Matrix3::from_diagonal(&eig.eigenvalues.map(f64::sqrt))
        * eig.eigenvectors.transpose();
    // Geometric-mean radius: the ellipsoid's semi-axes are 1/sqrt(eigenvalues).
    let r = eig
        .eigenvalues
        .iter()
        .map(|l| l.sqrt())
        .product::<f64>()
        .powf(-1.0 / 3.0);
    let s = sqrt_a * r;
    let residual_rms = (pts
        .iter()
        .map(|p| ((s * (p - h)).norm() / r - 1.0).powi(2))
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    Ok(MagFit {
        hard_iron_t: h * 1e-6,
        soft_iron: s,
        radius_t: r * 1e-6,
        residual_rms,
        coverage,
        samples: pts.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::rng::Rng;
    use nalgebra::UnitQuaternion;

    /// A field of 50 uT seen through known iron from random orientations, with 0.1 uT
    /// noise: the fit returns the hard iron and inverts the soft iron (up to the scale
    /// that keeps the mean field size).
    #[test]
    fn recovers_simulated_iron() {
        let soft = Matrix3::new(1.08, 0.04, -0.01, 0.04, 0.93, 0.03, -0.01, 0.03, 1.02);
        let hard = Vector3::new(8e-6, -5e-6, 12e-6);
        let field = Vector3::new(0.0, 20e-6, -45.8e-6);
        let mut rng = Rng::new(4);
        let samples: Vec<_> = (0..2000)
            .map(|_| {
                let q = UnitQuaternion::from_euler_angles(
                    (rng.uniform() - 0.5) * 6.3,
                    (rng.uniform() - 0.5) * 3.1,
                    (rng.uniform() - 0.5) * 6.3,
                );
                let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.1e-6;
                soft * (q.inverse() * field) + hard + noise
            })
            .collect();
        let f = fit_ellipsoid(&samples).unwrap();
        assert!(
            (f.hard_iron_t - hard).norm() < 0.1e-6,
            "hard {}",
            f.hard_iron_t
        );
        let c = soft.determinant().cbrt();
        let err = (f.soft_iron * soft / c - Matrix3::identity()).norm();
        assert!(err < 0.01, "soft iron error {err}");
        assert!(f.residual_rms < 0.005, "residual {}", f.residual_rms);
        assert!((f.radius_t / (field.norm() * c) - 1.0).abs() < 0.01);
    }

    #[test]
    fn refuses_too_little_rotation() {
        // Turning about z only: a ring, not an ellipsoid.
        let samples: Vec<_> = (0..500)
            .map(|k| {
                let q = UnitQuaternion::from_euler_angles(0.0, 0.0, k as f64 * 0.02);
                q.inverse() * Vector3::new(0.0, 20e-6, -45e-6)
            })
            .collect();
        let e = fit_ellipsoid(&samples).unwrap_err();
        assert!(
            matches!(
                e,
                FitError::Coverage(_) | FitError::NotAnEllipsoid | FitError::Singular
            ),
            "{e}"
        );
        assert_eq!(
            fit_ellipsoid(&samples[..10]).unwrap_err(),
            FitError::TooFew(10)
        );
    }
}
