//! Helpers shared by the integration tests, by concern (the test files are named by
//! the layer they test: `core_*`, `bag_*`, `ros_*`, `app_*`, `offline_*`).
#![allow(dead_code, unused_imports)]

mod bags;
mod demo;
mod netns;
mod peers;

pub use bags::*;
pub use demo::*;
pub use netns::*;
pub use peers::*;

use std::path::PathBuf;

pub fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("trifuse-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}
