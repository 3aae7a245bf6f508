//! The interface layer: what the node says, whatever carries it (DDS, a bag, a CSV file,
//! a future Zenoh or Foxglove transport). No transport crate is named here (a test in
//! `lib.rs` holds the imports):
//! - `msgs`: the message structs; `schema`: their `ros2msg` text and names;
//!   `type_hash` (+ `sha256`): REP-2011 hashes; `cdr`: the CDR encoding;
//! - `convert`: pipeline outputs -> messages (REP-145, output frames);
//! - `catalogue`: the one list of output topics (name, type, QoS intent, published,
//!   recorded) that every consumer iterates; `qos`: QoS intents and the override
//!   parameters, transport-neutral; `names`: ROS name resolution (namespace, remaps);
//! - `filter_stage`: `trifuse filter`'s message-in, message-out core.

pub mod catalogue;
pub mod cdr;
pub mod convert;
pub mod filter_stage;
pub mod msgs;
pub mod names;
pub mod qos;
pub mod schema;
pub mod sha256;
pub mod type_hash;
