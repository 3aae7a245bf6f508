//! Bags: the MCAP writer (rosbag2 layout), the reader with typed errors and `recover`,
//! the streaming reader (replay in bounded memory),
//! the recorded serial chunks, `info`, and the recorder (which topics and metadata a run
//! writes).

pub mod chunks;
pub mod info;
pub mod mcap_out;
pub mod reader;
pub mod recorder;
pub mod stream;
pub mod writer;
