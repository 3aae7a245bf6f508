//! A serial port as the run loop's source; reconnect and backoff belong here.
//!
//! Reconnect rule: when the port cannot be opened or a read fails (unplugged), the
//! source closes it, reports the link as disconnected, and retries with exponential
//! backoff (0.1 s doubling to `reconnect_max_backoff_s`) while `reconnect` is true. The
//! pipeline keeps its state: the gyro offset stays, the decoder drops the partial frame
//! (`Event::Break`), and the data gap (> 0.1 s) restarts the filter from the absolute
//! sensors.

use crate::app::source::{Event, Source, SourceError};
use crate::app::stamp_clock::host_now_s;
use crate::core::link::{LinkMonitor, LinkReport};
use crate::core::wire::DecoderStats;
use crate::edge::logging::{console, Level};
use crate::edge::serial::SerialPort;
use crate::iface::msgs::Time;
use crate::params::LinkSettings;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Bytes asked of the port per read.
const READ_BYTES: usize = 4096;
/// The first reconnect delay; it doubles up to `reconnect_max_backoff_s`.
const FIRST_BACKOFF: Duration = Duration::from_millis(100);

/// Ends the source: a simulated board has sent everything and the port has been quiet.
struct EndWhen {
    done: Arc<AtomicBool>,
    quiet: Duration,
}

pub struct SerialSource {
    name: String,
    baud: u32,
    reconnect: bool,
    max_backoff: Duration,
    port: Option<SerialPort>,
    /// The port should be open: false for a managed node before configure and after
    /// cleanup (no reconnect attempts then).
    wanted: bool,
    ever_opened: bool,
    backoff: Duration,
    next_attempt: Instant,
    link: LinkMonitor,
    end_when: Option<EndWhen>,
    last_data: Instant,
}

impl SerialSource {
    /// Opens `port` now (`open_now`), or leaves that to a managed node's configure. A
    /// port that cannot be opened is an error unless `reconnect` (then it is retried).
    pub fn new(
        port: &str,
        baud: u32,
        link: &LinkSettings,
        open_now: bool,
    ) -> Result<Self, SourceError> {
        // A managed node must not touch the device before configure: opening and
        // closing it toggles DTR, which resets many USB-serial boards.
        let opened = match open_now.then(|| SerialPort::open(port, baud)) {
            None => None,
            Some(Ok(p)) => Some(p),
            Some(Err(e)) if link.reconnect => {
                console(Level::Info, &format!("{e}; retrying (reconnect: true)"));
                None
            }
            Some(Err(e)) => return Err(e.into()),
        };
        let mut monitor = LinkMonitor::new();
        if opened.is_none() && open_now {
            monitor.disconnected(host_now_s());
        } else {
            monitor.connected();
        }
        Ok(SerialSource {
            name: port.to_string(),
            baud,
            reconnect: link.reconnect,
            max_backoff: Duration::from_secs_f64(link.reconnect_max_backoff_s),
            ever_opened: opened.is_some(),
            port: opened,
            wanted: open_now,
            backoff: FIRST_BACKOFF,
            next_attempt: Instant::now() + FIRST_BACKOFF,
            link: monitor,
            end_when: None,
            last_data: Instant::now(),
        })
    }

    /// The source ends once `done` is set and the port has been quiet for `quiet` (a
    /// simulated board that has sent everything).
    pub fn end_when(mut self, done: Arc<AtomicBool>, quiet: Duration) -> Self {
        self.end_when = Some(EndWhen { done, quiet });
        self
    }

    /// No port: wait for the next attempt, and try.
    fn reopen(&mut self, notices: &mut Vec<String>) -> Event {
        if !self.wanted {
            std::thread::sleep(Duration::from_millis(10));
            return Event::Idle;
        }
        let now = Instant::now();
        if now < self.next_attempt {
            std::thread::sleep(Duration::from_millis(10).min(self.next_attempt - now));
            return Event::Idle;
        }
        match SerialPort::open(&self.name, self.baud) {
            Ok(p) => {
                let what = if self.ever_opened {
                    "reconnected"
                } else {
                    "opened"
                };
                notices.push(format!("{}: {what}", self.name));
                self.ever_opened = true;
                self.link.connected();
                self.backoff = FIRST_BACKOFF;
                self.port = Some(p);
                Event::Break {
                    stamp: Time::from_secs_f64(host_now_s()),
                }
            }
            Err(_) => {
                self.backoff = (self.backoff * 2).min(self.max_backoff);
                self.next_attempt = Instant::now() + self.backoff;
                Event::Idle
            }
        }
    }
}

impl Source for SerialSource {
    fn name(&self) -> &str {
        &self.name
    }

    fn baud(&self) -> u32 {
        self.baud
    }

    fn next(&mut self, buf: &mut Vec<u8>, notices: &mut Vec<String>) -> Result<Event, SourceError> {
        buf.resize(READ_BYTES, 0);
        let Some(p) = self.port.as_mut() else {
            buf.clear();
            return Ok(self.reopen(notices));
        };
        let n = match p.read(buf) {
            Ok(n) => n,
            Err(e) if self.reconnect => {
                notices.push(format!("link lost: {e}; reconnecting"));
                buf.clear();
                self.port = None;
                self.link.disconnected(host_now_s());
                self.next_attempt = Instant::now() + self.backoff;
                return Ok(Event::Idle);
            }
            Err(e) => return Err(e.into()),
        };
        buf.truncate(n);
        if n == 0 {
            let ended = self.end_when.as_ref().is_some_and(|w| {
                w.done.load(Ordering::SeqCst) && self.last_data.elapsed() >= w.quiet
            });
            return Ok(if ended { Event::End } else { Event::Idle });
        }
        self.last_data = Instant::now();
        Ok(Event::Bytes { stamp: None })
    }

    fn send(&mut self, bytes: &[u8]) -> Result<bool, SourceError> {
        let Some(p) = self.port.as_mut() else {
            return Ok(false);
        };
        match p.write_all(bytes) {
            Ok(()) => Ok(true),
            // The next read finds the link lost and reconnects; the command is retried.
            Err(_) if self.reconnect => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    fn open(&mut self) -> Result<String, SourceError> {
        let p = SerialPort::open(&self.name, self.baud)?;
        self.port = Some(p);
        self.wanted = true;
        self.ever_opened = true;
        self.link.connected();
        Ok(format!("{} opened", self.name))
    }

    fn close(&mut self) -> String {
        self.port = None;
        self.wanted = false;
        format!("{} closed", self.name)
    }

    fn link_report(&mut self, now_s: f64, decoder: &DecoderStats) -> Option<LinkReport> {
        Some(self.link.report(now_s, decoder, self.baud, &self.name))
    }

    fn reconnects(&self) -> u64 {
        self.link.reconnects()
    }
}
