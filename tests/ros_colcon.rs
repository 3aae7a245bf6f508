//! The colcon package, built as a ROS 2 user builds it: a fresh workspace with trifuse in
//! `src/`, `colcon build` with colcon-core, colcon-cargo, colcon-ros-cargo and colcon-ros
//! from PyPI and cargo-ament-build from crates.io (scripts/test.sh installs them). The
//! install tree holds what `ros2 run` and `ros2 launch` look for, and the installed
//! `trifuse_node` runs the demo scenario from a parameter file alone. It builds trifuse
//! from scratch (a few minutes), so scripts/test.sh runs it on its own, after the rest.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The package's files as a clone has them (no build output, no bags or test data: the
/// build needs neither).
fn copy_package(to: &Path) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir_all(to).unwrap();
    for item in [
        "Cargo.toml",
        "Cargo.lock",
        "package.xml",
        "README.md",
        "src",
        "msg_mapping",
        "config",
        "launch",
        "benches",
        "examples",
    ] {
        let st = Command::new("cp")
            .arg("-r")
            .arg(root.join(item))
            .arg(to)
            .status()
            .unwrap();
        assert!(st.success(), "copying {item}");
    }
}

#[test]
#[ignore = "needs colcon (the .venv) and cargo-ament-build, and builds for minutes: scripts/test.sh runs it"]
fn colcon_build_installs_the_package_and_the_installed_node_runs() {
    let ws = common::tmp_dir("colcon-ws");
    copy_package(&ws.join("src/trifuse"));
    // colcon's own entry point, run by the venv's interpreter: the `colcon` script's
    // shebang names the venv where it was made, and CI moves the venv.
    let python = common::python();
    let colcon = python.with_file_name("colcon");
    let cargo_bin = std::env::var("CARGO_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(std::env::var("HOME").unwrap()).join(".cargo"))
        .join("bin");
    let path = format!(
        "{}:{}:{}",
        colcon.parent().unwrap().display(),
        cargo_bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new(&python)
        .args([
            "-c",
            "import sys; from colcon_core.command import main; sys.exit(main())",
            "build",
            "--event-handlers",
            "console_direct-",
        ])
        .current_dir(&ws)
        .env("PATH", &path)
        // The workspace's own build, as on a fresh machine: not the repository's target/.
        .env_remove("CARGO_TARGET_DIR")
        .output()
        .expect("run colcon (scripts/test.sh installs it into .venv)");
    assert!(
        out.status.success(),
        "colcon build failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let install = ws.join("install/trifuse");
    for f in [
        "lib/trifuse/trifuse_node",
        "lib/trifuse/trifuse",
        "share/ament_index/resource_index/packages/trifuse",
        "share/trifuse/package.xml",
        "share/trifuse/launch/trifuse.launch.py",
        "share/trifuse/config/trifuse.yaml",
    ] {
        assert!(install.join(f).exists(), "install tree lacks {f}");
    }
    // colcon's environment hooks for the package (what `source install/setup.bash` reads).
    assert!(
        ws.join("install/setup.sh").exists() && install.join("share/trifuse/package.sh").exists(),
        "no colcon setup files"
    );

    // The installed node, from a parameter file alone, on the installed virtual board.
    let sim_bin = install.join("lib/trifuse/trifuse");
    let (mut sim, pty) =
        common::start_sim_pty(&sim_bin, &["--duration", "4", "--scenario", "seed_tilt"]);
    let bag = ws.join("installed.mcap");
    let params = ws.join("node.yaml");
    std::fs::write(
        &params,
        format!(
            "/**:\n  ros__parameters:\n    port: {}\n    record: {}\n    no_publish: true\n    frame_id: imu_installed\n",
            pty,
            bag.display()
        ),
    )
    .unwrap();
    let node = Command::new(install.join("lib/trifuse/trifuse_node"))
        .args(["--ros-args", "--params-file"])
        .arg(&params)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    assert!(sim.wait().unwrap().success(), "the virtual board failed");
    std::thread::sleep(std::time::Duration::from_millis(500));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    let out = node.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "installed trifuse_node: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = trifuse::bag::reader::BagReader::open(&bag).expect("the node's bag");
    let msgs = r.messages(false).unwrap();
    let raw = msgs.iter().filter(|m| m.topic == "/imu/data_raw").count();
    let data = msgs.iter().filter(|m| m.topic == "/imu/data").count();
    // 4 s at 819.2 Hz = 3277 frames; imu/data after the 2 s offset window.
    assert!(raw > 3000, "{raw} imu/data_raw messages");
    assert!(data > 1000, "{data} imu/data messages");
    let imu: trifuse::iface::msgs::Imu = trifuse::iface::cdr::from_cdr(
        &msgs
            .iter()
            .find(|m| m.topic == "/imu/data_raw")
            .unwrap()
            .data,
    )
    .unwrap();
    assert_eq!(
        imu.header.frame_id, "imu_installed",
        "the file's parameters"
    );
    let _ = std::fs::remove_dir_all(&ws);
}
