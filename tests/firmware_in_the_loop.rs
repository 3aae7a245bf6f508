//! Firmware in the loop: virtual-board stimulus -> the unmodified firmware ELF in simavr
//! (ATmega328P build; firmware/sim/harness.c models the ADIS16350, the AD7706 and the
//! HMC1043 straps) -> pseudo-terminal -> `trifuse run` -> bag. Checks: every decoded
//! frame equals the stimulus, none lost, no CRC error, the documented rate for 10 s of
//! simulated time, the fused orientation as accurate as from the virtual board, and the
//! ATmega8 flash/RAM budget with the measured stack peak.
//!
//! Needs gcc-avr, avr-libc, simavr, libsimavr-dev, libelf-dev (scripts/test.sh installs
//! them); `make -C firmware test` runs it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use trifuse::bag::reader::BagReader;
use trifuse::core::board::BoardModel;
use trifuse::core::metrics::{errors, Rmse};
use trifuse::core::pipeline::{Pipeline, PipelineConfig};
use trifuse::core::wire::{Decoder, Frame, StatusFlags};
use trifuse::sim::{scenario, SensorModel, VirtualBoard};

mod common;

const SECONDS: f64 = 10.0;
const SEED: u64 = 21;

fn firmware_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("firmware")
}

fn board() -> VirtualBoard {
    VirtualBoard::new(
        scenario::by_name("seed_tilt").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        SEED,
    )
}

fn make(targets: &[&str]) {
    let out = Command::new("make")
        .arg("-C")
        .arg(firmware_dir())
        .args(targets)
        .output()
        .expect("make");
    assert!(
        out.status.success(),
        "make {targets:?} failed (gcc-avr, avr-libc, simavr, libsimavr-dev, libelf-dev needed: scripts/test.sh installs them):\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprint!("{}", String::from_utf8_lossy(&out.stdout));
}

fn symbol(elf: &Path, name: &str) -> u32 {
    let out = Command::new("avr-nm").arg(elf).output().expect("avr-nm");
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.ends_with(&format!(" {name}")))
        .unwrap_or_else(|| panic!("no {name} in {}", elf.display()));
    u32::from_str_radix(line.split(' ').next().unwrap(), 16).unwrap() & 0xFFFF
}

fn section_sizes(elf: &Path) -> HashMap<String, u64> {
    let out = Command::new("avr-size")
        .arg("-A")
        .arg(elf)
        .output()
        .expect("avr-size");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            Some((it.next()?.to_string(), it.next()?.parse().ok()?))
        })
        .collect()
}

#[test]
#[ignore = "needs the AVR toolchain and simavr: make -C firmware test (scripts/test.sh) runs it"]
fn firmware_in_simavr_sends_exactly_the_stimulus() {
    make(&["all", "size", "harness"]);
    let dir = common::tmp_dir("fil");
    let stimulus = dir.join("stimulus.txt");
    let frames = VirtualBoard::frames_for(SECONDS);
    let st = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "sim",
            "--scenario",
            "seed_tilt",
            "--seed",
            &SEED.to_string(),
            "--duration",
            &SECONDS.to_string(),
            "--stimulus",
        ])
        .arg(&stimulus)
        .status()
        .unwrap();
    assert!(st.success());
    let expected: Vec<Frame> = board().take(frames as usize).map(|s| s.frame).collect();

    // The node first: with reconnect (the default) it waits for the harness's pty link.
    let link = dir.join("board");
    let bag = dir.join("fil.mcap");
    let mut node = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["run", "--no-publish", "--port"])
        .arg(&link)
        .arg("--record")
        .arg(&bag)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let elf = firmware_dir().join("build/trifuse-atmega328p.elf");
    let start = Instant::now();
    let harness = Command::new(firmware_dir().join("build/harness"))
        .arg("-f")
        .arg(&elf)
        .arg("-s")
        .arg(&stimulus)
        .args(["-t", &(SECONDS + 0.5).to_string(), "-e"])
        .arg(format!("{:x}", symbol(&elf, "_end")))
        .arg("-l")
        .arg(&link)
        .output()
        .unwrap();
    let wall = start.elapsed();
    let report = String::from_utf8_lossy(&harness.stdout).to_string();
    assert!(
        harness.status.success(),
        "harness: {report}{}",
        String::from_utf8_lossy(&harness.stderr)
    );
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    assert!(node.wait().unwrap().success());
    let value = |k: &str| -> f64 {
        report
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{k} ")))
            .unwrap_or_else(|| panic!("no {k}: {report}"))
            .parse()
            .unwrap()
    };

    // Every frame the firmware sent, decoded from the bag's raw bytes.
    let reader = BagReader::open(&bag).unwrap();
    let msgs = reader.messages(false).unwrap();
    let chunks = trifuse::bag::chunks::serial_chunks(&reader, &msgs).unwrap();
    let mut d = Decoder::new();
    let got: Vec<Frame> = chunks
        .iter()
        .flat_map(|c| {
            d.push(&c.data)
                .filter_map(|x| x.frame())
                .map(|x| x.frame)
                .collect::<Vec<_>>()
        })
        .collect();
    let s = d.stats();
    assert_eq!(
        (
            s.crc_errors,
            s.framing_errors,
            s.lost_frames,
            s.skipped_bytes
        ),
        (0, 0, 0, 0),
        "{s:?}"
    );
    assert_eq!(
        got.len() as u64,
        frames,
        "frames received (harness: {report})"
    );
    let mut mag_samples = 0;
    // The field codes the harness served: the stimulus file's last six columns.
    let stim_mag: Vec<trifuse::core::wire::MagPhases> = std::fs::read_to_string(&stimulus)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<u16> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            trifuse::core::wire::MagPhases {
                set: [v[8], v[9], v[10]],
                reset: [v[11], v[12], v[13]],
            }
        })
        .collect();
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g.counter, i as u16);
        assert_eq!(
            (g.gyro_words, g.accel_words, g.temp_word, g.diag_stat),
            (e.gyro_words, e.accel_words, e.temp_word, e.diag_stat),
            "frame {i}"
        );
        assert!(
            g.status.has(StatusFlags::ADIS_READY) && !g.status.has(StatusFlags::TX_OVERFLOW),
            "frame {i} status {:?}",
            g.status
        );
        if g.status.has(StatusFlags::MAG_VALID) {
            // Each code is the one the stimulus held for that bridge and strap phase at
            // some moment (the six conversions of a sample happen at different times).
            for a in 0..3 {
                let set_ok = stim_mag.iter().any(|m| m.set[a] == g.mag.set[a]);
                let reset_ok = stim_mag.iter().any(|m| m.reset[a] == g.mag.reset[a]);
                assert!(
                    set_ok && reset_ok,
                    "frame {i} axis {a}: magnetometer codes {:?} not from the stimulus",
                    g.mag
                );
            }
            if i > 0 && got[i - 1].mag_counter != g.mag_counter {
                mag_samples += 1;
            }
        }
    }
    // The rate: sample-clock steps of 2250 ticks (819.2 Hz) within the capture's +-1 tick.
    let steps: Vec<u32> = got
        .windows(2)
        .map(|w| w[1].sample_clock.wrapping_sub(w[0].sample_clock))
        .collect();
    assert!(
        steps.iter().all(|s| (2249..=2251).contains(s)),
        "clock steps {:?}",
        steps
            .iter()
            .filter(|s| !(2249..=2251).contains(*s))
            .take(5)
            .collect::<Vec<_>>()
    );
    let span = steps.iter().map(|s| u64::from(*s)).sum::<u64>() as f64 / 1_843_200.0;
    let rate = steps.len() as f64 / span;
    let mag_rate = f64::from(mag_samples) / span;
    assert!((rate - 819.2).abs() < 0.01, "frame rate {rate}");
    assert!(mag_rate > 15.0, "magnetometer rate {mag_rate}");

    // Fusion from the firmware's frames vs from the virtual board's own frames.
    let truth: Vec<_> = board().take(frames as usize).map(|s| s.truth).collect();
    let score = |chunks: &[(f64, Vec<u8>)]| {
        let mut p = Pipeline::new(PipelineConfig::default());
        let mut rmse = Rmse::default();
        for (t, data) in chunks {
            p.push_bytes(data, *t, &mut |o| {
                if let (Some(q), Some(tr)) = (o.orientation, truth.get(o.seq as usize)) {
                    rmse.push(errors(&q, tr));
                }
            });
        }
        rmse.degrees().unwrap().0
    };
    let fil: Vec<(f64, Vec<u8>)> = chunks
        .iter()
        .map(|c| (c.stamp.as_secs_f64(), c.data.clone()))
        .collect();
    let sim: Vec<(f64, Vec<u8>)> = board()
        .take(frames as usize)
        .map(|s| {
            (
                100.0 + s.t_s,
                trifuse::core::wire::encode_frame(&s.frame).to_vec(),
            )
        })
        .collect();
    let (fil_rmse, sim_rmse) = (score(&fil), score(&sim));
    assert!(
        fil_rmse <= sim_rmse * 1.25 + 0.05,
        "firmware path {fil_rmse:.3} deg vs virtual board {sim_rmse:.3} deg"
    );

    // Budget on the ATmega8: flash <= 8 KB; data + bss + measured stack peak <= 1 KB.
    let m8 = section_sizes(&firmware_dir().join("build/trifuse-atmega8.elf"));
    let flash = m8[".text"] + m8[".data"];
    let stack = value("stack_peak_bytes") as u64;
    let ram = m8[".data"] + m8.get(".bss").copied().unwrap_or(0) + stack;
    let wire_bytes_per_s = value("bytes") / (value("cycles") / 14_745_600.0);
    let load = wire_bytes_per_s * 10.0 / 460_800.0;
    eprintln!(
        "firmware in the loop: {} frames in {SECONDS} s simulated ({:.1} s wall), {rate:.3} frames/s, magnetometer {mag_rate:.1} Hz, \
         0 lost, 0 CRC errors; UART load {:.1} % (margin {:.1} %); ATmega8 flash {flash} B of 8192, RAM {ram} B of 1024 \
         (data+bss {} B + stack peak {stack} B); RMSE {fil_rmse:.3} deg (virtual board {sim_rmse:.3} deg)",
        got.len(),
        wall.as_secs_f64(),
        load * 100.0,
        (1.0 - load) * 100.0,
        ram - stack
    );
    assert!(
        flash <= 8192 && ram <= 1024,
        "over budget: flash {flash}, RAM {ram}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trifuse sim --stimulus` for `scenario`, `seconds` long, into `dir`.
fn stimulus_file(dir: &Path, scenario: &str, seconds: f64) -> PathBuf {
    let stimulus = dir.join(format!("{scenario}.txt"));
    let st = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["sim", "--scenario", scenario, "--seed", &SEED.to_string()])
        .args(["--duration", &seconds.to_string(), "--stimulus"])
        .arg(&stimulus)
        .status()
        .unwrap();
    assert!(st.success());
    stimulus
}

/// The harness on the 328P build with `stimulus`, its UART at `link`, for `seconds` of
/// simulated time; its report.
fn harness(stimulus: &Path, seconds: f64, link: &Path) -> String {
    let elf = firmware_dir().join("build/trifuse-atmega328p.elf");
    let out = Command::new(firmware_dir().join("build/harness"))
        .arg("-f")
        .arg(&elf)
        .arg("-s")
        .arg(stimulus)
        .args(["-t", &seconds.to_string(), "-e"])
        .arg(format!("{:x}", symbol(&elf, "_end")))
        .arg("-l")
        .arg(link)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "harness: {report}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    report
}

/// Protocol v2 between the node and the real firmware: `trifuse run -p
/// gyro_range_dps:=75 -p output_rate_hz:=100` asks the board what it is, sets it to
/// SMPL_PRD 0x000F and SENS_AVG 0x0102; the board then sends 102.4 frames/s with the
/// 75 deg/s scale (its words are 4x the stimulus's ±300 deg/s words, as the host scales
/// them), and the orientation fused from its frames is as good as at full rate.
#[test]
#[ignore = "needs the AVR toolchain and simavr: make -C firmware test (scripts/test.sh) runs it"]
fn firmware_in_simavr_is_set_by_the_node_from_its_parameters() {
    use trifuse::core::board::adis16350::data14;
    use trifuse::core::wire::{CommandCode, Event};
    make(&["all", "harness"]);
    let dir = common::tmp_dir("fil-v2");
    let seconds = 8.0;
    let stimulus = stimulus_file(&dir, "seed_tilt", seconds);
    let stim_gyro: Vec<[u16; 3]> = std::fs::read_to_string(&stimulus)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<u16> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let link = dir.join("board");
    let bag = dir.join("v2.mcap");
    let log = dir.join("node.txt");
    let mut node = common::KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["run", "--no-publish", "--port"])
            .arg(&link)
            .arg("--record")
            .arg(&bag)
            .args([
                "--ros-args",
                "-p",
                "gyro_range_dps:=75",
                "-p",
                "output_rate_hz:=100",
            ])
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    harness(&stimulus, seconds, &link);
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    assert!(node.0.wait().unwrap().success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains("board configured")
            && text.contains("mcu ATmega328P")
            && text.contains("firmware 2.0"),
        "{text}"
    );
    let sent = common::sent_commands(&bag);
    assert_eq!(
        &sent[..3],
        &[
            (CommandCode::GetInfo as u8, 0),
            (CommandCode::SetRate as u8, 0x000F),
            (CommandCode::SetRangeFilter as u8, 0x0102),
        ],
        "{sent:?}"
    );
    // The frames and replies as the firmware sent them.
    let reader = BagReader::open(&bag).unwrap();
    let msgs = reader.messages(false).unwrap();
    let chunks = trifuse::bag::chunks::serial_chunks(&reader, &msgs).unwrap();
    let mut d = Decoder::new();
    let mut events = Vec::new();
    for c in &chunks {
        events.extend(d.push(&c.data));
    }
    let s = d.stats();
    assert_eq!((s.crc_errors, s.lost_frames), (0, 0), "{s:?}");
    let range_ack = events
        .iter()
        .position(|e| {
            matches!(e, Event::Reply(r)
                if r.command == CommandCode::SetRangeFilter as u8 && r.config.sens_avg == 0x0102)
        })
        .expect("SET_RANGE_FILTER acknowledged");
    let frames: Vec<Frame> = events
        .iter()
        .filter_map(|e| e.frame())
        .map(|f| f.frame)
        .collect();
    let first_clock = frames[0].sample_clock;
    let after: Vec<Frame> = events[range_ack..]
        .iter()
        .filter_map(|e| e.frame())
        .map(|f| f.frame)
        .collect();
    assert!(
        after.len() > 500,
        "{} frames after the range change",
        after.len()
    );
    // 102.4 frames/s: 18000 sample-clock ticks apart (+-1 for the capture).
    for w in after.windows(2) {
        let step = w[1].sample_clock.wrapping_sub(w[0].sample_clock);
        assert!((17_999..=18_001).contains(&step), "step {step}");
    }
    // Each word is 4x the stimulus word of its moment (saturated at the 14-bit rails).
    let mut compared = 0;
    for f in &after {
        let line = (f.sample_clock.wrapping_sub(first_clock) as f64 / 2250.0).round() as usize;
        let Some(st) = stim_gyro.get(line) else {
            continue;
        };
        for (a, (&w, &sw)) in f.gyro_words.iter().zip(st).enumerate() {
            let want = (4 * data14(sw)).clamp(-8192, 8191);
            let got = data14(w);
            assert!(
                (got - want).abs() <= 4,
                "line {line} axis {a}: {got} vs {want}"
            );
        }
        compared += 1;
    }
    assert!(compared > 500, "{compared} frames compared");
    // The orientation from these frames (the reply switches the host to 75 deg/s).
    let truth: Vec<_> = board()
        .take(VirtualBoard::frames_for(seconds) as usize)
        .map(|s| s.truth)
        .collect();
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut rmse = Rmse::default();
    for c in &chunks {
        p.push_bytes(&c.data, c.stamp.as_secs_f64(), &mut |o| {
            let line = (o.frame.sample_clock.wrapping_sub(first_clock) as f64 / 2250.0).round();
            if let (Some(q), Some(t)) = (o.orientation, truth.get(line as usize)) {
                rmse.push(errors(&q, t));
            }
        });
    }
    let deg = rmse.degrees().unwrap().0;
    eprintln!(
        "firmware v2 set by the node: {} frames at 102.4 frames/s after the set, words 4x the stimulus, RMSE {deg:.3} deg",
        after.len()
    );
    assert!(
        deg < 1.5,
        "orientation RMSE {deg} deg at 102.4 frames/s and +-75 deg/s"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Run-time sets from a real ROS 2 node reach the real firmware: rclpy (Jazzy wheels,
/// rmw_fastrtps_cpp) sets gyro_range_dps to 75 and then 300 (each answered once the
/// firmware acknowledged it), 200 is refused with the reason, output_rate_hz 100 sets
/// SMPL_PRD 0x000F; ~/self_test passes on the firmware and ~/gyro_autonull runs at
/// standstill. In a private network namespace.
#[test]
#[ignore = "needs the AVR toolchain, simavr, the rclpy venv and unshare: make -C firmware test (scripts/test.sh) runs it"]
fn firmware_in_simavr_takes_run_time_sets_from_rclpy() {
    use trifuse::core::wire::CommandCode;
    if !common::enter_private_netns("firmware_in_simavr_takes_run_time_sets_from_rclpy") {
        return;
    }
    make(&["all", "harness"]);
    let dir = common::tmp_dir("fil-rclpy");
    let seconds = 20.0;
    let stimulus = stimulus_file(&dir, "standstill", seconds);
    let link = dir.join("board");
    let bag = dir.join("rclpy.mcap");
    let log = dir.join("node.txt");
    let mut node = common::KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["run", "--port"])
            .arg(&link)
            .arg("--record")
            .arg(&bag)
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let (stim, lnk) = (stimulus.clone(), link.clone());
    let board = std::thread::spawn(move || harness(&stim, seconds, &lnk));
    // The board is configured (its start-up, then GET_INFO) before the client asks.
    common::wait_for_text(&log, "board configured", 1, Duration::from_secs(20));
    let python = std::env::var("TRIFUSE_RCLPY_JAZZY")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv-jazzy/bin/python")
        });
    let out = Command::new(python)
        .arg(common::peers_dir().join("rclpy_peer.py"))
        .args(["device", "/trifuse"])
        .current_dir(common::peers_dir())
        .output()
        .expect("run rclpy_peer.py device");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "rclpy_peer.py: {stdout}{}\nnode: {}",
        String::from_utf8_lossy(&out.stderr),
        std::fs::read_to_string(&log).unwrap_or_default()
    );
    let report = board.join().unwrap();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    assert!(node.0.wait().unwrap().success());
    let r: serde_yaml::Value = serde_yaml::from_str(&stdout).unwrap();
    let set = |i: usize| {
        (
            r["set"][i][2].as_bool().unwrap(),
            r["set"][i][3].as_str().unwrap().to_string(),
        )
    };
    assert_eq!(set(0), (true, String::new()), "{r:?}");
    assert_eq!(set(1), (true, String::new()), "{r:?}");
    assert!(!set(2).0 && set(2).1.contains("not one of"), "{:?}", set(2));
    assert_eq!(set(3), (true, String::new()), "{r:?}");
    assert_eq!(r["self_test"][0].as_bool(), Some(true), "{r:?}");
    assert!(
        r["self_test"][1].as_str().unwrap().contains("passed"),
        "{r:?}"
    );
    assert_eq!(r["gyro_autonull"][0].as_bool(), Some(true), "{r:?}");
    let sent: Vec<(u8, u16)> = common::sent_commands(&bag)
        .into_iter()
        .filter(|(c, _)| *c != CommandCode::GetInfo as u8)
        .collect();
    assert_eq!(
        sent,
        vec![
            (CommandCode::SetRangeFilter as u8, 0x0102),
            (CommandCode::SetRangeFilter as u8, 0x0402),
            (CommandCode::SetRate as u8, 0x000F),
            (CommandCode::SelfTest as u8, 0),
            (CommandCode::GyroAutonull as u8, 0),
        ],
        "harness: {report}"
    );
    eprintln!("firmware in the loop with rclpy: {stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}
