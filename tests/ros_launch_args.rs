//! The exact argv launch_ros's `Node` action builds (launch_ros/actions/node.py, Jazzy:
//! `[executable, *arguments, '--ros-args', '-r', '__node:=<name>', '-r', '__ns:=<ns>',
//! '--params-file', <a temporary YAML of the `parameters=[{...}]` dicts, keyed by the
//! node's full name or `/**`>, ..., '-r', '<from>:=<to>', *ros_arguments]`) runs the node,
//! with every rcl argument a launch file may add; an unknown one is named. No DDS here:
//! `demo --no-publish` records what the node would publish.

use std::process::Command;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("trifuse-launch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn launch_ros_argv_runs_the_node_with_every_rcl_argument() {
    let dir = tmp("argv");
    // launch_ros writes `parameters=[{...}]` dicts to a temporary file like this one.
    let generated = dir.join("launch_params_abc123.yaml");
    std::fs::write(
        &generated,
        "/robot1/imu_front:\n  ros__parameters:\n    frame_id: imu_front_link\n    world_frame: enu\n",
    )
    .unwrap();
    let shared = dir.join("shared.yaml");
    std::fs::write(
        &shared,
        "/**:\n  ros__parameters:\n    orientation_stddev: 0.02\n",
    )
    .unwrap();
    let bag = dir.join("bag.mcap");
    let argv = ["demo", "--no-publish", "--duration", "3", "--record"];
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(argv)
        .arg(&bag)
        .arg("--ros-args")
        .args([
            "-r",
            "__node:=imu_front",
            "-r",
            "__ns:=/robot1",
            "--params-file",
        ])
        .arg(&shared)
        .arg("--params-file")
        .arg(&generated)
        .args([
            "-p",
            "magnetic_field_stddev:=3e-8",
            "-r",
            "imu/data:=imu/filtered",
            "--log-level",
            "debug",
            "--log-level",
            "rcl:=warn",
            "-e",
            "/robot1/imu_front",
            "--log-config-file",
            "/dev/null",
            "--enable-rosout-logs",
            "--enable-stdout-logs",
            "--disable-external-lib-logs",
            "--",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("enclave") && err.contains("not used"), "{err}");
    // The parameters reached the node: frame_id from the generated file, the covariance
    // from -p (after the files), the stddev from the /** file.
    let r = trifuse::bag::reader::BagReader::open(&bag).unwrap();
    let raw = r
        .messages(false)
        .unwrap()
        .into_iter()
        .find(|m| m.topic.ends_with("imu/data_raw"))
        .expect("imu/data_raw recorded");
    let imu: trifuse::iface::msgs::Imu = trifuse::iface::cdr::from_cdr(&raw.data).unwrap();
    assert_eq!(imu.header.frame_id, "imu_front_link");
    let params = r.metadata().unwrap()["trifuse"]["params_yaml"].clone();
    assert!(params.contains("orientation_stddev: 0.02"), "{params}");
    assert!(params.contains("magnetic_field_stddev: 3e-8"), "{params}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_and_invalid_ros_arguments_are_named() {
    for (args, why) in [
        (&["--frobnicate"][..], "\"--frobnicate\""),
        (&["-r", "__node:=bad-name"][..], "not a valid node name"),
        (&["-r", "__ns:=/a//b"][..], "empty token"),
        (&["--log-level", "chatty"][..], "not a level"),
        (&["--enclave"][..], "needs an enclave"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["demo", "--no-publish", "--duration", "1", "--ros-args"])
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(why),
            "{args:?}: {err}"
        );
    }
}

/// `trifuse_node` (what `ros2 run trifuse trifuse_node` starts) runs from a parameter
/// file alone: `port`, `record` and `no_publish` are parameters. The virtual board feeds
/// a pseudo-terminal as a board feeds its serial port.
#[test]
fn trifuse_node_runs_from_a_params_file_alone() {
    use trifuse::sim::{scenario, SensorModel, VirtualBoard};
    let dir = tmp("node");
    let (mut master, slave) = serialport::TTYPort::pair().expect("pty pair");
    let path = serialport::SerialPort::name(&slave).expect("pty name");
    let bag = dir.join("node.mcap");
    let params = dir.join("node.yaml");
    std::fs::write(
        &params,
        format!(
            "/**:\n  ros__parameters:\n    port: {path}\n    record: {}\n    no_publish: true\n    reconnect: false\n",
            bag.display()
        ),
    )
    .unwrap();
    let node = Command::new(env!("CARGO_BIN_EXE_trifuse_node"))
        .args(["--ros-args", "--params-file"])
        .arg(&params)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut vb = VirtualBoard::new(
        scenario::by_name("standstill").unwrap(),
        SensorModel::default(),
        trifuse::core::board::BoardModel::default(),
        3,
    );
    // 3 s of frames in real time (speed 1), then an orderly stop (SIGINT, as ros2
    // launch sends).
    trifuse::sim::io::stream(&mut vb, (3.0 * 819.2) as u64, 1.0, &mut master, None, None)
        .expect("write the pty");
    std::thread::sleep(std::time::Duration::from_millis(300));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    let out = node.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains(&format!("reading {path}")), "{err}");
    let r = trifuse::bag::reader::BagReader::open(&bag).unwrap();
    let n = r
        .messages(false)
        .unwrap()
        .iter()
        .filter(|m| m.topic.ends_with("imu/data_raw"))
        .count();
    assert!(n > 2000, "{n} imu/data_raw messages recorded");
    drop(slave);
    let _ = std::fs::remove_dir_all(&dir);
}
