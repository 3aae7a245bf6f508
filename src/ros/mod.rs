//! The ROS 2 edge: messages, conversion from pipeline outputs, and the DDS node.

pub mod args;
pub mod cdr;
pub mod convert;
pub mod filter_stage;
pub mod lifecycle_services;
pub mod msgs;
pub mod node;
pub mod param_services;
pub mod qos;
pub mod sha256;
pub mod type_hash;
