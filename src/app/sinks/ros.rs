//! The ROS 2 publisher as a run-loop sink (every sample's topics, `/diagnostics`,
//! `/rosout`), and the `/clock` stamp clock of `use_sim_time`.

use crate::app::report::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};
use crate::app::stamp_clock::StampClock;
use crate::iface::msgs::{DiagnosticArray, Time};
use crate::ros::node::RosNode;
use std::rc::Rc;

pub struct RosSink {
    node: Rc<RosNode>,
    /// Writes that failed (a best-effort drop, a stalled reader's full window).
    publish_failures: u64,
}

impl RosSink {
    pub fn new(node: Rc<RosNode>) -> Self {
        RosSink {
            node,
            publish_failures: 0,
        }
    }
}

/// The DDS sink's part of the report: writes that failed (never waited for).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PublishFailures(pub u64);

impl Sink for RosSink {
    fn name(&self) -> &'static str {
        "ros"
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        self.publish_failures += self.node.publish(s.messages) as u64;
        Ok(())
    }

    fn status(&mut self, d: &DiagnosticArray, _: f64, _: bool) -> Result<(), SinkError> {
        self.node.publish_diagnostics(d);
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
pub struct RosClock {
    node: Rc<RosNode>,
    latest: Option<Time>,
}

impl RosClock {
    pub fn new(node: Rc<RosNode>) -> Self {
        RosClock { node, latest: None }
    }
}

impl StampClock for RosClock {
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
