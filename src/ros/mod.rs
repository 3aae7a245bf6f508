//! The ROS 2 edge: messages, conversion from pipeline outputs, and the DDS node.

pub mod cdr;
pub mod convert;
pub mod filter_stage;
pub mod msgs;
pub mod node;
pub mod param_services;
pub mod qos;
