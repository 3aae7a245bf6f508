//! trifuse: driver and fusion core for the ADIS16350 + HMC1043 rotation-measurement board.
//!
//! The pure core (`wire`, `board`, `calib`, `fusion`, `pipeline`, `sim`) does no I/O; the
//! edges (`serial`, `ros`, `bag`) are thin. See `docs/ARCHITECTURE.md`.

pub mod bag;
pub mod bag_read;
pub mod board;
pub mod calib;
pub mod calibrate;
pub mod clock;
pub mod diagnostics;
pub mod eval;
pub mod filter_mode;
pub mod fusion;
pub mod lifecycle;
pub mod link;
pub mod logging;
pub mod metrics;
pub mod output;
pub mod params;
pub mod pipeline;
pub mod recorder;
pub mod replay;
pub mod ros;
pub mod ros_args;
pub mod serial;
pub mod session;
pub mod signals;
pub mod sim;
pub mod sim_io;
pub mod smooth_bag;
pub mod testkit;
pub mod trial;
pub mod wire;
