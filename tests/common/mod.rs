//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// True when this process sees no network interface but loopback (a private namespace).
pub fn in_private_netns() -> bool {
    // /proc/self/net follows the network namespace (/sys/class/net follows the mount).
    match std::fs::read_to_string("/proc/self/net/dev") {
        Ok(t) => t.lines().skip(2).all(|l| l.trim_start().starts_with("lo:")),
        Err(_) => false,
    }
}

/// Runs `test_name` of this test binary again inside a fresh network namespace with
/// multicast on loopback, so DDS discovery can never leave the machine. Returns true
/// when the caller is already inside one and should do the work itself.
pub fn enter_private_netns(test_name: &str) -> bool {
    if in_private_netns() {
        return true;
    }
    assert!(
        std::env::var_os("TRIFUSE_IN_NETNS").is_none(),
        "re-executed but still not in a private network namespace"
    );
    let exe = std::env::current_exe().expect("test binary path");
    let setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let status = Command::new("unshare")
        .env("TRIFUSE_IN_NETNS", "1")
        .args(["-n", "sh", "-c", setup])
        .arg(&exe)
        .args([test_name, "--exact", "--include-ignored", "--nocapture", "--test-threads=1"])
        .status()
        .expect("unshare (util-linux) must be installed; DDS tests refuse to run outside a private network namespace");
    assert!(
        status.success(),
        "{test_name} failed inside its private network namespace"
    );
    false
}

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

pub fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("trifuse-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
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

/// Runs `trifuse demo ARGS --record BAG` to the end; fails the test with the demo's
/// stderr if it fails. Returns its stdout.
pub fn run_demo(args: &[&str], bag: &std::path::Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .arg("demo")
        .args(args)
        .arg("--record")
        .arg(bag)
        .output()
        .expect("run trifuse demo");
    assert!(
        out.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Messages on `topic` in a bag (complete, strict read).
pub fn count_messages(bag: &std::path::Path, topic: &str) -> u64 {
    trifuse::bag::reader::BagReader::open(bag)
        .expect("open the bag")
        .messages(false)
        .expect("read the bag")
        .iter()
        .filter(|m| m.topic == topic)
        .count() as u64
}

/// `<exe> sim --pty <args>` in the background (the virtual board on a pseudo-terminal),
/// and the terminal's path, which it prints first.
pub fn start_sim_pty(exe: &std::path::Path, args: &[&str]) -> (std::process::Child, String) {
    let mut sim = Command::new(exe)
        .args(["sim", "--pty"])
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start trifuse sim --pty");
    let mut path = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(sim.stdout.take().expect("sim stdout")),
        &mut path,
    )
    .expect("the pty path");
    (sim, path.trim().to_string())
}
