//! trifuse: driver and fusion core for the ADIS16350 + HMC1043 rotation-measurement board.
//!
//! The pure core (`wire`, `board`, `calib`, `fusion`, `pipeline`, `sim`) does no I/O; the
//! edges (`serial`, `ros`, `bag`) are thin. See `docs/ARCHITECTURE.md`.

pub mod wire;
pub mod board;
pub mod sim;
pub mod fusion;
pub mod calib;
pub mod clock;
pub mod metrics;
pub mod pipeline;
pub mod params;
pub mod ros;
pub mod bag;
pub mod serial;
pub mod signals;
pub mod recorder;
pub mod session;
pub mod sim_io;
