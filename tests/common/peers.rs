//! The third-party peers of `tests/peers`: the Python venv (Cyclone DDS, mcap, rosbags)
//! and the C++ Fast DDS peers.

use std::path::PathBuf;
use std::process::Command;

/// The Python interpreter with the interop peers (cyclonedds, mcap, mcap-ros2-support).
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("TRIFUSE_PYTHON") {
        return p.into();
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        venv.exists(),
        "no interop venv: run scripts/test.sh (or set TRIFUSE_PYTHON)"
    );
    venv
}

pub fn peers_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peers")
}

/// Starts a Python peer from tests/peers and waits for its "ready" line.
pub fn start_peer(script: &str, args: &[&std::ffi::OsStr]) -> std::process::Child {
    use std::io::{BufRead, BufReader};
    let mut child = Command::new(python())
        .arg(peers_dir().join(script))
        .args(args)
        .current_dir(peers_dir())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("start {script}: {e}"));
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().expect("peer stdout"))
        .read_line(&mut line)
        .expect("peer output");
    assert_eq!(line.trim(), "ready", "{script} did not start");
    child
}

/// Builds a C++ Fast DDS peer from tests/peers/NAME.cpp into `dir`.
pub fn build_fast_dds_peer(name: &str, dir: &std::path::Path) -> std::path::PathBuf {
    let exe = dir.join(name);
    let build = Command::new("g++")
        .args(["-std=c++17", "-O1"])
        .arg(peers_dir().join(format!("{name}.cpp")))
        .args(["-lfastrtps", "-lfastcdr", "-o"])
        .arg(&exe)
        .output()
        .expect("g++ (scripts/test.sh installs g++ and libfastrtps-dev)");
    assert!(
        build.status.success(),
        "building the Fast DDS peer {name}: {}",
        String::from_utf8_lossy(&build.stderr)
    );
    exe
}

/// The strings of a JSON (YAML) list, from a peer's report.
pub fn strings(v: &serde_yaml::Value) -> Vec<&str> {
    v.as_sequence()
        .expect("a list")
        .iter()
        .filter_map(serde_yaml::Value::as_str)
        .collect()
}

/// Runs a Python checker from tests/peers with `args`; fails the test with its output
/// unless it succeeds. Returns its stdout.
pub fn run_python(script: &str, args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(python())
        .arg(peers_dir().join(script))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("run {script}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{script} failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// `check_bag.py`: the bag read by Python `mcap` + `mcap-ros2-support`, and what a peer
/// received (`peer_out`, JSON lines) equal to the recorded messages field for field;
/// `frames`: the imu/data_raw count the bag must hold. Returns the checker's report.
pub fn check_bag_against_peer(
    bag: &std::path::Path,
    peer_out: &std::path::Path,
    frames: Option<u64>,
) -> String {
    let n = frames.map(|f| f.to_string());
    let mut args: Vec<&std::ffi::OsStr> = vec![bag.as_os_str(), peer_out.as_os_str()];
    if let Some(n) = &n {
        args.extend([std::ffi::OsStr::new("--frames"), std::ffi::OsStr::new(n)]);
    }
    run_python("check_bag.py", &args)
}
