//! Faults a real installation sees, through the real binary and a pseudo-terminal
//! (`trifuse run --no-publish`: no DDS participant):
//! - the device unplugged and plugged back (the pty closed and a new one at the same
//!   path): reconnect, log and diagnostics say so, frames and stamps resume;
//! - the device missing at start (fails, or waits with `reconnect: true`), busy, or not
//!   permitted;
//! - the wrong baud rate (bytes but no valid frame), reported as such;
//! - bad configuration: each refused with file, key and reason;
//! - load: the board at full rate and at the line-rate limit, no frame lost;
//! - a second signal forces the exit, completed chunks stay readable.

mod common;

use serialport::TTYPort;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use trifuse::bag::reader::BagReader;
use trifuse::core::board::BoardModel;
use trifuse::iface::cdr::from_cdr;
use trifuse::iface::msgs::{DiagnosticArray, Imu};
use trifuse::sim::{scenario, SensorModel, VirtualBoard};

fn trifuse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trifuse"))
}

fn pty() -> (TTYPort, TTYPort, String) {
    use std::os::fd::AsRawFd;
    let (m, s) = TTYPort::pair().expect("pty");
    // Children must not inherit the master, or closing it here would not hang up the port.
    for fd in [m.as_raw_fd(), s.as_raw_fd()] {
        // SAFETY: fcntl on descriptors we own.
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    let name = serialport::SerialPort::name(&s).unwrap();
    (m, s, name)
}

/// Points `link` at `target` atomically (as udev's symlink of a replugged adapter).
fn point(link: &Path, target: &str) {
    let tmp = link.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(target, &tmp).unwrap();
    std::fs::rename(&tmp, link).unwrap();
}

fn board() -> VirtualBoard {
    VirtualBoard::new(
        scenario::by_name("seed_tilt").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        5,
    )
}

fn params(dir: &Path, body: &str) -> PathBuf {
    common::write_params(dir, body)
}

fn run_node(
    port: &Path,
    params: Option<&Path>,
    bag: Option<&Path>,
    stderr: &Path,
) -> common::KillOnDrop {
    let mut c = trifuse();
    c.args(["run", "--no-publish", "--port"]).arg(port);
    if let Some(p) = params {
        c.arg("--params-file").arg(p);
    }
    if let Some(b) = bag {
        c.arg("--record").arg(b);
    }
    common::KillOnDrop(
        c.stdout(Stdio::null())
            .stderr(std::fs::File::create(stderr).unwrap())
            .spawn()
            .expect("start trifuse run"),
    )
}

fn stop(child: &mut Child) -> std::process::ExitStatus {
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    child.wait().unwrap()
}

fn wait_for(file: &Path, text: &str, limit: Duration) -> String {
    let start = Instant::now();
    loop {
        let s = std::fs::read_to_string(file).unwrap_or_default();
        if s.contains(text) || start.elapsed() > limit {
            return s;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn unplug_and_replug_reconnects_and_frames_resume() {
    let dir = common::tmp_dir("replug");
    let link = dir.join("board");
    let (mut m1, s1, n1) = pty();
    point(&link, &n1);
    let bag = dir.join("replug.mcap");
    let log = dir.join("stderr.txt");
    let mut node = run_node(&link, None, Some(&bag), &log);
    let mut vb = board();
    std::thread::sleep(Duration::from_millis(500));
    let first = VirtualBoard::frames_for(3.0);
    trifuse::sim::io::stream(&mut vb, first, 1.0, &mut m1, None, None).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    drop(m1); // unplugged
    drop(s1);
    // The board keeps sending (and counting) while unplugged: it skips what the outage
    // took, measured, as a real board's clock runs on.
    let mut outages = vec![Instant::now()];
    let text = wait_for(&log, "link lost", Duration::from_secs(5));
    assert!(text.contains("link lost"), "{text}");
    std::thread::sleep(Duration::from_millis(700)); // 0.7 s without the device
    let (mut m2, _s2, n2) = pty();
    point(&link, &n2); // plugged back: same path, new device
    let text = wait_for(&log, "reconnected", Duration::from_secs(5));
    assert!(text.contains("reconnected"), "{text}");
    let mut gaps = vec![outages[0].elapsed().as_secs_f64()];
    for _ in 0..VirtualBoard::frames_for(gaps[0]) {
        vb.next_frame();
    }
    let second = VirtualBoard::frames_for(3.0);
    trifuse::sim::io::stream(&mut vb, second, 1.0, &mut m2, None, None).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    // Unplugged and plugged back a second time.
    drop(m2);
    drop(_s2);
    outages.push(Instant::now());
    let count = |what: &str| std::fs::read_to_string(&log).unwrap().matches(what).count();
    let start = Instant::now();
    while count("link lost") < 2 && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(count("link lost"), 2);
    std::thread::sleep(Duration::from_millis(700));
    let (mut m3, _s3, n3) = pty();
    point(&link, &n3);
    let start = Instant::now();
    while count("reconnected") < 2 && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(
        count("reconnected"),
        2,
        "{}",
        std::fs::read_to_string(&log).unwrap()
    );
    gaps.push(outages[1].elapsed().as_secs_f64());
    for _ in 0..VirtualBoard::frames_for(gaps[1]) {
        vb.next_frame();
    }
    let third = VirtualBoard::frames_for(2.0);
    trifuse::sim::io::stream(&mut vb, third, 1.0, &mut m3, None, None).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(stop(&mut node).success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("2 reconnects"), "{text}");
    // The frames lost while unplugged are counted live as `info` counts them, and the
    // replay reproduces the live outputs across the reconnect.
    let live_lost: u64 = text
        .rsplit(" frames, ")
        .next()
        .and_then(|t| t.split(" lost").next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no lost count in {text}"));
    assert!(
        live_lost >= 600,
        "{live_lost} frames lost live over a 0.9 s outage"
    );
    let info = trifuse().arg("info").arg(&bag).output().unwrap();
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.contains(&format!(" ok, {live_lost} lost")),
        "live {live_lost}: {info}"
    );
    let verify = trifuse()
        .args(["replay", "--verify"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        verify.status.success(),
        "{}{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );

    let r = BagReader::open(&bag).unwrap();
    let msgs = r.messages(false).unwrap();
    let raw: Vec<Imu> = msgs
        .iter()
        .filter(|m| m.topic == "/imu/data_raw")
        .map(|m| from_cdr(&m.data).unwrap())
        .collect();
    // Every frame sent while plugged in arrived (a partial frame at the unplug may not).
    assert!(
        raw.len() as u64 >= first + second + third - 2,
        "{} of {} frames",
        raw.len(),
        first + second + third
    );
    let stamps: Vec<u64> = raw.iter().map(|i| i.header.stamp.as_nanos()).collect();
    if let Some(i) = stamps.windows(2).position(|w| w[1] <= w[0]) {
        let around: Vec<i64> = stamps[i.saturating_sub(3)..(i + 4).min(stamps.len())]
            .iter()
            .map(|s| (*s as i64) - stamps[0] as i64)
            .collect();
        panic!(
            "stamps not monotonic across the reconnect at {i} of {}: {around:?}",
            stamps.len()
        );
    }
    // The stamps jump by the outages, as the board's clock ran on.
    let mut jumps: Vec<f64> = stamps
        .windows(2)
        .map(|w| (w[1] - w[0]) as f64 * 1e-9)
        .filter(|d| *d > 0.3)
        .collect();
    jumps.sort_by(f64::total_cmp);
    gaps.sort_by(f64::total_cmp);
    assert_eq!(jumps.len(), 2, "stamp jumps {jumps:?} for outages {gaps:?}");
    for (j, g) in jumps.iter().zip(&gaps) {
        assert!(
            (j - g).abs() < 0.4,
            "stamp jump {j} s for an outage of {g} s"
        );
    }
    // The link diagnostics said so.
    let link_reports: Vec<DiagnosticArray> = msgs
        .iter()
        .filter(|m| m.topic == "/diagnostics")
        .map(|m| from_cdr::<DiagnosticArray>(&m.data).unwrap())
        .filter(|d| d.status[0].name == trifuse::app::run_loop::LINK_STATUS_NAME)
        .collect();
    assert!(link_reports
        .iter()
        .any(|d| d.status[0].level == 2 && d.status[0].message.contains("disconnected")));
    assert_eq!(link_reports.last().unwrap().status[0].level, 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_device_fails_clearly_or_waits_for_it() {
    let dir = common::tmp_dir("missing");
    let link = dir.join("ttyUSB9");
    let p = params(&dir, "    reconnect: false\n");
    let out = trifuse()
        .args(["run", "--no-publish", "--port"])
        .arg(&link)
        .arg("--params-file")
        .arg(&p)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("ttyUSB9") && err.contains("cannot open") && err.contains("No such file"),
        "{err}"
    );

    // reconnect: true (the default): it waits, and reads the board once it appears.
    let log = dir.join("stderr.txt");
    let bag = dir.join("late.mcap");
    let mut node = run_node(&link, None, Some(&bag), &log);
    let text = wait_for(&log, "retrying", Duration::from_secs(5));
    assert!(
        text.contains("ttyUSB9") && text.contains("retrying"),
        "{text}"
    );
    std::thread::sleep(Duration::from_millis(1500));
    // Until it first opens, the port is "not found", not "disconnected".
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains("not found") && !text.contains("disconnected for"),
        "{text}"
    );
    let (mut m, _s, n) = pty();
    point(&link, &n);
    let text = wait_for(&log, "ttyUSB9: opened", Duration::from_secs(5));
    assert!(text.contains("ttyUSB9: opened"), "{text}");
    let frames = VirtualBoard::frames_for(1.0);
    trifuse::sim::io::stream(&mut board(), frames, 1.0, &mut m, None, None).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(stop(&mut node).success());
    assert_eq!(common::count_messages(&bag, "/imu/data_raw"), frames);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn busy_and_forbidden_devices_are_named() {
    let dir = common::tmp_dir("busy");
    let p = params(&dir, "    reconnect: false\n");
    let (_m, _s, name) = pty();
    // Another program holds the port (serialport takes an exclusive lock).
    let _holder = serialport::new(&name, 460_800).open_native().unwrap();
    let out = trifuse()
        .args(["run", "--no-publish", "--port", &name, "--params-file"])
        .arg(&p)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(&name) && err.contains("cannot open"), "{err}");
    drop(_holder);

    // Not permitted: a device node only root may open, opened as nobody.
    let (_m2, _s2, name2) = pty();
    std::fs::set_permissions(&name2, std::os::unix::fs::PermissionsExt::from_mode(0o600)).unwrap();
    let is_root = unsafe { libc::geteuid() } == 0;
    let mut cmd = if is_root {
        let mut c = Command::new("setpriv");
        c.args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            env!("CARGO_BIN_EXE_trifuse"),
        ]);
        c
    } else {
        trifuse()
    };
    // The parameter file must be readable by nobody too.
    std::fs::set_permissions(&p, std::os::unix::fs::PermissionsExt::from_mode(0o644)).unwrap();
    std::fs::set_permissions(&dir, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let out = cmd
        .args(["run", "--no-publish", "--port", &name2, "--params-file"])
        .arg(&p)
        .output()
        .expect("setpriv (util-linux)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&name2) && err.contains("ermission denied"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wrong_baud_rate_is_reported_as_such() {
    let dir = common::tmp_dir("baud");
    let (mut m, _s, name) = pty();
    let log = dir.join("stderr.txt");
    let mut node = run_node(Path::new(&name), None, None, &log);
    // What a 460800-baud stream looks like at another rate: bytes, never a valid frame.
    let mut rng = trifuse::sim::Rng::new(3);
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(2500) {
        let chunk: Vec<u8> = (0..400).map(|_| rng.next_u64() as u8).collect();
        m.write_all(&chunk).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    let text = wait_for(&log, "wrong baud rate", Duration::from_secs(3));
    assert!(stop(&mut node).success());
    assert!(
        text.contains("wrong baud rate") && text.contains("460800"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_configuration_is_refused_with_file_key_and_reason() {
    let dir = common::tmp_dir("config");
    let cases: &[(&str, &[&str])] = &[
        ("trifuse: [unclosed\n", &["not valid YAML"]),
        (
            "trifuse:\n  ros__parameters:\n    frame_idd: imu\n",
            &["'frame_idd'", "unknown parameter"],
        ),
        (
            "trifuse:\n  ros__parameters:\n    reconnect: yes please\n",
            &["'reconnect'", "wrong type"],
        ),
        (
            "trifuse:\n  ros__parameters:\n    complementary_tilt_tau_s: -1.0\n",
            &["'complementary_tilt_tau_s'", "outside"],
        ),
        (
            "trifuse:\n  ros__parameters:\n    mag_soft_iron: [1, 0, 0]\n",
            &["'mag_soft_iron'", "expected 9"],
        ),
        (
            "trifuse:\n  parameters:\n    frame_id: x\n",
            &["no ros__parameters"],
        ),
        (
            "other_node:\n  ros__parameters: {}\n",
            &["no section for this node"],
        ),
    ];
    for (i, (text, words)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{i}.yaml"));
        std::fs::write(&f, text).unwrap();
        let out = trifuse()
            .args([
                "run",
                "--no-publish",
                "--port",
                "/dev/null",
                "--params-file",
            ])
            .arg(&f)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "case {i}: {err}");
        assert!(
            err.contains(&format!("bad{i}.yaml")),
            "case {i} does not name the file: {err}"
        );
        for w in *words {
            assert!(err.contains(w), "case {i} lacks {w:?}: {err}");
        }
    }
    let out = trifuse()
        .args([
            "run",
            "--no-publish",
            "--port",
            "/dev/null",
            "--params-file",
            "/nonexistent/p.yaml",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1)
            && err.contains("/nonexistent/p.yaml")
            && err.contains("cannot read"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Streams `seconds` of data at `rate_hz` as fast as the node takes it; returns the node's
/// decoder counters from the bag.
fn load(rate_hz: f64, seconds: f64) -> (u64, trifuse::core::pipeline::PipelineStats) {
    let dir = common::tmp_dir(&format!("load{rate_hz}"));
    let (mut m, _s, name) = pty();
    let bag = dir.join("load.mcap");
    let log = dir.join("stderr.txt");
    let mut node = run_node(Path::new(&name), None, Some(&bag), &log);
    std::thread::sleep(Duration::from_millis(300));
    let mut vb = board().with_frame_rate(rate_hz);
    let frames = (seconds * rate_hz) as u64;
    trifuse::sim::io::stream(&mut vb, frames, 0.0, &mut m, None, None).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!(stop(&mut node).success());
    let r = trifuse::app::replay::replay(
        &bag,
        trifuse::app::replay::ReplayOptions {
            params: None,
            rate: None,
            publish: None,
            transport: None,
            outputs: Default::default(),
        },
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (frames, r.stats)
}

#[test]
fn full_rate_and_line_rate_lose_nothing() {
    // CI's share: 60 s of data each (time-compressed); scripts/soak.sh runs 10 minutes.
    for rate in [
        trifuse::core::wire::NOMINAL_FRAME_RATE_HZ,
        460_800.0 / 410.0,
    ] {
        let (sent, s) = load(rate, 60.0);
        let d = s.decoder;
        assert_eq!(d.frames_ok, sent, "rate {rate}: frames");
        assert_eq!(
            (d.lost_frames, d.crc_errors, d.skipped_bytes, s.clock_jumps),
            (0, 0, 0, 0),
            "rate {rate}"
        );
    }
}

#[test]
fn a_second_signal_forces_the_exit_and_completed_chunks_survive() {
    let dir = common::tmp_dir("twosignals");
    let bag = dir.join("two.mcap");
    let mut child = trifuse()
        .args(["demo", "--no-publish", "--duration", "60", "--record"])
        .arg(&bag)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(3000));
    // Two signals for certain: two of one kind would merge while pending, and a single
    // one finishes the bag in a few ms. Stopped, the child gets SIGINT and SIGTERM as
    // two pending signals; continued, it takes both: the second must force the exit.
    let pid = child.id() as i32;
    // SAFETY: kill(2) on our own child.
    unsafe {
        libc::kill(pid, libc::SIGSTOP);
        libc::kill(pid, libc::SIGINT);
        libc::kill(pid, libc::SIGTERM);
        libc::kill(pid, libc::SIGCONT);
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    let r = BagReader::open(&bag).unwrap();
    let n = r.messages(true).unwrap().len();
    assert!(n > 1000, "{n} messages readable");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ros_args_set_parameters_namespace_and_remaps() {
    let dir = common::tmp_dir("rosargs");
    let (mut m, _s, name) = pty();
    let bag = dir.join("ns.mcap");
    let log = dir.join("stderr.txt");
    let mut node = trifuse()
        .args(["run", "--no-publish", "--port", &name, "--record"])
        .arg(&bag)
        .args([
            "--ros-args",
            "-p",
            "frame_id:=imu_front",
            "-r",
            "__ns:=/robot1",
            "-r",
            "imu/data:=imu/filtered",
        ])
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    trifuse::sim::io::stream(
        &mut board(),
        VirtualBoard::frames_for(3.0),
        0.0,
        &mut m,
        None,
        None,
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    assert!(
        stop(&mut node).success(),
        "{}",
        std::fs::read_to_string(&log).unwrap()
    );
    let msgs = BagReader::open(&bag).unwrap().messages(false).unwrap();
    let topics: std::collections::BTreeSet<&str> = msgs.iter().map(|m| m.topic.as_str()).collect();
    for t in [
        "/robot1/imu/data_raw",
        "/robot1/imu/filtered",
        "/robot1/imu/mag",
        "/robot1/trifuse/serial",
        "/diagnostics",
    ] {
        assert!(topics.contains(t), "{t} missing from {topics:?}");
    }
    let first: Imu = from_cdr(
        &msgs
            .iter()
            .find(|m| m.topic == "/robot1/imu/data_raw")
            .unwrap()
            .data,
    )
    .unwrap();
    assert_eq!(first.header.frame_id, "imu_front");
    // A bad -p is refused with the name and the reason (1); a stray argument is usage (2).
    let refused = |ros: &[&str], code: i32, words: &[&str]| {
        let out = trifuse()
            .args(["run", "--no-publish", "--port", "/dev/null", "--ros-args"])
            .args(ros)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.code() == Some(code) && words.iter().all(|w| err.contains(w)),
            "{ros:?}: {err}"
        );
    };
    refused(
        &["-p", "gyro_range_dps:=200"],
        1,
        &["-p gyro_range_dps", "not one of"],
    );
    refused(&["--bogus"], 2, &["--bogus"]);
    let _ = std::fs::remove_dir_all(&dir);
}

fn library_bag(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(name)
}

/// `--record` never replaces an existing bag silently, and never deletes a folder that is
/// not a bag; a missing folder says "cannot create".
#[test]
fn record_refuses_an_existing_path_unless_overwrite() {
    let d = common::tmp_dir("overwrite");
    let out = d.join("out.mcap");
    let replay = |extra: &[&str]| {
        trifuse()
            .arg("replay")
            .arg(library_bag("standstill"))
            .arg("--record")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(replay(&[]).status.success());
    let again = replay(&[]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again.status.success() && err.contains("already exists") && err.contains("--overwrite"),
        "{err}"
    );
    assert!(replay(&["--overwrite"]).status.success());
    let folder = d.join("notes");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("todo.txt"), "keep me").unwrap();
    let o = trifuse()
        .args([
            "demo",
            "--no-publish",
            "--duration",
            "1",
            "--overwrite",
            "--record",
        ])
        .arg(&folder)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("not a bag"), "{err}");
    assert!(folder.join("todo.txt").exists());
    let o = trifuse()
        .args([
            "demo",
            "--no-publish",
            "--duration",
            "1",
            "--record",
            "/nonexistent/x.mcap",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("cannot create") && err.contains("/nonexistent"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Replay rates that mean nothing are refused; at a tiny rate SIGTERM still ends the
/// replay at once; `-p` alone re-fuses the data.
#[test]
fn replay_rates_signals_and_ros_parameters() {
    for rate in ["0", "-1", "nan", "inf"] {
        let o = trifuse()
            .arg("replay")
            .arg(library_bag("standstill"))
            .arg(format!("--rate={rate}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("positive finite"),
            "--rate {rate}: {err}"
        );
    }
    let child = trifuse()
        .arg("replay")
        .arg(library_bag("standstill"))
        .args(["--rate", "1e-9"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let t = Instant::now();
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait_with_output().unwrap().status;
    let took = t.elapsed();
    assert!(took < Duration::from_secs(1), "SIGTERM took {took:?}");
    assert!(status.success(), "{status:?}");
    let o = trifuse()
        .arg("replay")
        .arg(library_bag("seed_tilt"))
        .args(["--ros-args", "-p", "filter:=kalman"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains("the given parameters"),
        "{out}"
    );
    // Where parameters mean nothing they are refused, not dropped.
    for args in [&["info"][..], &["sim", "--pty", "--duration", "1"][..]] {
        let mut c = trifuse();
        c.args(args);
        if args[0] == "info" {
            c.arg(library_bag("standstill"));
        }
        let o = c
            .args(["--ros-args", "-p", "frame_id:=x"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("mean nothing here"),
            "{args:?}: {err}"
        );
    }
}

/// Calibrations that would be no calibration are refused with the reason; so is a
/// domain id out of range, by its name.
#[test]
fn meaningless_calibrations_and_domain_ids_are_refused() {
    let o = trifuse()
        .args(["calibrate", "gyro", "--window", "0"])
        .arg(library_bag("standstill"))
        .arg("--out")
        .arg(std::env::temp_dir().join(format!("trifuse-never-{}.yaml", std::process::id())))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("at least 1 s"), "{err}");
    let o = trifuse()
        .arg("allan")
        .arg(library_bag("seed_tilt"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("not at rest"), "{err}");
    let o = trifuse()
        .env("ROS_DOMAIN_ID", "999")
        .args(["demo", "--no-publish", "--duration", "1", "--record"])
        .arg(std::env::temp_dir().join(format!("trifuse-dom-{}.mcap", std::process::id())))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("ROS_DOMAIN_ID=\"999\" is not a ROS domain id"),
        "{err}"
    );
}

/// The board moving while the node measures its gyro offset at start: the log says so
/// once, with what to do (imu/data waits for the standstill).
#[test]
fn a_board_moving_at_start_is_said_once_with_what_to_do() {
    let dir = common::tmp_dir("moving");
    let (mut m, _s, n) = pty();
    let log = dir.join("stderr.txt");
    let mut node = run_node(Path::new(&n), None, None, &log);
    let mut vb = VirtualBoard::new(
        scenario::by_name("fast_rotation").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        4,
    );
    // Skip the scenario's opening hold: the node starts while the board turns.
    for _ in 0..VirtualBoard::frames_for(2.5) {
        vb.next_frame();
    }
    std::thread::sleep(Duration::from_millis(300));
    trifuse::sim::io::stream(
        &mut vb,
        VirtualBoard::frames_for(4.0),
        1.0,
        &mut m,
        None,
        None,
    )
    .unwrap();
    assert!(stop(&mut node).success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(text.matches("the board moves").count(), 1, "{text}");
    assert!(text.contains("gyro_offset_rad_s"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A full disk while recording (here a file-size limit, RLIMIT_FSIZE, in the child
/// only): the node says the recording failed, closes the bag as far as it can, and goes
/// on reading the board; the complete chunks are readable through `bag recover`.
#[test]
fn a_full_disk_stops_the_recording_not_the_node() {
    use std::os::unix::process::CommandExt;
    let dir = common::tmp_dir("fulldisk");
    let (mut m, _s, n) = pty();
    let bag = dir.join("full.mcap");
    let log = dir.join("stderr.txt");
    let mut c = trifuse();
    c.args(["run", "--no-publish", "--port", &n, "--record"])
        .arg(&bag)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap());
    // SAFETY: async-signal-safe calls only, between fork and exec.
    unsafe {
        c.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 300 * 1024,
                rlim_max: 300 * 1024,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            // EFBIG instead of the default SIGXFSZ kill: what a full disk's ENOSPC is.
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let mut node = c.spawn().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    trifuse::sim::io::stream(
        &mut board(),
        VirtualBoard::frames_for(6.0),
        1.0,
        &mut m,
        None,
        None,
    )
    .unwrap();
    let text = wait_for(&log, "recording to", Duration::from_secs(2));
    assert!(
        text.contains("failed") && text.contains("publishing goes on"),
        "{text}"
    );
    // The user is told the OS's reason (EFBIG here, ENOSPC on a full disk), not only the
    // mcap crate's "attempted another write after a write method failed".
    assert!(text.contains("File too large"), "{text}");
    // Still running: it reads the board after the failure and stops cleanly on SIGINT.
    assert!(
        node.try_wait().unwrap().is_none(),
        "the node stopped: {text}"
    );
    assert!(stop(&mut node).success());
    let out = dir.join("saved");
    let o = trifuse()
        .args(["bag", "recover"])
        .arg(&bag)
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let saved = BagReader::open(&out)
        .unwrap()
        .messages(false)
        .unwrap()
        .len();
    assert!(
        saved > 1000,
        "{saved} messages saved from the full disk's bag"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
