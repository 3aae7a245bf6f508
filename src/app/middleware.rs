//! What the run loop needs of a ROS node, whatever middleware carries it (the RMW of
//! rcl): DDS (`ros::node::RosNode`) or Zenoh with rmw_zenoh's mapping
//! (`zenoh::node::ZenohNode`, cargo feature `zenoh`). The ROS sink, endpoint and clock
//! (`sinks/ros.rs`, `endpoints/ros.rs`) are written once over it, so a transport is
//! one implementation here, not a second node.

use crate::core::device::{Outcome, RequestId};
use crate::core::lifecycle::{Lifecycle, Work, WorkError};
use crate::iface::convert::Messages;
use crate::iface::msgs::{DiagnosticArray, Time};
use crate::params::Params;
use crate::ros::lifecycle_services::Changed;
use crate::ros::node::{RosNode, Service};
use crate::ros::param_services::AskDevice;

pub trait Middleware {
    /// A Trigger service request waiting for its answer.
    type Call;
    /// The sink's name in reports and logs.
    const NAME: &'static str;
    fn service(call: &Self::Call) -> Service;
    /// One sample's messages; returns the writes that failed.
    fn publish(&self, m: &Messages) -> usize;
    fn publish_diagnostics(&self, d: &DiagnosticArray) -> usize;
    /// A `/rosout` line (`warn`: WARN, else INFO).
    fn log(&self, warn: bool, msg: &str);
    fn poll_services(&self) -> Vec<Self::Call>;
    /// Answers a Trigger request; false when the answer could not be sent.
    fn respond(&self, call: Self::Call, success: bool, message: String) -> bool;
    /// The parameter services (`ros::param_services::ParamDesk`); the names changed,
    /// with their values.
    fn serve_parameters(&self, params: &mut Params, device: AskDevice<'_>)
        -> Vec<(String, String)>;
    fn complete_sets(
        &self,
        params: &mut Params,
        done: &[(RequestId, Outcome)],
    ) -> Vec<(String, String)>;
    /// The lifecycle services (nothing when the node is not managed).
    fn serve_lifecycle(
        &self,
        lc: &mut Lifecycle,
        work: &mut dyn FnMut(Work) -> Result<String, WorkError>,
    ) -> Vec<Changed>;
    /// Lines about other nodes of this node's name.
    fn duplicate_names(&self) -> Vec<String>;
    /// The newest `/clock` time since the last call (use_sim_time).
    fn poll_clock(&self) -> Option<Time>;
    /// A middleware status for `/diagnostics`, once a second (DDS: its security).
    fn status(&self) -> Option<crate::iface::msgs::DiagnosticStatus> {
        None
    }
}

impl Middleware for RosNode {
    type Call = crate::ros::node::ServiceCall;
    const NAME: &'static str = "ros";
    fn service(call: &Self::Call) -> Service {
        call.service
    }
    fn publish(&self, m: &Messages) -> usize {
        RosNode::publish(self, m)
    }
    fn publish_diagnostics(&self, d: &DiagnosticArray) -> usize {
        RosNode::publish_diagnostics(self, d)
    }
    fn log(&self, warn: bool, msg: &str) {
        RosNode::log(self, warn, msg)
    }
    fn poll_services(&self) -> Vec<Self::Call> {
        RosNode::poll_services(self)
    }
    fn respond(&self, call: Self::Call, success: bool, message: String) -> bool {
        RosNode::respond(self, call, success, message)
    }
    fn serve_parameters(
        &self,
        params: &mut Params,
        device: AskDevice<'_>,
    ) -> Vec<(String, String)> {
        RosNode::serve_parameters(self, params, device)
    }
    fn complete_sets(
        &self,
        params: &mut Params,
        done: &[(RequestId, Outcome)],
    ) -> Vec<(String, String)> {
        RosNode::complete_sets(self, params, done)
    }
    fn serve_lifecycle(
        &self,
        lc: &mut Lifecycle,
        work: &mut dyn FnMut(Work) -> Result<String, WorkError>,
    ) -> Vec<Changed> {
        RosNode::serve_lifecycle(self, lc, work)
    }
    fn duplicate_names(&self) -> Vec<String> {
        RosNode::duplicate_names(self)
    }
    fn poll_clock(&self) -> Option<Time> {
        RosNode::poll_clock(self)
    }
    fn status(&self) -> Option<crate::iface::msgs::DiagnosticStatus> {
        Some(self.security().diagnostic())
    }
}

#[cfg(feature = "zenoh")]
impl Middleware for crate::zenoh::node::ZenohNode {
    type Call = crate::zenoh::node::ZenohCall;
    const NAME: &'static str = "zenoh";
    fn service(call: &Self::Call) -> Service {
        call.service
    }
    fn publish(&self, m: &Messages) -> usize {
        Self::publish(self, m)
    }
    fn publish_diagnostics(&self, d: &DiagnosticArray) -> usize {
        Self::publish_diagnostics(self, d)
    }
    fn log(&self, warn: bool, msg: &str) {
        Self::log(self, warn, msg)
    }
    fn poll_services(&self) -> Vec<Self::Call> {
        Self::poll_services(self)
    }
    fn respond(&self, call: Self::Call, success: bool, message: String) -> bool {
        Self::respond(self, call, success, message)
    }
    fn serve_parameters(
        &self,
        params: &mut Params,
        device: AskDevice<'_>,
    ) -> Vec<(String, String)> {
        Self::serve_parameters(self, params, device)
    }
    fn complete_sets(
        &self,
        params: &mut Params,
        done: &[(RequestId, Outcome)],
    ) -> Vec<(String, String)> {
        Self::complete_sets(self, params, done)
    }
    fn serve_lifecycle(
        &self,
        _: &mut Lifecycle,
        _: &mut dyn FnMut(Work) -> Result<String, WorkError>,
    ) -> Vec<Changed> {
        // Refused at start-up (`app::live`): a managed node needs the lifecycle
        // services, which the Zenoh node does not serve.
        Vec::new()
    }
    fn duplicate_names(&self) -> Vec<String> {
        Self::duplicate_names(self)
    }
    fn poll_clock(&self) -> Option<Time> {
        Self::poll_clock(self)
    }
    fn status(&self) -> Option<crate::iface::msgs::DiagnosticStatus> {
        let (status, line) = Self::status(self);
        if let Some((warn, line)) = line {
            use crate::edge::logging::{console, Level};
            console(if warn { Level::Warn } else { Level::Info }, &line);
            Self::log(self, warn, &line);
        }
        Some(status)
    }
}

/// The middleware a run publishes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Transport {
    #[default]
    Dds,
    Zenoh,
}

impl Transport {
    /// `--transport` first, then the `transport` parameter unless `auto`, then
    /// `RMW_IMPLEMENTATION` as every ROS 2 process reads it (`rmw_zenoh_cpp`: Zenoh).
    pub fn select(cli: Option<Transport>, param: &str, rmw: Option<&str>) -> Transport {
        match (cli, param) {
            (Some(t), _) => t,
            (None, "dds") => Transport::Dds,
            (None, "zenoh") => Transport::Zenoh,
            _ if rmw.map(str::trim) == Some("rmw_zenoh_cpp") => Transport::Zenoh,
            _ => Transport::Dds,
        }
    }

    /// Whether this build can speak it.
    pub const fn built(self) -> bool {
        match self {
            Transport::Dds => true,
            Transport::Zenoh => cfg!(feature = "zenoh"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Transport::{self, *};

    #[test]
    fn the_flag_beats_the_parameter_which_beats_rmw_implementation() {
        let z = Some("rmw_zenoh_cpp");
        assert_eq!(Transport::select(None, "auto", z), Zenoh);
        assert_eq!(
            Transport::select(None, "auto", Some("rmw_fastrtps_cpp")),
            Dds
        );
        assert_eq!(Transport::select(None, "auto", None), Dds);
        assert_eq!(Transport::select(None, "dds", z), Dds);
        assert_eq!(Transport::select(None, "zenoh", None), Zenoh);
        assert_eq!(Transport::select(Some(Dds), "zenoh", z), Dds);
        assert_eq!(Transport::select(Some(Zenoh), "dds", None), Zenoh);
    }
}
