//! The libraries' log (RustDDS, ros2-client: the `log` crate) on stderr, when `RUST_LOG`
//! asks for it: `RUST_LOG=warn`, `RUST_LOG=rustdds=debug,ros2_client=info`. Nothing is
//! logged without it. This is how a DDS Security handshake that fails is seen (README
//! "Security"). Zenoh's own log goes through `tracing` (`src/zenoh/node.rs`).

use log::{LevelFilter, Log, Metadata, Record};

/// The `target=level` rules of `RUST_LOG` (a bare level applies to every target).
struct StderrLog {
    rules: Vec<(String, LevelFilter)>,
}

impl StderrLog {
    fn level_for(&self, target: &str) -> LevelFilter {
        // The longest matching prefix wins, as env_logger does.
        self.rules
            .iter()
            .filter(|(t, _)| t.is_empty() || target.starts_with(t.as_str()))
            .max_by_key(|(t, _)| t.len())
            .map_or(LevelFilter::Off, |(_, l)| *l)
    }
}

impl Log for StderrLog {
    fn enabled(&self, m: &Metadata) -> bool {
        m.level() <= self.level_for(m.target())
    }
    fn log(&self, r: &Record) {
        if self.enabled(r.metadata()) {
            eprintln!("[{} {}] {}", r.level(), r.target(), r.args());
        }
    }
    fn flush(&self) {}
}

/// The rules of `spec`; a part that is no level is skipped.
fn parse(spec: &str) -> Vec<(String, LevelFilter)> {
    spec.split(',')
        .filter_map(|part| {
            let (target, level) = match part.split_once('=') {
                Some((t, l)) => (t.trim(), l.trim()),
                None => ("", part.trim()),
            };
            let level: LevelFilter = level.parse().ok()?;
            Some((target.replace('-', "_"), level))
        })
        .collect()
}

/// Installs the logger if `RUST_LOG` is set.
pub fn init() {
    let Ok(spec) = std::env::var("RUST_LOG") else {
        return;
    };
    let rules = parse(&spec);
    let max = rules
        .iter()
        .map(|(_, l)| *l)
        .max()
        .unwrap_or(LevelFilter::Off);
    if log::set_boxed_logger(Box::new(StderrLog { rules })).is_ok() {
        log::set_max_level(max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_pick_the_longest_prefix() {
        let l = StderrLog {
            rules: parse("warn,rustdds=debug,rustdds::security=trace,bogus=loud"),
        };
        assert_eq!(l.level_for("ros2_client::node"), LevelFilter::Warn);
        assert_eq!(l.level_for("rustdds::discovery"), LevelFilter::Debug);
        assert_eq!(l.level_for("rustdds::security::auth"), LevelFilter::Trace);
        assert_eq!(l.rules.len(), 3, "a part that is no level is skipped");
        assert_eq!(parse("ros2-client=info")[0].0, "ros2_client");
    }
}
