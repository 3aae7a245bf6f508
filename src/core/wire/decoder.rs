//! Sans-IO stream decoder: bytes in, CRC-checked frames out.
//!
//! Frames have a fixed encoded length, so at each 0x00 delimiter the decoder tries the
//! last `WIRE_FRAME_LEN - 1` bytes before it. Garbage before a frame (even without a
//! zero byte in it) therefore never costs the frame that follows: resynchronisation
//! takes at most one frame length and every intact frame is recovered.

use super::{cobs_decode, parse_payload, Frame, FrameError, PAYLOAD_LEN, WIRE_FRAME_LEN};

const BLOCK_LEN: usize = WIRE_FRAME_LEN - 1;

/// Counters of what the decoder saw; all monotonic since construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Bytes pushed in.
    pub bytes_in: u64,
    /// Frames that passed every check.
    pub frames_ok: u64,
    /// Candidates of the right length whose CRC did not match.
    pub crc_errors: u64,
    /// Candidates that were too short or not valid COBS.
    pub framing_errors: u64,
    /// CRC-valid frames of another protocol version.
    pub version_errors: u64,
    /// Frames missing according to counter gaps.
    pub lost_frames: u64,
    /// Frames whose counter did not move forward (duplicates, reordering, board reset).
    pub out_of_order: u64,
    /// Bytes that were not part of a valid frame (delimiters of bad candidates included).
    pub skipped_bytes: u64,
}

/// Where a frame stands in the counter sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// The first frame, or the successor of the previous one.
    InSequence,
    /// After this many lost frames.
    AfterGap(u16),
    /// Counter did not move forward: a duplicate or a late frame. Consumers drop it.
    Stale,
    /// The board restarted its counter; `seq` continues from the previous frame.
    Restart,
}

/// A frame with its place in the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decoded {
    pub frame: Frame,
    /// Frame counter unwrapped to 64 bits (monotonic across wraps and restarts).
    pub seq: u64,
    pub order: Order,
}

/// Streaming decoder. Allocation-free; feed it any split of the byte stream.
#[derive(Debug, Clone)]
pub struct Decoder {
    /// Ring of the last `BLOCK_LEN` bytes since the previous delimiter.
    ring: [u8; BLOCK_LEN],
    /// Bytes seen since the previous delimiter (may exceed `BLOCK_LEN`).
    run: usize,
    last_counter: Option<u16>,
    last_seq: u64,
    /// Counter of the previous backwards frame: two consecutive ones mean the board restarted.
    backwards: Option<u16>,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    pub fn new() -> Self {
        Decoder {
            ring: [0; BLOCK_LEN],
            run: 0,
            last_counter: None,
            last_seq: 0,
            backwards: None,
            stats: DecoderStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Forget the partial frame (after a reconnect: its rest never comes). The counter
    /// history stays, so the frames the board sent while the link was down count as
    /// lost, live as in replay and `info` (a board restarted meanwhile is detected as
    /// any restart is). An outage longer than the 16-bit counter's period (80 s at
    /// 819.2 Hz) aliases.
    pub fn reset_stream(&mut self) {
        self.stats.skipped_bytes += self.run as u64;
        self.run = 0;
    }

    /// Feeds `bytes`; the iterator yields each frame completed by them. Bytes the
    /// iterator has not reached when dropped are still consumed.
    pub fn push<'a>(&'a mut self, bytes: &'a [u8]) -> Frames<'a> {
        self.stats.bytes_in += bytes.len() as u64;
        Frames {
            decoder: self,
            input: bytes,
        }
    }

    fn on_delimiter(&mut self) -> Option<Decoded> {
        let run = self.run;
        self.run = 0;
        if run < BLOCK_LEN {
            if run > 0 {
                self.stats.framing_errors += 1;
            }
            self.stats.skipped_bytes += run as u64 + 1;
            return None;
        }
        self.stats.skipped_bytes += (run - BLOCK_LEN) as u64;
        // Unroll the ring: the oldest byte of the last BLOCK_LEN sits at `run % BLOCK_LEN`.
        let start = run % BLOCK_LEN;
        let mut block = [0u8; BLOCK_LEN];
        block[..BLOCK_LEN - start].copy_from_slice(&self.ring[start..]);
        block[BLOCK_LEN - start..].copy_from_slice(&self.ring[..start]);
        let mut payload = [0u8; PAYLOAD_LEN + 1];
        let parsed = match cobs_decode(&block, &mut payload) {
            Ok(n) => parse_payload(&payload[..n]),
            Err(_) => Err(FrameError::Length(0)),
        };
        match parsed {
            Ok(frame) => {
                self.stats.frames_ok += 1;
                Some(self.track_counter(frame))
            }
            Err(e) => {
                match e {
                    FrameError::Crc { .. } => self.stats.crc_errors += 1,
                    FrameError::Version(_) => self.stats.version_errors += 1,
                    FrameError::Length(_) => self.stats.framing_errors += 1,
                }
                self.stats.skipped_bytes += BLOCK_LEN as u64 + 1;
                None
            }
        }
    }

    fn track_counter(&mut self, frame: Frame) -> Decoded {
        let counter = frame.counter;
        let Some(last) = self.last_counter else {
            self.last_counter = Some(counter);
            self.last_seq = u64::from(counter);
            return Decoded {
                frame,
                seq: self.last_seq,
                order: Order::InSequence,
            };
        };
        let gap = counter.wrapping_sub(last).wrapping_sub(1);
        let order = if gap >= 0x8000 {
            // Backwards: a duplicate or reordered frame, not a loss; unless it continues
            // the previous backwards frame, which means the board restarted.
            let restart = self.backwards == Some(counter.wrapping_sub(1));
            self.backwards = Some(counter);
            if !restart {
                self.stats.out_of_order += 1;
                let back = u64::from(last.wrapping_sub(counter));
                return Decoded {
                    frame,
                    seq: self.last_seq.saturating_sub(back),
                    order: Order::Stale,
                };
            }
            self.last_seq += 1;
            Order::Restart
        } else {
            self.stats.lost_frames += u64::from(gap);
            self.last_seq += u64::from(gap) + 1;
            if gap == 0 {
                Order::InSequence
            } else {
                Order::AfterGap(gap)
            }
        };
        self.backwards = None;
        self.last_counter = Some(counter);
        Decoded {
            frame,
            seq: self.last_seq,
            order,
        }
    }
}

/// Iterator over the frames completed by one `push`.
pub struct Frames<'a> {
    decoder: &'a mut Decoder,
    input: &'a [u8],
}

impl Frames<'_> {
    /// Bytes of this push not consumed yet (behind the frame last yielded).
    pub fn remaining(&self) -> usize {
        self.input.len()
    }
}

impl Iterator for Frames<'_> {
    type Item = Decoded;

    fn next(&mut self) -> Option<Decoded> {
        while let Some((&b, rest)) = self.input.split_first() {
            self.input = rest;
            let d = &mut *self.decoder;
            if b == 0 {
                if let Some(f) = d.on_delimiter() {
                    return Some(f);
                }
            } else {
                d.ring[d.run % BLOCK_LEN] = b;
                d.run = d.run.saturating_add(1);
            }
        }
        None
    }
}

impl Drop for Frames<'_> {
    fn drop(&mut self) {
        // Consume the rest so a partially iterated push loses nothing.
        for _ in self.by_ref() {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::wire::{encode_frame, StatusFlags};

    fn frame(counter: u16) -> Frame {
        Frame {
            status: StatusFlags(StatusFlags::ADIS_READY),
            counter,
            sample_clock: u32::from(counter) * 2250,
            gyro_words: [counter, 2, 3],
            ..Frame::default()
        }
    }

    fn stream(counters: impl IntoIterator<Item = u16>) -> Vec<u8> {
        counters
            .into_iter()
            .flat_map(|c| encode_frame(&frame(c)))
            .collect()
    }

    #[test]
    fn decodes_clean_stream_in_any_split() {
        let bytes = stream(0..50);
        for split in [1, 2, 7, 40, 41, 1000] {
            let mut d = Decoder::new();
            let got: Vec<Frame> = bytes
                .chunks(split)
                .flat_map(|c| d.push(c).map(|x| x.frame).collect::<Vec<_>>())
                .collect();
            assert_eq!(got, (0..50).map(frame).collect::<Vec<_>>());
            let s = d.stats();
            assert_eq!(
                (s.frames_ok, s.crc_errors, s.lost_frames, s.skipped_bytes),
                (50, 0, 0, 0)
            );
        }
    }

    #[test]
    fn garbage_without_zero_does_not_cost_the_next_frame() {
        let mut bytes = vec![0x55u8; 100];
        bytes.extend(stream(0..3));
        let mut d = Decoder::new();
        let got: Vec<Decoded> = d.push(&bytes).collect();
        assert_eq!(got.len(), 3);
        assert_eq!(d.stats().skipped_bytes, 100);
    }

    #[test]
    fn counts_gaps_and_duplicates() {
        // 3 and 4 lost, 5 duplicated, 6 replayed late, then the counter wraps cleanly.
        let bytes = stream([1, 2, 5, 5, 6, 7, 6, 8, 1008, 1009]);
        let mut d = Decoder::new();
        assert_eq!(d.push(&bytes).count(), 10);
        let s = d.stats();
        assert_eq!(s.out_of_order, 2);
        assert_eq!(s.lost_frames, 2 + 999);
        let mut d = Decoder::new();
        assert_eq!(d.push(&stream([0xFFFE, 0xFFFF, 0, 1])).count(), 4);
        assert_eq!((d.stats().lost_frames, d.stats().out_of_order), (0, 0));
    }

    #[test]
    fn board_restart_reanchors_counter() {
        let bytes = stream([10000, 10001, 0, 1, 2, 3]);
        let mut d = Decoder::new();
        assert_eq!(d.push(&bytes).count(), 6);
        let s = d.stats();
        // Frame 0 looks backwards once; 1 continues it, so the decoder follows the restart.
        assert_eq!((s.out_of_order, s.lost_frames), (1, 0));
        let mut d = Decoder::new();
        let seqs: Vec<(u64, Order)> = d.push(&bytes).map(|x| (x.seq, x.order)).collect();
        assert_eq!(seqs[2].1, Order::Stale);
        assert_eq!(seqs[3], (10002, Order::Restart));
        assert_eq!(seqs[5], (10004, Order::InSequence));
    }

    #[test]
    fn corrupted_byte_costs_one_frame() {
        let mut bytes = stream(0..5);
        bytes[41 * 2 + 10] ^= 0x40;
        let mut d = Decoder::new();
        let got: Vec<u16> = d.push(&bytes).map(|f| f.frame.counter).collect();
        assert_eq!(got, vec![0, 1, 3, 4]);
        let s = d.stats();
        assert_eq!(s.crc_errors + s.framing_errors, 1);
        assert_eq!(s.lost_frames, 1);
    }
}
