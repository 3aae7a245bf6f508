//! Zenoh, as rmw_zenoh maps ROS 2 onto it (README "Over Zenoh", `docs/zenoh.md`):
//! `mapping` (keys, tokens, attachment, environment; pure, in every build) and `node`
//! (the session and the node's entities; cargo feature `zenoh`).

pub mod mapping;
#[cfg(feature = "zenoh")]
pub mod node;
