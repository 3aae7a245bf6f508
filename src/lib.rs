//! trifuse: driver and fusion node for the ADIS16350 + HMC1043 rotation-measurement board.
//!
//! The folders are the layers (`docs/ARCHITECTURE.md`):
//! - `core`: no I/O (wire, board, calibration math, fusion, pipeline, clock, health,
//!   metrics); it imports nothing from the other layers (a unit test in `core` checks);
//! - `sim`: the virtual board (and `sim::io`, which paces it into a writer);
//! - `edge`: serial port, signals, the console log;
//! - `ros`: messages, CDR, conversion, the DDS node and its services, rcl arguments;
//! - `zenoh`: rmw_zenoh's mapping, and the node on Zenoh (cargo feature `zenoh`);
//! - `bag`: MCAP writer, reader, recover, the session recorder;
//! - `params`: the parameter table and its loader (typed settings);
//! - `offline`: tools over recordings (trial files, eval, calibrate, smooth);
//! - `app`: the one run loop, its sources and sinks, and the configurations of it.
//!
//! The CLI (`src/cli/`) is the binaries' only module.

pub mod app;
pub mod bag;
pub mod core;
pub mod edge;
pub mod iface;
pub mod offline;
pub mod params;
pub mod ros;
pub mod sim;
pub mod zenoh;

#[cfg(test)]
mod structure_tests {
    //! The architecture, checked on the sources (`docs/ARCHITECTURE.md` draws it).
    use std::path::{Path, PathBuf};

    /// The layers, lowest first: each may name only the ones before it.
    const LAYERS: [&str; 10] = [
        "core", "sim", "iface", "edge", "bag", "params", "ros", "zenoh", "offline", "app",
    ];

    /// Every `.rs` file of a layer (`src/<layer>/` or `src/<layer>.rs`), with its text.
    fn layer_files(layer: &str) -> Vec<(PathBuf, String)> {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut todo = vec![src.join(layer), src.join(format!("{layer}.rs"))];
        let mut out = Vec::new();
        while let Some(p) = todo.pop() {
            if p.is_dir() {
                todo.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
            } else if p.extension().is_some_and(|e| e == "rs") && p.is_file() {
                let text = std::fs::read_to_string(&p).unwrap();
                out.push((p, text));
            }
        }
        out
    }

    /// The code of a line, without its comment.
    fn code(line: &str) -> &str {
        line.split("//").next().unwrap_or("")
    }

    /// Each layer names only the layers below it, in its code and in its tests (so the
    /// core's tests need nothing outside the core, and there is no cycle between files of
    /// different layers).
    #[test]
    fn each_layer_names_only_the_layers_below_it() {
        let mut checked = 0;
        for (rank, layer) in LAYERS.iter().enumerate() {
            let files = layer_files(layer);
            assert!(!files.is_empty(), "no files for layer {layer}");
            for (path, text) in files {
                for (n, line) in text.lines().enumerate() {
                    // Outside string literals (a check may spell out what it forbids).
                    let line: String = code(line).split('"').step_by(2).collect();
                    for above in &LAYERS[rank + 1..] {
                        assert!(
                            !line.contains(&format!("crate::{above}")),
                            "{}:{}: layer {layer} names {above}, a layer above it: {line}",
                            path.display(),
                            n + 1
                        );
                    }
                }
                checked += 1;
            }
        }
        // Every library file belongs to a layer (a new top-level folder must be placed).
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let (mut all, mut todo) = (0, vec![src.clone()]);
        while let Some(p) = todo.pop() {
            if p.is_dir() && ![src.join("cli"), src.join("bin")].contains(&p) {
                todo.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
            } else if p.extension().is_some_and(|e| e == "rs")
                && !p.ends_with("src/lib.rs")
                && !p.ends_with("src/main.rs")
            {
                all += 1;
            }
        }
        assert_eq!(checked, all, "files outside the layers");
    }

    /// The transport-neutral layer names no transport crate.
    #[test]
    fn the_interface_layer_names_no_transport() {
        for (path, text) in layer_files("iface") {
            for (n, line) in text.lines().enumerate() {
                for t in ["ros2_client", "rustdds", "mcap", "serialport", "std::net"] {
                    assert!(
                        !code(line).contains(t),
                        "{}:{}: iface names {t}",
                        path.display(),
                        n + 1
                    );
                }
            }
        }
    }

    /// No topic is named outside the catalogue: a consumer that wrote a topic of its own
    /// (a publisher, a channel, a look-up by name) fails here.
    #[test]
    fn topics_are_named_only_in_the_catalogue() {
        let names: Vec<&str> = crate::iface::catalogue::CATALOGUE
            .iter()
            .map(|t| t.name.trim_start_matches('/'))
            .collect();
        let mut files = Vec::new();
        for layer in LAYERS.iter().chain(["cli"].iter()) {
            files.extend(layer_files(layer));
        }
        for (path, text) in files {
            if path.ends_with("iface/catalogue.rs") {
                continue;
            }
            // Tests may name what they check.
            let code_part = text.split("#[cfg(test)]").next().unwrap_or("");
            for (n, line) in code_part.lines().enumerate() {
                for lit in code(line).split('"').skip(1).step_by(2) {
                    let lit = lit.trim_start_matches('/');
                    for name in &names {
                        assert!(
                            lit != *name && !lit.ends_with(&format!("/{name}")),
                            "{}:{}: names the topic {name:?} outside the catalogue: {line}",
                            path.display(),
                            n + 1
                        );
                    }
                }
            }
        }
    }
}
