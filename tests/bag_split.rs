//! Split bags (issue 26.4): `max_bag_size` and `max_bag_duration` give NAME_0.mcap,
//! NAME_1.mcap, ... in one rosbag2 directory with one `metadata.yaml`; each file stands
//! alone; `info`, `replay --verify` and `bag recover` read the whole set; third-party
//! readers (Python `mcap`, `rosbags`) read it too. Recordings are made by replaying a
//! library bag (deterministic), so the split and the unsplit recording can be compared
//! message for message.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use trifuse::bag::reader::BagReader;

const LIBRARY_BAG: &str = "kalman_tilt";

fn trifuse(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(args)
        .output()
        .expect("run trifuse")
}

fn ok(out: std::process::Output) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    text
}

/// The library bag replayed into a new recording at `to`, with these `-p` parameters.
fn record_replay(to: &Path, params: &[&str]) -> String {
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(LIBRARY_BAG);
    let mut args: Vec<std::ffi::OsString> = vec!["replay".into(), bag.into(), "--record".into()];
    args.push(to.into());
    if !params.is_empty() {
        args.push("--ros-args".into());
        for p in params {
            args.push("-p".into());
            args.push(p.into());
        }
    }
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    ok(trifuse(&refs))
}

fn metadata(dir: &Path) -> serde_yaml::Value {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).expect("metadata.yaml");
    serde_yaml::from_str::<serde_yaml::Value>(&text).unwrap()["rosbag2_bagfile_information"].clone()
}

fn messages(bag: &Path) -> Vec<(String, u64, u64, Vec<u8>)> {
    BagReader::open(bag)
        .unwrap()
        .messages(false)
        .unwrap()
        .into_iter()
        .map(|m| (m.topic, m.log_time_ns, m.publish_time_ns, m.data))
        .collect()
}

#[test]
fn a_size_split_bag_holds_the_same_messages_and_replays_byte_exact() {
    let dir = common::tmp_dir("split-size");
    let (whole, split) = (dir.join("whole"), dir.join("split"));
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&split);
    const MAX: u64 = 300_000;
    record_replay(&whole, &[]);
    record_replay(&split, &[&format!("max_bag_size:={MAX}")]);

    // metadata.yaml lists every file, in order, with counts that add up.
    let m = metadata(&split);
    let listed: Vec<&str> = m["relative_file_paths"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(listed.len() >= 4, "{listed:?}");
    for (k, f) in listed.iter().enumerate() {
        assert_eq!(*f, format!("split_{k}.mcap"));
    }
    let on_disk = std::fs::read_dir(&split)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "mcap")
        })
        .count();
    assert_eq!(on_disk, listed.len());
    let per_file: u64 = m["files"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|f| f["message_count"].as_u64().unwrap())
        .sum();
    assert_eq!(per_file, m["message_count"].as_u64().unwrap());

    // Each file but the last reached the limit and overshot it by less than one chunk
    // (256 KiB before compression, under 80 KiB after) plus its summary; each stands alone: complete, with
    // every channel and the session's parameters.
    for (k, f) in listed.iter().enumerate() {
        let path = split.join(f);
        let size = std::fs::metadata(&path).unwrap().len();
        if k + 1 < listed.len() {
            assert!((MAX..MAX + 192 * 1024).contains(&size), "{f}: {size} bytes");
        }
        let r = BagReader::open(&path).unwrap();
        r.check_complete().unwrap();
        let summary = mcap::Summary::read(&std::fs::read(&path).unwrap())
            .unwrap()
            .expect("a summary");
        // Every recorded catalogue topic (the demo knows its truth).
        let recorded = trifuse::iface::catalogue::CATALOGUE
            .iter()
            .filter(|t| t.recorded)
            .count();
        assert_eq!(
            summary.channels.len(),
            recorded,
            "{f}: every channel declared"
        );
        assert!(r.metadata().unwrap().contains_key("trifuse"), "{f}");
        assert_eq!(
            m["files"][k]["message_count"].as_u64().unwrap(),
            r.messages(false).unwrap().len() as u64,
            "{f}"
        );
    }

    // The same messages as the unsplit recording, in the same order.
    let (a, b) = (messages(&whole), messages(&split));
    assert!(a.len() > 10_000);
    assert!(a == b, "split {} messages, whole {}", b.len(), a.len());

    // Replay reads the whole set and reproduces every recorded output byte for byte,
    // and info counts what the unsplit bag counts.
    let v = ok(trifuse(&[
        "replay".as_ref(),
        split.as_os_str(),
        "--verify".as_ref(),
    ]));
    assert!(v.contains("reproduced byte for byte"), "{v}");
    let info_split = ok(trifuse(&["info".as_ref(), split.as_os_str()]));
    let info_whole = ok(trifuse(&["info".as_ref(), whole.as_os_str()]));
    assert!(
        info_split.contains(&format!("files:    {} (a split bag)", listed.len())),
        "{info_split}"
    );
    let body = |s: &str| {
        s.lines()
            .skip_while(|l| !l.starts_with("duration"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(body(&info_split), body(&info_whole));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_duration_split_keeps_each_file_within_its_span() {
    let dir = common::tmp_dir("split-duration");
    let split = dir.join("bytime");
    let _ = std::fs::remove_dir_all(&split);
    record_replay(&split, &["max_bag_duration:=2"]);
    let m = metadata(&split);
    let files = m["files"].as_sequence().unwrap();
    let total_s = m["duration"]["nanoseconds"].as_u64().unwrap() as f64 * 1e-9;
    assert_eq!(
        files.len(),
        (total_s / 2.0).floor() as usize + 1,
        "{total_s} s"
    );
    for f in files {
        let span_s = f["duration"]["nanoseconds"].as_u64().unwrap() as f64 * 1e-9;
        assert!(span_s < 2.0, "{f:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn splitting_a_single_mcap_file_is_refused_at_start() {
    let dir = common::tmp_dir("split-file");
    let out = trifuse(&[
        "demo".as_ref(),
        "--no-publish".as_ref(),
        "--duration".as_ref(),
        "1".as_ref(),
        "--record".as_ref(),
        dir.join("one.mcap").as_os_str(),
        "--ros-args".as_ref(),
        "-p".as_ref(),
        "max_bag_size:=100000".as_ref(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("one.mcap") && err.contains("max_bag_size") && err.contains("directory"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A split recording cut off in its last file (power loss): `bag recover` reads every
/// file and keeps every message of the complete ones and of the last one's whole chunks.
#[test]
fn recover_reads_every_file_of_a_cut_split_bag() {
    let dir = common::tmp_dir("split-recover");
    let (split, out) = (dir.join("cut"), dir.join("recovered"));
    let _ = std::fs::remove_dir_all(&split);
    let _ = std::fs::remove_dir_all(&out);
    record_replay(&split, &["max_bag_size:=300000"]);
    let listed = metadata(&split)["relative_file_paths"]
        .as_sequence()
        .unwrap()
        .len();
    let last = split.join(format!("cut_{}.mcap", listed - 1));
    let before: usize = (0..listed - 1)
        .map(|k| messages(&split.join(format!("cut_{k}.mcap"))).len())
        .sum();
    let total = messages(&split).len();
    // Cut the last file inside its first chunk: its end (summary, footer) is gone, and
    // so are its messages; the earlier files are whole.
    let bytes = std::fs::read(&last).unwrap();
    // Walk the records (opcode, u64 length, body) after the 8-byte magic to the first
    // chunk (opcode 0x06).
    let mut first_chunk = 8;
    while bytes[first_chunk] != 0x06 {
        let len = u64::from_le_bytes(bytes[first_chunk + 1..first_chunk + 9].try_into().unwrap());
        first_chunk += 9 + len as usize;
    }
    std::fs::write(&last, &bytes[..first_chunk + 200]).unwrap();
    let replay = trifuse(&["replay".as_ref(), split.as_os_str()]);
    assert!(!replay.status.success());
    assert!(
        String::from_utf8_lossy(&replay.stderr).contains("cut_"),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    ok(trifuse(&[
        "bag".as_ref(),
        "recover".as_ref(),
        split.as_os_str(),
        out.as_os_str(),
    ]));
    let got = messages(&out).len();
    assert!(got >= before && got < total, "{before} <= {got} < {total}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Python `mcap` reads each file and `rosbags` reads the directory through its
/// `metadata.yaml`: the same counts per topic, and as many as trifuse reads.
#[test]
#[ignore = "needs the interop venv: scripts/test.sh runs it"]
fn a_split_bag_opens_in_third_party_readers() {
    let dir = common::tmp_dir("split-readers");
    let split = dir.join("forpeers");
    let _ = std::fs::remove_dir_all(&split);
    record_replay(&split, &["max_bag_size:=300000"]);
    let report = common::run_python("check_split.py", &[split.as_os_str()]);
    // Each file of the split bag stands alone as MCAP (tests/peers/check_mcap.py).
    let mut files: Vec<_> = std::fs::read_dir(&split)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    let args: Vec<&std::ffi::OsStr> = files.iter().map(|f| f.as_os_str()).collect();
    let conformance = common::run_python("check_mcap.py", &args);
    assert_eq!(
        conformance.matches("\"chunks\"").count(),
        files.len(),
        "{conformance}"
    );
    let counts: serde_yaml::Value = serde_yaml::from_str(report.lines().last().unwrap()).unwrap();
    let mut ours = std::collections::BTreeMap::<String, u64>::new();
    for (t, ..) in messages(&split) {
        *ours.entry(t).or_default() += 1;
    }
    assert!(counts["files"].as_u64().unwrap() >= 4, "{report}");
    for (t, n) in &ours {
        assert_eq!(
            counts["counts"][t.as_str()].as_u64(),
            Some(*n),
            "{t}: {report}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
