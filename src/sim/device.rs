//! The virtual board's firmware side of protocol v2: it takes the host's commands and
//! answers them as the C firmware does (`firmware/PROTOCOL.md`, "Protocol v2"): one
//! command per 10 ms of board time, applied after a frame, deduplicated by
//! (seq, command, arg), NACKs with the firmware's reasons, `BUSY` during a self-test
//! or an auto-null, and the reset cause held until a `GET_INFO`. Pure: the edge
//! (`sim::io`) hands it the bytes read from the host and writes its replies.

use super::VirtualBoard;
use crate::core::board::GyroRange;
use crate::core::wire::{
    encode_reply, parse_command_block, sens_avg_range_dps, sens_avg_valid, smpl_prd_rate_hz,
    smpl_prd_valid, Command, CommandCode, CommandError, DeviceConfig, DeviceIdentity, Reply,
    ReplyResult, ResetCause, StatusFlags, COMMAND_MIN_INTERVAL_S, COMMAND_WIRE_LEN,
    MAG_ADC_RATES_HZ, MCU_VIRTUAL, PROTOCOL_V2, REPLY_WIRE_LEN,
};
use std::collections::VecDeque;

/// How long the ADIS16350's self-test runs, s [U]; the firmware gives it up to 100 ms.
pub const SELF_TEST_S: f64 = 0.035;
/// How long the firmware holds `BUSY` after an auto-null, s [U].
pub const AUTONULL_S: f64 = 0.050;
/// Commands the board's 32-byte receive ring holds (9 bytes each); more are lost.
const RX_COMMANDS: usize = 3;
/// DIAG_STAT bit 5: self-test failed [F] (ADIS1636x convention).
pub const DIAG_SELF_TEST_FAILED: u16 = 1 << 5;

/// A command being carried out over several frames.
#[derive(Debug, Clone, Copy)]
struct Running {
    cmd: Command,
    until_s: f64,
}

/// The virtual board's command handling.
#[derive(Debug, Clone)]
pub struct DeviceModel {
    /// Bytes since the last delimiter (only the last `COMMAND_WIRE_LEN - 1` matter).
    rx: Vec<u8>,
    queue: VecDeque<Command>,
    config: DeviceConfig,
    identity: DeviceIdentity,
    /// Why this start happened (GET_INFO's detail, always).
    reset_cause: ResetCause,
    /// The status bits still report it (until a GET_INFO has been answered).
    cause_in_status: bool,
    last: Option<(Command, Reply)>,
    next_allowed_s: f64,
    running: Option<Running>,
    /// A reply to send once, then restart (RESET).
    restart_after_reply: bool,
    /// Whether the next self-test fails (an injected fault).
    pub self_test_fails: bool,
    /// A worn-out EEPROM (an injected fault): every `SET_*` is refused with NACK
    /// `EEPROM` and changes nothing, as the firmware does once a byte no longer reads back.
    pub eeprom_fault: bool,
    /// Commands lost because the receive ring was full.
    pub rx_overflows: u64,
}

impl Default for DeviceModel {
    fn default() -> Self {
        Self::new(ResetCause::PowerOn)
    }
}

impl DeviceModel {
    pub fn new(reset_cause: ResetCause) -> Self {
        DeviceModel {
            rx: Vec::with_capacity(64),
            queue: VecDeque::new(),
            config: DeviceConfig::default(),
            identity: DeviceIdentity {
                protocol: PROTOCOL_V2,
                mcu: MCU_VIRTUAL,
                firmware: 0x0200,
                build_id: 0,
                serial: 1,
            },
            reset_cause,
            cause_in_status: true,
            last: None,
            next_allowed_s: 0.0,
            running: None,
            restart_after_reply: false,
            self_test_fails: false,
            eeprom_fault: false,
            rx_overflows: 0,
        }
    }

    pub fn config(&self) -> DeviceConfig {
        self.config
    }

    /// Bytes from the host, in any split.
    pub fn receive(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if b != 0 {
                if self.rx.len() == 64 {
                    self.rx.drain(..32);
                }
                self.rx.push(b);
                continue;
            }
            let block = &self.rx[self.rx.len().saturating_sub(COMMAND_WIRE_LEN - 1)..];
            let parsed = parse_command_block(block);
            self.rx.clear();
            let cmd = match parsed {
                Ok(c) => c,
                // Another kind with a good CRC is refused; a bad CRC gets nothing.
                Err(CommandError::Kind(_)) => Command {
                    seq: 0,
                    code: 0,
                    arg: 0,
                },
                Err(_) => continue,
            };
            if self.queue.len() == RX_COMMANDS {
                self.rx_overflows += 1;
            } else {
                self.queue.push_back(cmd);
            }
        }
    }

    fn reply(&self, cmd: &Command, result: ReplyResult, detail: u16) -> Reply {
        Reply {
            seq: cmd.seq,
            command: cmd.code,
            result,
            config: self.config,
            flags: 0,
            identity: self.identity,
            detail,
        }
    }

    /// Applies the registers of `config` to the board's model.
    fn apply(&self, board: &mut VirtualBoard) {
        board.set_rates(
            smpl_prd_rate_hz(self.config.smpl_prd),
            MAG_ADC_RATES_HZ[usize::from(self.config.mag_rate & 3)],
        );
        if let Some(r) =
            sens_avg_range_dps(self.config.sens_avg).and_then(|d| GyroRange::from_dps(i64::from(d)))
        {
            board.set_gyro_range(r);
        }
        board.set_filter_taps((self.config.sens_avg & 7) as u8);
    }

    /// After the frame at board time `t_s` was sent: finishes a running command or takes
    /// the next one (one per 10 ms); the reply to write behind the frame, if any. Sets the
    /// board's extra status bits for the frames that follow.
    pub fn step(&mut self, t_s: f64, board: &mut VirtualBoard) -> Option<[u8; REPLY_WIRE_LEN]> {
        let out = self.step_reply(t_s, board);
        let busy = if self.running.is_some() {
            StatusFlags::BUSY
        } else {
            0
        };
        let cause = if self.cause_in_status {
            self.reset_cause.bits()
        } else {
            0
        };
        board.set_status_extra((cause << StatusFlags::RESET_CAUSE_SHIFT) | busy);
        let bytes = out.map(|r| encode_reply(&r));
        if bytes.is_some() && self.restart_after_reply {
            self.restart_after_reply = false;
            self.reset_cause = ResetCause::External;
            self.cause_in_status = true;
            self.running = None;
            self.queue.clear();
            // `last` stays (the firmware keeps it in .noinit RAM): a retried RESET
            // whose reply was lost is answered, not executed again.
            board.restart_counter();
            board.set_status_extra(ResetCause::External.bits() << StatusFlags::RESET_CAUSE_SHIFT);
        }
        bytes
    }

    fn step_reply(&mut self, t_s: f64, board: &mut VirtualBoard) -> Option<Reply> {
        if let Some(r) = self.running {
            if t_s < r.until_s {
                return self.refuse_while_busy(t_s);
            }
            self.running = None;
            let detail = match CommandCode::from_u8(r.cmd.code) {
                Some(CommandCode::SelfTest) if self.self_test_fails => DIAG_SELF_TEST_FAILED,
                Some(CommandCode::GyroAutonull) => {
                    board.autonull();
                    0
                }
                _ => 0,
            };
            let reply = self.reply(&r.cmd, ReplyResult::Ack, detail);
            self.last = Some((r.cmd, reply));
            return Some(reply);
        }
        if t_s < self.next_allowed_s {
            return None;
        }
        let cmd = self.queue.pop_front()?;
        self.next_allowed_s = t_s + COMMAND_MIN_INTERVAL_S;
        if let Some((c, r)) = self.last {
            if c == cmd {
                return Some(r);
            }
        }
        let Some(code) = CommandCode::from_u8(cmd.code) else {
            return Some(self.reply(&cmd, ReplyResult::UnknownCommand, 0));
        };
        let result = match code {
            CommandCode::GetInfo => {
                let r = self.reply(&cmd, ReplyResult::Ack, self.reset_cause.bits().into());
                self.cause_in_status = false;
                self.last = Some((cmd, r));
                return Some(r);
            }
            CommandCode::SetRate | CommandCode::SetRangeFilter | CommandCode::SetMagRate
                if self.eeprom_fault =>
            {
                ReplyResult::Eeprom
            }
            CommandCode::SetRate if smpl_prd_valid(cmd.arg) => {
                self.config.smpl_prd = cmd.arg;
                self.apply(board);
                ReplyResult::Ack
            }
            CommandCode::SetRangeFilter if sens_avg_valid(cmd.arg) => {
                self.config.sens_avg = cmd.arg;
                self.apply(board);
                ReplyResult::Ack
            }
            CommandCode::SetMagRate if cmd.arg <= 3 => {
                self.config.mag_rate = cmd.arg as u8;
                self.apply(board);
                ReplyResult::Ack
            }
            CommandCode::SetRate | CommandCode::SetRangeFilter | CommandCode::SetMagRate => {
                ReplyResult::BadArgument
            }
            CommandCode::SelfTest | CommandCode::GyroAutonull => {
                let s = if code == CommandCode::SelfTest {
                    SELF_TEST_S
                } else {
                    AUTONULL_S
                };
                self.running = Some(Running {
                    cmd,
                    until_s: t_s + s,
                });
                return None;
            }
            CommandCode::Reset => {
                self.restart_after_reply = true;
                ReplyResult::Ack
            }
        };
        let r = self.reply(&cmd, result, 0);
        if result == ReplyResult::Ack {
            self.last = Some((cmd, r));
        }
        Some(r)
    }

    /// While busy: `GET_INFO` is answered, anything else refused with `BUSY`.
    fn refuse_while_busy(&mut self, t_s: f64) -> Option<Reply> {
        if t_s < self.next_allowed_s {
            return None;
        }
        let cmd = self.queue.pop_front()?;
        self.next_allowed_s = t_s + COMMAND_MIN_INTERVAL_S;
        if self.running.is_some_and(|r| r.cmd == cmd) {
            // A retry of the command being run: its reply follows when it ends.
            return None;
        }
        if cmd.code == CommandCode::GetInfo as u8 {
            let r = self.reply(&cmd, ReplyResult::Ack, self.reset_cause.bits().into());
            self.cause_in_status = false;
            return Some(r);
        }
        Some(self.reply(&cmd, ReplyResult::Busy, 0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::wire::encode_command;

    fn board() -> VirtualBoard {
        VirtualBoard::new(
            crate::sim::scenario::all().remove(0),
            crate::sim::SensorModel::default(),
            crate::core::board::BoardModel::default(),
            1,
        )
        .with_protocol(PROTOCOL_V2)
    }

    fn parse(w: &[u8]) -> Reply {
        let mut p = [0u8; 32];
        let n = crate::core::wire::cobs_decode(&w[..w.len() - 1], &mut p).unwrap();
        crate::core::wire::parse_reply_payload(&p[..n]).unwrap()
    }

    #[test]
    fn one_command_per_10_ms_retries_answered_once_and_bad_values_refused() {
        let mut d = DeviceModel::default();
        let mut b = board();
        let set = Command::new(1, CommandCode::SetRate, 0x000F);
        d.receive(&encode_command(&set));
        d.receive(&encode_command(&set)); // a retry
        d.receive(&encode_command(&Command::new(2, CommandCode::SetRate, 0)));
        let r = parse(&d.step(0.0, &mut b).unwrap());
        assert_eq!(
            (r.seq, r.result, r.config.smpl_prd),
            (1, ReplyResult::Ack, 0x000F)
        );
        assert!((b.frame_rate_hz() - 102.4).abs() < 1e-9);
        assert!(d.step(0.005, &mut b).is_none(), "within 10 ms");
        let again = parse(&d.step(0.010, &mut b).unwrap());
        assert_eq!(again, r, "the retry gets the kept reply");
        let bad = parse(&d.step(0.020, &mut b).unwrap());
        assert_eq!(
            (bad.result, bad.config.smpl_prd),
            (ReplyResult::BadArgument, 0x000F)
        );
    }

    #[test]
    fn a_self_test_is_busy_then_reports_diag_stat() {
        let mut d = DeviceModel {
            self_test_fails: true,
            ..DeviceModel::default()
        };
        let mut b = board();
        d.receive(&encode_command(&Command::new(5, CommandCode::SelfTest, 0)));
        d.receive(&encode_command(&Command::new(6, CommandCode::SetRate, 1)));
        assert!(d.step(0.0, &mut b).is_none());
        assert!(b.next_frame().frame.status.has(StatusFlags::BUSY));
        let busy = parse(&d.step(0.011, &mut b).unwrap());
        assert_eq!(busy.result, ReplyResult::Busy);
        let done = parse(&d.step(0.040, &mut b).unwrap());
        assert_eq!((done.seq, done.detail), (5, DIAG_SELF_TEST_FAILED));
        assert!(!b.next_frame().frame.status.has(StatusFlags::BUSY));
    }

    #[test]
    fn the_reset_cause_is_held_until_get_info() {
        let mut d = DeviceModel::new(ResetCause::Watchdog);
        let mut b = board();
        assert!(d.step(0.0, &mut b).is_none());
        assert_eq!(
            b.next_frame().frame.status.reset_cause(),
            ResetCause::Watchdog
        );
        d.receive(&encode_command(&Command::new(0, CommandCode::GetInfo, 0)));
        let r = parse(&d.step(0.01, &mut b).unwrap());
        assert_eq!(r.detail, u16::from(ResetCause::Watchdog.bits()));
        assert_eq!(
            b.next_frame().frame.status.reset_cause(),
            ResetCause::PowerOn
        );
    }
}
