//! `--csv FILE` in `run`, `demo` and `replay`: one row per sample, the published values
//! (read back bit for bit), checked against the bag the same run recorded.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use trifuse::iface::cdr::from_cdr;
use trifuse::iface::msgs::{Imu, MagneticField};

fn cell(c: &str) -> Option<f64> {
    (!c.is_empty()).then(|| c.parse().expect("a number"))
}

/// The CSV's rows equal the bag's imu/data_raw, imu/data and imu/mag, in order; returns
/// the number of rows.
fn check_csv_against_bag(csv: &Path, bag: &Path) -> usize {
    let text = std::fs::read_to_string(csv).expect("the CSV file");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(trifuse::app::sinks::csv::HEADER));
    let msgs = trifuse::bag::reader::BagReader::open(bag)
        .unwrap()
        .messages(false)
        .unwrap();
    let of = |topic: &'static str| msgs.iter().filter(move |m| m.topic == topic);
    let raw: Vec<Imu> = of("/imu/data_raw")
        .map(|m| from_cdr(&m.data).unwrap())
        .collect();
    let mut imu = of("/imu/data")
        .map(|m| from_cdr::<Imu>(&m.data).unwrap())
        .peekable();
    let mut mag = of("/imu/mag")
        .map(|m| from_cdr::<MagneticField>(&m.data).unwrap())
        .peekable();
    let rows: Vec<Vec<Option<f64>>> = lines.map(|l| l.split(',').map(cell).collect()).collect();
    assert_eq!(rows.len(), raw.len(), "a row per sample");
    for (row, r) in rows.iter().zip(&raw) {
        assert_eq!(row.len(), 14);
        let stamp = r.header.stamp.as_secs_f64();
        assert_eq!(row[0], Some(stamp));
        let (w, a) = (&r.angular_velocity, &r.linear_acceleration);
        assert_eq!(&row[5..11], &[w.x, w.y, w.z, a.x, a.y, a.z].map(Some));
        // The orientation and the field on the samples that have them.
        match imu.next_if(|i| i.header.stamp == r.header.stamp) {
            Some(i) => {
                let q = &i.orientation;
                assert_eq!(&row[1..5], &[q.x, q.y, q.z, q.w].map(Some));
            }
            None => assert!(row[1..5].iter().all(Option::is_none), "{row:?}"),
        }
        match mag.next_if(|m| m.header.stamp == r.header.stamp) {
            Some(m) => {
                let f = &m.magnetic_field;
                assert_eq!(&row[11..14], &[f.x, f.y, f.z].map(Some));
            }
            None => assert!(row[11..14].iter().all(Option::is_none), "{row:?}"),
        }
    }
    assert!(
        imu.next().is_none() && mag.next().is_none(),
        "messages left over"
    );
    rows.len()
}

#[test]
fn replay_writes_the_csv() {
    let dir = common::tmp_dir("csv_replay");
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/kalman_tilt");
    let csv = dir.join("replay.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["replay", "--verify", "--csv"])
        .arg(&csv)
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The replay reproduces the recording, so its rows are the recorded messages.
    let rows = check_csv_against_bag(&csv, &bag);
    assert!(rows > 7000, "{rows} rows");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_writes_the_csv() {
    let dir = common::tmp_dir("csv_demo");
    let (bag, csv) = (dir.join("demo.mcap"), dir.join("demo.csv"));
    let csv_arg = csv.display().to_string();
    common::run_demo(
        &[
            "--no-publish",
            "--duration",
            "4",
            "--speed",
            "0",
            "--scenario",
            "seed_tilt",
            "--csv",
            &csv_arg,
        ],
        &bag,
    );
    let rows = check_csv_against_bag(&csv, &bag);
    assert!(rows > 3000, "{rows} rows for 4 s");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_writes_the_csv() {
    let dir = common::tmp_dir("csv_run");
    let (bag, csv) = (dir.join("run.mcap"), dir.join("run.csv"));
    let (mut sim, pty) = common::start_sim_pty(
        env!("CARGO_BIN_EXE_trifuse").as_ref(),
        &["--duration", "30", "--scenario", "standstill"],
    );
    let node = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["run", "--no-publish", "--port", &pty, "--record"])
        .arg(&bag)
        .arg("--csv")
        .arg(&csv)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(3500));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    let out = node.wait_with_output().unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 2 s of standstill at start, so the orientation starts after about 1638 rows.
    let rows = check_csv_against_bag(&csv, &bag);
    assert!(rows > 2000, "{rows} rows for 3.5 s");
    let _ = std::fs::remove_dir_all(&dir);
}
