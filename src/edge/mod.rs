//! The thin edges to the operating system: serial port, signals, the console log.

pub mod files;
pub mod logging;
pub mod serial;
pub mod signals;
