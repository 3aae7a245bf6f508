//! File access for the core's formats (the core parses and writes text, never files).

use crate::core::calib::{Calibration, CalibrationError};
use std::path::Path;

/// Reads and checks a calibration file.
pub fn load_calibration(file: &Path) -> Result<Calibration, CalibrationError> {
    let text = std::fs::read_to_string(file).map_err(|source| CalibrationError::Read {
        file: file.into(),
        source,
    })?;
    Calibration::parse(&text, file)
}

pub fn save_calibration(cal: &Calibration, file: &Path) -> Result<(), CalibrationError> {
    std::fs::write(file, cal.to_yaml()).map_err(|source| CalibrationError::Write {
        file: file.into(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_file_is_named() {
        let e = load_calibration(Path::new("/nonexistent/cal.yaml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/cal.yaml") && e.contains("cannot read"),
            "{e}"
        );
    }

    #[test]
    fn saved_and_loaded_again() {
        let dir = std::env::temp_dir().join(format!("trifuse-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("cal.yaml");
        let mut c = Calibration::new();
        c.gyro_offset_rad_s = Some(vec![0.001, -0.002, 0.003]);
        save_calibration(&c, &f).unwrap();
        let back = load_calibration(&f).unwrap();
        assert_eq!(back.gyro_offset_rad_s, c.gyro_offset_rad_s);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
