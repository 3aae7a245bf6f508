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

use crate::core::pipeline::{Pipeline, PipelineConfig};
use crate::core::wire::{encode_frame, Decoder, Frame, MagPhases, StatusFlags, WIRE_FRAME_LEN};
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

/// Runs case `seed` with `n_frames` frames. `Err` describes a violated invariant.
pub fn stream_case(seed: u64, n_frames: usize) -> Result<CaseStats, String> {
    let mut r = Rng::new(seed);
    let start = if r.next_u64().is_multiple_of(2) {
        0xFFFF - (n_frames as u16) / 2
    } else {
        (r.next_u64() % 60_000) as u16
    };
    let frames: Vec<Frame> = (0..n_frames)
        .map(|k| random_frame(&mut r, start.wrapping_add(k as u16)))
        .collect();
    let mut stream = Vec::new();
    let mut intact: Vec<Frame> = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let f = frames[i];
        let mut w = encode_frame(&f).to_vec();
        let clean = w.clone();
        match r.next_u64() % 10 {
            0 => {
                let b = (r.next_u64() % WIRE_FRAME_LEN as u64) as usize;
                w[b] ^= 1 << (r.next_u64() % 8);
            }
            1 => w.truncate((r.next_u64() % (WIRE_FRAME_LEN as u64 - 1)) as usize),
            2 => {
                let n = r.next_u64() % 120;
                stream.extend((0..n).map(|_| r.next_u64() as u8));
            }
            3 => {
                // Duplicate.
                stream.extend_from_slice(&clean);
                intact.push(f);
            }
            4 if i + 1 < frames.len() => {
                // Swap with the next frame (reordering).
                let g = frames[i + 1];
                stream.extend_from_slice(&encode_frame(&g));
                intact.push(g);
                i += 1;
            }
            _ => {}
        }
        if w == clean {
            intact.push(f);
        }
        stream.extend_from_slice(&w);
        i += 1;
    }
    // Decoder, random splits.
    let mut d = Decoder::new();
    let mut got: Vec<Frame> = Vec::new();
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut bad_output = None;
    let mut rest = &stream[..];
    let mut t = 10.0;
    while !rest.is_empty() {
        let k = 1 + (r.next_u64() % 200) as usize;
        let (a, b) = rest.split_at(k.min(rest.len()));
        got.extend(d.push(a).map(|x| x.frame));
        t += 0.002;
        p.push_bytes(a, t, &mut |o| {
            let finite = o
                .imu
                .gyr_rad_s
                .iter()
                .chain(o.imu.acc_m_s2.iter())
                .all(|v| v.is_finite())
                && o.time.stamp_s.is_finite()
                && o.orientation
                    .is_none_or(|q| q.coords.iter().all(|v| v.is_finite()))
                && o.mag.is_none_or(|m| m.mag_t.iter().all(|v| v.is_finite()));
            if !finite && bad_output.is_none() {
                bad_output = Some(o.seq);
            }
        });
        rest = b;
    }
    if let Some(seq) = bad_output {
        return Err(format!("case {seed}: non-finite output at seq {seq}"));
    }
    for f in &intact {
        if !got.contains(f) {
            return Err(format!(
                "case {seed}: intact frame {} not recovered",
                f.counter
            ));
        }
    }
    if let Some(g) = got.iter().find(|g| !frames.contains(g)) {
        return Err(format!(
            "case {seed}: decoder produced a frame never sent (counter {})",
            g.counter
        ));
    }
    let s = d.stats();
    if s.frames_ok != got.len() as u64 || s.bytes_in != stream.len() as u64 {
        return Err(format!(
            "case {seed}: counters {s:?} disagree with {} frames, {} bytes",
            got.len(),
            stream.len()
        ));
    }
    if s.skipped_bytes + s.frames_ok * WIRE_FRAME_LEN as u64 > s.bytes_in {
        return Err(format!(
            "case {seed}: more bytes accounted than received: {s:?}"
        ));
    }
    if p.stats().decoder != s {
        return Err(format!(
            "case {seed}: pipeline decoder {:?} != decoder {s:?}",
            p.stats().decoder
        ));
    }
    Ok(CaseStats {
        bytes: stream.len() as u64,
        frames_sent: frames.len() as u64,
        frames_intact: intact.len() as u64,
        frames_decoded: got.len() as u64,
    })
}
