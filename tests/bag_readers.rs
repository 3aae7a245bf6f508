//! Our bags in third-party readers: every library bag in Python `mcap` +
//! `mcap-ros2-support` and in `rosbags`; a recorded bag directory's REP-2011 type hashes
//! against the ones `rosbags` computes.

mod common;

use std::process::Command;

/// Every bag of the library, read by Python `mcap` + `mcap-ros2-support` and by `rosbags`.
#[test]
#[ignore = "needs the interop venv: scripts/test.sh runs it"]
fn library_bags_open_in_third_party_readers() {
    let bags = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags");
    let mut dirs: Vec<_> = std::fs::read_dir(&bags)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    assert_eq!(dirs.len(), 8, "bags/ holds {} bag directories", dirs.len());
    let args: Vec<&std::ffi::OsStr> = dirs.iter().map(|d| d.as_os_str()).collect();
    eprintln!("{}", common::run_python("check_library.py", &args));
}

/// REP-2011 type hashes: a recorded bag directory's `metadata.yaml` (version 8) carries
/// each topic's `type_description_hash`, and `rosbags` computes the same hash for every
/// type on its own (ROS 2 Jazzy type store; the bag's definition for trifuse_msgs).
#[test]
#[ignore = "needs the interop venv: scripts/test.sh runs it"]
fn recorded_type_hashes_equal_rosbags() {
    let dir = common::tmp_dir("type-hashes");
    let bag = dir.join("hashes");
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "demo",
            "--no-publish",
            "--duration",
            "2",
            "--speed",
            "20",
            "--record",
        ])
        .arg(&bag)
        .output()
        .expect("run trifuse demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = common::run_python("check_hashes.py", &[bag.as_os_str()]);
    // The recording holds the published types and the serial chunks.
    for t in [
        "sensor_msgs/msg/Imu RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
        "sensor_msgs/msg/MagneticField RIHS01_",
        "trifuse_msgs/msg/SerialChunk RIHS01_",
        "diagnostic_msgs/msg/DiagnosticArray RIHS01_",
    ] {
        assert!(stdout.contains(t), "{t} missing:\n{stdout}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
