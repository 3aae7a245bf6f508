//! Protocol v2 end to end without ROS: the node sets a v2 virtual board from its
//! parameters (and records what it sent), a v1 board is left alone and reported, and the
//! host's device model and the board's command handling, joined by a lossy link, agree
//! on the configuration while a run-time range change keeps the orientation continuous.

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;
use trifuse::bag::reader::BagReader;
use trifuse::core::board::BoardModel;
use trifuse::core::device::{Device, DeviceState, Outcome, Request};
use trifuse::core::pipeline::{Pipeline, PipelineConfig};
use trifuse::core::wire::{CommandCode, Decoder, DeviceConfig, Event, PROTOCOL_V2};
use trifuse::iface::cdr::from_cdr;
use trifuse::iface::msgs::SerialChunk;
use trifuse::sim::device::DeviceModel;
use trifuse::sim::{scenario, SensorModel, VirtualBoard};

fn chunks(bag: &std::path::Path, topic: &str) -> Vec<Vec<u8>> {
    BagReader::open(bag)
        .unwrap()
        .messages(false)
        .unwrap()
        .iter()
        .filter(|m| m.topic == topic)
        .map(|m| from_cdr::<SerialChunk>(&m.data).unwrap().data)
        .collect()
}

/// `-p gyro_range_dps:=75 -p output_rate_hz:=100`: the board is asked, then set register
/// by register; it sends at 102.4 frames/s (the nearest SMPL_PRD rate) with the 75 deg/s
/// scale, the orientation is right, the bag holds the commands sent and replays byte
/// for byte (the range change is in the recorded replies), and `info` names the board.
#[test]
fn a_v2_board_is_set_from_the_parameters_and_replays_byte_exact() {
    let dir = common::tmp_dir("device-v2");
    let bag = dir.join("v2.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "demo",
            "--no-publish",
            "--duration",
            "6",
            "--overwrite",
            "--record",
        ])
        .arg(&bag)
        .args([
            "--ros-args",
            "-p",
            "gyro_range_dps:=75",
            "-p",
            "output_rate_hz:=100",
            "-p",
            "mag_rate_hz:=3",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("board configured") && stderr.contains("sample_rate_hz 102.40"),
        "{stderr}"
    );
    // What the host sent, in order: GET_INFO, then each register that differed.
    let sent = common::sent_commands(&bag);
    assert_eq!(
        sent,
        vec![
            (CommandCode::GetInfo as u8, 0),
            (CommandCode::SetRate as u8, 0x000F),
            (CommandCode::SetRangeFilter as u8, 0x0102),
            (CommandCode::SetMagRate as u8, 1),
        ]
    );
    // The board's last reply says so too.
    let mut d = Decoder::new();
    let mut last = None;
    for c in chunks(&bag, "/trifuse/serial") {
        for e in d.push(&c) {
            if let Event::Reply(r) = e {
                last = Some(*r);
            }
        }
    }
    let last = last.expect("replies recorded");
    assert_eq!(
        last.config,
        DeviceConfig {
            smpl_prd: 0x000F,
            sens_avg: 0x0102,
            mag_rate: 1
        }
    );
    // 102.4 frames/s after the set.
    let stamps = common::imu_raw_stamps(&bag);
    let tail = &stamps[stamps.len() / 2..];
    let rate = (tail.len() - 1) as f64 / (tail[tail.len() - 1] - tail[0]);
    assert!((rate - 102.4).abs() < 0.5, "rate {rate}");
    // A wrong scale (4x) would turn the orientation by far more than this.
    let rmse: f64 = stdout
        .lines()
        .find_map(|l| l.split("orientation RMSE ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .expect("the demo's RMSE");
    assert!(rmse < 1.5, "orientation RMSE {rmse} deg");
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
    let info = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .arg("info")
        .arg(&bag)
        .output()
        .unwrap();
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.contains("board:    protocol 2, firmware 2.0")
            && info.contains("102.40 frames/s, +-75 deg/s")
            && info.contains("device:   ")
            && info.contains("serial 1"),
        "{info}"
    );
}

/// A v1 board (no commands in its protocol) streams on; the node sends it nothing and
/// says the configuration parameters are unsupported.
#[test]
fn a_v1_board_is_left_alone_and_reported() {
    let dir = common::tmp_dir("device-v1");
    let bag = dir.join("v1.mcap");
    let log = dir.join("stderr.txt");
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let port = serialport::SerialPort::name(&slave).unwrap();
    let mut node = common::KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["run", "--no-publish", "--port", &port, "--record"])
            .arg(&bag)
            .args(["--ros-args", "-p", "output_rate_hz:=100"])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut vb = VirtualBoard::new(
        scenario::by_name("seed_tilt").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        3,
    );
    trifuse::sim::io::stream(&mut vb, 2048, 1.0, &mut master, None, None).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    assert!(node.0.wait().unwrap().success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains("protocol v1 board") && text.contains("unsupported"),
        "{text}"
    );
    assert_eq!(common::count_messages(&bag, "/trifuse/serial_tx"), 0);
    // Nothing came back on the line.
    serialport::SerialPort::set_timeout(&mut master, Duration::from_millis(100)).unwrap();
    let mut b = [0u8; 64];
    let n = std::io::Read::read(&mut master, &mut b).unwrap_or(0);
    assert_eq!(n, 0, "the node wrote to a v1 board");
    let meta = BagReader::open(&bag).unwrap().metadata().unwrap();
    assert_eq!(
        meta["trifuse_device"].get("protocol").map(String::as_str),
        Some("1")
    );
    drop(slave);
}

/// The host's device model and the board's command handling over a link that loses
/// the first copy of every command: every command is retried and answered once, the
/// board ends in the configuration asked for, a run-time range change (300 -> 75 deg/s)
/// changes the words' scale without a jump in the orientation, a refused value leaves
/// the board as it was, the self-test answers, and after a RESET the host asks the
/// board again and learns why it restarted.
#[test]
fn commands_over_a_lossy_link_and_a_range_change_in_flight() {
    let mut board = VirtualBoard::new(
        scenario::by_name("seed_tilt").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        11,
    )
    .with_protocol(PROTOCOL_V2);
    let mut model = DeviceModel::default();
    let mut host = Device::new(DeviceConfig::default());
    let mut pipeline = Pipeline::new(PipelineConfig::default());
    let mut sent = std::collections::HashMap::<Vec<u8>, u32>::new();
    let mut outputs = Vec::new();
    let (mut configure, mut refused, mut self_test) = (None, None, None);
    let mut outcomes = Vec::new();
    let frames = 13 * 819;
    let mut reset = None;
    for k in 0..frames {
        let sf = board.next_frame();
        let t = sf.t_s;
        let mut bytes = trifuse::core::wire::encode_frame(&sf.frame).to_vec();
        if let Some(r) = model.step(t, &mut board) {
            bytes.extend_from_slice(&r);
        }
        pipeline.push_bytes(&bytes, t, &mut |o| {
            outputs.push((o.seq, o.imu.gyr_rad_s, o.orientation, sf.truth))
        });
        if let Some(v) = pipeline.protocol_version() {
            host.frame_version(v);
        }
        for r in pipeline.take_replies() {
            host.on_reply(&r);
        }
        if k == 6 * 819 {
            configure = Some(host.request(Request::Configure(DeviceConfig {
                sens_avg: 0x0102,
                ..DeviceConfig::default()
            })));
        }
        if k == 8 * 819 {
            refused = Some(host.request(Request::Configure(DeviceConfig {
                smpl_prd: 0x0100, // reserved bits: the board refuses it
                sens_avg: 0x0102,
                mag_rate: 3,
            })));
        }
        if k == 10 * 819 {
            self_test = Some(host.request(Request::SelfTest));
        }
        if k == 11 * 819 {
            reset = Some(host.request(Request::Reset));
        }
        outcomes.extend(host.take_done());
        if let Some(cmd) = host.poll(t) {
            // The first copy of each command is lost on the way.
            let n = sent.entry(cmd.to_vec()).or_insert(0);
            *n += 1;
            if *n > 1 {
                model.receive(&cmd);
            }
        }
    }
    assert_eq!(host.state(), DeviceState::Configured, "{:?}", host.report());
    assert!(host.retries >= 3, "every command was retried");
    let done = |id| {
        outcomes
            .iter()
            .find(|(i, _)| Some(*i) == id)
            .map(|(_, o)| o.clone())
    };
    assert!(matches!(done(configure), Some(Outcome::Done(_))));
    assert!(matches!(done(refused), Some(Outcome::Failed(w)) if w.contains("refused")));
    assert!(matches!(done(self_test), Some(Outcome::Done(r)) if r.detail == 0));
    // RESET: the board restarts its counter; the host asks it again and learns why.
    assert!(matches!(done(reset), Some(Outcome::Done(_))));
    assert_eq!(pipeline.stats().restarts, 1);
    assert_eq!(
        host.reset_cause(),
        Some(trifuse::core::wire::ResetCause::External)
    );
    assert_eq!(
        host.config().map(|c| (c.smpl_prd, c.sens_avg)),
        Some((0x0001, 0x0102)),
        "the refused set changed nothing"
    );
    // Around the change: no jump in attitude, and as accurate after it as before.
    let change = (6 * 819) as u64;
    let mut max_step_deg: f64 = 0.0;
    let mut prev: Option<nalgebra::UnitQuaternion<f64>> = None;
    for (seq, _, q, _) in &outputs {
        if let (Some(p), Some(q)) = (prev, q) {
            if *seq > change - 819 && *seq < change + 2 * 819 {
                max_step_deg = max_step_deg.max(p.angle_to(q).to_degrees());
            }
        }
        prev = *q;
    }
    assert!(
        max_step_deg < 0.5,
        "the orientation jumped {max_step_deg} deg"
    );
    let rmse = |from: u64, to: u64| {
        let e: Vec<f64> = outputs
            .iter()
            .filter(|(s, _, q, _)| *s >= from && *s < to && q.is_some())
            .map(|(_, _, q, t)| q.unwrap().angle_to(t).to_degrees().powi(2))
            .collect();
        (e.iter().sum::<f64>() / e.len() as f64).sqrt()
    };
    let (before, after) = (rmse(3 * 819, change), rmse(change, 8 * 819));
    assert!(
        after < 1.5 && after < 2.0 * before + 0.3,
        "orientation RMSE {before:.2} deg before the change, {after:.2} after"
    );
}

/// After a reconnect (the board's port gone and back, here a fresh v2 board) the node
/// asks the board again and sets it again.
#[test]
fn a_reconnected_board_is_asked_and_set_again() {
    let dir = common::tmp_dir("device-reconnect");
    let link = dir.join("board");
    let bag = dir.join("reconnect.mcap");
    let log = dir.join("stderr.txt");
    let point = |target: &str| {
        let tmp = link.with_extension("new");
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(target, &tmp).unwrap();
        std::fs::rename(&tmp, &link).unwrap();
    };
    let exe = std::path::Path::new(env!("CARGO_BIN_EXE_trifuse"));
    let (mut sim1, pty1) = common::start_sim_pty(exe, &["--duration", "3"]);
    point(&pty1);
    let mut node = common::KillOnDrop(
        Command::new(exe)
            .args(["run", "--no-publish", "--port"])
            .arg(&link)
            .arg("--record")
            .arg(&bag)
            .args(["--ros-args", "-p", "gyro_range_dps:=150"])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let wait_for = |what: &str, n: usize| {
        let start = std::time::Instant::now();
        while std::fs::read_to_string(&log)
            .unwrap_or_default()
            .matches(what)
            .count()
            < n
            && start.elapsed() < Duration::from_secs(10)
        {
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    wait_for("board configured", 1);
    sim1.wait().unwrap(); // its 3 s are over: the port goes away
    wait_for("link lost", 1);
    let (mut sim2, pty2) = common::start_sim_pty(exe, &["--duration", "3"]);
    point(&pty2);
    wait_for("board configured", 2);
    sim2.wait().unwrap();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    assert!(node.0.wait().unwrap().success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(text.matches("board configured").count(), 2, "{text}");
    let sent = common::sent_commands(&bag);
    let once = [
        (CommandCode::GetInfo as u8, 0),
        (CommandCode::SetRangeFilter as u8, 0x0202),
    ];
    assert_eq!(sent, [once, once].concat(), "{text}");
}
