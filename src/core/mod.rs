//! The pure core: no I/O, no simulator, ROS, bag or parameter loading (the test below
//! reads the sources and checks). Everything the live port, the virtual board and
//! replay share.

pub mod board;
pub mod calib;
pub mod clock;
pub mod device;
pub mod diagnostics;
pub mod fusion;
pub mod lifecycle;
pub mod link;
pub mod metrics;
pub mod output;
pub mod pipeline;
pub mod rng;
pub mod wire;

#[cfg(test)]
mod tests {
    /// The layer rule, checked on the sources: no core file (outside its tests) names a
    /// module of another layer, or does I/O.
    #[test]
    fn the_core_imports_no_other_layer_and_does_no_io() {
        let forbidden = [
            "crate::app",
            "crate::bag",
            "crate::edge",
            "crate::offline",
            "crate::params",
            "crate::ros",
            "crate::sim",
            "std::fs",
            "std::net",
            "std::process",
            "std::thread",
            "std::io::Read",
            "serialport",
            "mcap::",
            "ros2_client",
            "rustdds",
        ];
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/core");
        let mut files = vec![root.clone()];
        let mut checked = 0;
        while let Some(p) = files.pop() {
            if p.is_dir() {
                files.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
                continue;
            }
            if p.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            // The tests too (they need nothing outside the core), but for this check's
            // own, which reads the sources and spells out what it forbids.
            let code = if p.ends_with("core/mod.rs") {
                text.split("#[cfg(test)]").next().unwrap_or("")
            } else {
                &text
            };
            for (n, line) in code.lines().enumerate() {
                let line = line.split("//").next().unwrap_or("");
                for f in forbidden {
                    assert!(
                        !line.contains(f),
                        "{}:{}: the core names {f}: {line}",
                        p.display(),
                        n + 1
                    );
                }
            }
            checked += 1;
        }
        assert!(checked > 20, "only {checked} core files found");
    }
}
