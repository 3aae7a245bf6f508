//! The host's side of protocol v2 (`firmware/PROTOCOL.md`): what the board is, what it is
//! set to, and the commands in flight. Pure: the run loop hands it the frames' protocol
//! version, the replies (in stream order) and the time; it hands back the bytes to send.
//!
//! At connect (and after every reconnect or board restart) a v2 board is asked
//! `GET_INFO`, then set, register by register, to the configuration the parameters ask
//! for. A v1 board is left alone and reported as not configurable. One command is in
//! flight at a time; one without a reply is sent again after [`COMMAND_TIMEOUT_S`] with
//! the same sequence number, [`COMMAND_TRIES`] times in all (the board answers a
//! repeat without executing it again).

use crate::core::wire::{
    encode_command, sens_avg_range_dps, smpl_prd_rate_hz, Command, CommandCode, DeviceConfig,
    DeviceIdentity, Reply, ReplyResult, ResetCause, COMMAND_TIMEOUT_S, COMMAND_TRIES,
    COMMAND_WIRE_LEN, FLAG_CONFIG_DEFAULT, LONG_COMMAND_TIMEOUT_S, PROTOCOL_V2,
};
use std::collections::VecDeque;

/// What a request asked for, as a caller names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    /// Set the board to this configuration (a run-time parameter set).
    Configure(DeviceConfig),
    SelfTest,
    GyroAutonull,
    Reset,
}

/// A caller's handle on its request.
pub type RequestId = u64;

/// How a request ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Every command was acknowledged; the last reply.
    Done(Reply),
    /// The board refused (its reason), or did not answer, or cannot take commands.
    Failed(String),
}

/// Where the board stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceState {
    /// No frame since the (re)connect.
    Unknown,
    /// A v1 board: it streams and takes no commands.
    V1,
    /// A v2 board that is being asked and set.
    Configuring,
    /// A v2 board in the configuration asked for.
    Configured,
    /// A v2 board that refused the configuration or stopped answering (the message says).
    Failed,
}

/// One command of a request, and how it went.
#[derive(Debug, Clone, Copy)]
struct InFlight {
    cmd: Command,
    sent_s: f64,
    tries: u8,
    /// The request it belongs to (`None`: the connect-time configuration).
    request: Option<RequestId>,
}

/// The host's model of a v2 board.
#[derive(Debug, Clone)]
pub struct Device {
    /// The configuration the parameters ask for.
    target: DeviceConfig,
    state: DeviceState,
    identity: Option<DeviceIdentity>,
    /// What the board reported in force, from its last reply.
    config: Option<DeviceConfig>,
    flags: u8,
    reset_cause: Option<ResetCause>,
    /// Why the state is `Failed`.
    problem: Option<String>,
    seq: u8,
    in_flight: Option<InFlight>,
    /// Commands waiting, each with its request.
    queue: VecDeque<(CommandCode, u16, Option<RequestId>)>,
    next_request: RequestId,
    done: Vec<(RequestId, Outcome)>,
    /// Replies whose sequence number matched no command in flight.
    pub unmatched_replies: u64,
    /// Commands sent again after a time-out.
    pub retries: u64,
    /// NACKs received.
    pub nacks: u64,
    /// Self-test results: (passed, DIAG_STAT).
    pub last_self_test: Option<(bool, u16)>,
    /// The target before each configuration request still open.
    previous_targets: Vec<(RequestId, DeviceConfig)>,
}

/// DIAG_STAT bit 5: the self-test failed [F] (ADIS1636x convention).
pub const DIAG_SELF_TEST_FAILED: u16 = 1 << 5;

impl Device {
    pub fn new(target: DeviceConfig) -> Self {
        Device {
            target,
            state: DeviceState::Unknown,
            identity: None,
            config: None,
            flags: 0,
            reset_cause: None,
            problem: None,
            seq: 0,
            in_flight: None,
            queue: VecDeque::new(),
            next_request: 1,
            done: Vec::new(),
            unmatched_replies: 0,
            retries: 0,
            nacks: 0,
            last_self_test: None,
            previous_targets: Vec::new(),
        }
    }

    pub fn state(&self) -> DeviceState {
        self.state
    }

    pub fn identity(&self) -> Option<DeviceIdentity> {
        self.identity
    }

    /// The configuration the board reported in force.
    pub fn config(&self) -> Option<DeviceConfig> {
        self.config
    }

    pub fn target(&self) -> DeviceConfig {
        self.target
    }

    /// Why the board last started, as its first reply said.
    pub fn reset_cause(&self) -> Option<ResetCause> {
        self.reset_cause
    }

    /// The configuration to set at the next connect (a set while no v2 board is there).
    pub fn set_target(&mut self, c: DeviceConfig) {
        self.target = c;
    }

    /// The byte stream broke (reconnect) or the board restarted: ask and set it again.
    pub fn reconnected(&mut self) {
        self.state = DeviceState::Unknown;
        self.problem = None;
        self.drop_in_flight("the link to the board was lost");
    }

    fn drop_in_flight(&mut self, why: &str) {
        let mut ids: Vec<RequestId> = self
            .in_flight
            .take()
            .and_then(|f| f.request)
            .into_iter()
            .collect();
        ids.extend(self.queue.drain(..).filter_map(|q| q.2));
        ids.dedup();
        for id in ids {
            self.done.push((id, Outcome::Failed(why.to_string())));
        }
    }

    /// A data frame of protocol `version` arrived.
    pub fn frame_version(&mut self, version: u8) {
        match (self.state, version) {
            (DeviceState::Unknown, v) if v >= PROTOCOL_V2 => {
                self.state = DeviceState::Configuring;
                self.queue.push_front((CommandCode::GetInfo, 0, None));
            }
            (DeviceState::Unknown, _) => self.state = DeviceState::V1,
            (DeviceState::V1, v) if v >= PROTOCOL_V2 => {
                // A board flashed with v2 behind the host's back: start over.
                self.state = DeviceState::Unknown;
                self.frame_version(v);
            }
            _ => {}
        }
    }

    /// Asks for `req`; its outcome comes from [`Self::take_done`] under the returned id.
    pub fn request(&mut self, req: Request) -> RequestId {
        let id = self.next_request;
        self.next_request += 1;
        if !matches!(
            self.state,
            DeviceState::Configuring | DeviceState::Configured | DeviceState::Failed
        ) {
            let why = match self.state {
                DeviceState::V1 => "the board speaks protocol v1, which takes no commands",
                _ => "no board is connected",
            };
            self.done.push((id, Outcome::Failed(why.to_string())));
            return id;
        }
        match req {
            Request::Configure(c) => {
                // Restored if the board refuses it (`fail_request`).
                self.previous_targets.push((id, self.target));
                self.target = c;
                let before = self.queue.len();
                self.queue_differences(c, Some(id));
                if self.queue.len() == before && self.in_flight.is_none() {
                    // Nothing to change: the board already holds it.
                    match self.last_reply_like() {
                        Some(r) => self.done.push((id, Outcome::Done(r))),
                        None => self.queue.push_back((CommandCode::GetInfo, 0, Some(id))),
                    }
                }
            }
            Request::SelfTest => self.queue.push_back((CommandCode::SelfTest, 0, Some(id))),
            Request::GyroAutonull => self
                .queue
                .push_back((CommandCode::GyroAutonull, 0, Some(id))),
            Request::Reset => self.queue.push_back((CommandCode::Reset, 0, Some(id))),
        }
        id
    }

    /// A reply standing for "the board is in this configuration" (for a no-op set).
    fn last_reply_like(&self) -> Option<Reply> {
        Some(Reply {
            seq: self.seq,
            command: 0,
            result: ReplyResult::Ack,
            config: self.config?,
            flags: self.flags,
            identity: self.identity?,
            detail: 0,
        })
    }

    /// Queues the SET commands for the registers where `want` differs from the board's.
    fn queue_differences(&mut self, want: DeviceConfig, request: Option<RequestId>) {
        let have = self.config;
        if have.map(|h| h.smpl_prd) != Some(want.smpl_prd) {
            self.queue
                .push_back((CommandCode::SetRate, want.smpl_prd, request));
        }
        if have.map(|h| h.sens_avg) != Some(want.sens_avg) {
            self.queue
                .push_back((CommandCode::SetRangeFilter, want.sens_avg, request));
        }
        if have.map(|h| h.mag_rate) != Some(want.mag_rate) {
            self.queue
                .push_back((CommandCode::SetMagRate, u16::from(want.mag_rate), request));
        }
    }

    /// A reply from the board, in stream order.
    pub fn on_reply(&mut self, r: &Reply) {
        self.identity = Some(r.identity);
        self.config = Some(r.config);
        self.flags = r.flags;
        let Some(f) = self.in_flight else {
            self.unmatched_replies += 1;
            return;
        };
        if f.cmd.seq != r.seq || f.cmd.code != r.command {
            self.unmatched_replies += 1;
            return;
        }
        self.in_flight = None;
        let code = CommandCode::from_u8(r.command);
        if code == Some(CommandCode::GetInfo) && f.request.is_none() {
            self.reset_cause = Some(ResetCause::from_bits(r.detail as u8));
        }
        if code == Some(CommandCode::SelfTest) && r.result == ReplyResult::Ack {
            self.last_self_test = Some((r.detail & DIAG_SELF_TEST_FAILED == 0, r.detail));
        }
        if r.result != ReplyResult::Ack {
            self.nacks += 1;
            let why = format!(
                "{} {:#06x}: {}",
                code.map_or("command", |c| c.name()),
                f.cmd.arg,
                r.result.describe()
            );
            match f.request {
                Some(id) => self.fail_request(id, why),
                None => {
                    self.queue.retain(|q| q.2.is_some());
                    self.state = DeviceState::Failed;
                    self.problem = Some(why);
                }
            }
            return;
        }
        if code == Some(CommandCode::GetInfo) && f.request.is_none() {
            let target = self.target;
            self.queue_differences(target, None);
        }
        if code == Some(CommandCode::Reset) {
            // The board restarts: the next frames start it over.
            let id = f.request;
            self.reconnected();
            if let Some(id) = id {
                self.done.push((id, Outcome::Done(*r)));
            }
            return;
        }
        if let Some(id) = f.request {
            if !self.queue.iter().any(|q| q.2 == Some(id)) {
                self.previous_targets.retain(|(i, _)| *i != id);
                self.done.push((id, Outcome::Done(*r)));
            }
        }
        if self.state == DeviceState::Configuring
            && self.queue.iter().all(|q| q.2.is_some())
            && self.config == Some(self.target)
        {
            self.state = DeviceState::Configured;
        }
    }

    /// A request that cannot be completed: the rest of it is dropped, and a refused
    /// configuration gives way to the one before it, to which the registers it already
    /// changed are set back (so the parameters and the board agree again).
    fn fail_request(&mut self, id: RequestId, why: String) {
        self.queue.retain(|q| q.2 != Some(id));
        if let Some(at) = self.previous_targets.iter().position(|(i, _)| *i == id) {
            let (_, before) = self.previous_targets.remove(at);
            self.target = before;
            self.queue_differences(before, None);
        }
        self.done.push((id, Outcome::Failed(why)));
    }

    /// The next bytes to send at host time `now_s`: a retry that is due, or the next
    /// queued command once nothing is in flight.
    pub fn poll(&mut self, now_s: f64) -> Option<[u8; COMMAND_WIRE_LEN]> {
        if let Some(f) = self.in_flight.as_mut() {
            let long = [CommandCode::SelfTest as u8, CommandCode::GyroAutonull as u8];
            let timeout = if long.contains(&f.cmd.code) {
                LONG_COMMAND_TIMEOUT_S
            } else {
                COMMAND_TIMEOUT_S
            };
            if now_s - f.sent_s < timeout {
                return None;
            }
            if f.tries >= COMMAND_TRIES {
                let f = *f;
                self.in_flight = None;
                let why = format!(
                    "the board did not answer {} ({} tries, {:.0} ms apart)",
                    CommandCode::from_u8(f.cmd.code).map_or("a command", |c| c.name()),
                    f.tries,
                    COMMAND_TIMEOUT_S * 1e3
                );
                match f.request {
                    Some(id) => self.fail_request(id, why),
                    None => {
                        self.queue.retain(|q| q.2.is_some());
                        self.state = DeviceState::Failed;
                        self.problem = Some(why);
                    }
                }
                return None;
            }
            f.tries += 1;
            f.sent_s = now_s;
            self.retries += 1;
            return Some(encode_command(&f.cmd));
        }
        let (code, arg, request) = self.queue.pop_front()?;
        self.seq = self.seq.wrapping_add(1);
        let cmd = Command::new(self.seq, code, arg);
        self.in_flight = Some(InFlight {
            cmd,
            sent_s: now_s,
            tries: 1,
            request,
        });
        Some(encode_command(&cmd))
    }

    /// Requests that ended since the last call.
    pub fn take_done(&mut self) -> Vec<(RequestId, Outcome)> {
        std::mem::take(&mut self.done)
    }

    /// One line on the board, for the log when its state changes.
    pub fn summary(&self) -> String {
        let (_, msg, values) = self.report();
        let keep = [
            "protocol",
            "firmware",
            "mcu",
            "serial",
            "reset_cause",
            "sample_rate_hz",
            "gyro_range_dps",
            "sensor_filter_taps",
            "mag_rate_hz",
        ];
        let v: Vec<String> = values
            .iter()
            .filter(|(k, _)| keep.contains(&k.as_str()))
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        format!("board: {msg}; {}", v.join(", "))
    }

    /// The board in words and values, for `/diagnostics`.
    pub fn report(&self) -> (u8, String, Vec<(String, String)>) {
        let mut v: Vec<(String, String)> = Vec::new();
        let (level, msg) = match self.state {
            DeviceState::Unknown => (0, "no frame from the board yet".to_string()),
            DeviceState::V1 => (
                1,
                "protocol v1 board: output_rate_hz, gyro_range_dps, sensor_filter_taps and mag_rate_hz are unsupported (the board streams as built; the host scales with gyro_range_dps)".to_string(),
            ),
            DeviceState::Configuring => (0, "configuring the board".to_string()),
            DeviceState::Configured => (0, "board configured".to_string()),
            DeviceState::Failed => (
                2,
                format!(
                    "board not configured: {}",
                    self.problem.as_deref().unwrap_or("unknown")
                ),
            ),
        };
        v.push((
            "protocol".into(),
            match self.state {
                DeviceState::V1 => "1".into(),
                DeviceState::Unknown => "unknown".into(),
                _ => self.identity.map_or("2".into(), |i| i.protocol.to_string()),
            },
        ));
        if let Some(i) = self.identity {
            v.push(("firmware".into(), i.firmware_version()));
            v.push(("build_id".into(), format!("{:08x}", i.build_id)));
            v.push(("mcu".into(), i.mcu_name()));
            v.push(("serial".into(), i.serial_text()));
        }
        if let Some(c) = self.reset_cause {
            v.push(("reset_cause".into(), c.name().into()));
        }
        if let Some(c) = self.config {
            v.push((
                "sample_rate_hz".into(),
                format!("{:.2}", smpl_prd_rate_hz(c.smpl_prd)),
            ));
            v.push((
                "gyro_range_dps".into(),
                sens_avg_range_dps(c.sens_avg).map_or("invalid".into(), |d| d.to_string()),
            ));
            v.push((
                "sensor_filter_taps".into(),
                (1u32 << (c.sens_avg & 7)).to_string(),
            ));
            v.push((
                "mag_rate_hz".into(),
                format!("{:.1}", crate::core::wire::mag_rate_hz(c.mag_rate)),
            ));
            v.push((
                "config_from_defaults".into(),
                (self.flags & FLAG_CONFIG_DEFAULT != 0).to_string(),
            ));
        }
        if let Some((ok, diag)) = self.last_self_test {
            v.push((
                "self_test".into(),
                format!(
                    "{} (DIAG_STAT {diag:#06x})",
                    if ok { "passed" } else { "FAILED" }
                ),
            ));
        }
        v.push(("command_retries".into(), self.retries.to_string()));
        v.push(("command_nacks".into(), self.nacks.to_string()));
        (level, msg, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::wire::{cobs_decode, parse_command_payload, DeviceIdentity};

    fn cmd(w: &[u8]) -> Command {
        let mut p = [0u8; 16];
        let n = cobs_decode(&w[..w.len() - 1], &mut p).unwrap();
        parse_command_payload(&p[..n]).unwrap()
    }

    fn reply(c: &Command, result: ReplyResult, config: DeviceConfig) -> Reply {
        Reply {
            seq: c.seq,
            command: c.code,
            result,
            config,
            flags: 0,
            identity: DeviceIdentity {
                protocol: 2,
                ..DeviceIdentity::default()
            },
            detail: 3,
        }
    }

    #[test]
    fn a_v2_board_is_asked_then_set_register_by_register() {
        let want = DeviceConfig {
            smpl_prd: 0x000F,
            sens_avg: 0x0102,
            mag_rate: 3,
        };
        let mut d = Device::new(want);
        d.frame_version(2);
        let c = cmd(&d.poll(0.0).unwrap());
        assert_eq!(c.code, CommandCode::GetInfo as u8);
        assert!(d.poll(0.01).is_none(), "one in flight");
        d.on_reply(&reply(&c, ReplyResult::Ack, DeviceConfig::default()));
        assert_eq!(d.reset_cause(), Some(ResetCause::Watchdog));
        let rate = cmd(&d.poll(0.02).unwrap());
        assert_eq!((rate.code, rate.arg), (CommandCode::SetRate as u8, 0x000F));
        // Lost reply: the same command again after the time-out, same seq.
        assert!(d.poll(0.05).is_none());
        assert_eq!(cmd(&d.poll(0.071).unwrap()), rate);
        let mut now = DeviceConfig {
            smpl_prd: 0x000F,
            ..DeviceConfig::default()
        };
        d.on_reply(&reply(&rate, ReplyResult::Ack, now));
        let range = cmd(&d.poll(0.08).unwrap());
        assert_eq!(range.arg, 0x0102);
        now.sens_avg = 0x0102;
        d.on_reply(&reply(&range, ReplyResult::Ack, now));
        assert_eq!(d.state(), DeviceState::Configured);
        assert!(d.poll(0.2).is_none());
    }

    #[test]
    fn a_refused_set_fails_its_request_and_keeps_the_board_state() {
        let mut d = Device::new(DeviceConfig::default());
        d.frame_version(2);
        let c = cmd(&d.poll(0.0).unwrap());
        d.on_reply(&reply(&c, ReplyResult::Ack, DeviceConfig::default()));
        let id = d.request(Request::Configure(DeviceConfig {
            sens_avg: 0x0302,
            ..DeviceConfig::default()
        }));
        let c = cmd(&d.poll(0.1).unwrap());
        d.on_reply(&reply(
            &c,
            ReplyResult::BadArgument,
            DeviceConfig::default(),
        ));
        let done = d.take_done();
        assert!(
            matches!(&done[..], [(i, Outcome::Failed(why))] if *i == id && why.contains("refused"))
        );
        assert_eq!(d.config(), Some(DeviceConfig::default()));
    }

    #[test]
    fn a_v1_board_takes_no_commands_and_a_silent_board_fails_after_the_tries() {
        let mut d = Device::new(DeviceConfig::default());
        d.frame_version(1);
        assert!(d.poll(0.0).is_none());
        let id = d.request(Request::SelfTest);
        assert!(
            matches!(&d.take_done()[..], [(i, Outcome::Failed(w))] if *i == id && w.contains("v1"))
        );
        let mut d = Device::new(DeviceConfig::default());
        d.frame_version(2);
        let mut sent = 0;
        for k in 0..40 {
            if d.poll(k as f64 * 0.06).is_some() {
                sent += 1;
            }
        }
        assert_eq!(sent, COMMAND_TRIES as usize);
        assert_eq!(d.state(), DeviceState::Failed);
    }
}
