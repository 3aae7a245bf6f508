//! Sans-IO stream decoder: bytes in, CRC-checked frames out.
//!
//! Frames have a fixed encoded length, so at each 0x00 delimiter the decoder tries the
//! last `WIRE_FRAME_LEN - 1` bytes before it. Garbage before a frame (even without a
//! zero byte in it) therefore never costs the frame that follows: resynchronisation
//! takes at most one frame length and every intact frame is recovered.
//!
//! Speed (issue 26, `docs/benchmarks.md`): the bytes between two delimiters are found
//! with one `memchr` (SIMD) rather than looked at one by one; a candidate that lies
//! whole inside one read is decoded in place, and only one that straddles two reads is
//! put together from the carried tail. COBS is undone on the fixed-length block in one
//! copy plus a walk over its code bytes, and the CRC runs eight bytes at a time.

use super::cobs::cobs_decode_zero_free;
use super::{
    parse_payload, parse_reply_payload, Frame, FrameError, Reply, PAYLOAD_LEN, REPLY_PAYLOAD_LEN,
    REPLY_WIRE_LEN, WIRE_FRAME_LEN,
};

const BLOCK_LEN: usize = WIRE_FRAME_LEN - 1;
/// A v2 reply's COBS block: tried when the data candidate fails or is too short, so the
/// data path costs nothing more.
const REPLY_BLOCK_LEN: usize = REPLY_WIRE_LEN - 1;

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
    /// v2 replies (ACK/NACK) that passed every check.
    pub replies: u64,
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

/// What the stream carried, in stream order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    Frame(Decoded),
    /// A v2 board's answer to a command. It takes effect between the frames around it.
    /// Boxed: replies are rare, and the item stays the size of a frame's (the decoder
    /// loop measured 35-37 ns per frame before and after replies, same machine and run).
    Reply(Box<Reply>),
}

impl Event {
    /// The data frame, if this is one.
    pub fn frame(&self) -> Option<Decoded> {
        match self {
            Event::Frame(d) => Some(*d),
            Event::Reply(_) => None,
        }
    }
}

/// Streaming decoder. Allocation-free; feed it any split of the byte stream.
#[derive(Debug, Clone)]
pub struct Decoder {
    /// The last `tail_len` (at most `BLOCK_LEN`) bytes since the previous delimiter,
    /// oldest first: the start of a candidate whose end comes in a later push.
    tail: [u8; BLOCK_LEN],
    tail_len: usize,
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
            tail: [0; BLOCK_LEN],
            tail_len: 0,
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
        self.tail_len = 0;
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

    /// Bytes without a delimiter: they may start the next candidate.
    fn absorb(&mut self, bytes: &[u8]) {
        self.run = self.run.saturating_add(bytes.len());
        if bytes.len() >= BLOCK_LEN {
            self.tail.copy_from_slice(&bytes[bytes.len() - BLOCK_LEN..]);
            self.tail_len = BLOCK_LEN;
        } else {
            let keep = self.tail_len.min(BLOCK_LEN - bytes.len());
            self.tail
                .copy_within(self.tail_len - keep..self.tail_len, 0);
            self.tail[keep..keep + bytes.len()].copy_from_slice(bytes);
            self.tail_len = keep + bytes.len();
        }
    }

    /// The last `N` bytes before a delimiter: from `seg` alone or with the carried tail
    /// (`run >= N` means the tail holds the rest).
    fn candidate<const N: usize>(&self, seg: &[u8], carried: usize) -> [u8; N] {
        match seg.len().checked_sub(N) {
            Some(from) => seg[from..].try_into().expect("N bytes"),
            None => {
                let need = N - seg.len();
                let mut j = [0u8; N];
                j[..need].copy_from_slice(&self.tail[carried - need..carried]);
                j[need..].copy_from_slice(seg);
                j
            }
        }
    }

    /// The last bytes before a delimiter as a reply, when they are one.
    #[cold]
    fn try_reply(&mut self, seg: &[u8], carried: usize, run: usize) -> Option<Event> {
        if run < REPLY_BLOCK_LEN {
            return None;
        }
        let block: [u8; REPLY_BLOCK_LEN] = self.candidate(seg, carried);
        let mut payload = [0u8; REPLY_PAYLOAD_LEN];
        cobs_decode_zero_free(&block, &mut payload).ok()?;
        let reply = parse_reply_payload(&payload).ok()?;
        self.stats.replies += 1;
        self.stats.skipped_bytes += (run - REPLY_BLOCK_LEN) as u64;
        Some(Event::Reply(Box::new(reply)))
    }

    /// A delimiter after `seg` (the bytes of this push since the previous one).
    #[inline]
    fn on_delimiter(&mut self, seg: &[u8]) -> Option<Event> {
        let run = self.run.saturating_add(seg.len());
        let carried = self.tail_len;
        self.run = 0;
        self.tail_len = 0;
        if run < BLOCK_LEN {
            if let Some(r) = self.try_reply(seg, carried, run) {
                return Some(r);
            }
            if run > 0 {
                self.stats.framing_errors += 1;
            }
            self.stats.skipped_bytes += run as u64 + 1;
            return None;
        }
        // In place when the candidate lies whole in this push (the common case): no copy.
        let joined: [u8; BLOCK_LEN];
        let block: &[u8; BLOCK_LEN] = match seg.len().checked_sub(BLOCK_LEN) {
            Some(from) => seg[from..].try_into().expect("BLOCK_LEN bytes"),
            None => {
                joined = self.candidate(seg, carried);
                &joined
            }
        };
        let mut payload = [0u8; PAYLOAD_LEN];
        let parsed = match cobs_decode_zero_free(block, &mut payload) {
            Ok(()) => parse_payload(&payload),
            Err(_) => Err(FrameError::Length(0)),
        };
        match parsed {
            Ok(frame) => {
                self.stats.skipped_bytes += (run - BLOCK_LEN) as u64;
                self.stats.frames_ok += 1;
                Some(Event::Frame(self.track_counter(frame)))
            }
            Err(e) => {
                if let Some(r) = self.try_reply(seg, carried, run) {
                    return Some(r);
                }
                self.stats.skipped_bytes += (run - BLOCK_LEN) as u64;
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

    #[inline]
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
    type Item = Event;

    // Inlined into the caller's loop whatever the codegen-unit split: as a call the
    // decoder measured 47.5 ns per frame in one build and 59-62 ns in another.
    #[inline]
    fn next(&mut self) -> Option<Event> {
        while !self.input.is_empty() {
            let d = &mut *self.decoder;
            match memchr::memchr(0, self.input) {
                Some(at) => {
                    let seg = &self.input[..at];
                    self.input = &self.input[at + 1..];
                    if let Some(f) = d.on_delimiter(seg) {
                        return Some(f);
                    }
                }
                None => {
                    d.absorb(self.input);
                    self.input = &[];
                }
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
                .flat_map(|c| {
                    d.push(c)
                        .filter_map(|e| e.frame())
                        .map(|x| x.frame)
                        .collect::<Vec<_>>()
                })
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
        let got: Vec<Decoded> = d.push(&bytes).filter_map(|e| e.frame()).collect();
        assert_eq!(got.len(), 3);
        assert_eq!(d.stats().skipped_bytes, 100);
    }

    #[test]
    fn counts_gaps_and_duplicates() {
        // 3 and 4 lost, 5 duplicated, 6 replayed late, then the counter wraps cleanly.
        let bytes = stream([1, 2, 5, 5, 6, 7, 6, 8, 1008, 1009]);
        let mut d = Decoder::new();
        assert_eq!(d.push(&bytes).filter_map(|e| e.frame()).count(), 10);
        let s = d.stats();
        assert_eq!(s.out_of_order, 2);
        assert_eq!(s.lost_frames, 2 + 999);
        let mut d = Decoder::new();
        assert_eq!(
            d.push(&stream([0xFFFE, 0xFFFF, 0, 1]))
                .filter_map(|e| e.frame())
                .count(),
            4
        );
        assert_eq!((d.stats().lost_frames, d.stats().out_of_order), (0, 0));
    }

    #[test]
    fn board_restart_reanchors_counter() {
        let bytes = stream([10000, 10001, 0, 1, 2, 3]);
        let mut d = Decoder::new();
        assert_eq!(d.push(&bytes).filter_map(|e| e.frame()).count(), 6);
        let s = d.stats();
        // Frame 0 looks backwards once; 1 continues it, so the decoder follows the restart.
        assert_eq!((s.out_of_order, s.lost_frames), (1, 0));
        let mut d = Decoder::new();
        let seqs: Vec<(u64, Order)> = d
            .push(&bytes)
            .filter_map(|e| e.frame())
            .map(|x| (x.seq, x.order))
            .collect();
        assert_eq!(seqs[2].1, Order::Stale);
        assert_eq!(seqs[3], (10002, Order::Restart));
        assert_eq!(seqs[5], (10004, Order::InSequence));
    }

    /// The decoder as the protocol states it, one byte at a time: at each delimiter,
    /// the last `BLOCK_LEN` bytes since the previous one are the candidate.
    fn reference(bytes: &[u8]) -> (Vec<Frame>, u64, u64, u64, u64) {
        let (mut since, mut got) = (Vec::new(), Vec::new());
        let (mut crc, mut framing, mut skipped) = (0, 0, 0u64);
        for &b in bytes {
            if b != 0 {
                since.push(b);
                continue;
            }
            let run = std::mem::take(&mut since);
            if run.len() < BLOCK_LEN {
                framing += u64::from(!run.is_empty());
                skipped += run.len() as u64 + 1;
                continue;
            }
            skipped += (run.len() - BLOCK_LEN) as u64;
            let mut p = [0u8; PAYLOAD_LEN + 1];
            match crate::core::wire::cobs_decode(&run[run.len() - BLOCK_LEN..], &mut p)
                .map_err(|_| FrameError::Length(0))
                .and_then(|n| parse_payload(&p[..n]))
            {
                Ok(f) => got.push(f),
                Err(e) => {
                    skipped += BLOCK_LEN as u64 + 1;
                    match e {
                        FrameError::Crc { .. } => crc += 1,
                        _ => framing += 1,
                    }
                }
            }
        }
        skipped += since.len() as u64;
        (got, crc, framing, skipped, bytes.len() as u64)
    }

    #[test]
    fn agrees_with_the_bytewise_reference_in_any_split() {
        let mut r = crate::core::rng::Rng::new(3);
        for case in 0..400 {
            // Frames with random damage: flipped bytes, dropped bytes, garbage runs.
            let mut bytes = Vec::new();
            for c in 0..30u16 {
                let mut w = encode_frame(&frame(c.wrapping_add(case))).to_vec();
                match r.next_u64() % 6 {
                    0 => w[(r.next_u64() % 41) as usize] ^= 1 << (r.next_u64() % 8),
                    1 => w.truncate((r.next_u64() % 41) as usize),
                    2 => bytes.extend((0..r.next_u64() % 90).map(|_| (r.next_u64() % 5) as u8)),
                    _ => {}
                }
                bytes.extend(w);
            }
            let (want, crc, framing, skipped, bytes_in) = reference(&bytes);
            let mut d = Decoder::new();
            let mut got = Vec::new();
            let mut at = 0;
            while at < bytes.len() {
                let n = 1 + (r.next_u64() % 100) as usize;
                let end = (at + n).min(bytes.len());
                got.extend(
                    d.push(&bytes[at..end])
                        .filter_map(|e| e.frame())
                        .map(|x| x.frame),
                );
                at = end;
            }
            d.reset_stream();
            let s = d.stats();
            assert_eq!(got, want, "case {case}");
            assert_eq!(
                (
                    s.crc_errors,
                    s.framing_errors + s.version_errors,
                    s.skipped_bytes,
                    s.bytes_in
                ),
                (crc, framing, skipped, bytes_in),
                "case {case}"
            );
        }
    }

    #[test]
    fn corrupted_byte_costs_one_frame() {
        let mut bytes = stream(0..5);
        bytes[41 * 2 + 10] ^= 0x40;
        let mut d = Decoder::new();
        let got: Vec<u16> = d
            .push(&bytes)
            .filter_map(|e| e.frame())
            .map(|f| f.frame.counter)
            .collect();
        assert_eq!(got, vec![0, 1, 3, 4]);
        let s = d.stats();
        assert_eq!(s.crc_errors + s.framing_errors, 1);
        assert_eq!(s.lost_frames, 1);
    }

    #[test]
    fn replies_come_out_between_the_frames_around_them_in_any_split() {
        use crate::core::wire::{encode_reply, DeviceConfig, DeviceIdentity, ReplyResult};
        let reply = Reply {
            seq: 3,
            command: 2,
            result: ReplyResult::Ack,
            config: DeviceConfig::default(),
            flags: 0,
            identity: DeviceIdentity::default(),
            detail: 0,
        };
        let mut bytes = stream([0, 1]);
        bytes.extend_from_slice(&[0x55; 17]); // garbage before the reply
        bytes.extend_from_slice(&encode_reply(&reply));
        bytes.extend(stream([2]));
        for split in 1..bytes.len() {
            let mut d = Decoder::new();
            let mut got: Vec<Event> = d.push(&bytes[..split]).collect();
            got.extend(d.push(&bytes[split..]));
            assert_eq!(got.len(), 4, "split {split}");
            assert_eq!(got[2], Event::Reply(Box::new(reply)), "split {split}");
            assert_eq!(got[3].frame().map(|f| f.frame.counter), Some(2));
            assert_eq!(d.stats().replies, 1);
            assert_eq!(d.stats().frames_ok, 3);
            assert_eq!(d.stats().lost_frames, 0);
        }
    }
}
