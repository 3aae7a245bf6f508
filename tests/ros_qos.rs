//! QoS against real peers, in a private network namespace (`ros::qos`):
//! - a Cyclone DDS (Python) and a Fast DDS (C++) reader, each once with rclcpp's default
//!   subscription QoS (reliable, volatile, keep last 10) and once with SensorDataQoS (best
//!   effort, keep last 5), receive imu/data_raw, imu/data, imu/mag and imu/temperature
//!   from one demo, field for field equal to the demo's bag, while a fifth, stalled
//!   reliable reader takes nothing;
//! - `qos_overrides./imu/data.publisher.reliability: best_effort` (rclcpp's parameter)
//!   leaves a reliable reader without imu/data but with the other topics, and the bag
//!   records the offered QoS; bad override values are refused with the reason.

mod common;

use std::io::BufRead;
use std::path::Path;
use std::process::{Child, Command, Stdio};

fn fast_dds_reader(exe: &Path, out: &Path, seconds: u32, mode: &str) -> Child {
    let mut c = Command::new(exe)
        .arg(out)
        .arg(seconds.to_string())
        .arg(mode)
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Fast DDS peer");
    let mut line = String::new();
    std::io::BufReader::new(c.stdout.as_mut().expect("stdout"))
        .read_line(&mut line)
        .expect("Fast DDS peer output");
    assert_eq!(line.trim(), "ready", "Fast DDS peer ({mode}) did not start");
    c
}

fn cyclone_reader(out: &Path, seconds: u32, mode: &str) -> Child {
    common::start_peer(
        "cyclone_sub.py",
        &[
            out.as_os_str(),
            seconds.to_string().as_ref(),
            "--qos".as_ref(),
            mode.as_ref(),
        ],
    )
}

fn check_bag(bag: &Path, peer: &Path, frames: u64, who: &str) -> String {
    let check = Command::new(common::python())
        .arg(common::peers_dir().join("check_bag.py"))
        .arg(bag)
        .arg(peer)
        .args(["--frames", &frames.to_string()])
        .output()
        .expect("run check_bag.py");
    assert!(
        check.status.success(),
        "{who} vs bag: {}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    String::from_utf8_lossy(&check.stdout).into_owned()
}

#[test]
#[ignore = "needs libfastrtps-dev, the interop venv and unshare: scripts/test.sh runs it"]
fn reliable_and_best_effort_readers_of_both_vendors_hear_every_topic() {
    if !common::enter_private_netns(
        "reliable_and_best_effort_readers_of_both_vendors_hear_every_topic",
    ) {
        return;
    }
    let dir = common::tmp_dir("qos-matrix");
    let fast = common::build_fast_dds_peer("fastdds_sub", &dir);
    let secs = 14;
    let mut readers = Vec::new();
    for mode in ["reliable10", "sensor"] {
        let out = dir.join(format!("cyclone-{mode}.jsonl"));
        readers.push((
            format!("Cyclone {mode}"),
            cyclone_reader(&out, secs, mode),
            out,
        ));
        let out = dir.join(format!("fastdds-{mode}.jsonl"));
        readers.push((
            format!("Fast DDS {mode}"),
            fast_dds_reader(&fast, &out, secs, mode),
            out,
        ));
    }
    let stalled = cyclone_reader(&dir.join("stalled.jsonl"), secs, "stall");
    let bag = dir.join("demo.mcap");
    common::run_demo(&["--duration", "6"], &bag);
    for (who, mut child, file) in readers {
        assert!(child.wait().unwrap().success(), "{who} failed");
        let report = check_bag(&bag, &file, 4915, &who);
        eprintln!("{who}: {report}");
    }
    let mut stalled = stalled;
    assert!(
        stalled.wait().unwrap().success(),
        "the stalled reader failed"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn a_qos_override_parameter_changes_what_a_reliable_reader_gets() {
    if !common::enter_private_netns("a_qos_override_parameter_changes_what_a_reliable_reader_gets")
    {
        return;
    }
    let dir = common::tmp_dir("qos-override");
    let params = dir.join("qos.yaml");
    std::fs::write(
        &params,
        "/**:\n  ros__parameters:\n    qos_overrides./imu/data.publisher.reliability: best_effort\n    qos_overrides./imu/mag.publisher.depth: 3\n",
    )
    .unwrap();
    let peer = dir.join("reliable.jsonl");
    let mut sub = cyclone_reader(&peer, 11, "reliable10");
    let bag = dir.join("demo.mcap");
    let p = params.to_string_lossy().into_owned();
    common::run_demo(&["--duration", "4", "--params-file", &p], &bag);
    assert!(sub.wait().unwrap().success());
    let got = std::fs::read_to_string(&peer).unwrap();
    let count = |topic: &str| {
        got.lines()
            .filter(|l| l.contains(&format!("\"topic\": \"{topic}\"")))
            .count()
    };
    assert_eq!(
        count("imu/data"),
        0,
        "a best-effort writer matched a reliable reader"
    );
    assert!(
        count("imu/data_raw") > 1000,
        "imu/data_raw: {}",
        count("imu/data_raw")
    );
    assert!(count("imu/mag") > 30, "imu/mag: {}", count("imu/mag"));
    // The bag records what each topic was offered with (rmw enums: reliability 2 = best
    // effort, 1 = reliable).
    let summary = Command::new(common::python())
        .arg("-c")
        .arg(
            "import sys\nfrom mcap.reader import make_reader\n\
             s = make_reader(open(sys.argv[1], 'rb')).get_summary()\n\
             for c in s.channels.values(): print(c.topic, repr(c.metadata['offered_qos_profiles']))",
        )
        .arg(&bag)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&summary.stdout);
    let line = |t: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("{t} ")))
            .unwrap_or_else(|| panic!("{t} not in {text}"))
            .to_string()
    };
    assert!(line("/imu/data").contains("reliability: 2"), "{text}");
    assert!(line("/imu/data_raw").contains("reliability: 1"), "{text}");
    assert!(line("/imu/mag").contains("depth: 3"), "{text}");
    assert!(line("/diagnostics").contains("reliability: 1"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_qos_overrides_are_refused_with_the_reason() {
    for (arg, why) in [
        (
            "qos_overrides./imu/data.publisher.reliability:=sometimes",
            "not one of",
        ),
        ("qos_overrides./imu/data.publisher.depth:=0", "outside"),
        (
            "qos_overrides./imu/data.publisher.deadline:=5",
            "cannot be overridden",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args([
                "demo",
                "--duration",
                "1",
                "--no-publish",
                "--ros-args",
                "-p",
                arg,
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("qos_overrides") && err.contains(why),
            "{arg}: {err}"
        );
    }
}
