//! A CSV file of every sample (`--csv FILE`), the format people plot from in Python
//! (`pandas.read_csv`): one row per sample, with the values as published (the output
//! frames applied), in SI units named in the header:
//!
//! `stamp_s, qx, qy, qz, qw, gyr_x_rad_s .. gyr_z_rad_s, acc_x_m_s2 .. acc_z_m_s2,
//! mag_x_t .. mag_z_t`
//!
//! The orientation is empty until the filter has one (`imu/data` starts after the gyro
//! offset is measured), and the field only on the samples a new field reading came with
//! (the magnetometer runs slower): pandas reads an empty cell as NaN. Numbers are
//! written with Rust's shortest round-trip form, so a value read back is the same f64.

use crate::app::sink::{Sample, Sink, SinkError};
use crate::core::output::PipelineStats;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum CsvError {
    #[error("{file}: cannot create: {source}")]
    Create {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {source}")]
    Write {
        file: PathBuf,
        source: std::io::Error,
    },
}

/// The header row.
pub const HEADER: &str = "stamp_s,qx,qy,qz,qw,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,mag_x_t,mag_y_t,mag_z_t";

const NAME: &str = "csv";

pub struct CsvSink {
    file: PathBuf,
    out: BufWriter<std::fs::File>,
    /// One row, reused.
    row: String,
}

impl CsvSink {
    pub fn create(path: &Path) -> Result<Self, CsvError> {
        let create = |source| CsvError::Create {
            file: path.into(),
            source,
        };
        let mut out = BufWriter::new(std::fs::File::create(path).map_err(create)?);
        writeln!(out, "{HEADER}").map_err(create)?;
        Ok(CsvSink {
            file: path.into(),
            out,
            row: String::with_capacity(512),
        })
    }

    fn error(&self, source: std::io::Error) -> SinkError {
        SinkError::new(
            NAME,
            CsvError::Write {
                file: self.file.clone(),
                source,
            },
        )
    }
}

/// Appends `,v` (or `,` alone for a missing value) for each value.
fn cells(row: &mut String, values: Option<&[f64]>, n: usize) {
    use std::fmt::Write as _;
    for i in 0..n {
        row.push(',');
        if let Some(v) = values {
            let _ = write!(row, "{}", v[i]);
        }
    }
}

impl Sink for CsvSink {
    fn name(&self) -> &'static str {
        NAME
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        use std::fmt::Write as _;
        let m = s.messages;
        let raw = &m.imu_raw;
        let row = &mut self.row;
        row.clear();
        let _ = write!(row, "{}", raw.header.stamp.as_secs_f64());
        let q = m.imu.as_ref().map(|i| {
            let o = &i.orientation;
            [o.x, o.y, o.z, o.w]
        });
        cells(row, q.as_ref().map(|q| &q[..]), 4);
        let (w, a) = (&raw.angular_velocity, &raw.linear_acceleration);
        cells(row, Some(&[w.x, w.y, w.z]), 3);
        cells(row, Some(&[a.x, a.y, a.z]), 3);
        let f = m.mag.as_ref().map(|f| {
            let v = &f.magnetic_field;
            [v.x, v.y, v.z]
        });
        cells(row, f.as_ref().map(|f| &f[..]), 3);
        row.push('\n');
        let r = self.out.write_all(self.row.as_bytes());
        r.map_err(|e| self.error(e))
    }

    fn finish(&mut self, _: &PipelineStats, _: bool) -> Result<(), SinkError> {
        let r = self.out.flush();
        r.map_err(|e| self.error(e))
    }

    fn fail(&mut self, e: &SinkError) -> (String, &'static str) {
        // What reached the file stays; the rest of the run goes on without it.
        let _ = self.out.flush();
        (
            format!("writing {} failed: {}", self.file.display(), e.source),
            "trifuse: csv",
        )
    }
}
