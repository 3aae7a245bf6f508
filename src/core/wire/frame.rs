//! The data frame (v1's layout, kept by v2): field layout, encoding (board side) and
//! payload parsing (host side). Byte offsets are normative and listed in
//! `firmware/PROTOCOL.md`.

use super::command::ResetCause;
use super::{
    cobs_encode, crc16_ccitt_false, PAYLOAD_LEN, PROTOCOL_V2, PROTOCOL_VERSION, WIRE_FRAME_LEN,
};
use thiserror::Error;

/// Firmware status bits (payload byte 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusFlags(pub u8);

impl StatusFlags {
    /// ADIS16350 start-up time has elapsed and its words are live.
    pub const ADIS_READY: u8 = 1 << 0;
    /// The magnetometer fields hold a real sample (clear until the first one completes).
    pub const MAG_VALID: u8 = 1 << 1;
    /// The board dropped one or more frames because the UART was still busy.
    pub const TX_OVERFLOW: u8 = 1 << 2;
    /// The AD7706 did not signal data-ready in time; magnetometer fields are stale.
    pub const MAG_TIMEOUT: u8 = 1 << 3;
    /// An ADIS16350 word had its EA (error/alarm) bit set; `diag_stat` says which.
    pub const ADIS_ALARM: u8 = 1 << 4;
    /// Bits that v1 defines; the rest must be zero.
    pub const DEFINED: u8 = 0x1F;
    /// v2, bits 5-6: why the board last started ([`ResetCause`]), held until a `GET_INFO`.
    pub const RESET_CAUSE_MASK: u8 = 0x60;
    pub const RESET_CAUSE_SHIFT: u8 = 5;
    /// v2: a self-test or auto-null runs; the sensor words are not measurements.
    pub const BUSY: u8 = 1 << 7;
    /// Bits that v2 defines.
    pub const DEFINED_V2: u8 = 0xFF;

    /// True when every bit of `mask` is set.
    pub fn has(self, mask: u8) -> bool {
        self.0 & mask == mask
    }

    /// The reset cause a v2 board reports (power-on for a v1 board).
    pub fn reset_cause(self) -> ResetCause {
        ResetCause::from_bits((self.0 & Self::RESET_CAUSE_MASK) >> Self::RESET_CAUSE_SHIFT)
    }
}

/// AD7706 output codes (offset binary) of the three HMC1043 bridges in both strap phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MagPhases {
    /// Codes read after the SET pulse, x/y/z bridge.
    pub set: [u16; 3],
    /// Codes read after the RESET pulse, x/y/z bridge.
    pub reset: [u16; 3],
}

/// One decoded frame, raw as the board sent it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Protocol version of the frame: 1, or 2 from a board that takes commands.
    pub version: u8,
    /// Firmware status bits.
    pub status: StatusFlags,
    /// Frame counter, +1 per sample period (wraps at 2^16); gaps mean lost frames.
    pub counter: u16,
    /// Device sample clock at the ADIS16350 data-ready edge, ticks of [`super::SAMPLE_CLOCK_HZ`].
    pub sample_clock: u32,
    /// ADIS16350 XGYRO/YGYRO/ZGYRO_OUT words (ND, EA and 14-bit data, unmodified).
    pub gyro_words: [u16; 3],
    /// ADIS16350 XACCL/YACCL/ZACCL_OUT words.
    pub accel_words: [u16; 3],
    /// ADIS16350 XTEMP_OUT word.
    pub temp_word: u16,
    /// ADIS16350 DIAG_STAT register.
    pub diag_stat: u16,
    /// Magnetometer sample counter, +1 per completed SET/RESET cycle of all three axes.
    pub mag_counter: u8,
    /// The newest complete magnetometer sample.
    pub mag: MagPhases,
}

impl Default for Frame {
    fn default() -> Self {
        Frame {
            version: PROTOCOL_VERSION,
            status: StatusFlags::default(),
            counter: 0,
            sample_clock: 0,
            gyro_words: [0; 3],
            accel_words: [0; 3],
            temp_word: 0,
            diag_stat: 0,
            mag_counter: 0,
            mag: MagPhases::default(),
        }
    }
}

/// Why a candidate payload is not a frame.
#[derive(Debug, Error, PartialEq, Eq, Clone, Copy)]
pub enum FrameError {
    #[error("payload is {0} bytes, v1 frames are {PAYLOAD_LEN}")]
    Length(usize),
    #[error("protocol version {0}, this host speaks {PROTOCOL_VERSION} and {PROTOCOL_V2}")]
    Version(u8),
    #[error("CRC mismatch: frame says {sent:04X}, computed {computed:04X}")]
    Crc { sent: u16, computed: u16 },
}

fn put_u16(buf: &mut [u8], at: usize, v: u16) {
    buf[at..at + 2].copy_from_slice(&v.to_le_bytes());
}
fn get_u16(buf: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([buf[at], buf[at + 1]])
}

impl Frame {
    /// The 39-byte payload, CRC included.
    pub fn to_payload(&self) -> [u8; PAYLOAD_LEN] {
        let mut p = [0u8; PAYLOAD_LEN];
        p[0] = self.version;
        p[1] = self.status.0;
        put_u16(&mut p, 2, self.counter);
        p[4..8].copy_from_slice(&self.sample_clock.to_le_bytes());
        for i in 0..3 {
            put_u16(&mut p, 8 + 2 * i, self.gyro_words[i]);
            put_u16(&mut p, 14 + 2 * i, self.accel_words[i]);
            put_u16(&mut p, 25 + 2 * i, self.mag.set[i]);
            put_u16(&mut p, 31 + 2 * i, self.mag.reset[i]);
        }
        put_u16(&mut p, 20, self.temp_word);
        put_u16(&mut p, 22, self.diag_stat);
        p[24] = self.mag_counter;
        let crc = crc16_ccitt_false(&p[..PAYLOAD_LEN - 2]);
        put_u16(&mut p, PAYLOAD_LEN - 2, crc);
        p
    }
}

/// Board side: the exact bytes sent on the UART for `frame` (COBS block + 0x00).
pub fn encode_frame(frame: &Frame) -> [u8; WIRE_FRAME_LEN] {
    let payload = frame.to_payload();
    let mut out = [0u8; WIRE_FRAME_LEN];
    let n = cobs_encode(&payload, &mut out);
    debug_assert_eq!(n, WIRE_FRAME_LEN - 1);
    out[WIRE_FRAME_LEN - 1] = 0;
    out
}

/// Host side: checks length, version and CRC of a COBS-decoded payload.
// Inlined into the decoder whatever the codegen-unit split (as a call it cost the decoder
// 9 % more instructions per frame: callgrind, session 6).
#[inline]
pub fn parse_payload(p: &[u8]) -> Result<Frame, FrameError> {
    if p.len() != PAYLOAD_LEN {
        return Err(FrameError::Length(p.len()));
    }
    let sent = get_u16(p, PAYLOAD_LEN - 2);
    let body: &[u8; PAYLOAD_LEN - 2] = p[..PAYLOAD_LEN - 2].try_into().expect("checked length");
    let computed = super::crc::crc16_frame(body);
    if sent != computed {
        return Err(FrameError::Crc { sent, computed });
    }
    // Version is checked after the CRC so a corrupted byte counts as a CRC error.
    if p[0] != PROTOCOL_VERSION && p[0] != PROTOCOL_V2 {
        return Err(FrameError::Version(p[0]));
    }
    let w = |at| get_u16(p, at);
    Ok(Frame {
        version: p[0],
        status: StatusFlags(p[1]),
        counter: w(2),
        sample_clock: u32::from_le_bytes([p[4], p[5], p[6], p[7]]),
        gyro_words: [w(8), w(10), w(12)],
        accel_words: [w(14), w(16), w(18)],
        temp_word: w(20),
        diag_stat: w(22),
        mag_counter: p[24],
        mag: MagPhases {
            set: [w(25), w(27), w(29)],
            reset: [w(31), w(33), w(35)],
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::wire::cobs_decode;

    fn sample() -> Frame {
        Frame {
            version: 1,
            status: StatusFlags(StatusFlags::ADIS_READY | StatusFlags::MAG_VALID),
            counter: 0xFFFE,
            sample_clock: 0xDEAD_BEEF,
            gyro_words: [0x8001, 0x3FFF, 0x2000],
            accel_words: [0x8000, 0x0193, 0x3E6D],
            temp_word: 0x0FFF,
            diag_stat: 0x0010,
            mag_counter: 200,
            mag: MagPhases {
                set: [0, 1, 0xFFFF],
                reset: [0x8000, 0x7FFF, 0x0100],
            },
        }
    }

    #[test]
    fn wire_frame_has_fixed_length_and_one_zero() {
        let w = encode_frame(&sample());
        assert_eq!(w.iter().filter(|&&b| b == 0).count(), 1);
        assert_eq!(*w.last().unwrap(), 0);
    }

    #[test]
    fn roundtrip_through_cobs() {
        let w = encode_frame(&sample());
        let mut p = [0u8; PAYLOAD_LEN + 1];
        let n = cobs_decode(&w[..WIRE_FRAME_LEN - 1], &mut p).unwrap();
        assert_eq!(parse_payload(&p[..n]), Ok(sample()));
    }

    #[test]
    fn every_single_bit_flip_is_caught() {
        let p = sample().to_payload();
        for bit in 0..PAYLOAD_LEN * 8 {
            let mut q = p;
            q[bit / 8] ^= 1 << (bit % 8);
            assert!(parse_payload(&q).is_err(), "bit {bit} flip undetected");
        }
    }
}
