//! Decoder under random corruption, truncation and garbage between frames: no panic,
//! every intact frame recovered, counters consistent. Seeded, so failures reproduce.

use trifuse::core::wire::{encode_frame, Decoder, Frame, StatusFlags, WIRE_FRAME_LEN};
use trifuse::sim::Rng;

fn frame(k: u16, r: &mut Rng) -> Frame {
    Frame {
        status: StatusFlags(StatusFlags::ADIS_READY),
        counter: k,
        sample_clock: u32::from(k) * 2250,
        gyro_words: [r.next_u64() as u16, r.next_u64() as u16, 0],
        accel_words: [0, r.next_u64() as u16, 0x8000],
        temp_word: r.next_u64() as u16,
        ..Frame::default()
    }
}

#[test]
fn intact_frames_survive_any_damage_between_them() {
    let mut r = Rng::new(2024);
    for case in 0..300 {
        let n = 50;
        let frames: Vec<Frame> = (0..n)
            .map(|k| frame(k as u16 ^ (case as u16) << 7, &mut r))
            .collect();
        let mut stream = Vec::new();
        let mut intact = Vec::new();
        for f in &frames {
            let mut w = encode_frame(f).to_vec();
            match r.next_u64() % 6 {
                // Flip a bit: the frame is damaged and must not come out.
                0 => {
                    let i = (r.next_u64() % (WIRE_FRAME_LEN as u64)) as usize;
                    w[i] ^= 1 << (r.next_u64() % 8);
                    if w == encode_frame(f).to_vec() {
                        intact.push(*f);
                    }
                }
                // Truncate it.
                1 => w.truncate((r.next_u64() % (WIRE_FRAME_LEN as u64 - 1)) as usize),
                // Garbage before it (with or without zero bytes).
                2 => {
                    let g: Vec<u8> = (0..r.next_u64() % 100)
                        .map(|_| r.next_u64() as u8)
                        .collect();
                    stream.extend(g);
                    intact.push(*f);
                }
                _ => intact.push(*f),
            }
            stream.extend(w);
        }
        // Feed in random pieces.
        let mut d = Decoder::new();
        let mut got = Vec::new();
        let mut rest = &stream[..];
        while !rest.is_empty() {
            let k = 1 + (r.next_u64() % 97) as usize;
            let (a, b) = rest.split_at(k.min(rest.len()));
            got.extend(d.push(a).filter_map(|x| x.frame()).map(|x| x.frame));
            rest = b;
        }
        // Truncated frames followed by a frame can merge; a merged candidate fails the CRC,
        // but the frame that follows the truncation still decodes thanks to the fixed length.
        for f in &intact {
            assert!(
                got.contains(f),
                "case {case}: intact frame {} lost",
                f.counter
            );
        }
        for g in &got {
            assert!(frames.contains(g), "case {case}: decoder invented a frame");
        }
        let s = d.stats();
        assert_eq!(s.frames_ok, got.len() as u64);
        assert_eq!(s.bytes_in, stream.len() as u64);
        // Every byte is either in a good frame or counted as skipped (a trailing partial is pending).
        assert!(s.skipped_bytes + s.frames_ok * WIRE_FRAME_LEN as u64 <= s.bytes_in);
    }
}

#[test]
fn pure_garbage_never_panics_and_yields_almost_nothing() {
    let mut r = Rng::new(99);
    let mut d = Decoder::new();
    let mut frames = 0;
    for _ in 0..2000 {
        let g: Vec<u8> = (0..(r.next_u64() % 300))
            .map(|_| (r.next_u64() % 4) as u8)
            .collect();
        frames += d.push(&g).count();
    }
    // A random 39-byte payload passes CRC-16 with probability 2^-16 at best; with the
    // version byte and COBS structure on top, none is expected in this many bytes.
    assert!(frames <= 1, "{frames} frames from garbage");
    assert!(d.stats().skipped_bytes > 0);
}
