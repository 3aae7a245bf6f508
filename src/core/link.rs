//! Link supervision (pure): is the board connected, sending, and sending valid frames?
//! Driven by host time once per second by the live session; its reports go to
//! `/diagnostics` as the status "trifuse: link" (replay skips them in the golden check,
//! since they describe the live port, not the data).

use crate::core::wire::DecoderStats;

/// State of the serial link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// Frames arrive.
    Ok,
    /// The port is open but nothing arrived in the last period.
    NoData,
    /// Bytes arrive but none forms a valid frame: most likely the wrong baud rate.
    NoValidFrames,
    /// The port is closed (unplugged, or not there yet); reconnecting.
    Disconnected,
}

/// One link report.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkReport {
    pub state: LinkState,
    pub message: String,
    pub values: Vec<(String, String)>,
}

/// Bytes without a single valid frame after which the link counts as garbled. A v1 frame
/// is 41 bytes, so this is 50 frames' worth.
pub const GARBLED_BYTES: u64 = 2050;

#[derive(Debug, Clone, Default)]
pub struct LinkMonitor {
    last: DecoderStats,
    /// Bytes since the last valid frame.
    bytes_without_frame: u64,
    reconnects: u64,
    disconnected_since_s: Option<f64>,
    /// The port was open at least once (until then it is "not found", not "disconnected").
    ever_connected: bool,
}

impl LinkMonitor {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn disconnected(&mut self, now_s: f64) {
        self.disconnected_since_s.get_or_insert(now_s);
    }

    pub fn connected(&mut self) {
        if self.disconnected_since_s.take().is_some() && self.ever_connected {
            self.reconnects += 1;
        }
        self.ever_connected = true;
    }

    pub fn reconnects(&self) -> u64 {
        self.reconnects
    }

    /// Call once per period with the decoder counters; `baud` for the message.
    pub fn report(
        &mut self,
        now_s: f64,
        stats: &DecoderStats,
        baud: u32,
        port: &str,
    ) -> LinkReport {
        let bytes = stats.bytes_in - self.last.bytes_in;
        let frames = stats.frames_ok - self.last.frames_ok;
        self.last = *stats;
        if frames > 0 {
            self.bytes_without_frame = 0;
        } else {
            self.bytes_without_frame += bytes;
        }
        let (state, message) = if let Some(since) = self.disconnected_since_s {
            if !self.ever_connected {
                (
                    LinkState::Disconnected,
                    format!(
                        "{port} not found for {:.1} s (never opened yet): waiting for it",
                        now_s - since
                    ),
                )
            } else {
                (
                    LinkState::Disconnected,
                    format!(
                        "{port} disconnected for {:.1} s: reconnecting",
                        now_s - since
                    ),
                )
            }
        } else if frames == 0 && self.bytes_without_frame >= GARBLED_BYTES {
            (
                LinkState::NoValidFrames,
                format!(
                    "{port}: {} bytes without a valid frame: wrong baud rate (the board sends at {baud}) or not a trifuse board",
                    self.bytes_without_frame
                ),
            )
        } else if bytes == 0 {
            (LinkState::NoData, format!("{port}: no data"))
        } else {
            (LinkState::Ok, format!("{port}: ok"))
        };
        let values = vec![
            ("state".to_string(), format!("{state:?}")),
            ("bytes_last_period".to_string(), bytes.to_string()),
            ("frames_last_period".to_string(), frames.to_string()),
            ("reconnects".to_string(), self.reconnects.to_string()),
        ];
        LinkReport {
            state,
            message,
            values,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_port_never_opened_is_not_found_rather_than_disconnected() {
        let mut m = LinkMonitor::new();
        let s = DecoderStats::default();
        m.disconnected(0.0);
        let r = m.report(1.0, &s, 460_800, "/dev/x");
        assert!(r.message.contains("not found"), "{}", r.message);
        m.connected();
        assert_eq!(m.reconnects(), 0, "the first open is no reconnect");
        m.disconnected(2.0);
        let r = m.report(3.0, &s, 460_800, "/dev/x");
        assert!(
            r.message.contains("disconnected for 1.0 s"),
            "{}",
            r.message
        );
        m.connected();
        assert_eq!(m.reconnects(), 1);
    }

    #[test]
    fn classifies_link_states() {
        let mut m = LinkMonitor::new();
        m.connected(); // the port opened at start
        let mut s = DecoderStats {
            bytes_in: 33_000,
            frames_ok: 800,
            ..Default::default()
        };
        assert_eq!(m.report(1.0, &s, 460_800, "p").state, LinkState::Ok);
        assert_eq!(m.report(2.0, &s, 460_800, "p").state, LinkState::NoData);
        s.bytes_in += 30_000; // garbage only
        let r = m.report(3.0, &s, 460_800, "p");
        assert_eq!(r.state, LinkState::NoValidFrames);
        assert!(r.message.contains("wrong baud rate"));
        m.disconnected(3.5);
        assert_eq!(
            m.report(4.0, &s, 460_800, "p").state,
            LinkState::Disconnected
        );
        m.connected();
        assert_eq!(m.reconnects(), 1);
        s.bytes_in += 4100;
        s.frames_ok += 100;
        assert_eq!(m.report(5.0, &s, 460_800, "p").state, LinkState::Ok);
    }
}
