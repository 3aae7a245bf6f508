//! The run loop's sinks, one file each (`sink::Sink`).

pub mod csv;
pub mod foxglove;
pub mod golden;
pub mod recorder;
pub mod ros;
pub mod truth;
