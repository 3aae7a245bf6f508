//! Wire protocol between the board and the host (spec: `firmware/PROTOCOL.md`): v1's
//! data frames, and v2's commands and replies.
//!
//! Sans-IO: [`Decoder::push`] takes whatever bytes a serial read returned and yields
//! complete, CRC-checked [`Frame`]s and [`Reply`]s in stream order; [`encode_frame`] and
//! [`encode_reply`] are the board side (used by the virtual board and mirrored by the C
//! firmware), [`encode_command`] the host's.

mod cobs;
mod command;
mod crc;
mod decoder;
mod frame;

pub use cobs::{cobs_decode, cobs_decode_fixed, cobs_encode, CobsError};
pub use command::{
    encode_command, encode_reply, mag_rate_code, mag_rate_hz, parse_command_block,
    parse_command_payload, parse_reply_payload, sens_avg, sens_avg_range_dps, sens_avg_valid,
    smpl_prd_for_rate, smpl_prd_rate_hz, smpl_prd_valid, Command, CommandCode, CommandError,
    DeviceConfig, DeviceIdentity, Reply, ReplyResult, ResetCause, COMMAND_KIND,
    COMMAND_MIN_INTERVAL_S, COMMAND_PAYLOAD_LEN, COMMAND_TIMEOUT_S, COMMAND_TRIES,
    COMMAND_WIRE_LEN, FLAG_CONFIG_DEFAULT, FLAG_SERIAL_UNSET, LONG_COMMAND_TIMEOUT_S,
    MAG_ADC_RATES_HZ, MCU_VIRTUAL, REPLY_KIND, REPLY_PAYLOAD_LEN, REPLY_WIRE_LEN,
};
pub use crc::{crc16_bitwise, crc16_ccitt_false};
pub use decoder::{Decoded, Decoder, DecoderStats, Event, Order};
pub use frame::{encode_frame, parse_payload, Frame, FrameError, MagPhases, StatusFlags};

/// Protocol version carried in byte 0 of a v1 data frame.
pub const PROTOCOL_VERSION: u8 = 1;
/// Byte 0 of a data frame from a v2 board (same layout; the board takes commands).
pub const PROTOCOL_V2: u8 = 2;
/// Payload length before COBS, CRC included (bytes).
pub const PAYLOAD_LEN: usize = 39;
/// Bytes on the wire per frame: COBS adds one code byte, then the 0x00 delimiter.
pub const WIRE_FRAME_LEN: usize = PAYLOAD_LEN + 2;
/// Frame delimiter.
pub const DELIMITER: u8 = 0x00;
/// Device sample-clock rate: Timer1 of the board at F_CPU / 8 = 14.7456 MHz / 8.
pub const SAMPLE_CLOCK_HZ: u32 = 1_843_200;
/// ADIS16350 internal sample rate with the default SMPL_PRD (1638.4 / (1 + 1)).
pub const NOMINAL_FRAME_RATE_HZ: f64 = 819.2;
/// UART baud rate: 0 % error from a 14.7456 MHz crystal (UBRR = 1, U2X = 0).
pub const BAUD_RATE: u32 = 460_800;
