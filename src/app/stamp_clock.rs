//! The clock a live source's bytes are stamped with when they arrive: host time, or
//! `/clock` under `use_sim_time` (`sinks/ros.rs` has that one). A bag's bytes carry their
//! recorded stamps and need none.

use crate::iface::msgs::Time;
use std::time::{SystemTime, UNIX_EPOCH};

pub trait StampClock {
    /// The time to stamp bytes arriving now; `None` while there is none yet (no /clock).
    fn now(&mut self) -> Option<Time>;

    /// The stamp of a status sent at host time `host_s` (the link's report).
    fn status_stamp(&self, host_s: f64) -> Time;
}

/// Host time, s since the Unix epoch.
pub fn host_now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The host's clock (the default).
pub struct HostClock;

impl StampClock for HostClock {
    fn now(&mut self) -> Option<Time> {
        Some(Time::from_secs_f64(host_now_s()))
    }

    fn status_stamp(&self, host_s: f64) -> Time {
        Time::from_secs_f64(host_s)
    }
}
