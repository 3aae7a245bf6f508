//! The node's log output, as rcl's `--log-level`, `--enable-/--disable-stdout-logs` and
//! `--enable-/--disable-rosout-logs` set it: one severity threshold filters stderr and
//! `/rosout` alike (rcutils' levels). Set once at start-up from `--ros-args`
//! ([`crate::ros::args::RosArgs::log`]); read by the run loop's logger.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// rcutils severities (and rcl_interfaces/Log levels: 10, 20, 30, 40, 50).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Debug = 10,
    Info = 20,
    Warn = 30,
    Error = 40,
    Fatal = 50,
}

impl Level {
    /// rcl's names, case-insensitive (`debug`, `INFO`, `warn`, `error`, `fatal`; `unset`
    /// is info, the default).
    pub fn parse(s: &str) -> Option<Level> {
        Some(match s.to_ascii_lowercase().as_str() {
            "debug" => Level::Debug,
            "info" | "unset" => Level::Info,
            "warn" | "warning" => Level::Warn,
            "error" => Level::Error,
            "fatal" => Level::Fatal,
            _ => return None,
        })
    }

    fn from_u8(v: u8) -> Level {
        match v {
            10 => Level::Debug,
            30 => Level::Warn,
            40 => Level::Error,
            50 => Level::Fatal,
            _ => Level::Info,
        }
    }
}

/// Where the node's log lines go and from which severity on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogConfig {
    pub level: Level,
    pub stdout: bool,
    pub rosout: bool,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            level: Level::Info,
            stdout: true,
            rosout: true,
        }
    }
}

static LEVEL: AtomicU8 = AtomicU8::new(Level::Info as u8);
static STDOUT: AtomicBool = AtomicBool::new(true);
static ROSOUT: AtomicBool = AtomicBool::new(true);

/// Sets the process's log configuration (once, at start-up).
pub fn configure(c: LogConfig) {
    LEVEL.store(c.level as u8, Ordering::Relaxed);
    STDOUT.store(c.stdout, Ordering::Relaxed);
    ROSOUT.store(c.rosout, Ordering::Relaxed);
}

/// The configuration in force.
pub fn config() -> LogConfig {
    LogConfig {
        level: Level::from_u8(LEVEL.load(Ordering::Relaxed)),
        stdout: STDOUT.load(Ordering::Relaxed),
        rosout: ROSOUT.load(Ordering::Relaxed),
    }
}

/// A line of `level` goes to stderr (the console logger).
pub fn to_console(level: Level) -> bool {
    let c = config();
    c.stdout && level >= c.level
}

/// A line of `level` goes to `/rosout`.
pub fn to_rosout(level: Level) -> bool {
    let c = config();
    c.rosout && level >= c.level
}

/// Writes `msg` to stderr if `level` passes (`trifuse: ` prefixed, as before).
pub fn console(level: Level, msg: &str) {
    if to_console(level) {
        eprintln!("trifuse: {msg}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_parse_as_rcl_names_them_and_order() {
        assert_eq!(Level::parse("DEBUG"), Some(Level::Debug));
        assert_eq!(Level::parse("warn"), Some(Level::Warn));
        assert_eq!(Level::parse("loud"), None);
        assert!(Level::Error > Level::Warn && Level::Debug < Level::Info);
    }
}
