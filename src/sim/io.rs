//! Virtual-board edge: writes its byte stream to a pseudo-terminal or a file, paced at
//! the sensor's rate (or faster), and hands the ground truth to whoever scores it.

use crate::core::wire::{encode_frame, NOMINAL_FRAME_RATE_HZ};
use crate::sim::Rng;
use crate::sim::VirtualBoard;
use std::io::Write;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

/// True orientation of one simulated frame.
#[derive(Debug, Clone, Copy)]
pub struct TruthSample {
    pub index: u64,
    pub q_body_to_world: nalgebra::UnitQuaternion<f64>,
}

/// Faults of a bad link, applied to the byte stream after the board encoded it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkFaults {
    /// Probability per byte of one flipped bit.
    pub bit_error_rate: f64,
    /// Probability per byte that it is lost.
    pub drop_rate: f64,
    /// Every this many seconds, a burst of 30 random bytes (line noise). 0 = none.
    pub noise_burst_every_s: f64,
    /// Link outages (as in a cable pulled and plugged back): (start s, length s).
    pub outages: [(f64, f64); 2],
    pub seed: u64,
}

impl LinkFaults {
    /// The corrupted-link preset: 1e-4 bit errors and drops per byte, a noise burst every
    /// 2 s, and two outages of 0.5 s.
    pub fn corrupted() -> Self {
        LinkFaults {
            bit_error_rate: 1e-4,
            drop_rate: 1e-4,
            noise_burst_every_s: 2.0,
            outages: [(4.0, 0.5), (8.0, 0.5)],
            seed: 77,
        }
    }

    fn apply(&self, rng: &mut Rng, t_s: f64, dt_s: f64, bytes: &[u8], out: &mut Vec<u8>) {
        if self
            .outages
            .iter()
            .any(|(a, l)| *l > 0.0 && t_s >= *a && t_s < a + l)
        {
            return;
        }
        if self.noise_burst_every_s > 0.0
            && (t_s / self.noise_burst_every_s).floor()
                != ((t_s - dt_s) / self.noise_burst_every_s).floor()
            && t_s > dt_s
        {
            out.extend((0..30).map(|_| rng.next_u64() as u8));
        }
        for &b in bytes {
            if rng.uniform() < self.drop_rate {
                continue;
            }
            if rng.uniform() < self.bit_error_rate {
                out.push(b ^ (1 << (rng.next_u64() % 8)));
            } else {
                out.push(b);
            }
        }
    }
}

/// A v2 board's other direction: its command handling and where the host's bytes come
/// from (a non-blocking read: 0 when nothing is waiting).
pub struct Commands<'a> {
    pub device: &'a mut crate::sim::device::DeviceModel,
    pub read: &'a mut dyn FnMut(&mut [u8]) -> usize,
}

/// Writes `frames` frames. `speed` 1.0 = real time, 0 = as fast as the sink takes them.
/// Returns the number of frames written.
pub fn stream(
    board: &mut VirtualBoard,
    frames: u64,
    speed: f64,
    out: &mut impl Write,
    truth: Option<&Sender<TruthSample>>,
    faults: Option<LinkFaults>,
) -> std::io::Result<u64> {
    stream_until(board, frames, speed, out, truth, faults, None, &|| false)
}

/// [`stream`] that ends early once `stop` says so (the caller's signal handling: the
/// simulator knows none), and with `commands`, a board that answers the host's commands
/// (each reply follows the frame after which the board handled it).
#[allow(clippy::too_many_arguments)]
pub fn stream_until(
    board: &mut VirtualBoard,
    frames: u64,
    speed: f64,
    out: &mut impl Write,
    truth: Option<&Sender<TruthSample>>,
    faults: Option<LinkFaults>,
    mut commands: Option<Commands<'_>>,
    stop: &dyn Fn() -> bool,
) -> std::io::Result<u64> {
    let mut rng = Rng::new(faults.map_or(0, |f| f.seed));
    let start = Instant::now();
    // Write in batches of about 5 ms so the sleep granularity does not matter.
    let batch = 4u64;
    let mut buf = Vec::with_capacity(batch as usize * crate::core::wire::WIRE_FRAME_LEN);
    let mut sent = 0;
    let mut rx = [0u8; 256];
    // Pacing follows board time, so a rate change keeps real time.
    let t0_s = board.next_t_s();
    let mut due_s = 0.0;
    // `frames` at the board's starting rate is a duration: a board the host sets to
    // another rate sends for as long.
    let end_s = board.next_t_s() + (frames as f64 - 0.5) / board.frame_rate_hz();
    while board.next_t_s() < end_s && !stop() {
        buf.clear();
        let mut n = 0;
        if let Some(c) = commands.as_mut() {
            loop {
                let got = (c.read)(&mut rx);
                if got == 0 {
                    break;
                }
                c.device.receive(&rx[..got]);
            }
        }
        while n < batch && board.next_t_s() < end_s {
            n += 1;
            let sf = board.next_frame();
            if let Some(tx) = truth {
                // The scorer may have gone; the stream goes on regardless.
                let _ = tx.send(TruthSample {
                    index: sf.index,
                    q_body_to_world: sf.truth,
                });
            }
            let wire = encode_frame(&sf.frame);
            match &faults {
                Some(f) => f.apply(
                    &mut rng,
                    sf.t_s,
                    1.0 / NOMINAL_FRAME_RATE_HZ,
                    &wire,
                    &mut buf,
                ),
                None => buf.extend_from_slice(&wire),
            }
            if let Some(c) = commands.as_mut() {
                if let Some(reply) = c.device.step(sf.t_s, board) {
                    buf.extend_from_slice(&reply);
                }
            }
        }
        if speed > 0.0 {
            let due = Duration::from_secs_f64(due_s / speed);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        out.write_all(&buf)?;
        sent += n;
        due_s = board.next_t_s() - t0_s;
    }
    out.flush()?;
    Ok(sent)
}

/// A writer into a pseudo-terminal that nobody may be reading: a real board sends
/// whether anyone listens, so bytes that cannot be written (the terminal's buffer is full
/// because no reader is attached, or the reader went away) are dropped and counted, and
/// the board keeps its pace. Other errors are returned.
pub struct Unheard<W> {
    inner: W,
    /// Bytes dropped because nobody read them.
    pub dropped_bytes: u64,
}

impl<W: Write> Unheard<W> {
    pub fn new(inner: W) -> Self {
        Unheard {
            inner,
            dropped_bytes: 0,
        }
    }

    fn unheard(e: &std::io::Error) -> bool {
        use std::io::ErrorKind::{BrokenPipe, TimedOut, WouldBlock};
        matches!(e.kind(), TimedOut | WouldBlock | BrokenPipe)
            || e.raw_os_error() == Some(libc::EIO)
    }
}

impl<W: Write> Write for Unheard<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.inner.write(buf) {
            Err(e) if Self::unheard(&e) => {
                self.dropped_bytes += buf.len() as u64;
                Ok(buf.len())
            }
            r => r,
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self.inner.flush() {
            Err(e) if Self::unheard(&e) => Ok(()),
            r => r,
        }
    }
}

/// Firmware-in-the-loop stimulus: one line per sample with the ADIS16350 words (gyro xyz,
/// accel xyz, temp, diag) and the bridges' SET and RESET codes for the field at that
/// sample's time (instantaneous: the firmware's own acquisition adds its latency).
pub fn write_stimulus(
    board: &mut VirtualBoard,
    frames: u64,
    out: &mut impl Write,
) -> std::io::Result<()> {
    let mut field = board.reseeded(0x5EED_F1E1D);
    for _ in 0..frames {
        let sf = board.next_frame();
        let f = sf.frame;
        let temp = board.trajectory().state(sf.t_s).temp_c;
        let m = field.mag_codes_at(sf.t_s, temp);
        let words = [
            f.gyro_words[0],
            f.gyro_words[1],
            f.gyro_words[2],
            f.accel_words[0],
            f.accel_words[1],
            f.accel_words[2],
            f.temp_word,
            f.diag_stat,
            m.set[0],
            m.set[1],
            m.set[2],
            m.reset[0],
            m.reset[1],
            m.reset[2],
        ];
        let line: Vec<String> = words.iter().map(|v| v.to_string()).collect();
        writeln!(out, "{}", line.join(" "))?;
    }
    out.flush()
}
