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

/// A child process killed when dropped: a test that fails part-way leaves no node
/// running (an orphaned node with `reconnect: true` would reopen a later test's
/// pseudo-terminal of the same number and hold its lock).
pub struct KillOnDrop(pub std::process::Child);

impl std::ops::Deref for KillOnDrop {
    type Target = std::process::Child;
    fn deref(&self) -> &std::process::Child {
        &self.0
    }
}

impl std::ops::DerefMut for KillOnDrop {
    fn deref_mut(&mut self) -> &mut std::process::Child {
        &mut self.0
    }
}

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}
