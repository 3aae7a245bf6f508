//! The node's services against real clients, each test inside a private network
//! namespace: std_srvs/Trigger (`~/reset`, `~/calibrate_gyro`) and the rcl_interfaces
//! parameter services from Cyclone DDS and Fast DDS clients, the lifecycle_msgs
//! interface of a managed node, and the warning about a duplicate node name.

mod common;

use std::process::Command;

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
    let params = common::params_with(
        &dir,
        &[("service_mapping: enhanced", "service_mapping: cyclone")],
    );
    let demo = common::standstill_demo(&dir, 20, Some(&params));
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("trigger_client.py"))
        .args(["/trifuse/reset", "10", "/trifuse/calibrate_gyro", "12"])
        .current_dir(common::peers_dir())
        .output()
        .expect("run trigger_client.py");
    let demo_err = common::stop_demo(demo);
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
    let params = common::params_with(
        &dir,
        &[("service_mapping: enhanced", "service_mapping: cyclone")],
    );
    let demo = common::standstill_demo(&dir, 25, Some(&params));
    let out = Command::new(common::python())
        .arg(common::peers_dir().join("param_client.py"))
        .arg("/trifuse")
        .current_dir(common::peers_dir())
        .output()
        .expect("run param_client.py");
    let demo_err = common::stop_demo(demo);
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
    let listed = common::strings(&r["list"]);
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
    let frames = common::strings(&r["frame_ids_seen"]);
    assert!(
        frames.contains(&"base_imu"),
        "published frame_ids {frames:?}"
    );
    let logs = common::strings(&r["rosout"]);
    assert!(
        logs.iter().any(|l| l.contains("parameter frame_id set to")),
        "/rosout: {logs:?}"
    );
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
    // Generous time-outs (the demo is killed when the client is done).
    let demo = common::standstill_demo(&dir, 40, None);
    let out = Command::new(&exe)
        .args(["/trifuse/reset", "15", "/trifuse/calibrate_gyro", "20"])
        .output()
        .expect("run the Fast DDS client");
    let demo_err = common::stop_demo(demo);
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
    let demo = common::standstill_demo(&dir, 20, None);
    let out = Command::new(&exe)
        .args(["/trifuse", "12"])
        .output()
        .expect("run the Fast DDS client");
    let demo_err = common::stop_demo(demo);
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
    // The virtual board on a pseudo-terminal, and the node on it as on a real port.
    let (params, mut sim, pty) = managed_board(&dir, 60);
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
    let demo_err = common::stop_demo(demo);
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

/// Watches a path for opens (inotify `IN_OPEN`): how a test sees that a process opened a
/// device without being that process.
struct OpenWatch(i32);

impl OpenWatch {
    fn new(path: &str) -> Self {
        let c = std::ffi::CString::new(path).unwrap();
        // SAFETY: plain syscalls on a descriptor this struct owns.
        let fd = unsafe { libc::inotify_init1(libc::IN_NONBLOCK | libc::IN_CLOEXEC) };
        assert!(fd >= 0, "inotify_init1");
        let w = unsafe { libc::inotify_add_watch(fd, c.as_ptr(), libc::IN_OPEN) };
        assert!(w >= 0, "inotify_add_watch {path}");
        OpenWatch(fd)
    }

    /// Opens seen since the last call.
    fn opens(&self) -> usize {
        let mut buf = [0u8; 4096];
        let mut n = 0;
        loop {
            // SAFETY: reads into a buffer of the length given.
            let r = unsafe { libc::read(self.0, buf.as_mut_ptr().cast(), buf.len()) };
            if r <= 0 {
                return n;
            }
            // Each event is a 16-byte header (no name for a watched file itself).
            n += r as usize / std::mem::size_of::<libc::inotify_event>();
        }
    }
}

impl Drop for OpenWatch {
    fn drop(&mut self) {
        unsafe { libc::close(self.0) };
    }
}

/// A managed node does not open its device before configure: opening and closing a
/// serial port toggles DTR, which resets many USB-serial boards. The watch proves itself
/// by seeing configure's open.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn a_managed_node_opens_the_port_only_on_configure() {
    if !common::enter_private_netns("a_managed_node_opens_the_port_only_on_configure") {
        return;
    }
    let dir = common::tmp_dir("lifecycle_open");
    let (params, mut sim, pty) = managed_board(&dir, 30);
    let watch = OpenWatch::new(&pty);
    let node = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["run", "--port", &pty, "--params-file"])
        .arg(&params)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse run");
    // The client's first step answers only once the node is up (its services exist).
    let client = |steps: &[&str]| {
        let out = Command::new(common::python())
            .arg(common::peers_dir().join("lifecycle_client.py"))
            .arg("/trifuse")
            .args(steps)
            .current_dir(common::peers_dir())
            .output()
            .expect("run lifecycle_client.py");
        assert!(
            out.status.success(),
            "client failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let before = client(&["get_state", "sleep:1"]);
    let opens_before = watch.opens();
    let after = client(&["change:1:", "sleep:0.5"]);
    std::thread::sleep(std::time::Duration::from_millis(200));
    let opens_on_configure = watch.opens();
    client(&["change:0:shutdown"]);
    let err = common::stop_demo(node);
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(before.contains("unconfigured"), "{before}\n{err}");
    assert_eq!(
        opens_before, 0,
        "the unconfigured node opened {pty} {opens_before} times\n{err}"
    );
    assert!(after.contains("true"), "configure: {after}\n{err}");
    assert!(
        opens_on_configure >= 1,
        "configure did not open {pty} (is the watch blind?)\n{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A managed node's parameters (Cyclone service mapping: the Cyclone lifecycle client)
/// and the virtual board standing still on a pseudo-terminal for `seconds`.
fn managed_board(
    dir: &std::path::Path,
    seconds: u32,
) -> (std::path::PathBuf, std::process::Child, String) {
    let params = common::params_with(
        dir,
        &[
            ("service_mapping: enhanced", "service_mapping: cyclone"),
            ("lifecycle: false", "lifecycle: true"),
        ],
    );
    let (sim, pty) = common::start_sim_pty(
        env!("CARGO_BIN_EXE_trifuse").as_ref(),
        &[
            "--duration",
            &seconds.to_string(),
            "--scenario",
            "standstill",
        ],
    );
    (params, sim, pty)
}
