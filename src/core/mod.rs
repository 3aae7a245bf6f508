//! The pure core: no I/O, no simulator, ROS, bag or parameter loading (the test below
//! reads the sources and checks). Everything the live port, the virtual board and
//! replay share.

pub mod board;
pub mod calib;
pub mod clock;
pub mod diagnostics;
pub mod fusion;
pub mod lifecycle;
pub mod link;
pub mod metrics;
pub mod output;
pub mod pipeline;
pub mod testkit;
pub mod wire;
