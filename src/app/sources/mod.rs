//! The run loop's byte sources, one file each (`source::Source`).

pub mod bag;
pub mod pty;
pub mod serial;
