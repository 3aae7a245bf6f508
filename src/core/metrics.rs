//! Orientation error metric of BROAD (Laidig et al., Data 6(7):72, 2021).
//!
//! `q_err = q_est * q_true^-1` (error in the earth frame); total = 2 acos(|w|),
//! heading = 2 atan(|z / w|), inclination = 2 acos(sqrt(w^2 + z^2)).

use nalgebra::UnitQuaternion;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleErrors {
    pub total_rad: f64,
    pub heading_rad: f64,
    pub inclination_rad: f64,
}

pub fn errors(est: &UnitQuaternion<f64>, truth: &UnitQuaternion<f64>) -> AngleErrors {
    let e = est * truth.inverse();
    let (w, z) = (e.w.abs(), if e.w < 0.0 { -e.k } else { e.k });
    AngleErrors {
        total_rad: 2.0 * w.min(1.0).acos(),
        heading_rad: 2.0 * (z / w.max(1e-300)).abs().atan(),
        inclination_rad: 2.0 * (w * w + z * z).sqrt().min(1.0).acos(),
    }
}

/// Accumulates squared errors for an RMSE.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rmse {
    n: u64,
    total: f64,
    heading: f64,
    inclination: f64,
}

impl Rmse {
    pub fn push(&mut self, e: AngleErrors) {
        self.n += 1;
        self.total += e.total_rad * e.total_rad;
        self.heading += e.heading_rad * e.heading_rad;
        self.inclination += e.inclination_rad * e.inclination_rad;
    }
    pub fn count(&self) -> u64 {
        self.n
    }
    /// (total, heading, inclination) RMSE in degrees; `None` without samples.
    pub fn degrees(&self) -> Option<(f64, f64, f64)> {
        (self.n > 0).then(|| {
            let f = |s: f64| (s / self.n as f64).sqrt().to_degrees();
            (f(self.total), f(self.heading), f(self.inclination))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn splits_heading_and_inclination() {
        let truth = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let yaw_err = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.05);
        let e = errors(&(yaw_err * truth), &truth);
        assert!((e.heading_rad - 0.05).abs() < 1e-12 && e.inclination_rad < 1e-7);
        let tilt_err = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.02);
        let e = errors(&(tilt_err * truth), &truth);
        assert!((e.inclination_rad - 0.02).abs() < 1e-9 && e.heading_rad < 1e-9);
        assert!((e.total_rad - 0.02).abs() < 1e-9);
    }
}
