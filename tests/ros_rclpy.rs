//! Real ROS 2 as trifuse's peer: rclpy from PyPI's wheels (Jazzy and Kilted, each on
//! rmw_fastrtps_cpp, ROS 2's default RMW), in the venvs `scripts/test.sh` makes. Each test
//! runs for both distributions, inside a private network namespace:
//! - subscriptions with rclpy's default QoS and with SensorDataQoS: every message equals
//!   the bag's, field for field (`check_bag.py`), and the graph as rclpy sees it (node,
//!   topic types, the publishers' QoS);
//! - the parameter services (list, get, describe with ranges and read-only, set valid,
//!   out-of-range, unknown, read-only and wrong-type values) and the Trigger services;
//! - rcl's own YAML parser on `config/trifuse.yaml`: every value typed, and the same
//!   names, types and values trifuse loads;
//! - a lifecycle client (configure, activate, deactivate, shutdown, transition events),
//!   a `/clock` publisher for `use_sim_time`, and a driver feeding `trifuse filter`.
//!
//! Known gap (docs/ARCHITECTURE.md): rclpy reports trifuse's type hashes as INVALID,
//! because RustDDS 0.15.1 writes no USER_DATA into discovery (its SEDP writer ignores the
//! field), where rmw_fastrtps reads `typehash=RIHS01_...;` from. Not asserted either way.

mod common;

use std::path::PathBuf;
use std::process::Command;

/// The interpreter of a distribution's rclpy venv.
fn rclpy(distro: &str) -> PathBuf {
    let var = format!("TRIFUSE_RCLPY_{}", distro.to_uppercase());
    if let Ok(p) = std::env::var(&var) {
        return p.into();
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!(".venv-{distro}/bin/python"));
    assert!(
        venv.exists(),
        "no rclpy venv for {distro}: run scripts/test.sh (or set {var})"
    );
    venv
}

/// Runs the rclpy peer in `mode` and returns its JSON report.
fn peer(distro: &str, args: &[&std::ffi::OsStr]) -> serde_yaml::Value {
    let out = Command::new(rclpy(distro))
        .arg(common::peers_dir().join("rclpy_peer.py"))
        .args(args)
        .output()
        .expect("run rclpy_peer.py");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "rclpy_peer.py ({distro}) failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_yaml::from_str(stdout.lines().last().unwrap_or("")).expect("a JSON report")
}

fn subscriptions(distro: &str) {
    use std::io::{BufRead, BufReader};
    let dir = common::tmp_dir(&format!("rclpy_sub_{distro}"));
    let bag = dir.join("demo.mcap");
    let start = |qos: &str| {
        let out = dir.join(format!("{qos}.jsonl"));
        let mut c = Command::new(rclpy(distro))
            .arg(common::peers_dir().join("rclpy_peer.py"))
            .args(["sub".as_ref(), out.as_os_str(), "12".as_ref(), qos.as_ref()])
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("start rclpy_peer.py sub");
        let mut line = String::new();
        let mut stdout = BufReader::new(c.stdout.take().unwrap());
        stdout.read_line(&mut line).unwrap();
        assert_eq!(line.trim(), "ready", "rclpy ({distro}) did not start");
        (c, stdout, out)
    };
    let peers = [start("default"), start("sensor")];
    let duration = 6.0;
    common::run_demo(&["--duration", &duration.to_string()], &bag);
    let frames = (duration * 819.2_f64).round() as u64;
    for (mut child, mut stdout, out) in peers {
        let mut report = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut report).unwrap();
        assert!(child.wait().unwrap().success(), "rclpy subscriber failed");
        let g: serde_yaml::Value = serde_yaml::from_str(report.trim()).expect("graph JSON");
        // Every received message equals the bag's, field for field; most arrive.
        eprintln!(
            "{distro} {}: {}",
            out.display(),
            common::check_bag_against_peer(&bag, &out, Some(frames))
        );
        let nodes = common::strings(&g["nodes"]);
        assert!(nodes.contains(&"/trifuse"), "{report}");
        assert_eq!(
            common::strings(&g["topics"]["/imu/data"]),
            ["sensor_msgs/msg/Imu"]
        );
        assert_eq!(
            common::strings(&g["topics"]["/imu/mag"]),
            ["sensor_msgs/msg/MagneticField"]
        );
        assert_eq!(
            common::strings(&g["topics"]["/imu/temperature"]),
            ["sensor_msgs/msg/Temperature"]
        );
        assert_eq!(
            common::strings(&g["topics"]["/diagnostics"]),
            ["diagnostic_msgs/msg/DiagnosticArray"]
        );
        for t in ["imu/data_raw", "imu/data", "imu/mag", "imu/temperature"] {
            let p = &g["publishers"][t][0];
            assert_eq!(p["node"].as_str(), Some("trifuse"), "{t}: {report}");
            assert_eq!(p["namespace"].as_str(), Some("/"));
            // The QoS rclpy reads from discovery: reliable and volatile (history and
            // depth are not announced in DDS discovery).
            assert_eq!(p["reliability"].as_str(), Some("reliable"), "{t}: {report}");
            assert_eq!(p["durability"].as_str(), Some("volatile"), "{t}: {report}");
        }
        eprintln!(
            "{distro}: rclpy reads the type hash of imu/data as {}",
            g["publishers"]["imu/data"][0]["type_hash"]
                .as_str()
                .unwrap_or("?")
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn parameters_and_triggers(distro: &str) {
    let dir = common::tmp_dir(&format!("rclpy_params_{distro}"));
    let demo = common::standstill_demo(&dir, 30, None);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let r = peer(distro, &["services".as_ref(), "/trifuse".as_ref()]);
    common::stop_demo(demo);
    let list = common::strings(&r["list"]);
    for s in trifuse::params::specs() {
        assert!(list.contains(&s.name), "list lacks {}", s.name);
    }
    // get: type ids of rcl_interfaces (4 string, 3 double, 2 integer) and values.
    assert_eq!(r["get"][0][0].as_u64(), Some(4));
    assert_eq!(r["get"][0][1].as_str(), Some("imu_link"));
    assert_eq!(r["get"][1][1].as_f64(), Some(2.0));
    assert_eq!(r["get"][2][1].as_u64(), Some(460_800));
    // describe: ranges and read-only as the table declares them.
    let d = &r["describe"];
    assert_eq!(d[0]["float_range"][0][0].as_f64(), Some(0.01));
    assert_eq!(d[0]["float_range"][0][1].as_f64(), Some(1000.0));
    assert_eq!(d[0]["read_only"].as_bool(), Some(true));
    assert_eq!(d[1]["integer_range"][0][1].as_u64(), Some(4_000_000));
    assert_eq!(d[2]["read_only"].as_bool(), Some(false));
    assert!(!d[2]["description"].as_str().unwrap_or("").is_empty());
    // set: the valid one is taken, each other refused with its reason.
    let set = |i: usize| {
        (
            r["set"][i][0].as_bool().unwrap(),
            r["set"][i][1].as_str().unwrap().to_string(),
        )
    };
    assert_eq!(set(0), (true, String::new()));
    assert!(!set(1).0 && set(1).1.contains("outside"), "{:?}", set(1));
    assert!(!set(2).0 && set(2).1.contains("unknown"), "{:?}", set(2));
    assert!(!set(3).0 && set(3).1.contains("read-only"), "{:?}", set(3));
    assert!(!set(4).0 && set(4).1.contains("wrong type"), "{:?}", set(4));
    assert_eq!(r["after_set"].as_f64(), Some(0.02));
    // /parameter_events: one event with the accepted change only.
    let ev = &r["parameter_events"];
    assert_eq!(ev.as_sequence().map(Vec::len), Some(1), "{ev:?}");
    assert_eq!(ev[0][0][0].as_str(), Some("orientation_stddev"), "{ev:?}");
    assert_eq!(ev[0][0][1].as_f64(), Some(0.02), "{ev:?}");
    assert_eq!(ev[0].as_sequence().map(Vec::len), Some(1), "{ev:?}");
    // The Trigger services: a filter restart, and a gyro offset measured at standstill.
    assert_eq!(r["reset"][0].as_bool(), Some(true), "{:?}", r["reset"]);
    assert_eq!(
        r["calibrate_gyro"][0].as_bool(),
        Some(true),
        "{:?}",
        r["calibrate_gyro"]
    );
    assert!(r["calibrate_gyro"][1]
        .as_str()
        .unwrap()
        .contains("gyro offset"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A real rclpy node sets the board's parameters through the node, which answers once
/// the (v2 virtual) board has: 75 and 300 deg/s are taken and reach the board, 200 is
/// refused with the reason, 100 frames/s becomes SMPL_PRD 0x000F; ~/self_test passes
/// and ~/gyro_autonull runs at standstill.
fn board_parameters_and_services(distro: &str) {
    use trifuse::core::wire::CommandCode;
    let dir = common::tmp_dir(&format!("rclpy_device_{distro}"));
    let demo = common::standstill_demo(&dir, 30, None);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let r = peer(distro, &["device".as_ref(), "/trifuse".as_ref()]);
    // SIGINT: the demo finishes its bag (the commands sent are read from it).
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(demo.id() as i32, libc::SIGINT) };
    let log = demo
        .wait_with_output()
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .unwrap_or_default();
    let set = |i: usize| {
        (
            r["set"][i][2].as_bool().unwrap(),
            r["set"][i][3].as_str().unwrap().to_string(),
        )
    };
    assert_eq!(set(0), (true, String::new()), "{r:?}");
    assert_eq!(set(1), (true, String::new()), "{r:?}");
    assert!(!set(2).0 && set(2).1.contains("not one of"), "{:?}", set(2));
    assert_eq!(set(3), (true, String::new()), "{r:?}");
    assert_eq!(r["after"][0].as_i64(), Some(300), "{r:?}");
    assert_eq!(r["after"][1].as_f64(), Some(100.0), "{r:?}");
    assert!(
        log.contains("parameter gyro_range_dps set to 75 (the board agreed)"),
        "{log}"
    );
    assert_eq!(r["self_test"][0].as_bool(), Some(true), "{r:?}");
    assert!(r["self_test"][1].as_str().unwrap().contains("passed"));
    assert_eq!(r["gyro_autonull"][0].as_bool(), Some(true), "{r:?}");
    // What reached the board, in the bag: the connect-time GET_INFO, then the sets and
    // the two commands, in order.
    let bag = dir.join("demo.mcap");
    let sent = common::sent_commands(&bag);
    let codes: Vec<(u8, u16)> = sent.into_iter().filter(|(c, _)| *c != 1).collect();
    // Replay is byte-exact across the run-time range and rate changes: the board's
    // replies in the recorded bytes rescale the frames behind them.
    let replay = std::process::Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["replay", "--verify"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    assert_eq!(
        codes,
        vec![
            (CommandCode::SetRangeFilter as u8, 0x0102),
            (CommandCode::SetRangeFilter as u8, 0x0402),
            (CommandCode::SetRate as u8, 0x000F),
            (CommandCode::SelfTest as u8, 0),
            (CommandCode::GyroAutonull as u8, 0),
        ]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A board that refuses: a virtual board with a worn-out EEPROM NACKs every SET. rclpy's
/// set of gyro_range_dps 75 and output_rate_hz 100 is refused with the board's reason,
/// the parameters keep their values, and the commands that are no SET still work.
fn a_board_refusal_reaches_the_client(distro: &str) {
    let dir = common::tmp_dir(&format!("rclpy_refusal_{distro}"));
    let exe = std::path::Path::new(env!("CARGO_BIN_EXE_trifuse"));
    let (mut sim, pty) = common::start_sim_pty(
        exe,
        &[
            "--scenario",
            "standstill",
            "--duration",
            "30",
            "--eeprom-fault",
        ],
    );
    let log = dir.join("node.txt");
    let mut node = common::KillOnDrop(
        Command::new(exe)
            .args(["run", "--port", &pty])
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    common::wait_for_text(
        &log,
        "board configured",
        1,
        std::time::Duration::from_secs(10),
    );
    let r = peer(distro, &["device".as_ref(), "/trifuse".as_ref()]);
    // SAFETY: kill(2) on our own children.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    let _ = node.0.wait();
    let _ = sim.kill();
    let _ = sim.wait();
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    let set = |i: usize| {
        (
            r["set"][i][2].as_bool().unwrap(),
            r["set"][i][3].as_str().unwrap().to_string(),
        )
    };
    let stored = "the board could not store its configuration";
    assert!(
        !set(0).0 && set(0).1.contains(stored),
        "{:?}
{text}",
        set(0)
    );
    assert_eq!(set(1), (true, String::new()), "300 is what the board has");
    assert!(!set(2).0 && set(2).1.contains("not one of"), "{:?}", set(2));
    assert!(!set(3).0 && set(3).1.contains(stored), "{:?}", set(3));
    assert_eq!(r["after"][0].as_i64(), Some(300), "{r:?}");
    assert_eq!(r["after"][1].as_f64(), Some(819.2), "{r:?}");
    assert_eq!(r["self_test"][0].as_bool(), Some(true), "{r:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// rcl's YAML parser and trifuse's loader agree on the shipped parameter file: the same
/// names, each typed, with the same types and values.
fn rcl_reads_the_parameter_file(distro: &str) {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/trifuse.yaml");
    let rcl = peer(distro, &["yaml".as_ref(), file.as_os_str()]);
    let mut ours = trifuse::params::Params::default();
    ours.load_file(&file, "trifuse", "/")
        .expect("trifuse loads it");
    let rcl = rcl.as_mapping().expect("name -> [type, value]");
    for s in trifuse::params::specs() {
        use trifuse::params::Value;
        let Some(v) = rcl.get(s.name) else {
            // Only a parameter whose default is an empty list is left out of the file.
            assert_eq!(
                ours.get(s.name),
                Some(&Value::DoubleArray(Vec::new())),
                "rcl did not get {}",
                s.name
            );
            continue;
        };
        let (ty, value) = (v[0].as_str().unwrap(), &v[1]);
        let same = match ours.get(s.name).unwrap() {
            Value::Bool(b) => ty == "bool" && value.as_bool() == Some(*b),
            Value::Int(i) => ty == "integer" && value.as_i64() == Some(*i),
            Value::Double(x) => ty == "double" && value.as_f64() == Some(*x),
            Value::Str(t) => ty == "string" && value.as_str() == Some(t.as_str()),
            Value::DoubleArray(xs) => {
                ty == "double_array"
                    && value.as_sequence().is_some_and(|a| {
                        a.iter().map(|e| e.as_f64()).eq(xs.iter().map(|x| Some(*x)))
                    })
            }
        };
        assert!(
            same,
            "{}: rcl {ty} {value:?}, trifuse {:?}",
            s.name,
            ours.get(s.name)
        );
        assert_ne!(ty, "not_set", "{} is untyped in rcl", s.name);
    }
}

/// A managed node driven by rclpy's lifecycle client: configure, activate, deactivate,
/// shutdown, with every transition event.
fn lifecycle(distro: &str) {
    let dir = common::tmp_dir(&format!("rclpy_lifecycle_{distro}"));
    let params = common::params_with(&dir, &[("lifecycle: false", "lifecycle: true")]);
    let (mut sim, pty) = common::start_sim_pty(
        env!("CARGO_BIN_EXE_trifuse").as_ref(),
        &["--duration", "30", "--scenario", "standstill"],
    );
    let node = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["run", "--port", &pty, "--params-file"])
        .arg(&params)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let r = peer(distro, &["lifecycle".as_ref(), "/trifuse".as_ref()]);
    let t0 = std::time::Instant::now();
    let mut node = node;
    let status = loop {
        if let Some(s) = node.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed().as_secs() > 10 {
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let err = common::stop_demo(node);
    let _ = sim.kill();
    let _ = sim.wait();
    assert_eq!(r["initial"].as_str(), Some("unconfigured"), "{r:?}");
    let steps: Vec<(bool, &str)> = r["steps"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|s| (s[1].as_bool().unwrap(), s[2].as_str().unwrap()))
        .collect();
    assert_eq!(
        steps,
        [(true, "inactive"), (true, "active"), (true, "inactive")],
        "{err}"
    );
    assert_eq!(r["shutdown"].as_bool(), Some(true));
    assert!(
        status.is_some_and(|s| s.success()),
        "the node did not exit cleanly after shutdown: {err}"
    );
    let events: Vec<Vec<&str>> = r["events"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|e| common::strings(e))
        .collect();
    let want = [
        ["unconfigured", "configuring"],
        ["configuring", "inactive"],
        ["inactive", "activating"],
        ["activating", "active"],
        ["active", "deactivating"],
        ["deactivating", "inactive"],
        ["inactive", "shuttingdown"],
        ["shuttingdown", "finalized"],
    ];
    assert_eq!(events, want, "{r:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `use_sim_time` with an rclpy `/clock` publisher: every stamp is sim time.
fn sim_time(distro: &str) {
    use std::io::{BufRead, BufReader};
    let dir = common::tmp_dir(&format!("rclpy_clock_{distro}"));
    let params = dir.join("p.yaml");
    std::fs::write(
        &params,
        "trifuse:\n  ros__parameters:\n    use_sim_time: true\n",
    )
    .unwrap();
    let mut clock = Command::new(rclpy(distro))
        .arg(common::peers_dir().join("rclpy_peer.py"))
        .args(["clock", "12"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(clock.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(line.trim(), "ready");
    let bag = dir.join("simtime.mcap");
    let p = params.display().to_string();
    common::run_demo(&["--duration", "6", "--params-file", &p], &bag);
    let _ = clock.kill();
    let _ = clock.wait();
    let stamps = common::imu_raw_stamps(&bag);
    assert!(stamps.len() > 2000, "{} samples", stamps.len());
    assert!(
        stamps.windows(2).all(|w| w[1] > w[0]),
        "stamps not monotonic"
    );
    // Sim time from 1000 s, not the system clock.
    assert!(
        stamps.iter().all(|t| (1000.0..1015.0).contains(t)),
        "{:?} .. {:?}",
        stamps.first(),
        stamps.last()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trifuse filter` fed by an rclpy driver's imu/data_raw and imu/mag; rclpy takes its
/// imu/data and scores it against the truth.
fn filter(distro: &str) {
    let f = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["filter", "--ros-args", "-r", "__ns:=/other"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse filter");
    let r = peer(
        distro,
        &["filter".as_ref(), "/other".as_ref(), "8".as_ref()],
    );
    // SAFETY: kill(2) of our own child: SIGINT ends the filter node cleanly.
    unsafe { libc::kill(f.id() as i32, libc::SIGINT) };
    let out = f.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let (sent, got) = (r["sent"].as_u64().unwrap(), r["received"].as_u64().unwrap());
    // Discovery takes the first second or two (rclpy and RustDDS on two cores).
    assert!(
        got * 2 >= sent,
        "{got} imu/data for {sent} imu/data_raw: {err}"
    );
    assert!(r["scored"].as_u64().unwrap() > 500, "{r:?}");
    let worst = r["max_error_deg"].as_f64().unwrap();
    assert!(worst < 1.0, "orientation error up to {worst} deg");
}

macro_rules! for_both_distros {
    ($($name:ident => $body:ident($distro:literal);)*) => {$(
        #[test]
        #[ignore = "needs the rclpy venvs and unshare: scripts/test.sh runs it"]
        fn $name() {
            if !common::enter_private_netns(stringify!($name)) {
                return;
            }
            $body($distro);
        }
    )*};
}

for_both_distros! {
    rclpy_jazzy_subscribes_field_for_field_and_sees_the_graph => subscriptions("jazzy");
    rclpy_kilted_subscribes_field_for_field_and_sees_the_graph => subscriptions("kilted");
    rclpy_jazzy_parameters_and_triggers => parameters_and_triggers("jazzy");
    rclpy_kilted_parameters_and_triggers => parameters_and_triggers("kilted");
    rclpy_jazzy_sets_the_board_and_calls_its_services => board_parameters_and_services("jazzy");
    rclpy_kilted_hears_a_board_refusal => a_board_refusal_reaches_the_client("kilted");
    rcl_jazzy_reads_the_parameter_file => rcl_reads_the_parameter_file("jazzy");
    rcl_kilted_reads_the_parameter_file => rcl_reads_the_parameter_file("kilted");
    rclpy_jazzy_drives_the_lifecycle => lifecycle("jazzy");
    rclpy_kilted_drives_the_lifecycle => lifecycle("kilted");
    rclpy_jazzy_clock_drives_sim_time => sim_time("jazzy");
    rclpy_kilted_clock_drives_sim_time => sim_time("kilted");
    rclpy_jazzy_feeds_trifuse_filter => filter("jazzy");
    rclpy_kilted_feeds_trifuse_filter => filter("kilted");
}
