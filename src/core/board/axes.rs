//! Sensor-axis to body-axis mapping, loaded from `msg_mapping/mapping.yaml`.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use thiserror::Error;

/// The mapping file compiled into the binary.
pub const MAPPING_YAML: &str = include_str!("../../../msg_mapping/mapping.yaml");

#[derive(Debug, Error)]
pub enum AxesError {
    #[error("msg_mapping/mapping.yaml: {0}")]
    Yaml(#[from] serde_yaml::Error),
    #[error("msg_mapping/mapping.yaml: {name} is not a proper signed permutation (det {det})")]
    NotRotation { name: &'static str, det: f64 },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MappingFile {
    imu_to_body: [[i8; 3]; 3],
    mag_to_body: [[i8; 3]; 3],
}

/// Signed-permutation rotations from sensor axes to the REP-103 body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisMap {
    pub imu_to_body: Matrix3<f64>,
    pub mag_to_body: Matrix3<f64>,
}

fn checked(name: &'static str, rows: [[i8; 3]; 3]) -> Result<Matrix3<f64>, AxesError> {
    let m = Matrix3::from_fn(|r, c| f64::from(rows[r][c]));
    let is_perm = rows
        .iter()
        .all(|row| row.iter().filter(|v| **v != 0).count() == 1)
        && rows.iter().flatten().all(|v| v.abs() <= 1);
    let det = m.determinant();
    if !is_perm
        || (det - 1.0).abs() > 1e-12
        || (m.transpose() * m - Matrix3::identity()).norm() > 1e-12
    {
        return Err(AxesError::NotRotation { name, det });
    }
    Ok(m)
}

impl AxisMap {
    /// Parses a mapping file's text.
    pub fn parse(yaml: &str) -> Result<Self, AxesError> {
        let f: MappingFile = serde_yaml::from_str(yaml)?;
        Ok(AxisMap {
            imu_to_body: checked("imu_to_body", f.imu_to_body)?,
            mag_to_body: checked("mag_to_body", f.mag_to_body)?,
        })
    }

    /// The mapping shipped in `msg_mapping/mapping.yaml`.
    pub fn builtin() -> Self {
        // The file is part of the build and covered by a unit test, so this cannot fail at run time.
        Self::parse(MAPPING_YAML).unwrap_or_else(|e| panic!("built-in mapping invalid: {e}"))
    }

    pub fn imu(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.imu_to_body * v
    }
    pub fn mag(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.mag_to_body * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_parses() {
        let m = AxisMap::parse(MAPPING_YAML).unwrap();
        assert!((m.imu_to_body.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_reflection_and_scaling() {
        let refl =
            "imu_to_body: [[-1,0,0],[0,1,0],[0,0,1]]\nmag_to_body: [[1,0,0],[0,1,0],[0,0,1]]";
        assert!(matches!(
            AxisMap::parse(refl),
            Err(AxesError::NotRotation {
                name: "imu_to_body",
                ..
            })
        ));
        let dup = "imu_to_body: [[1,0,0],[1,0,0],[0,0,1]]\nmag_to_body: [[1,0,0],[0,1,0],[0,0,1]]";
        assert!(AxisMap::parse(dup).is_err());
    }

    #[test]
    fn rotated_mount_maps_axes() {
        // Sensor x along body y, sensor y along body -x: a 90 degree yaw mount.
        let y = "imu_to_body: [[0,-1,0],[1,0,0],[0,0,1]]\nmag_to_body: [[1,0,0],[0,1,0],[0,0,1]]";
        let m = AxisMap::parse(y).unwrap();
        assert_eq!(
            m.imu(Vector3::new(1.0, 0.0, 0.0)),
            Vector3::new(0.0, 1.0, 0.0)
        );
    }
}
