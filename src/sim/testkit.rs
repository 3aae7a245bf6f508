//! Randomised robustness cases for the decoder and the frame-to-sample path, shared by
//! the property test (`tests/decoder_props.rs`, a short run in CI) and the long run
//! (`examples/fuzz_stream.rs`, `scripts/fuzz.sh`: ten million cases and more).
//!
//! A case builds a stream of frames with random content (counter wrap-around, values at
//! the rails, implausible magnetometer codes), damages it (bit flips, truncations,
//! garbage, duplicated and reordered frames), feeds it in random splits through a
//! [`Decoder`] and a [`Pipeline`], and checks the invariants: no panic, no frame that
//! was not sent, every intact frame recovered, counters consistent, nothing non-finite
//! published.

use crate::core::pipeline::{Output, Pipeline, PipelineConfig};
use crate::core::wire::{
    encode_frame, Decoder, DecoderStats, Frame, MagPhases, StatusFlags, WIRE_FRAME_LEN,
};
use crate::sim::Rng;

fn random_frame(r: &mut Rng, counter: u16) -> Frame {
    let w = |r: &mut Rng| -> u16 {
        match r.next_u64() % 8 {
            0 => 0x9FFF,              // +rail
            1 => 0xA000,              // -rail
            2 => r.next_u64() as u16, // anything, flags included
            _ => 0x8000 | (r.next_u64() % 600) as u16,
        }
    };
    let m = |r: &mut Rng| -> u16 {
        match r.next_u64() % 6 {
            0 => 0,
            1 => 0xFFFF,
            _ => 32768u16
                .wrapping_add((r.next_u64() % 8000) as u16)
                .wrapping_sub(4000),
        }
    };
    Frame {
        version: 1,
        status: StatusFlags((r.next_u64() as u8) & StatusFlags::DEFINED),
        counter,
        sample_clock: u32::from(counter)
            .wrapping_mul(2250)
            .wrapping_add((r.next_u64() % 3) as u32),
        gyro_words: [w(r), w(r), w(r)],
        accel_words: [w(r), w(r), w(r)],
        temp_word: w(r),
        diag_stat: if r.next_u64().is_multiple_of(10) {
            r.next_u64() as u16
        } else {
            0
        },
        mag_counter: (counter / 33) as u8,
        mag: MagPhases {
            set: [m(r), m(r), m(r)],
            reset: [m(r), m(r), m(r)],
        },
    }
}

/// What one case did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CaseStats {
    pub bytes: u64,
    pub frames_sent: u64,
    pub frames_intact: u64,
    pub frames_decoded: u64,
}

/// An invariant a damaged stream broke.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Violation {
    #[error("non-finite output at seq {0}")]
    NotFinite(u64),
    #[error("intact frame {0} not recovered")]
    IntactLost(u16),
    #[error("decoder produced a frame never sent (counter {0})")]
    Invented(u16),
    #[error("counters {counters} disagree with {frames} frames, {bytes} bytes")]
    Counters {
        counters: String,
        frames: usize,
        bytes: usize,
    },
    #[error("more bytes accounted than received: {0}")]
    Overcounted(String),
    #[error("pipeline decoder {pipeline} != decoder {decoder}")]
    PipelineCounters { pipeline: String, decoder: String },
}

/// A failed case: its seed (to run it again) and what broke.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("case {seed}: {violation}")]
pub struct CaseFailure {
    pub seed: u64,
    pub violation: Violation,
}

/// Runs case `seed` with `n_frames` frames. `Err` names the violated invariant.
pub fn stream_case(seed: u64, n_frames: usize) -> Result<CaseStats, CaseFailure> {
    let mut r = Rng::new(seed);
    let frames = random_frames(&mut r, n_frames);
    let damaged = damage(&mut r, &frames);
    let fed = feed(&mut r, &damaged.stream);
    let fail = |violation| CaseFailure { seed, violation };
    // The order of the checks is the order of the reports: the first one fails the case.
    check_outputs_finite(&fed).map_err(fail)?;
    check_intact_recovered(&damaged.intact, &fed.got).map_err(fail)?;
    check_nothing_invented(&frames, &fed.got).map_err(fail)?;
    check_counters(&fed, damaged.stream.len()).map_err(fail)?;
    Ok(CaseStats {
        bytes: damaged.stream.len() as u64,
        frames_sent: frames.len() as u64,
        frames_intact: damaged.intact.len() as u64,
        frames_decoded: fed.got.len() as u64,
    })
}

/// `n_frames` random frames with consecutive counters, half of the cases starting just
/// before the wrap-around (its handling is where counters go wrong).
fn random_frames(r: &mut Rng, n_frames: usize) -> Vec<Frame> {
    let start = if r.next_u64().is_multiple_of(2) {
        0xFFFF - (n_frames as u16) / 2
    } else {
        (r.next_u64() % 60_000) as u16
    };
    (0..n_frames)
        .map(|k| random_frame(r, start.wrapping_add(k as u16)))
        .collect()
}

/// The frames as sent over a bad link: the bytes, and the frames among them that
/// arrived intact (which the decoder must recover).
struct Damaged {
    stream: Vec<u8>,
    intact: Vec<Frame>,
}

/// Sends every frame with one random kind of damage, or none.
fn damage(r: &mut Rng, frames: &[Frame]) -> Damaged {
    let mut d = Damaged {
        stream: Vec::new(),
        intact: Vec::new(),
    };
    let mut i = 0;
    while i < frames.len() {
        i += d.send(r, frames, i);
    }
    d
}

impl Damaged {
    /// Sends frame `i`: a bit flip, a truncation, garbage before it, a duplicate, a swap
    /// with the next frame, or clean. Returns the frames it used (a swap sends two).
    fn send(&mut self, r: &mut Rng, frames: &[Frame], i: usize) -> usize {
        let f = frames[i];
        let mut w = encode_frame(&f).to_vec();
        let clean = w.clone();
        let mut used = 1;
        match r.next_u64() % 10 {
            0 => {
                let b = (r.next_u64() % WIRE_FRAME_LEN as u64) as usize;
                w[b] ^= 1 << (r.next_u64() % 8);
            }
            1 => w.truncate((r.next_u64() % (WIRE_FRAME_LEN as u64 - 1)) as usize),
            2 => {
                let n = r.next_u64() % 120;
                self.stream.extend((0..n).map(|_| r.next_u64() as u8));
            }
            3 => {
                // Duplicate.
                self.stream.extend_from_slice(&clean);
                self.intact.push(f);
            }
            4 if i + 1 < frames.len() => {
                // Swap with the next frame (reordering).
                let g = frames[i + 1];
                self.stream.extend_from_slice(&encode_frame(&g));
                self.intact.push(g);
                used = 2;
            }
            _ => {}
        }
        if w == clean {
            self.intact.push(f);
        }
        self.stream.extend_from_slice(&w);
        used
    }
}

/// What came out of the stream: the decoder's frames and counters, the pipeline's
/// counters, and the first output with a non-finite value.
struct Fed {
    got: Vec<Frame>,
    decoder: DecoderStats,
    pipeline: DecoderStats,
    bad_output: Option<u64>,
}

/// Feeds the stream in random splits (as a port's reads cut it) through a [`Decoder`]
/// and, the same reads, through a [`Pipeline`].
fn feed(r: &mut Rng, stream: &[u8]) -> Fed {
    let mut d = Decoder::new();
    let mut got: Vec<Frame> = Vec::new();
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut bad_output = None;
    let mut rest = stream;
    let mut t = 10.0;
    while !rest.is_empty() {
        let k = 1 + (r.next_u64() % 200) as usize;
        let (a, b) = rest.split_at(k.min(rest.len()));
        got.extend(d.push(a).filter_map(|x| x.frame()).map(|x| x.frame));
        t += 0.002;
        p.push_bytes(a, t, &mut |o| {
            if !output_finite(o) && bad_output.is_none() {
                bad_output = Some(o.seq);
            }
        });
        rest = b;
    }
    Fed {
        got,
        decoder: d.stats(),
        pipeline: p.stats().decoder,
        bad_output,
    }
}

/// Every value a subscriber would see is finite, whatever the frame's content.
fn output_finite(o: &Output) -> bool {
    o.imu
        .gyr_rad_s
        .iter()
        .chain(o.imu.acc_m_s2.iter())
        .all(|v| v.is_finite())
        && o.time.stamp_s.is_finite()
        && o.orientation
            .is_none_or(|q| q.coords.iter().all(|v| v.is_finite()))
        && o.mag.is_none_or(|m| m.mag_t.iter().all(|v| v.is_finite()))
}

/// Nothing non-finite was published.
fn check_outputs_finite(fed: &Fed) -> Result<(), Violation> {
    match fed.bad_output {
        Some(seq) => Err(Violation::NotFinite(seq)),
        None => Ok(()),
    }
}

/// Damage to one frame loses no other: every intact frame is decoded.
fn check_intact_recovered(intact: &[Frame], got: &[Frame]) -> Result<(), Violation> {
    match intact.iter().find(|f| !got.contains(f)) {
        Some(f) => Err(Violation::IntactLost(f.counter)),
        None => Ok(()),
    }
}

/// The CRC lets no damaged frame through: every decoded frame was sent.
fn check_nothing_invented(frames: &[Frame], got: &[Frame]) -> Result<(), Violation> {
    match got.iter().find(|g| !frames.contains(g)) {
        Some(g) => Err(Violation::Invented(g.counter)),
        None => Ok(()),
    }
}

/// The counters account for the stream (diagnostics report them), and the pipeline's
/// decoder counts what a bare decoder counts.
fn check_counters(fed: &Fed, stream_len: usize) -> Result<(), Violation> {
    let s = fed.decoder;
    if s.frames_ok != fed.got.len() as u64 || s.bytes_in != stream_len as u64 {
        return Err(Violation::Counters {
            counters: format!("{s:?}"),
            frames: fed.got.len(),
            bytes: stream_len,
        });
    }
    if s.skipped_bytes + s.frames_ok * WIRE_FRAME_LEN as u64 > s.bytes_in {
        return Err(Violation::Overcounted(format!("{s:?}")));
    }
    if fed.pipeline != s {
        return Err(Violation::PipelineCounters {
            pipeline: format!("{:?}", fed.pipeline),
            decoder: format!("{s:?}"),
        });
    }
    Ok(())
}
