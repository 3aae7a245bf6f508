//! The node against real third-party DDS peers, each test inside a private network
//! namespace: Cyclone DDS (Python `cyclonedds`) and Fast DDS (C++) subscribers receive
//! what `trifuse demo`, `replay --publish` and `trifuse filter` publish, and it equals
//! the recorded bag field for field; `/clock`, `/tf`, NED, namespaces, `/diagnostics`.

mod common;

use std::process::Command;

#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn cyclone_dds_peer_and_mcap_reader_agree_with_the_demo() {
    if !common::enter_private_netns("cyclone_dds_peer_and_mcap_reader_agree_with_the_demo") {
        return;
    }
    let dir = common::tmp_dir("interop");
    let peer_out = dir.join("peer.jsonl");
    let bag = dir.join("demo.mcap");
    let mut sub = common::start_peer("cyclone_sub.py", &[peer_out.as_os_str(), "14".as_ref()]);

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

    let report = common::check_bag_against_peer(&bag, &peer_out, Some(frames));

    eprintln!("{report}");
    let _ = std::fs::remove_dir_all(&dir);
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
    let mut sub = common::start_peer("cyclone_sub.py", &[peer_out.as_os_str(), "11".as_ref()]);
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
    let mcap = trifuse::bag::reader::mcap_files(&bag).unwrap().remove(0);
    let report = common::check_bag_against_peer(&mcap, &peer_out, None);
    eprintln!("{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `use_sim_time`: stamps follow a real peer's `/clock`, stay monotonic when it jumps
/// back, follow it when it jumps forward, and the jumps show in /diagnostics.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn sim_time_follows_clock_through_jumps() {
    if !common::enter_private_netns("sim_time_follows_clock_through_jumps") {
        return;
    }
    let dir = common::tmp_dir("simtime");
    let params = dir.join("p.yaml");
    std::fs::write(
        &params,
        "trifuse:\n  ros__parameters:\n    use_sim_time: true\n",
    )
    .unwrap();
    let mut clock = common::start_peer("clock_pub.py", &["12".as_ref()]);
    let bag = dir.join("simtime.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["demo", "--duration", "10", "--params-file"])
        .arg(&params)
        .arg("--record")
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    clock.kill().ok();
    clock.wait().ok();
    let msgs = trifuse::bag::reader::BagReader::open(&bag)
        .unwrap()
        .messages(false)
        .unwrap();
    let stamps = common::imu_raw_stamps(&bag);
    assert!(stamps.len() > 5000, "{} samples", stamps.len());
    assert!(
        stamps.windows(2).all(|w| w[1] > w[0]),
        "stamps not monotonic"
    );
    // Sim time, not the system clock: 1000 s plus at most 12 s, with the net +400 s of
    // the two jumps at the end (the 100 s step back is held, the 500 s step forward followed).
    assert!(
        stamps.iter().all(|t| (1000.0..1420.0).contains(t)),
        "{:?} .. {:?}",
        stamps.first(),
        stamps.last()
    );
    assert!(
        *stamps.last().unwrap() > 1400.0,
        "forward jump not followed: {}",
        stamps.last().unwrap()
    );
    let jumps: Vec<u64> = msgs
        .iter()
        .filter(|m| m.topic == "/diagnostics")
        .map(|m| {
            trifuse::iface::cdr::from_cdr::<trifuse::iface::msgs::DiagnosticArray>(&m.data).unwrap()
        })
        .filter(|d| d.status[0].name == "trifuse: board")
        .filter_map(|d| {
            d.status[0]
                .values
                .iter()
                .find(|kv| kv.key == "host_clock_jumps")
                .and_then(|kv| kv.value.parse().ok())
        })
        .collect();
    assert_eq!(
        jumps.last().copied(),
        Some(2),
        "jumps seen in /diagnostics: {jumps:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `publish_tf: true` with `world_frame: ned`: a Cyclone DDS peer gets `/tf`
/// (fixed_frame -> frame_id) at 1/8 of the imu/data rate with the same rotation as
/// imu/data, and the NED/FRD specific force at rest points along -z.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn tf_and_ned_frames_reach_a_cyclone_peer() {
    use serde_yaml::Value as Y;
    if !common::enter_private_netns("tf_and_ned_frames_reach_a_cyclone_peer") {
        return;
    }
    let dir = common::tmp_dir("tf");
    let params = common::params_with(
        &dir,
        &[
            ("publish_tf: false", "publish_tf: true"),
            ("world_frame: enu", "world_frame: ned"),
            ("fixed_frame: odom", "fixed_frame: map"),
        ],
    );
    let sub = common::start_peer("tf_sub.py", &["9".as_ref()]);
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "demo",
            "--scenario",
            "standstill",
            "--duration",
            "8",
            "--params-file",
        ])
        .arg(&params)
        .arg("--record")
        .arg(dir.join("demo.mcap"))
        .output()
        .expect("run trifuse demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer = sub.wait_with_output().expect("tf_sub.py");
    let stdout = String::from_utf8_lossy(&peer.stdout);
    eprintln!("{stdout}");
    let line = stdout.lines().last().expect("peer output");
    let r: Y = serde_yaml::from_str(line).expect("json");
    let (tf, data, matched) = (
        r["tf"].as_u64().unwrap(),
        r["imu_data"].as_u64().unwrap(),
        r["matched"].as_u64().unwrap(),
    );
    assert!(tf > 400, "only {tf} transforms");
    assert!(
        (data / 8).abs_diff(tf) < data / 40 + 10,
        "{tf} transforms for {data} imu/data"
    );
    assert!(matched * 10 >= tf * 9, "{matched} of {tf} matched imu/data");
    assert_eq!(
        r["max_diff"].as_f64(),
        Some(0.0),
        "tf rotation != imu/data orientation"
    );
    assert_eq!(r["parents"][0].as_str(), Some("map"));
    assert_eq!(r["children"][0].as_str(), Some("imu_link"));
    let az = r["mean_acc"][2].as_f64().unwrap();
    assert!((az + 9.81).abs() < 0.1, "NED/FRD specific force z {az}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trifuse filter` as a drop-in for imu_filter_madgwick: a Cyclone DDS peer plays
/// another driver (imu/data_raw 200 Hz, imu/mag 50 Hz, tilted and turning) under
/// `/other`; trifuse (namespace from `--ros-args -r __ns:=/other`) answers on
/// imu/data with the true orientation and the other fields unchanged.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn filter_mode_serves_another_driver() {
    use serde_yaml::Value as Y;
    if !common::enter_private_netns("filter_mode_serves_another_driver") {
        return;
    }
    use std::io::BufRead;
    // With the live view too: a Foxglove client sees the filter's imu/data.
    let mut filter = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "filter",
            "--foxglove",
            "127.0.0.1:0",
            "--ros-args",
            "-r",
            "__ns:=/other",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse filter");
    let mut err = std::io::BufReader::new(filter.stderr.take().unwrap());
    let mut ferr = String::new();
    let url = loop {
        let mut line = String::new();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "no live view: {ferr}"
        );
        ferr.push_str(&line);
        if let Some(rest) = line.split("Foxglove live view on ").nth(1) {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    let view = Command::new("node")
        .arg(common::peers_dir().join("foxglove/client.mjs"))
        .args([url.as_str(), "7", "/dev/null"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("node: the Foxglove client");
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("imu_pub.py"))
        .args(["/other", "8"])
        .current_dir(common::peers_dir())
        .output()
        .expect("run imu_pub.py");
    // SAFETY: kill(2) of our own child: SIGINT ends the filter node cleanly.
    unsafe { libc::kill(filter.id() as i32, libc::SIGINT) };
    let status = filter.wait().expect("trifuse filter");
    std::io::Read::read_to_string(&mut err, &mut ferr).unwrap();
    assert!(status.success(), "filter node failed: {ferr}");
    let v = view.wait_with_output().unwrap();
    let vs: Y = serde_yaml::from_str(String::from_utf8_lossy(&v.stdout).trim()).expect("json");
    assert!(
        vs["counts"]["/other/imu/data"].as_u64().unwrap_or(0) > 500,
        "the live view: {vs:?}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "peer failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}{ferr}");
    let r: Y = serde_yaml::from_str(stdout.trim()).expect("json");
    let (sent, got) = (r["sent"].as_u64().unwrap(), r["received"].as_u64().unwrap());
    // Discovery takes the first few hundred ms; after that nothing should be lost.
    assert!(
        got * 10 >= sent * 8,
        "{got} imu/data for {sent} imu/data_raw"
    );
    assert!(r["scored"].as_u64().unwrap() > 800);
    let worst = r["max_error_deg"].as_f64().unwrap();
    assert!(worst < 1.0, "orientation error up to {worst} deg");
    assert_eq!(r["same_fields"].as_bool(), Some(true));
    assert!(ferr.contains("imu/data out"), "{ferr}");
}

/// Two boards on one host under two namespaces (`-r __ns:=/left`, `/right`), at the same
/// time: a Cyclone DDS subscriber per namespace receives only its own node's messages
/// (every one equals a message of that node's bag, field for field), and enough of them.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn two_nodes_in_two_namespaces_do_not_collide() {
    if !common::enter_private_netns("two_nodes_in_two_namespaces_do_not_collide") {
        return;
    }
    let dir = common::tmp_dir("two_ns");
    let mut subs = Vec::new();
    for ns in ["left", "right"] {
        let out = dir.join(format!("{ns}.jsonl"));
        subs.push((
            ns,
            out.clone(),
            common::start_peer(
                "cyclone_sub.py",
                &[out.as_os_str(), "12".as_ref(), format!("/{ns}").as_ref()],
            ),
        ));
    }
    let demos: Vec<_> = [("left", "seed_tilt", "1"), ("right", "fast_rotation", "2")]
        .iter()
        .map(|(ns, scenario, seed)| {
            let child = Command::new(env!("CARGO_BIN_EXE_trifuse"))
                .args([
                    "demo",
                    "--duration",
                    "6",
                    "--scenario",
                    scenario,
                    "--seed",
                    seed,
                ])
                .arg("--record")
                .arg(dir.join(format!("{ns}.mcap")))
                .args(["--ros-args", "-r", &format!("__ns:=/{ns}")])
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("start trifuse demo");
            (*ns, child)
        })
        .collect();
    for (ns, d) in demos {
        let o = d.wait_with_output().unwrap();
        assert!(
            o.status.success(),
            "{ns}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    for (ns, out, sub) in subs {
        assert!(
            sub.wait_with_output().unwrap().status.success(),
            "{ns} subscriber"
        );
        let report =
            common::check_bag_against_peer(&dir.join(format!("{ns}.mcap")), &out, Some(4915));
        eprintln!("{ns}: {report}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A Fast DDS (eProsima, C++, Debian's libfastrtps-dev) subscriber built by this test
/// receives imu/data_raw, imu/data, imu/mag and imu/temperature from `trifuse demo`;
/// every message it got equals the bag's, field for field (check_bag.py).
#[test]
#[ignore = "needs libfastrtps-dev, the interop venv and unshare: scripts/test.sh runs it"]
fn fast_dds_peer_agrees_with_the_demo() {
    use std::io::BufRead;
    if !common::enter_private_netns("fast_dds_peer_agrees_with_the_demo") {
        return;
    }
    let dir = common::tmp_dir("fastdds");
    let exe = common::build_fast_dds_peer("fastdds_sub", &dir);
    let peer_out = dir.join("peer.jsonl");
    let mut sub = Command::new(&exe)
        .arg(&peer_out)
        .arg("14")
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("start the Fast DDS peer");
    let mut lines = std::io::BufReader::new(sub.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().and_then(Result::ok).as_deref(), Some("ready"));
    let bag = dir.join("demo.mcap");
    common::run_demo(&["--duration", "6"], &bag);
    assert!(sub.wait().unwrap().success(), "Fast DDS peer failed");
    let received = lines.next().and_then(Result::ok).unwrap_or_default();
    let report = common::check_bag_against_peer(&bag, &peer_out, Some(4915));
    eprintln!("{received}: {report}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// /diagnostics reaches a Cyclone DDS peer and reflects faults injected on the virtual
/// board's link (`demo --corrupt`: bit errors, dropped bytes, noise, outages): warnings
/// naming link errors, CRC errors and lost frames counted.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn diagnostics_reach_a_peer_and_reflect_link_faults() {
    use serde_yaml::Value as Y;
    if !common::enter_private_netns("diagnostics_reach_a_peer_and_reflect_link_faults") {
        return;
    }
    let dir = common::tmp_dir("diag");
    let sub = common::start_peer("diag_sub.py", &["11".as_ref()]);
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["demo", "--corrupt", "--duration", "9", "--record"])
        .arg(dir.join("demo.mcap"))
        .output()
        .expect("run trifuse demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer = sub.wait_with_output().expect("diag_sub.py");
    let stdout = String::from_utf8_lossy(&peer.stdout);
    let line = stdout.lines().last().expect("peer output");
    eprintln!("{line}");
    let r: Y = serde_yaml::from_str(line).expect("json");
    let reports = r["counts"]["trifuse: board"].as_u64().unwrap_or(0);
    assert!(reports >= 6, "{reports} board reports in 9 s");
    // The middleware's own status beside the link's: DDS reports its security (off).
    let security = r["counts"]["trifuse: security"].as_u64().unwrap_or(0);
    assert!(security >= 6, "{security} security reports in 9 s: {line}");
    let warned = common::strings(&r["messages"])
        .iter()
        .any(|m| m.contains("link errors"));
    assert!(warned, "no warning about link errors: {line}");
    let n = |k: &str| {
        r["last"][k]
            .as_str()
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0)
    };
    assert!(n("crc_errors") > 0 && n("lost_frames") > 0, "{line}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every DDS test re-executes itself by name in a private namespace: a name that
/// matches no test (a renamed test still passing its old name) would run nothing and
/// pass. The re-execution checks that exactly one test ran.
#[test]
fn a_name_that_matches_no_test_fails_the_reexecution() {
    let none = "running 0 tests\n\ntest result: ok. 0 passed; 0 failed; 0 ignored; 0 measured; 31 filtered out; finished in 0.00s\n";
    let one = "running 1 test\ntest x ... ok\n\ntest result: ok. 1 passed; 0 failed; 0 ignored; 0 measured; 30 filtered out; finished in 1.20s\n";
    assert!(common::ran_exactly_one(none).is_err());
    assert!(common::ran_exactly_one(one).is_ok());
    assert!(common::ran_exactly_one("no summary at all").is_err());
    // And for real, where a namespace can be made: the re-execution of a name no test
    // has panics instead of passing.
    if !common::in_private_netns() {
        let r = std::panic::catch_unwind(|| common::enter_private_netns("no_test_is_named_this"));
        assert!(r.is_err(), "re-executing a name that runs nothing passed");
    }
}
