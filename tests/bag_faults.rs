//! Nothing lost, and bad bags refused clearly:
//! - SIGINT and SIGTERM while recording: exit 0 and a finished bag (summary present);
//! - SIGKILL: the file is cut, `trifuse bag recover` saves every complete chunk;
//! - not MCAP, truncated, wrong profile, unknown schema: exit 1 (no panic) and an error
//!   that names the file and the problem.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::Duration;
use trifuse::bag::reader::{BagReadError, BagReader};

fn trifuse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trifuse"))
}

fn start_recording(bag: &Path) -> Child {
    trifuse()
        .args(["demo", "--no-publish", "--duration", "60", "--record"])
        .arg(bag)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start trifuse demo")
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: plain kill(2) on our own child.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

fn run_ok(bag: &Path) -> Output {
    trifuse().arg("info").arg(bag).output().unwrap()
}

#[test]
fn sigint_and_sigterm_finish_the_bag() {
    let dir = common::tmp_dir("signals");
    for (sig, name) in [(libc::SIGINT, "int.mcap"), (libc::SIGTERM, "term.mcap")] {
        let bag = dir.join(name);
        let mut child = start_recording(&bag);
        std::thread::sleep(Duration::from_millis(2500));
        signal(&child, sig);
        let status = child.wait().unwrap();
        assert!(status.success(), "signal {sig}: exit {status:?}");
        let r = BagReader::open(&bag).unwrap();
        r.check_complete()
            .unwrap_or_else(|e| panic!("signal {sig}: {e}"));
        let n = r.messages(false).unwrap().len();
        assert!(n > 1000, "signal {sig}: only {n} messages");
        assert!(run_ok(&bag).status.success());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigkill_leaves_complete_chunks_that_recover_saves() {
    let dir = common::tmp_dir("sigkill");
    let bag = dir.join("killed.mcap");
    let mut child = start_recording(&bag);
    std::thread::sleep(Duration::from_millis(4000));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let r = BagReader::open(&bag).unwrap();
    assert!(
        matches!(r.check_complete(), Err(BagReadError::Truncated { .. })),
        "a killed recording has no summary"
    );
    let out = run_ok(&bag);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("killed.mcap") && err.contains("truncated") && err.contains("recover"),
        "{err}"
    );
    // What a lenient read sees in the cut file is what recover must save.
    let salvage = r.messages(true).unwrap().len();
    assert!(
        salvage > 1000,
        "only {salvage} messages in complete chunks after 4 s"
    );
    let fixed = dir.join("fixed.mcap");
    let out = trifuse()
        .args(["bag", "recover"])
        .arg(&bag)
        .arg(&fixed)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f = BagReader::open(&fixed).unwrap();
    f.check_complete().unwrap();
    assert_eq!(f.messages(false).unwrap().len(), salvage);
    // The recovered bag still replays: its serial bytes and stored parameters survived.
    let out = trifuse().arg("replay").arg(&fixed).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn refused(bag: &Path, words: &[&str]) {
    for cmd in ["info", "replay"] {
        let out = trifuse().arg(cmd).arg(bag).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd} {}: {err}", bag.display());
        let fname = bag.file_name().unwrap().to_string_lossy();
        assert!(
            err.contains(fname.as_ref()),
            "{cmd}: error does not name the file: {err}"
        );
        for w in words {
            assert!(err.contains(w), "{cmd}: error lacks {w:?}: {err}");
        }
    }
}

fn write_mcap(path: &Path, profile: &str, schema_encoding: &str) {
    let f = std::fs::File::create(path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile(profile)
        .create(f)
        .unwrap();
    let s = w
        .add_schema("trifuse_msgs/msg/SerialChunk", schema_encoding, b"{}")
        .unwrap();
    let c = w
        .add_channel(s, "/trifuse/serial", "cdr", &Default::default())
        .unwrap();
    let h = mcap::records::MessageHeader {
        channel_id: c,
        sequence: 1,
        log_time: 1,
        publish_time: 1,
    };
    w.write_to_known_channel(&h, &[0, 1, 0, 0]).unwrap();
    w.finish().unwrap();
}

#[test]
fn bad_bags_are_refused_with_the_file_and_the_problem() {
    let dir = common::tmp_dir("badbags");
    let text = dir.join("notes.mcap");
    std::fs::write(&text, "this is not a bag\n").unwrap();
    refused(&text, &["not an MCAP file"]);

    let good = trifuse::bag::reader::mcap_files(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/seed_tilt"),
    )
    .unwrap()
    .remove(0);
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    refused(&cut, &["truncated"]);

    let prof = dir.join("profile.mcap");
    write_mcap(&prof, "ros1", "ros2msg");
    refused(&prof, &["profile \"ros1\""]);

    let schema = dir.join("schema.mcap");
    write_mcap(&schema, "ros2", "jsonschema");
    refused(&schema, &["/trifuse/serial", "jsonschema"]);

    let missing = dir.join("nothing-here.mcap");
    refused(&missing, &["cannot read"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bag recover` resynchronises after damage: 4 bytes overwritten at the start, in the
/// middle and at the end of a library bag each cost at most the chunk they hit, and
/// recover keeps at least what Python's `mcap` StreamReader keeps of the same file.
#[test]
#[ignore = "needs the interop venv (Python mcap): scripts/test.sh runs it"]
fn recover_resynchronises_after_damage_anywhere() {
    let src =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/shaking/shaking_0.mcap");
    let bytes = std::fs::read(&src).unwrap();
    let dir = std::env::temp_dir().join(format!("trifuse-resync-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let python_count = |f: &std::path::Path| -> u64 {
        let code = "import sys\nfrom mcap.stream_reader import StreamReader\nfrom mcap.records import Message\nn = 0\ntry:\n    for r in StreamReader(open(sys.argv[1], 'rb')).records:\n        n += isinstance(r, Message)\nexcept Exception:\n    pass\nprint(n)\n";
        let o = std::process::Command::new(common::python())
            .args(["-c", code])
            .arg(f)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
    };
    let intact = python_count(&src);
    for (label, at) in [
        ("start", 300),
        ("middle", bytes.len() / 2),
        ("end", bytes.len() - 5000),
    ] {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&[0xde, 0xad, 0xbe, 0xef]);
        let damaged = dir.join(format!("{label}.mcap"));
        std::fs::write(&damaged, &b).unwrap();
        let out = dir.join(format!("{label}_recovered"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["bag", "recover"])
            .arg(&damaged)
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let ours = trifuse::bag::reader::BagReader::open(&out)
            .unwrap()
            .messages(false)
            .unwrap()
            .len() as u64;
        let py = python_count(&damaged);
        eprintln!("damage at the {label}: recover keeps {ours}, Python {py}, of {intact}");
        assert!(ours >= py, "{label}: recover {ours} < Python {py}");
        // A chunk holds at most 128 KiB before compression: about 500 messages here.
        assert!(
            ours + 1000 >= intact,
            "{label}: recover kept {ours} of {intact}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
