//! Calibration file: what `trifuse calibrate ...` writes and the node reads
//! (parameter `calibration_file`). Values in it replace the parameter defaults.
//!
//! ```yaml
//! trifuse_calibration: 1                     # format version
//! gyro_offset_rad_s: [x, y, z]               # standstill offset (skips the start-up wait)
//! gyro_temp_coeff_rad_s_per_c: [x, y, z]     # seed eq. 1
//! accel_temp_coeff_m_s2_per_c: [x, y, z]     # seed eq. 3
//! mag_hard_iron_t: [x, y, z]
//! mag_soft_iron: [9 values, row-major]
//! ```
//! Every key but the version is optional; an unknown key, a wrong length or a value
//! that is not finite is refused, naming the file and the key.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Error)]
pub enum CalibrationError {
    #[error("calibration file {file}: cannot read: {source}")]
    Read {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("calibration file {file}: cannot write: {source}")]
    Write {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("calibration file {file}: {reason}")]
    Format { file: PathBuf, reason: String },
    #[error("calibration file {file}: key '{key}': {reason}")]
    Key {
        file: PathBuf,
        key: &'static str,
        reason: String,
    },
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub trifuse_calibration: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_offset_rad_s: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_temp_coeff_rad_s_per_c: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_temp_coeff_m_s2_per_c: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_hard_iron_t: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_soft_iron: Option<Vec<f64>>,
}

fn vec3(
    file: &Path,
    key: &'static str,
    v: &Option<Vec<f64>>,
    limit: f64,
) -> Result<Option<Vector3<f64>>, CalibrationError> {
    let Some(v) = v else { return Ok(None) };
    let err = |reason: String| CalibrationError::Key {
        file: file.into(),
        key,
        reason,
    };
    if v.len() != 3 {
        return Err(err(format!("has {} values, expected 3 (x y z)", v.len())));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite() || x.abs() > limit) {
        return Err(err(format!("value {x} is not finite or beyond +-{limit}")));
    }
    Ok(Some(Vector3::new(v[0], v[1], v[2])))
}

impl Calibration {
    pub fn new() -> Self {
        Calibration {
            trifuse_calibration: FORMAT_VERSION,
            ..Default::default()
        }
    }

    /// Parses and checks `text` (read from `file`).
    pub fn parse(text: &str, file: &Path) -> Result<Self, CalibrationError> {
        let c: Calibration = serde_yaml::from_str(text).map_err(|e| CalibrationError::Format {
            file: file.into(),
            reason: e.to_string(),
        })?;
        if c.trifuse_calibration != FORMAT_VERSION {
            return Err(CalibrationError::Format {
                file: file.into(),
                reason: format!(
                    "format version {}, this trifuse reads {FORMAT_VERSION}",
                    c.trifuse_calibration
                ),
            });
        }
        // Validate now, so a bad file fails at start-up and not when applied.
        c.checked(file)?;
        Ok(c)
    }

    pub fn to_yaml(&self) -> String {
        let body = serde_yaml::to_string(self).unwrap_or_default();
        format!("# trifuse calibration (read by the node: parameter calibration_file)\n{body}")
    }

    /// The values the file sets, each checked (finite, in range; the soft iron not
    /// singular). The pipeline applies them (`PipelineConfig::apply_calibration`).
    pub fn checked(&self, file: &Path) -> Result<CalibrationValues, CalibrationError> {
        let soft_iron =
            match &self.mag_soft_iron {
                None => None,
                Some(m) => Some(super::mag_iron::check_soft_iron(m).map_err(|e| {
                    CalibrationError::Key {
                        file: file.into(),
                        key: "mag_soft_iron",
                        reason: e.to_string(),
                    }
                })?),
            };
        Ok(CalibrationValues {
            gyro_offset_rad_s: vec3(file, "gyro_offset_rad_s", &self.gyro_offset_rad_s, 1.0)?,
            gyro_temp_coeff_rad_s_per_c: vec3(
                file,
                "gyro_temp_coeff_rad_s_per_c",
                &self.gyro_temp_coeff_rad_s_per_c,
                0.1,
            )?,
            accel_temp_coeff_m_s2_per_c: vec3(
                file,
                "accel_temp_coeff_m_s2_per_c",
                &self.accel_temp_coeff_m_s2_per_c,
                1.0,
            )?,
            mag_hard_iron_t: vec3(file, "mag_hard_iron_t", &self.mag_hard_iron_t, 1e-3)?,
            mag_soft_iron: soft_iron,
        })
    }
}

/// A calibration file's values, checked; `None` where the file says nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationValues {
    pub gyro_offset_rad_s: Option<Vector3<f64>>,
    pub gyro_temp_coeff_rad_s_per_c: Option<Vector3<f64>>,
    pub accel_temp_coeff_m_s2_per_c: Option<Vector3<f64>>,
    pub mag_hard_iron_t: Option<Vector3<f64>>,
    pub mag_soft_iron: Option<nalgebra::Matrix3<f64>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_and_apply() {
        let mut c = Calibration::new();
        c.gyro_offset_rad_s = Some(vec![0.001, -0.002, 0.003]);
        c.mag_soft_iron = Some(vec![1.0, 0.0, 0.0, 0.0, 1.1, 0.0, 0.0, 0.0, 0.9]);
        let back = Calibration::parse(&c.to_yaml(), Path::new("c.yaml")).unwrap();
        assert_eq!(back, c);
        let v = back.checked(Path::new("c.yaml")).unwrap();
        assert_eq!(
            v.gyro_offset_rad_s,
            Some(Vector3::new(0.001, -0.002, 0.003))
        );
        assert!((v.mag_soft_iron.unwrap()[(1, 1)] - 1.1).abs() < 1e-15);
        assert_eq!(v.mag_hard_iron_t, None);
    }

    #[test]
    fn bad_files_name_file_and_key() {
        let f = Path::new("cal.yaml");
        let e = Calibration::parse("trifuse_calibration: 1\ngyro_offset_rad_s: [1, 2]\n", f)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cal.yaml") && e.contains("gyro_offset_rad_s") && e.contains("expected 3"),
            "{e}"
        );
        let e = Calibration::parse("trifuse_calibration: 1\ngyro_ofset: [1, 2, 3]\n", f)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown field") && e.contains("gyro_ofset"),
            "{e}"
        );
        let e = Calibration::parse("trifuse_calibration: 2\n", f)
            .unwrap_err()
            .to_string();
        assert!(e.contains("format version 2"), "{e}");
        let e = Calibration::parse(
            "trifuse_calibration: 1\nmag_soft_iron: [0,0,0,0,0,0,0,0,0]\n",
            f,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("singular"), "{e}");
        let e = Calibration::parse("{{{", f).unwrap_err().to_string();
        assert!(e.contains("cal.yaml"), "{e}");
    }
}
