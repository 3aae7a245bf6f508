//! The DDS transport (ros2-client / RustDDS): the participant and node, publishers,
//! servers, `/rosout`, `/clock`, the QoS mapping, the rcl_interfaces parameter services
//! and the lifecycle services. What the messages are and which topics exist is
//! `iface`; this layer only carries them.

pub mod args;
#[cfg(feature = "security")]
pub mod keystore;
pub mod lifecycle_services;
pub mod messages;
pub mod node;
pub mod param_services;
#[cfg(feature = "security")]
pub mod policy;
pub mod qos;
pub mod security;
