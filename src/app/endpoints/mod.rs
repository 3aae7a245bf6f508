//! The run loop's service endpoints, one file each (`endpoint::Endpoint`).

pub mod ros;
