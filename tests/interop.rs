//! Interop with real third-party peers, inside a private network namespace:
//! - an Eclipse Cyclone DDS subscriber (Python `cyclonedds`) receives imu/data_raw,
//!   imu/data and imu/mag from `trifuse demo`, and every message it got equals, field for
//!   field, the message recorded in the demo's bag;
//! - the bag is read by Python `mcap` + `mcap-ros2-support` with the expected counts.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn cyclone_dds_peer_and_mcap_reader_agree_with_the_demo() {
    if !common::enter_private_netns("cyclone_dds_peer_and_mcap_reader_agree_with_the_demo") {
        return;
    }
    let dir = common::tmp_dir("interop");
    let peer_out = dir.join("peer.jsonl");
    let bag = dir.join("demo.mcap");
    let py = common::python();
    let mut sub = Command::new(&py)
        .arg(common::peers_dir().join("cyclone_sub.py"))
        .arg(&peer_out)
        .arg("14")
        .current_dir(common::peers_dir())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Cyclone DDS subscriber");
    let mut line = String::new();
    BufReader::new(sub.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(line.trim(), "ready", "subscriber did not start");

    let duration = 6.0;
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["demo", "--duration", &duration.to_string(), "--record"])
        .arg(&bag)
        .output()
        .expect("run trifuse demo");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = (duration * 819.2_f64).round() as u64;
    assert!(
        stdout.contains(&format!("demo: {frames} frames, 0 lost, orientation RMSE")),
        "{stdout}"
    );
    assert!(sub.wait().unwrap().success(), "subscriber failed");

    let check = Command::new(&py)
        .arg(common::peers_dir().join("check_bag.py"))
        .arg(&bag)
        .arg(&peer_out)
        .args(["--frames", &frames.to_string()])
        .output()
        .expect("run check_bag.py");
    assert!(
        check.status.success(),
        "third-party check failed: {}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&check.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}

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
    assert_eq!(dirs.len(), 7, "bags/ holds {} bag directories", dirs.len());
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("check_library.py"))
        .args(&dirs)
        .output()
        .expect("run check_library.py");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&out.stdout));
}

/// `trifuse replay --publish` republishes a library bag on ROS 2; a Cyclone DDS peer
/// receives it and every message equals the recorded one (stamps included).
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn replay_publishes_the_recorded_messages() {
    if !common::enter_private_netns("replay_publishes_the_recorded_messages") {
        return;
    }
    let dir = common::tmp_dir("replay-publish");
    let peer_out = dir.join("peer.jsonl");
    let py = common::python();
    let mut sub = Command::new(&py)
        .arg(common::peers_dir().join("cyclone_sub.py"))
        .arg(&peer_out)
        .arg("11")
        .current_dir(common::peers_dir())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Cyclone DDS subscriber");
    let mut line = String::new();
    BufReader::new(sub.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(line.trim(), "ready");
    let bag = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/seed_tilt");
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["replay", "--rate", "2", "--publish", "--verify"])
        .arg(&bag)
        .output()
        .expect("run trifuse replay");
    let took = start.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 14.1 s of data at rate 2 takes about 7 s: the original timing, scaled.
    assert!(
        (6.0..9.5).contains(&took),
        "replay at rate 2 took {took:.2} s"
    );
    assert!(sub.wait().unwrap().success());
    let mcap = trifuse::bag_read::mcap_file(&bag).unwrap();
    let check = Command::new(&py)
        .arg(common::peers_dir().join("check_bag.py"))
        .arg(&mcap)
        .arg(&peer_out)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&check.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}
