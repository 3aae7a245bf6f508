//! Serial port edge: open the board's port raw, 8N1, and read whatever arrives.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::time::Duration;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SerialError {
    #[error("serial port {port}: cannot open: {reason}")]
    Open { port: PathBuf, reason: String },
    #[error("serial port {port}: read failed: {source}")]
    Read {
        port: PathBuf,
        source: std::io::Error,
    },
    #[error("serial port {port}: write failed: {source}")]
    Write {
        port: PathBuf,
        source: std::io::Error,
    },
}

pub struct SerialPort {
    path: PathBuf,
    port: serialport::TTYPort,
}

impl SerialPort {
    pub fn open(path: &str, baud: u32) -> Result<Self, SerialError> {
        let port = serialport::new(path, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(50))
            .open_native()
            .map_err(|e| SerialError::Open {
                port: path.into(),
                reason: e.to_string(),
            })?;
        Ok(SerialPort {
            path: path.into(),
            port,
        })
    }

    /// Reads into `buf`; `Ok(0)` after a quiet timeout.
    pub fn read(&mut self, buf: &mut [u8]) -> Result<usize, SerialError> {
        match self.port.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if e.kind() == std::io::ErrorKind::TimedOut
                    || e.kind() == std::io::ErrorKind::WouldBlock =>
            {
                Ok(0)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(source) => Err(SerialError::Read {
                port: self.path.clone(),
                source,
            }),
        }
    }

    /// Sends `bytes` (a command: a few bytes, which the driver's buffer takes at once).
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
        self.port
            .write_all(bytes)
            .and_then(|()| self.port.flush())
            .map_err(|source| SerialError::Write {
                port: self.path.clone(),
                source,
            })
    }

    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}
