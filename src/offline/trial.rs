//! Trial files in the format of ../shared/data/broad (BROAD, Laidig et al. 2021):
//! gzipped or plain CSV, a `# ... sampling_rate_hz=R` line, then
//! `t_s,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,gt_w,gt_x,gt_y,gt_z,moving`
//! (gyro rad/s, acc m/s^2, mag uT, ground truth sensor-to-ENU, empty where lost).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::io::BufRead;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TrialError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: line {line}: {reason}")]
    Parse {
        file: String,
        line: usize,
        reason: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSample {
    pub t_s: f64,
    pub gyr_rad_s: Vector3<f64>,
    pub acc_m_s2: Vector3<f64>,
    pub mag_t: Vector3<f64>,
    pub truth: Option<UnitQuaternion<f64>>,
    pub moving: bool,
}

#[derive(Debug, Clone)]
pub struct Trial {
    pub name: String,
    pub rate_hz: f64,
    pub samples: Vec<TrialSample>,
}

const COLUMNS: &str =
    "t_s,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,gt_w,gt_x,gt_y,gt_z,moving";

/// Parses a trial from `reader`; `file` and `name` are for messages and the report.
pub fn parse(reader: impl BufRead, file: &str, name: &str) -> Result<Trial, TrialError> {
    let mut rate_hz = 0.0;
    let mut samples = Vec::new();
    let mut header_seen = false;
    for (i, line) in reader.lines().enumerate() {
        let line = line.map_err(|source| TrialError::Io {
            file: file.into(),
            source,
        })?;
        let err = |reason: String| TrialError::Parse {
            file: file.into(),
            line: i + 1,
            reason,
        };
        if let Some(rest) = line.strip_prefix('#') {
            if let Some(r) = rest.split("sampling_rate_hz=").nth(1) {
                rate_hz = r
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| {
                        err(format!("bad sampling rate {r:?} (a positive number of Hz)"))
                    })?;
            }
            continue;
        }
        if !header_seen {
            if line.trim() != COLUMNS {
                return Err(err(format!("expected the column line {COLUMNS:?}")));
            }
            header_seen = true;
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 15 {
            return Err(err(format!("{} fields, expected 15", f.len())));
        }
        let num = |k: usize| -> Result<f64, TrialError> {
            f[k].trim()
                .parse::<f64>()
                .map_err(|_| err(format!("field {} ({:?}) is not a number", k + 1, f[k])))
        };
        let v = |k: usize| -> Result<Vector3<f64>, TrialError> {
            Ok(Vector3::new(num(k)?, num(k + 1)?, num(k + 2)?))
        };
        // Empty, non-finite or zero-norm truth fields: no truth for this sample (a
        // normalised zero quaternion would be NaN).
        let truth = if f[10..14].iter().any(|x| x.trim().is_empty()) {
            None
        } else {
            let q = Quaternion::new(num(10)?, num(11)?, num(12)?, num(13)?);
            let n = q.norm();
            (n.is_finite() && n > 1e-9).then(|| UnitQuaternion::new_normalize(q))
        };
        samples.push(TrialSample {
            t_s: num(0)?,
            gyr_rad_s: v(1)?,
            acc_m_s2: v(4)?,
            mag_t: v(7)? * 1e-6,
            truth,
            moving: f[14].trim() == "1",
        });
    }
    if samples.is_empty() {
        return Err(TrialError::Parse {
            file: file.into(),
            line: 0,
            reason: "no samples".into(),
        });
    }
    if rate_hz <= 0.0 && samples.len() > 1 {
        rate_hz = (samples.len() - 1) as f64 / (samples[samples.len() - 1].t_s - samples[0].t_s);
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(TrialError::Parse {
            file: file.into(),
            line: 0,
            reason: "no sampling_rate_hz header, and the stamps give no rate (one sample, or stamps that do not increase)".into(),
        });
    }
    Ok(Trial {
        name: name.into(),
        rate_hz,
        samples,
    })
}

/// Reads a trial file (gzip if it ends in .gz).
pub fn load(path: &std::path::Path) -> Result<Trial, TrialError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| TrialError::Io {
        file: file.clone(),
        source,
    })?;
    let name = path
        .file_name()
        .map(|n| {
            n.to_string_lossy()
                .trim_end_matches(".gz")
                .trim_end_matches(".csv")
                .to_string()
        })
        .unwrap_or_default();
    if path.extension().is_some_and(|e| e == "gz") {
        parse(
            std::io::BufReader::new(flate2::read::GzDecoder::new(f)),
            &file,
            &name,
        )
    } else {
        parse(std::io::BufReader::new(f), &file, &name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rows_and_missing_truth() {
        let text = format!(
            "# BROAD trial x, sampling_rate_hz=100\n{COLUMNS}\n0,0.1,0,0,0,0,9.8,20,0,-40,1,0,0,0,0\n0.01,0,0,0,0,0,9.8,20,0,-40,,,,,1\n"
        );
        let t = parse(text.as_bytes(), "x.csv", "x").unwrap();
        assert_eq!((t.rate_hz, t.samples.len()), (100.0, 2));
        assert!(
            t.samples[0].truth.is_some() && t.samples[1].truth.is_none() && t.samples[1].moving
        );
        assert!((t.samples[0].mag_t.x - 20e-6).abs() < 1e-18);
        let e = parse(format!("{COLUMNS}\n1,2,3\n").as_bytes(), "y.csv", "y")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("y.csv: line 2") && e.contains("expected 15"),
            "{e}"
        );
    }
}
