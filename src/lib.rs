//! trifuse: driver and fusion node for the ADIS16350 + HMC1043 rotation-measurement board.
//!
//! The folders are the layers (`docs/ARCHITECTURE.md`):
//! - `core`: no I/O (wire, board, calibration math, fusion, pipeline, clock, health,
//!   metrics); it imports nothing from the other layers (a unit test in `core` checks);
//! - `sim`: the virtual board (and `sim::io`, which paces it into a writer);
//! - `edge`: serial port, signals, the console log;
//! - `ros`: messages, CDR, conversion, the DDS node and its services, rcl arguments;
//! - `bag`: MCAP writer, reader, recover, the session recorder;
//! - `params`: the parameter table and its loader (typed settings);
//! - `offline`: tools over recordings (trial files, eval, calibrate, smooth);
//! - `app`: the one run loop, its sources and sinks, and the configurations of it.
//!
//! The CLI (`src/cli/`) is the binaries' only module.

pub mod app;
pub mod bag;
pub mod core;
pub mod edge;
pub mod offline;
pub mod params;
pub mod ros;
pub mod sim;
