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
