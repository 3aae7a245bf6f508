//! Interop with real third-party peers, inside a private network namespace:
//! - an Eclipse Cyclone DDS subscriber (Python `cyclonedds`) receives imu/data_raw,
//!   imu/data and imu/mag from `trifuse demo`, and every message it got equals, field for
//!   field, the message recorded in the demo's bag;
//! - the bag is read by Python `mcap` + `mcap-ros2-support` with the expected counts.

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
    let py = common::python();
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
    assert_eq!(dirs.len(), 8, "bags/ holds {} bag directories", dirs.len());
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
    let mcap = trifuse::bag::reader::mcap_file(&bag).unwrap();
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
    let r = trifuse::bag::reader::BagReader::open(&bag).unwrap();
    let msgs = r.messages(false).unwrap();
    let stamps: Vec<f64> = msgs
        .iter()
        .filter(|m| m.topic == "/imu/data_raw")
        .map(|m| {
            trifuse::ros::msgs::from_cdr::<trifuse::ros::msgs::Imu>(&m.data)
                .unwrap()
                .header
                .stamp
                .as_secs_f64()
        })
        .collect();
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
            trifuse::ros::msgs::from_cdr::<trifuse::ros::msgs::DiagnosticArray>(&m.data).unwrap()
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

/// The std_srvs/Trigger services answer a real client: a Cyclone DDS (Python) client
/// speaking rmw_cyclonedds's request/reply mapping (`service_mapping: cyclone`) calls
/// `~/reset` and `~/calibrate_gyro` on `trifuse demo` (the standstill scenario).
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn trigger_services_answer_a_cyclone_client() {
    if !common::enter_private_netns("trigger_services_answer_a_cyclone_client") {
        return;
    }
    let dir = common::tmp_dir("services");
    let params = params_with(
        &dir,
        &[("service_mapping: enhanced", "service_mapping: cyclone")],
    );
    let demo = standstill_demo(&dir, 20, Some(&params));
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("trigger_client.py"))
        .args(["/trifuse/reset", "10", "/trifuse/calibrate_gyro", "12"])
        .current_dir(common::peers_dir())
        .output()
        .expect("run trigger_client.py");
    let demo_err = stop_demo(demo);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "client failed: {stdout}{}\ndemo: {}",
        String::from_utf8_lossy(&out.stderr),
        demo_err
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert!(
        lines[0].contains("\"service\": \"/trifuse/reset\"")
            && lines[0].contains("\"success\": true")
            && lines[0].contains("filter restarted"),
        "{}",
        lines[0]
    );
    // A new standstill window (2 s) is measured before the reply.
    assert!(
        lines[1].contains("\"service\": \"/trifuse/calibrate_gyro\"")
            && lines[1].contains("\"success\": true")
            && lines[1].contains("gyro offset ["),
        "{}",
        lines[1]
    );
    let secs: f64 = lines[1]
        .rsplit("\"seconds\": ")
        .next()
        .and_then(|s| s.trim_end_matches('}').parse().ok())
        .expect("seconds");
    assert!(
        secs >= 1.9,
        "calibrate_gyro answered after {secs} s, before its window"
    );
    eprintln!("{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The parameter services answer a real client: a Cyclone DDS (Python) client speaking
/// rmw_cyclonedds's mapping lists, gets, describes (description and range) and sets
/// parameters on `trifuse demo`; bad values are refused with their reason, a good one
/// changes the published frame_id, and the change is logged on /rosout.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn parameter_services_answer_a_cyclone_client() {
    use serde_yaml::Value as Y;
    if !common::enter_private_netns("parameter_services_answer_a_cyclone_client") {
        return;
    }
    let dir = common::tmp_dir("params");
    let params = params_with(
        &dir,
        &[("service_mapping: enhanced", "service_mapping: cyclone")],
    );
    let demo = standstill_demo(&dir, 25, Some(&params));
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("param_client.py"))
        .arg("/trifuse")
        .current_dir(common::peers_dir())
        .output()
        .expect("run param_client.py");
    let demo_err = stop_demo(demo);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "client failed: {stdout}{}\ndemo: {}",
        String::from_utf8_lossy(&out.stderr),
        demo_err
    );
    eprintln!("{stdout}");
    // JSON is YAML.
    let r: Y = serde_yaml::from_str(&stdout).expect("client output");
    let listed = strings(&r["list"]);
    for s in trifuse::params::specs() {
        assert!(listed.contains(&s.name), "{} not listed", s.name);
    }
    let get = &r["get"];
    assert_eq!(get["frame_id"][0].as_u64(), Some(4));
    assert_eq!(get["frame_id"][1].as_str(), Some("imu_link"));
    assert_eq!(get["gyro_range_dps"][1].as_i64(), Some(300));
    assert_eq!(get["mounting_rpy_deg"][0].as_u64(), Some(8));
    assert_eq!(get["no_such_parameter"][0].as_u64(), Some(0));
    let d = &r["describe"];
    assert!(d[0]["description"].as_str().unwrap().contains("standstill"));
    assert_eq!(d[0]["float_range"][0][0].as_f64(), Some(0.1));
    assert_eq!(d[0]["float_range"][0][1].as_f64(), Some(3600.0));
    assert_eq!(d[0]["read_only"].as_bool(), Some(true));
    assert_eq!(d[1]["read_only"].as_bool(), Some(false));
    let set = r["set"].as_sequence().unwrap();
    let ok = |i: usize| set[i][0].as_bool().unwrap();
    let reason = |i: usize| set[i][1].as_str().unwrap().to_string();
    assert!(ok(0), "frame_id refused: {}", reason(0));
    assert!(
        !ok(1) && reason(1).contains("orientation_stddev"),
        "{}",
        reason(1)
    );
    assert!(!ok(2) && reason(2).contains("read-only"), "{}", reason(2));
    assert!(
        !ok(3) && reason(3).contains("unknown parameter"),
        "{}",
        reason(3)
    );
    assert!(ok(4), "integer array refused: {}", reason(4));
    assert_eq!(r["get_after"].as_str(), Some("base_imu"));
    let frames = strings(&r["frame_ids_seen"]);
    assert!(
        frames.contains(&"base_imu"),
        "published frame_ids {frames:?}"
    );
    let logs = strings(&r["rosout"]);
    assert!(
        logs.iter().any(|l| l.contains("parameter frame_id set to")),
        "/rosout: {logs:?}"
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
    let params = params_with(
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
    let filter = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["filter", "--ros-args", "-r", "__ns:=/other"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse filter");
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("imu_pub.py"))
        .args(["/other", "8"])
        .current_dir(common::peers_dir())
        .output()
        .expect("run imu_pub.py");
    // SAFETY: kill(2) of our own child: SIGINT ends the filter node cleanly.
    unsafe { libc::kill(filter.id() as i32, libc::SIGINT) };
    let f = filter.wait_with_output().expect("trifuse filter");
    let ferr = String::from_utf8_lossy(&f.stderr);
    assert!(f.status.success(), "filter node failed: {ferr}");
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
        let check = Command::new(common::python())
            .arg(common::peers_dir().join("check_bag.py"))
            .arg(dir.join(format!("{ns}.mcap")))
            .arg(&out)
            .args(["--frames", "4915"])
            .output()
            .expect("run check_bag.py");
        assert!(
            check.status.success(),
            "{ns}: {}{}",
            String::from_utf8_lossy(&check.stdout),
            String::from_utf8_lossy(&check.stderr)
        );
        eprintln!("{ns}: {}", String::from_utf8_lossy(&check.stdout));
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
    let check = Command::new(common::python())
        .arg(common::peers_dir().join("check_bag.py"))
        .arg(&bag)
        .arg(&peer_out)
        .args(["--frames", "4915"])
        .output()
        .expect("run check_bag.py");
    assert!(
        check.status.success(),
        "Fast DDS peer vs bag: {}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    eprintln!("{received}: {}", String::from_utf8_lossy(&check.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Trigger services with the default `service_mapping: enhanced` answer a Fast DDS
/// (C++) client that speaks rmw_fastrtps's request/reply mapping.
#[test]
#[ignore = "needs libfastrtps-dev and unshare: scripts/test.sh runs it"]
fn trigger_services_answer_a_fast_dds_client() {
    if !common::enter_private_netns("trigger_services_answer_a_fast_dds_client") {
        return;
    }
    let dir = common::tmp_dir("fastdds_srv");
    let exe = common::build_fast_dds_peer("fastdds_trigger", &dir);
    let demo = standstill_demo(&dir, 20, None);
    let out = Command::new(&exe)
        .args(["/trifuse/reset", "10", "/trifuse/calibrate_gyro", "12"])
        .output()
        .expect("run the Fast DDS client");
    let demo_err = stop_demo(demo);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "Fast DDS client failed: {stdout}{}\ndemo: {}",
        String::from_utf8_lossy(&out.stderr),
        demo_err
    );
    eprintln!("{stdout}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert!(
        lines[0].contains("\"success\": true") && lines[0].contains("filter restarted"),
        "{}",
        lines[0]
    );
    assert!(
        lines[1].contains("\"success\": true") && lines[1].contains("gyro offset ["),
        "{}",
        lines[1]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The parameter services with the default `service_mapping: enhanced` answer a Fast
/// DDS (C++) client on rmw_fastrtps's mapping: get, a runtime set that takes, a set of a
/// read-only parameter that is refused with the reason, and the new value read back.
#[test]
#[ignore = "needs libfastrtps-dev and unshare: scripts/test.sh runs it"]
fn parameter_services_answer_a_fast_dds_client() {
    use serde_yaml::Value as Y;
    if !common::enter_private_netns("parameter_services_answer_a_fast_dds_client") {
        return;
    }
    let dir = common::tmp_dir("fastdds_params");
    let exe = common::build_fast_dds_peer("fastdds_params", &dir);
    let demo = standstill_demo(&dir, 20, None);
    let out = Command::new(&exe)
        .args(["/trifuse", "12"])
        .output()
        .expect("run the Fast DDS client");
    let demo_err = stop_demo(demo);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "Fast DDS client failed: {stdout}{}\ndemo: {}",
        String::from_utf8_lossy(&out.stderr),
        demo_err
    );
    eprintln!("{stdout}");
    let calls: Vec<Y> = stdout
        .lines()
        .map(|l| serde_yaml::from_str(l).expect("json line"))
        .collect();
    assert_eq!(calls.len(), 4, "{stdout}");
    let got = &calls[0]["values"];
    assert_eq!(
        got[0][0].as_u64(),
        Some(4),
        "frame_id is a string: {stdout}"
    );
    assert_eq!(got[0][1].as_str(), Some("imu_link"));
    assert_eq!(got[1][0].as_u64(), Some(2), "gyro_range_dps is an integer");
    assert_eq!(got[1][1].as_i64(), Some(300));
    let set = |i: usize| {
        (
            calls[i]["results"][0][0].as_bool(),
            calls[i]["results"][0][1].as_str().unwrap_or("").to_string(),
        )
    };
    assert_eq!(set(1).0, Some(true), "frame_id refused: {}", set(1).1);
    assert_eq!(set(2).0, Some(false));
    assert!(set(2).1.contains("read-only"), "{}", set(2).1);
    assert_eq!(calls[3]["values"][0][1].as_str(), Some("fast_imu"));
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
    let warned = strings(&r["messages"])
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

/// config/trifuse.yaml with `edits` (whole-line substitutions), written into `dir`.
fn params_with(dir: &std::path::Path, edits: &[(&str, &str)]) -> std::path::PathBuf {
    let mut yaml = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trifuse.yaml"),
    )
    .unwrap();
    for (from, to) in edits {
        assert!(
            yaml.contains(from),
            "config/trifuse.yaml has no line {from:?}"
        );
        yaml = yaml.replace(from, to);
    }
    let p = dir.join("params.yaml");
    std::fs::write(&p, yaml).unwrap();
    p
}

/// `trifuse demo` of the standstill scenario in the background, recording into `dir`.
fn standstill_demo(
    dir: &std::path::Path,
    seconds: u32,
    params: Option<&std::path::Path>,
) -> std::process::Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trifuse"));
    c.args([
        "demo",
        "--scenario",
        "standstill",
        "--duration",
        &seconds.to_string(),
    ]);
    if let Some(p) = params {
        c.arg("--params-file").arg(p);
    }
    c.arg("--record")
        .arg(dir.join("demo.mcap"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse demo")
}

/// Stops a background demo; returns what it wrote on stderr.
fn stop_demo(mut demo: std::process::Child) -> String {
    let _ = demo.kill();
    demo.wait_with_output()
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .unwrap_or_default()
}

/// The strings of a JSON (YAML) list, from a peer's report.
fn strings(v: &serde_yaml::Value) -> Vec<&str> {
    v.as_sequence()
        .expect("a list")
        .iter()
        .filter_map(serde_yaml::Value::as_str)
        .collect()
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
    let check = Command::new(common::python())
        .arg(common::peers_dir().join("check_hashes.py"))
        .arg(&bag)
        .output()
        .expect("run check_hashes.py");
    let stdout = String::from_utf8_lossy(&check.stdout);
    assert!(
        check.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&check.stderr)
    );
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

/// Managed node (`lifecycle: true`): a Cyclone DDS client walks the transitions as
/// `ros2 lifecycle set` would. The node starts unconfigured and publishes nothing until
/// it is active; an invalid transition is refused; deactivate stops the topics;
/// shutdown ends the process cleanly. Recording follows the active state, and the bag
/// replays exactly.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn lifecycle_transitions_from_a_cyclone_client() {
    if !common::enter_private_netns("lifecycle_transitions_from_a_cyclone_client") {
        return;
    }
    let dir = common::tmp_dir("lifecycle");
    let params = params_with(
        &dir,
        &[
            ("service_mapping: enhanced", "service_mapping: cyclone"),
            ("lifecycle: false", "lifecycle: true"),
        ],
    );
    // The virtual board on a pseudo-terminal, and the node on it as on a real port.
    let (mut sim, pty) = common::start_sim_pty(
        env!("CARGO_BIN_EXE_trifuse").as_ref(),
        &["--duration", "60", "--scenario", "standstill"],
    );
    let bag = dir.join("managed.mcap");
    let node = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["run", "--port", &pty, "--params-file"])
        .arg(&params)
        .arg("--record")
        .arg(&bag)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse run");
    let steps = [
        "get_state",
        "available",
        "change:3:", // activate while unconfigured: refused
        "change:1:", // configure
        "get_state",
        "sleep:1.5",         // inactive: nothing published
        "change:0:activate", // by label, as `ros2 lifecycle set /trifuse activate`
        "sleep:3",
        "change:4:", // deactivate
        "sleep:1",
        "sleep:1.5", // inactive again: the count must not move
        "change:2:", // cleanup
        "get_state",
        "graph",
        "change:0:shutdown",
    ];
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("lifecycle_client.py"))
        .arg("/trifuse")
        .args(steps)
        .current_dir(common::peers_dir())
        .output()
        .expect("run lifecycle_client.py");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    // Shutdown ends the node by itself, cleanly.
    let mut demo = node;
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = demo.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed().as_secs() > 10 {
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let demo_err = stop_demo(demo);
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(
        out.status.success(),
        "client failed: {stdout}{}\nnode: {demo_err}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        status.is_some_and(|s| s.success()),
        "the node did not exit cleanly after shutdown ({status:?}): {demo_err}"
    );
    let lines: Vec<serde_yaml::Value> = stdout
        .lines()
        .map(|l| serde_yaml::from_str(l).expect("JSON line"))
        .collect();
    assert_eq!(lines.len(), steps.len() + 1, "{stdout}");
    let imu = |i: usize| lines[i]["imu"].as_u64().unwrap();
    let state = |i: usize| lines[i]["state"][1].as_str().unwrap().to_string();
    let ok = |i: usize| lines[i]["success"].as_bool().unwrap();
    assert_eq!(state(0), "unconfigured", "{stdout}");
    let avail: Vec<String> = lines[1]["transitions"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|t| t[1].as_str().unwrap().to_string())
        .collect();
    assert_eq!(avail, ["configure", "shutdown"], "{stdout}");
    assert!(
        !ok(2),
        "activate from unconfigured must be refused: {stdout}"
    );
    assert!(ok(3), "configure: {stdout}");
    assert_eq!(state(4), "inactive");
    assert_eq!(imu(5), 0, "published while inactive: {stdout}");
    assert!(ok(6), "activate: {stdout}");
    // 3 s active at 819.2 Hz: most of the 2458 samples arrive.
    assert!(imu(7) > 1500, "active for 3 s: {stdout}");
    assert!(ok(8), "deactivate: {stdout}");
    assert_eq!(imu(10), imu(9), "published after deactivate: {stdout}");
    assert!(ok(11), "cleanup: {stdout}");
    assert_eq!(state(12), "unconfigured");
    assert_eq!(
        lines[13]["transitions"].as_sequence().unwrap().len(),
        7,
        "the whole graph: {stdout}"
    );
    assert!(ok(14), "shutdown: {stdout}");
    // Each accepted transition gives two events: into the transition state, then out.
    let events: Vec<(String, String)> = lines[15]["events"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e[2].as_str().unwrap().to_string(),
                e[3].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want = [
        ("unconfigured", "configuring"),
        ("configuring", "inactive"),
        ("inactive", "activating"),
        ("activating", "active"),
        ("active", "deactivating"),
        ("deactivating", "inactive"),
        ("inactive", "cleaningup"),
        ("cleaningup", "unconfigured"),
        ("unconfigured", "shuttingdown"),
        ("shuttingdown", "finalized"),
    ];
    let want: Vec<(String, String)> = want
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert_eq!(events, want, "{stdout}");
    assert!(demo_err.contains("lifecycle: refused"), "{demo_err}");
    // Recording follows the active state: 3 s of samples, and the bag replays exactly.
    let n = common::count_messages(&bag, "/imu/data_raw");
    assert!(
        (2000..3400).contains(&n),
        "{n} samples recorded for about 3 s active"
    );
    let replay = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["replay", "--verify"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two nodes with the same fully qualified name: each sees the other announce it on
/// `ros_discovery_info` and warns (stderr and /rosout), as ROS 2 does; a node of another
/// name on the same graph does not.
#[test]
#[ignore = "needs unshare: scripts/test.sh runs it"]
fn a_duplicate_node_name_is_warned_about() {
    if !common::enter_private_netns("a_duplicate_node_name_is_warned_about") {
        return;
    }
    let dir = common::tmp_dir("dup-name");
    let start = |bag: &str, ros_args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["demo", "--duration", "6", "--record"])
            .arg(dir.join(bag))
            .args(ros_args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("start trifuse demo")
    };
    let a = start("a.mcap", &[]);
    let b = start("b.mcap", &[]);
    let c = start("c.mcap", &["--ros-args", "-r", "__node:=other"]);
    let err = |p: std::process::Child| {
        let o = p.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let (ea, eb, ec) = (err(a), err(b), err(c));
    for e in [&ea, &eb] {
        assert_eq!(
            e.matches("another node named /trifuse is on the ROS graph")
                .count(),
            1,
            "warned once: {e}"
        );
    }
    assert!(!ec.contains("another node named"), "{ec}");
    let _ = std::fs::remove_dir_all(&dir);
}
