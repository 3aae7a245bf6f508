//! Protocol v2: host-to-board command frames and the board's replies (ACK/NACK).
//! Layout and rules are normative in `firmware/PROTOCOL.md`, "Protocol v2"; the golden
//! vectors in `firmware/protocol/golden_v2.txt` pin every byte.
//!
//! Both sides live here: the host encodes commands and parses replies; the virtual board
//! (`sim`) parses commands and encodes replies, as the C firmware does.

use super::{cobs_decode, cobs_encode, crc16_ccitt_false};
use thiserror::Error;

/// Byte 0 of a command payload (`C`).
pub const COMMAND_KIND: u8 = 0x43;
/// Byte 0 of a reply payload (`R`).
pub const REPLY_KIND: u8 = 0x52;
/// Command payload, CRC included (bytes).
pub const COMMAND_PAYLOAD_LEN: usize = 7;
/// Command on the wire: COBS code byte, payload, delimiter.
pub const COMMAND_WIRE_LEN: usize = COMMAND_PAYLOAD_LEN + 2;
/// Reply payload, CRC included (bytes).
pub const REPLY_PAYLOAD_LEN: usize = 26;
/// Reply on the wire.
pub const REPLY_WIRE_LEN: usize = REPLY_PAYLOAD_LEN + 2;
/// The board handles at most one command per this time, s (the line budget).
pub const COMMAND_MIN_INTERVAL_S: f64 = 0.010;
/// The host retries a command without reply after this time, s.
pub const COMMAND_TIMEOUT_S: f64 = 0.050;
/// The retry time-out of `SELF_TEST` and `GYRO_AUTONULL`, which the board answers when
/// they end (at most 100 ms of self-test), s.
pub const LONG_COMMAND_TIMEOUT_S: f64 = 0.200;
/// Tries per command, the first included.
pub const COMMAND_TRIES: u8 = 6;

/// Command codes (payload byte 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommandCode {
    GetInfo = 1,
    SetRate = 2,
    SetRangeFilter = 3,
    SelfTest = 4,
    GyroAutonull = 5,
    SetMagRate = 6,
    Reset = 7,
}

impl CommandCode {
    pub fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            1 => Self::GetInfo,
            2 => Self::SetRate,
            3 => Self::SetRangeFilter,
            4 => Self::SelfTest,
            5 => Self::GyroAutonull,
            6 => Self::SetMagRate,
            7 => Self::Reset,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::GetInfo => "GET_INFO",
            Self::SetRate => "SET_RATE",
            Self::SetRangeFilter => "SET_RANGE_FILTER",
            Self::SelfTest => "SELF_TEST",
            Self::GyroAutonull => "GYRO_AUTONULL",
            Self::SetMagRate => "SET_MAG_RATE",
            Self::Reset => "RESET",
        }
    }
}

/// One command as sent: the code stays a byte so a board can be sent (and can refuse) an
/// unknown one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Command {
    pub seq: u8,
    pub code: u8,
    pub arg: u16,
}

impl Command {
    pub fn new(seq: u8, code: CommandCode, arg: u16) -> Self {
        Command {
            seq,
            code: code as u8,
            arg,
        }
    }
}

/// Reply result (payload byte 3): ACK or the board's reason for a NACK.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplyResult {
    Ack,
    UnknownCommand,
    BadArgument,
    Busy,
    Eeprom,
    /// A reason this host does not know.
    Other(u8),
}

impl ReplyResult {
    pub fn from_u8(v: u8) -> Self {
        match v {
            0 => Self::Ack,
            1 => Self::UnknownCommand,
            2 => Self::BadArgument,
            3 => Self::Busy,
            4 => Self::Eeprom,
            o => Self::Other(o),
        }
    }

    pub fn to_u8(self) -> u8 {
        match self {
            Self::Ack => 0,
            Self::UnknownCommand => 1,
            Self::BadArgument => 2,
            Self::Busy => 3,
            Self::Eeprom => 4,
            Self::Other(o) => o,
        }
    }

    /// The reason in words, for a refused parameter set or a service reply.
    pub fn describe(self) -> String {
        match self {
            Self::Ack => "accepted".into(),
            Self::UnknownCommand => "the board does not know this command".into(),
            Self::BadArgument => "the board refused the value (out of range)".into(),
            Self::Busy => "the board is busy with a self-test or an auto-null".into(),
            Self::Eeprom => "the board could not store its configuration".into(),
            Self::Other(o) => format!("the board refused it (reason {o})"),
        }
    }
}

/// Why the board last started (status bits 5-6, `GET_INFO`'s detail).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ResetCause {
    #[default]
    PowerOn,
    /// The reset pin or a `RESET` command.
    External,
    BrownOut,
    Watchdog,
}

impl ResetCause {
    pub fn from_bits(v: u8) -> Self {
        match v & 3 {
            0 => Self::PowerOn,
            1 => Self::External,
            2 => Self::BrownOut,
            _ => Self::Watchdog,
        }
    }

    pub fn bits(self) -> u8 {
        self as u8
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::PowerOn => "power-on",
            Self::External => "reset pin or RESET command",
            Self::BrownOut => "brown-out",
            Self::Watchdog => "watchdog",
        }
    }
}

/// Reply `flags` bit 0: the EEPROM block was invalid at start; defaults are in force.
pub const FLAG_CONFIG_DEFAULT: u8 = 1 << 0;
/// Reply `flags` bit 1: no serial number in EEPROM.
pub const FLAG_SERIAL_UNSET: u8 = 1 << 1;
/// `mcu` of the virtual board.
pub const MCU_VIRTUAL: u8 = 0x80;

/// The board's configuration registers as a reply reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceConfig {
    /// ADIS16350 SMPL_PRD.
    pub smpl_prd: u16,
    /// ADIS16350 SENS_AVG.
    pub sens_avg: u16,
    /// AD7706 update-rate code (0-3).
    pub mag_rate: u8,
}

impl Default for DeviceConfig {
    /// The firmware's defaults (PROTOCOL.md, EEPROM).
    fn default() -> Self {
        DeviceConfig {
            smpl_prd: 0x0001,
            sens_avg: 0x0402,
            mag_rate: 3,
        }
    }
}

/// What the board is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeviceIdentity {
    pub protocol: u8,
    /// 1 ATmega8, 2 ATmega328P, 0x80 the virtual board.
    pub mcu: u8,
    /// major << 8 | minor.
    pub firmware: u16,
    pub build_id: u32,
    /// 0xFFFF_FFFF when unset.
    pub serial: u32,
}

impl DeviceIdentity {
    pub fn mcu_name(&self) -> String {
        match self.mcu {
            1 => "ATmega8".into(),
            2 => "ATmega328P".into(),
            MCU_VIRTUAL => "virtual board".into(),
            o => format!("unknown MCU {o}"),
        }
    }

    pub fn firmware_version(&self) -> String {
        format!("{}.{}", self.firmware >> 8, self.firmware & 0xFF)
    }

    pub fn serial_text(&self) -> String {
        if self.serial == u32::MAX {
            "unset".into()
        } else {
            self.serial.to_string()
        }
    }
}

/// A reply frame, decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reply {
    pub seq: u8,
    pub command: u8,
    pub result: ReplyResult,
    pub config: DeviceConfig,
    pub flags: u8,
    pub identity: DeviceIdentity,
    /// Per command: `GET_INFO` the reset cause, `SELF_TEST` DIAG_STAT.
    pub detail: u16,
}

/// Why bytes are not a command or a reply.
#[derive(Debug, Error, PartialEq, Eq, Clone, Copy)]
pub enum CommandError {
    #[error("{what} payload is {got} bytes, expected {want}")]
    Length {
        what: &'static str,
        got: usize,
        want: usize,
    },
    #[error("CRC mismatch: frame says {sent:04X}, computed {computed:04X}")]
    Crc { sent: u16, computed: u16 },
    #[error("frame kind 0x{0:02X} is not a command or a reply")]
    Kind(u8),
    #[error("not valid COBS")]
    Cobs,
}

fn get_u16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn check_crc(p: &[u8]) -> Result<(), CommandError> {
    let n = p.len();
    let sent = get_u16(p, n - 2);
    let computed = crc16_ccitt_false(&p[..n - 2]);
    if sent != computed {
        return Err(CommandError::Crc { sent, computed });
    }
    Ok(())
}

/// Host side: the exact bytes of `cmd` on the wire.
pub fn encode_command(cmd: &Command) -> [u8; COMMAND_WIRE_LEN] {
    let mut p = [0u8; COMMAND_PAYLOAD_LEN];
    p[0] = COMMAND_KIND;
    p[1] = cmd.seq;
    p[2] = cmd.code;
    p[3..5].copy_from_slice(&cmd.arg.to_le_bytes());
    let crc = crc16_ccitt_false(&p[..5]);
    p[5..7].copy_from_slice(&crc.to_le_bytes());
    let mut out = [0u8; COMMAND_WIRE_LEN];
    let n = cobs_encode(&p, &mut out);
    debug_assert_eq!(n, COMMAND_WIRE_LEN - 1);
    out
}

/// Board side: a COBS-decoded command payload.
pub fn parse_command_payload(p: &[u8]) -> Result<Command, CommandError> {
    if p.len() != COMMAND_PAYLOAD_LEN {
        return Err(CommandError::Length {
            what: "command",
            got: p.len(),
            want: COMMAND_PAYLOAD_LEN,
        });
    }
    check_crc(p)?;
    if p[0] != COMMAND_KIND {
        return Err(CommandError::Kind(p[0]));
    }
    Ok(Command {
        seq: p[1],
        code: p[2],
        arg: get_u16(p, 3),
    })
}

/// Board side: the bytes between two delimiters (COBS block) as a command.
pub fn parse_command_block(block: &[u8]) -> Result<Command, CommandError> {
    let mut p = [0u8; COMMAND_PAYLOAD_LEN + 1];
    if block.len() != COMMAND_WIRE_LEN - 1 {
        return Err(CommandError::Length {
            what: "command",
            got: block.len().saturating_sub(1),
            want: COMMAND_PAYLOAD_LEN,
        });
    }
    let n = cobs_decode(block, &mut p).map_err(|_| CommandError::Cobs)?;
    parse_command_payload(&p[..n])
}

/// Board side: the exact bytes of `reply` on the wire.
pub fn encode_reply(r: &Reply) -> [u8; REPLY_WIRE_LEN] {
    let mut p = [0u8; REPLY_PAYLOAD_LEN];
    p[0] = REPLY_KIND;
    p[1] = r.seq;
    p[2] = r.command;
    p[3] = r.result.to_u8();
    p[4..6].copy_from_slice(&r.config.smpl_prd.to_le_bytes());
    p[6..8].copy_from_slice(&r.config.sens_avg.to_le_bytes());
    p[8] = r.config.mag_rate;
    p[9] = r.flags;
    p[10] = r.identity.protocol;
    p[11] = r.identity.mcu;
    p[12..14].copy_from_slice(&r.identity.firmware.to_le_bytes());
    p[14..18].copy_from_slice(&r.identity.build_id.to_le_bytes());
    p[18..22].copy_from_slice(&r.identity.serial.to_le_bytes());
    p[22..24].copy_from_slice(&r.detail.to_le_bytes());
    let crc = crc16_ccitt_false(&p[..24]);
    p[24..26].copy_from_slice(&crc.to_le_bytes());
    let mut out = [0u8; REPLY_WIRE_LEN];
    let n = cobs_encode(&p, &mut out);
    debug_assert_eq!(n, REPLY_WIRE_LEN - 1);
    out
}

/// Host side: a COBS-decoded reply payload.
pub fn parse_reply_payload(p: &[u8]) -> Result<Reply, CommandError> {
    if p.len() != REPLY_PAYLOAD_LEN {
        return Err(CommandError::Length {
            what: "reply",
            got: p.len(),
            want: REPLY_PAYLOAD_LEN,
        });
    }
    check_crc(p)?;
    if p[0] != REPLY_KIND {
        return Err(CommandError::Kind(p[0]));
    }
    let u32_at = |at: usize| u32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]]);
    Ok(Reply {
        seq: p[1],
        command: p[2],
        result: ReplyResult::from_u8(p[3]),
        config: DeviceConfig {
            smpl_prd: get_u16(p, 4),
            sens_avg: get_u16(p, 6),
            mag_rate: p[8],
        },
        flags: p[9],
        identity: DeviceIdentity {
            protocol: p[10],
            mcu: p[11],
            firmware: get_u16(p, 12),
            build_id: u32_at(14),
            serial: u32_at(18),
        },
        detail: get_u16(p, 22),
    })
}

/// ADIS16350 sample rate of an SMPL_PRD value, frames/s: 1638.4/(N+1) with time base 0,
/// 52.85/(N+1) with time base 1 (board.md section 1).
pub fn smpl_prd_rate_hz(smpl_prd: u16) -> f64 {
    let n = f64::from(smpl_prd & 0x7F);
    if smpl_prd & 0x80 == 0 {
        1638.4 / (n + 1.0)
    } else {
        52.85 / (n + 1.0)
    }
}

/// Whether the board accepts this SMPL_PRD (PROTOCOL.md: reserved bits zero, not the
/// 1638.4 frames/s the line cannot carry).
pub fn smpl_prd_valid(smpl_prd: u16) -> bool {
    smpl_prd & 0xFF00 == 0 && smpl_prd != 0
}

/// The SMPL_PRD whose rate is nearest to `hz` (log distance), among the valid ones.
pub fn smpl_prd_for_rate(hz: f64) -> u16 {
    (1u16..=0xFF)
        .filter(|&v| smpl_prd_valid(v))
        .min_by(|&a, &b| {
            let da = (smpl_prd_rate_hz(a) / hz).ln().abs();
            let db = (smpl_prd_rate_hz(b) / hz).ln().abs();
            da.total_cmp(&db)
        })
        .unwrap_or(1)
}

/// SENS_AVG range field (bits 10:8) of a gyro range in deg/s.
pub fn sens_avg(range_dps: u16, taps_code: u8) -> u16 {
    let r = match range_dps {
        75 => 1,
        150 => 2,
        _ => 4,
    };
    (r << 8) | u16::from(taps_code & 7)
}

/// Whether the board accepts this SENS_AVG (one range bit, taps code 0-6, rest zero).
pub fn sens_avg_valid(v: u16) -> bool {
    let range = (v >> 8) & 7;
    v & !0x0707 == 0 && matches!(range, 1 | 2 | 4) && v & 7 <= 6
}

/// Gyro range of a SENS_AVG, deg/s.
pub fn sens_avg_range_dps(v: u16) -> Option<u16> {
    match (v >> 8) & 7 {
        1 => Some(75),
        2 => Some(150),
        4 => Some(300),
        _ => None,
    }
}

/// AD7706 update rates of the rate codes, Hz (CLK = 1).
pub const MAG_ADC_RATES_HZ: [f64; 4] = [50.0, 60.0, 250.0, 500.0];
/// Magnetometer sample rate per AD7706 update rate: six conversions with settling each
/// (measured 27.3 Hz at 500 Hz in the firmware-in-the-loop run).
pub const MAG_RATE_PER_ADC_HZ: f64 = 27.3 / 500.0;

/// Magnetometer sample rate of a rate code, Hz.
pub fn mag_rate_hz(code: u8) -> f64 {
    MAG_ADC_RATES_HZ[usize::from(code & 3)] * MAG_RATE_PER_ADC_HZ
}

/// The rate code whose magnetometer rate is nearest to `hz`.
pub fn mag_rate_code(hz: f64) -> u8 {
    (0u8..4)
        .min_by(|&a, &b| {
            let da = (mag_rate_hz(a) / hz).ln().abs();
            let db = (mag_rate_hz(b) / hz).ln().abs();
            da.total_cmp(&db)
        })
        .unwrap_or(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_survives_the_wire_and_every_bit_flip_is_caught() {
        let c = Command::new(200, CommandCode::SetRangeFilter, 0x0104);
        let w = encode_command(&c);
        assert_eq!(w.iter().filter(|&&b| b == 0).count(), 1);
        assert_eq!(parse_command_block(&w[..COMMAND_WIRE_LEN - 1]), Ok(c));
        for bit in 0..(COMMAND_WIRE_LEN - 1) * 8 {
            let mut q = w;
            q[bit / 8] ^= 1 << (bit % 8);
            assert_ne!(
                parse_command_block(&q[..COMMAND_WIRE_LEN - 1]),
                Ok(c),
                "bit {bit}"
            );
        }
    }

    #[test]
    fn a_reply_survives_the_wire() {
        let r = Reply {
            seq: 7,
            command: 4,
            result: ReplyResult::Busy,
            config: DeviceConfig::default(),
            flags: FLAG_SERIAL_UNSET,
            identity: DeviceIdentity {
                protocol: 2,
                mcu: 1,
                firmware: 0x0200,
                build_id: 0,
                serial: 0,
            },
            detail: 0,
        };
        let w = encode_reply(&r);
        let mut p = [0u8; REPLY_PAYLOAD_LEN + 1];
        let n = cobs_decode(&w[..REPLY_WIRE_LEN - 1], &mut p).unwrap();
        assert_eq!(parse_reply_payload(&p[..n]), Ok(r));
    }

    #[test]
    fn rates_and_ranges_map_to_the_registers() {
        assert_eq!(smpl_prd_for_rate(819.2), 0x0001);
        assert_eq!(smpl_prd_for_rate(100.0), 0x000F); // 102.4, the nearest
        assert!((smpl_prd_rate_hz(smpl_prd_for_rate(1.0)) - 1.0).abs() < 0.02);
        assert!(!smpl_prd_valid(0) && !smpl_prd_valid(0x0100));
        assert_eq!(sens_avg(75, 4), 0x0104);
        assert!(sens_avg_valid(0x0402) && !sens_avg_valid(0x0304) && !sens_avg_valid(0x0107));
        assert_eq!(sens_avg_range_dps(0x0204), Some(150));
        assert_eq!(mag_rate_code(27.0), 3);
        assert_eq!(mag_rate_code(3.0), 1);
    }
}
