//! Absolute attitude from the gravity and field vectors (seed eq. 2, 4, 5).
//!
//! ZYX Euler angles of the body-to-ENU rotation R = Rz(yaw) Ry(pitch) Rx(roll). At rest the
//! specific force is f = R^T (0, 0, g): f = g (-sin p, cos p sin r, cos p cos r), hence
//! roll = atan2(fy, fz), pitch = atan2(-fx, sqrt(fy^2 + fz^2)) (seed eq. 2). The field is
//! de-rotated by the tilt alone, m_l = Ry(p) Rx(r) m (seed eq. 4), and with the horizontal
//! field pointing to magnetic north (+y in ENU), yaw = atan2(m_lx, m_ly) - declination
//! (seed eq. 5, rewritten for ENU and x-forward/y-left/z-up axes).

use nalgebra::{Rotation3, Vector3};

/// Roll and pitch (rad) from the specific force (any unit).
pub fn tilt_rad(acc: &Vector3<f64>) -> (f64, f64) {
    let roll = acc.y.atan2(acc.z);
    let pitch = (-acc.x).atan2((acc.y * acc.y + acc.z * acc.z).sqrt());
    (roll, pitch)
}

/// Yaw (rad, ENU: 0 = body x east, counter-clockwise positive) from the field and the tilt.
pub fn heading_rad(mag: &Vector3<f64>, roll: f64, pitch: f64, declination_rad: f64) -> f64 {
    let level = Rotation3::from_euler_angles(roll, pitch, 0.0) * mag;
    wrap_pi(level.x.atan2(level.y) - declination_rad)
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn recovers_known_attitudes() {
        let g = Vector3::new(0.0, 0.0, 9.81);
        let incl = 65f64.to_radians();
        let field = Vector3::new(0.0, incl.cos(), -incl.sin()) * 49e-6;
        for (y, p, r) in [
            (0.0, 0.0, 0.0),
            (30.0, 10.0, -20.0),
            (-170.0, -45.0, 45.0),
            (90.0, 44.0, 0.0),
        ] {
            let (y, p, r): (f64, f64, f64) =
                (f64::to_radians(y), f64::to_radians(p), f64::to_radians(r));
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let (rr, pp) = tilt_rad(&(q.inverse() * g));
            assert!((rr - r).abs() < 1e-9 && (pp - p).abs() < 1e-9);
            let yy = heading_rad(&(q.inverse() * field), rr, pp, 0.0);
            assert!(wrap_pi(yy - y).abs() < 1e-9, "yaw {yy} vs {y}");
        }
    }

    #[test]
    fn declination_shifts_heading() {
        let field = Vector3::new(0.0, 20e-6, -40e-6);
        let h = heading_rad(&field, 0.0, 0.0, 5f64.to_radians());
        assert!((h + 5f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn wrap() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
    }
}
