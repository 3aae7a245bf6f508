//! Virtual board -> pseudo-terminal -> the serial edge (opened by path, as a real port) ->
//! decoder: every frame equals what the virtual board sent, none lost, none corrupted.

mod common;

use trifuse::core::board::BoardModel;
use trifuse::core::wire::{Decoder, Frame, BAUD_RATE};
use trifuse::edge::serial::SerialPort;
use trifuse::sim::{scenario, SensorModel, VirtualBoard};

#[test]
fn virtual_board_through_a_pty_arrives_intact() {
    let (mut master, slave) = serialport::TTYPort::pair().expect("pty pair");
    let path = serialport::SerialPort::name(&slave).expect("pty name");
    let frames = 8192u64; // 10 s of data at 819.2 Hz
    let make = || {
        VirtualBoard::new(
            scenario::by_name("fast_rotation").unwrap(),
            SensorModel::default(),
            BoardModel::default(),
            7,
        )
    };
    let expected: Vec<Frame> = make().take(frames as usize).map(|s| s.frame).collect();

    let mut port = SerialPort::open(&path, BAUD_RATE).expect("open pty slave as a serial port");
    let writer = std::thread::spawn(move || {
        let mut vb = make();
        let n =
            trifuse::sim::io::stream(&mut vb, frames, 0.0, &mut master, None, None).expect("write");
        (n, master)
    });
    let mut d = Decoder::new();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    let mut idle = 0;
    while got.len() < expected.len() && idle < 40 {
        let n = port.read(&mut buf).expect("read");
        if n == 0 {
            idle += 1;
            continue;
        }
        idle = 0;
        got.extend(d.push(&buf[..n]).filter_map(|x| x.frame()).map(|x| x.frame));
    }
    let (sent, _master) = writer.join().unwrap();
    drop(slave);
    assert_eq!(sent, frames);
    assert_eq!(got.len(), expected.len(), "frames received");
    assert!(
        got == expected,
        "a frame differs from what the virtual board sent"
    );
    let s = d.stats();
    assert_eq!(
        (
            s.crc_errors,
            s.lost_frames,
            s.skipped_bytes,
            s.framing_errors
        ),
        (0, 0, 0, 0)
    );
}

/// The README's `trifuse sim --pty` workflow by hand: the virtual board keeps sending
/// while no reader is attached (bytes dropped, as a real board's would be), a node that
/// attaches late reads it, and the board runs its whole duration.
#[test]
fn the_virtual_board_keeps_sending_with_no_reader_and_a_late_node_reads_it() {
    use std::io::BufRead;
    let dir = std::env::temp_dir().join(format!("trifuse-simpty-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut sim = std::process::Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "sim",
            "--pty",
            "--duration",
            "4",
            "--scenario",
            "standstill",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut path = String::new();
    std::io::BufReader::new(sim.stdout.take().unwrap())
        .read_line(&mut path)
        .unwrap();
    let path = path.trim().to_string();
    // Nobody reads for a second (the board would have stopped after 0.7 s before).
    std::thread::sleep(std::time::Duration::from_secs(1));
    let bag = dir.join("late.mcap");
    let node = std::process::Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["run", "--no-publish", "--port", &path, "--record"])
        .arg(&bag)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    assert!(node.wait_with_output().unwrap().status.success());
    let out = sim.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("3277 frames sent"),
        "the board ran its 4 s: {err}"
    );
    let n = common::count_messages(&bag, "/imu/data_raw");
    assert!(n > 800, "the late node read {n} samples");
    let _ = std::fs::remove_dir_all(&dir);
}
