//! The application: the one run loop (`run_loop.rs`), its byte sources (`source.rs`,
//! `sources/`), sinks (`sink.rs`, `sinks/`) and service endpoints (`endpoint.rs`,
//! `endpoints/`), the set-up they share (`setup.rs`), and its configurations: `live.rs`
//! (`run`, `demo`) and `replay.rs`. `filter_node.rs` is `trifuse filter` (DDS in, DDS
//! out: no byte source).

pub mod endpoint;
pub mod endpoints;
pub mod filter_node;
pub mod live;
pub mod middleware;
pub mod replay;
pub mod report;
pub mod run_loop;
pub mod setup;
pub mod sink;
pub mod sinks;
pub mod source;
pub mod sources;
pub mod stamp_clock;
