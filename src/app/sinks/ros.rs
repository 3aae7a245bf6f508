//! The ROS 2 publisher as a run-loop sink (every sample's topics, `/diagnostics`,
//! `/rosout`), and the `/clock` stamp clock of `use_sim_time`, over either middleware
//! (`app::middleware`: DDS or Zenoh).

use crate::app::middleware::Middleware;
use crate::app::report::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};
use crate::app::stamp_clock::StampClock;
use crate::iface::msgs::{DiagnosticArray, Time};
use std::rc::Rc;

pub struct RosSink<M> {
    node: Rc<M>,
    /// Writes that failed (a best-effort drop, a stalled reader's full window).
    publish_failures: u64,
}

impl<M: Middleware> RosSink<M> {
    pub fn new(node: Rc<M>) -> Self {
        RosSink {
            node,
            publish_failures: 0,
        }
    }
}

/// The DDS sink's part of the report: writes that failed (never waited for).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PublishFailures(pub u64);

impl<M: Middleware> Sink for RosSink<M> {
    fn name(&self) -> &'static str {
        M::NAME
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        self.publish_failures += self.node.publish(s.messages) as u64;
        Ok(())
    }

    fn status(&mut self, d: &DiagnosticArray, _: f64, _: bool) -> Result<(), SinkError> {
        match self.node.status() {
            // The middleware's own state (Zenoh: the router), beside the link's.
            Some(extra) => {
                let mut d = d.clone();
                d.status.push(extra);
                self.node.publish_diagnostics(&d);
            }
            None => {
                self.node.publish_diagnostics(d);
            }
        }
        Ok(())
    }

    fn log(&mut self, warn: bool, line: &str) {
        self.node.log(warn, line);
    }

    fn report(&self, r: &mut RunReport) {
        r.put(PublishFailures(self.publish_failures));
    }
}

/// `/clock` time (use_sim_time): the newest received; none until the first.
pub struct RosClock<M> {
    node: Rc<M>,
    latest: Option<Time>,
}

impl<M: Middleware> RosClock<M> {
    pub fn new(node: Rc<M>) -> Self {
        RosClock { node, latest: None }
    }
}

impl<M: Middleware> StampClock for RosClock<M> {
    fn now(&mut self) -> Option<Time> {
        if let Some(t) = self.node.poll_clock() {
            self.latest = Some(t);
        }
        self.latest
    }

    fn status_stamp(&self, _: f64) -> Time {
        self.latest.unwrap_or_default()
    }
}
