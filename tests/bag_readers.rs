//! Our bags in third-party readers: every library bag in Python `mcap` +
//! `mcap-ros2-support` and in `rosbags`; a recorded bag directory's REP-2011 type hashes
//! against the ones `rosbags` computes.

mod common;

use std::process::Command;

/// `tests/peers/foxglove/read_mcap.mjs` on `file`: its JSON report.
fn foxglove_read(file: &std::path::Path) -> String {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/foxglove");
    assert!(
        dir.join("node_modules/@mcap/core").is_dir(),
        "no npm packages for the MCAP readers: run scripts/test.sh (npm ci in {})",
        dir.display()
    );
    let out = Command::new("node")
        .arg(dir.join("read_mcap.mjs"))
        .arg(file)
        .output()
        .expect("run node");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "read_mcap.mjs {}: {stdout}{}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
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

/// trifuse's own MCAP writer (`bag/mcap_out.rs`) with each chunk codec: a recording
/// passes the MCAP conformance checks (`check_mcap.py`: every record, index, offset and
/// CRC as the specification lays them out, read with the Python `mcap` package's
/// parsers and CRC validation) and the third-party readers (Python `mcap` +
/// `mcap-ros2-support` decoding every message, `rosbags`, counts agreeing; Foxglove's npm
/// `@mcap/core`, streamed and indexed, with its CRC validation).
#[test]
#[ignore = "needs the interop venv: scripts/test.sh runs it"]
fn recordings_of_every_codec_pass_the_conformance_checks_and_the_readers() {
    let dir = common::tmp_dir("codecs");
    let config = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trifuse.yaml"),
    )
    .unwrap();
    assert!(config.contains("bag_compression: zstd"));
    let mut bags = Vec::new();
    for codec in ["zstd", "lz4", "none"] {
        let params = dir.join(format!("{codec}.yaml"));
        std::fs::write(
            &params,
            config.replace(
                "bag_compression: zstd",
                &format!("bag_compression: {codec}"),
            ),
        )
        .unwrap();
        let bag = dir.join(codec);
        let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["demo", "--no-publish", "--duration", "8", "--speed", "0"])
            .arg("--params-file")
            .arg(&params)
            .arg("--record")
            .arg(&bag)
            .output()
            .expect("run trifuse demo");
        assert!(
            out.status.success(),
            "{codec}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let file = bag.join(format!("{codec}_0.mcap"));
        let head = std::fs::read(&file).unwrap();
        // The chunks say the codec they were written with.
        let named = |s: &[u8]| head.windows(s.len()).any(|w| w == s);
        match codec {
            "none" => assert!(!named(b"\x04\0\0\0zstd") && !named(b"\x03\0\0\0lz4")),
            c => assert!(named(
                &[&(c.len() as u32).to_le_bytes()[..], c.as_bytes()].concat()
            )),
        }
        let report = common::run_python("check_mcap.py", &[file.as_os_str()]);
        assert!(report.contains("\"chunks\""), "{report}");
        // Foxglove's readers (npm @mcap/core): stream and indexed, CRCs validated, the
        // same messages as Python's count.
        let fox = foxglove_read(&file);
        let count = |s: &str, key: &str| -> u64 {
            let i = s.find(key).unwrap_or_else(|| panic!("{key} in {s}")) + key.len();
            s[i..]
                .chars()
                .take_while(char::is_ascii_digit)
                .collect::<String>()
                .parse()
                .unwrap()
        };
        assert_eq!(
            count(&fox, "\"messages\":"),
            count(&report, "\"messages\": "),
            "{codec}: Foxglove {fox} / Python {report}"
        );
        assert!(count(&fox, "\"decoded\":") > 5000, "{fox}");
        bags.push(bag);
    }
    let args: Vec<&std::ffi::OsStr> = bags.iter().map(|d| d.as_os_str()).collect();
    let report = common::run_python("check_library.py", &args);
    assert!(report.contains("3 bags agree"), "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}
