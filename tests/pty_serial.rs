//! Virtual board -> pseudo-terminal -> the serial edge (opened by path, as a real port) ->
//! decoder: every frame equals what the virtual board sent, none lost, none corrupted.

use trifuse::board::BoardModel;
use trifuse::serial::SerialPort;
use trifuse::sim::{scenario, SensorModel, VirtualBoard};
use trifuse::wire::{Decoder, Frame, BAUD_RATE};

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
            trifuse::sim_io::stream(&mut vb, frames, 0.0, &mut master, None, None).expect("write");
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
        got.extend(d.push(&buf[..n]).map(|x| x.frame));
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
