//! The virtual board as the run loop's source (`trifuse demo`): the board writes into a
//! pseudo-terminal from a thread of its own, paced as a real board, and the node reads
//! the other end as the serial port it is (`SerialSource`). The board's ground truth
//! comes over a channel, by frame counter.

use super::serial::SerialSource;
use crate::app::source::{Event, Source, SourceError};
use crate::core::link::LinkReport;
use crate::core::wire::{DecoderStats, BAUD_RATE};
use crate::params::LinkSettings;
use crate::sim::io::{LinkFaults, TruthSample};
use crate::sim::VirtualBoard;
use nalgebra::UnitQuaternion;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
use thiserror::Error;

/// How the board's thread ended badly.
#[derive(Debug, Error)]
pub enum PtyError {
    #[error("virtual board thread panicked")]
    Panicked,
    #[error("virtual board writing to the pseudo-terminal: {0}")]
    Write(std::io::Error),
}

/// The source ends once the board has sent everything and the port was quiet this long.
const QUIET: Duration = Duration::from_millis(300);

/// What the board's thread gives back: frames sent, and both ends of the terminal (kept
/// open until the node has drained it).
type Board = JoinHandle<(
    std::io::Result<u64>,
    serialport::TTYPort,
    serialport::TTYPort,
)>;

/// What the board sends.
pub struct BoardPlan {
    pub frames: u64,
    /// 1 = real time.
    pub speed: f64,
    pub faults: Option<LinkFaults>,
}

pub struct PtySource {
    port: SerialSource,
    board: Option<Board>,
    truth_rx: Receiver<TruthSample>,
    truth: VecDeque<TruthSample>,
}

impl PtySource {
    /// Creates the terminal and starts the board (`make_board` runs in its thread).
    pub fn start(
        make_board: impl FnOnce() -> VirtualBoard + Send + 'static,
        plan: BoardPlan,
        link: &LinkSettings,
        open_now: bool,
    ) -> Result<Self, SourceError> {
        let (mut master, slave) = serialport::TTYPort::pair().map_err(SourceError::Pty)?;
        if plan.speed <= 0.0 {
            // As fast as possible: the board waits for its reader, however long the
            // reader is held up (a disk that throttles a time-compressed day of
            // recording held it for more than the pty's default 100 ms).
            serialport::SerialPort::set_timeout(&mut master, std::time::Duration::from_secs(60))
                .map_err(SourceError::Pty)?;
        }
        let name = serialport::SerialPort::name(&slave).ok_or(SourceError::PtyName)?;
        // The node's commands come back on the same terminal: the board answers them.
        let mut input = master.try_clone_native().map_err(SourceError::Pty)?;
        serialport::SerialPort::set_timeout(&mut input, Duration::ZERO)
            .map_err(SourceError::Pty)?;
        let (tx, truth_rx) = std::sync::mpsc::channel();
        let done = Arc::new(AtomicBool::new(false));
        let board_done = done.clone();
        let board = std::thread::spawn(move || {
            let mut vb = make_board().with_protocol(crate::core::wire::PROTOCOL_V2);
            let mut device = crate::sim::device::DeviceModel::default();
            let mut read = |b: &mut [u8]| std::io::Read::read(&mut input, b).unwrap_or(0);
            let r = crate::sim::io::stream_until(
                &mut vb,
                plan.frames,
                plan.speed,
                &mut master,
                Some(&tx),
                plan.faults,
                Some(crate::sim::io::Commands {
                    device: &mut device,
                    read: &mut read,
                }),
                &crate::edge::signals::stop_requested,
            );
            board_done.store(true, Ordering::SeqCst);
            (r, master, slave)
        });
        let port = SerialSource::new(&name, BAUD_RATE, link, open_now)?.end_when(done, QUIET);
        Ok(PtySource {
            port,
            board: Some(board),
            truth_rx,
            truth: VecDeque::new(),
        })
    }

    /// Waits for the board's thread; the frames it sent.
    pub fn join(mut self) -> Result<u64, PtyError> {
        let Some(b) = self.board.take() else {
            return Ok(0);
        };
        let (sent, _, _) = b.join().map_err(|_| PtyError::Panicked)?;
        sent.map_err(PtyError::Write)
    }
}

impl Source for PtySource {
    fn name(&self) -> &str {
        self.port.name()
    }

    fn baud(&self) -> u32 {
        self.port.baud()
    }

    fn next(&mut self, buf: &mut Vec<u8>, notices: &mut Vec<String>) -> Result<Event, SourceError> {
        self.port.next(buf, notices)
    }

    fn send(&mut self, bytes: &[u8]) -> Result<bool, SourceError> {
        self.port.send(bytes)
    }

    fn has_truth(&self) -> bool {
        true
    }

    fn truth(&mut self, seq: u64, _index: u64) -> Option<UnitQuaternion<f64>> {
        self.truth.extend(self.truth_rx.try_iter());
        while self.truth.front().is_some_and(|t| t.index < seq) {
            self.truth.pop_front();
        }
        self.truth
            .front()
            .filter(|t| t.index == seq)
            .map(|t| t.q_body_to_world)
    }

    fn open(&mut self) -> Result<String, SourceError> {
        self.port.open()
    }

    fn close(&mut self) -> String {
        self.port.close()
    }

    fn link_report(&mut self, now_s: f64, decoder: &DecoderStats) -> Option<LinkReport> {
        self.port.link_report(now_s, decoder)
    }

    fn reconnects(&self) -> u64 {
        self.port.reconnects()
    }
}
