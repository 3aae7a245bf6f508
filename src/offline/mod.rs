//! Offline tools over recordings: trial files (BROAD format), `eval`, `calibrate`,
//! `smooth`, and the Allan report.

pub mod allan_report;
pub mod calibrate;
pub mod eval;
pub mod smooth;
pub mod trial;
