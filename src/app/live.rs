//! The live configurations of the run loop: `trifuse run` (a serial port) and `trifuse
//! demo` (the virtual board on a pseudo-terminal): a live source, the ROS 2 sink and
//! endpoint (unless `--no-publish`), the recorder, and the truth scorer when the source
//! knows the truth.

use super::endpoint::Endpoint;
use super::endpoints::ros::RosEndpoint;
use super::middleware::{Middleware, Transport};
use super::run_loop::{OnSinkFailure, Options, RunError, RunLoop, RunReport};
use super::setup::{self, LoadedCalibration, Outputs, RecordingOf};
use super::sink::{Sink, SinkError};
use super::sinks::ros::{RosClock, RosSink};
use super::sinks::truth::TruthScorer;
use super::source::{Source, SourceError};
use super::stamp_clock::{HostClock, StampClock};
use crate::core::calib::{Calibration, CalibrationError};
use crate::iface::catalogue::TopicNames;
use crate::params::{LinkSettings, Params};
use crate::ros::node::{RosConfig, RosError, RosNode};
use std::path::PathBuf;
use std::rc::Rc;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LiveError {
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error(transparent)]
    Sink(#[from] SinkError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error("use_sim_time needs /clock from DDS: it cannot be used with --no-publish")]
    SimTimeWithoutRos,
    #[error("lifecycle: true needs the lifecycle_msgs services on DDS: it cannot be used with --no-publish")]
    LifecycleWithoutRos,
    #[error("lifecycle: true needs the lifecycle_msgs services, which the Zenoh node does not serve: use transport dds")]
    LifecycleOnZenoh,
    #[error("this trifuse was built without Zenoh (RMW_IMPLEMENTATION=rmw_zenoh_cpp, --transport zenoh or the transport parameter asked for it): build it with `cargo build --release --features zenoh`, or choose --transport dds")]
    ZenohNotBuilt,
    #[cfg(feature = "zenoh")]
    #[error(transparent)]
    Zenoh(#[from] crate::zenoh::node::ZenohError),
}

impl From<RunError> for LiveError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Source(s) => LiveError::Source(s),
            RunError::Sink(s) => LiveError::Sink(s),
        }
    }
}

pub struct LiveConfig {
    pub params: Params,
    /// The node's names (namespace, remaps); also the bag's topic names.
    pub ros: RosConfig,
    /// Open a DDS participant (or a Zenoh session) and publish (false: record only).
    pub publish: bool,
    /// `--transport`, if given (`Transport::select`).
    pub transport: Option<Transport>,
    /// The files the run writes (bag, CSV).
    pub outputs: Outputs,
    /// A loaded calibration file (path, contents), applied over the parameters.
    pub calibration: Option<(PathBuf, Calibration)>,
}

/// Where a node's sink, endpoint and clock go.
struct Parts<'a> {
    sinks: &'a mut Vec<Box<dyn Sink>>,
    endpoints: &'a mut Vec<Box<dyn Endpoint>>,
    clock: &'a mut Box<dyn StampClock>,
    managed: bool,
    use_sim_time: bool,
}

impl Parts<'_> {
    /// The node's sink and endpoint (and its `/clock` under use_sim_time).
    fn attach<M: Middleware + 'static>(&mut self, n: Rc<M>) {
        self.sinks.push(Box::new(RosSink::new(n.clone())));
        self.endpoints
            .push(Box::new(RosEndpoint::new(n.clone(), self.managed)));
        if self.use_sim_time {
            *self.clock = Box::new(RosClock::new(n));
        }
    }
}

/// The node on Zenoh; its session's log lines go to the console.
#[cfg(feature = "zenoh")]
pub fn zenoh_node(ros: &RosConfig) -> Result<Rc<crate::zenoh::node::ZenohNode>, LiveError> {
    use crate::edge::logging::{console, Level};
    let node = crate::zenoh::node::ZenohNode::new(ros, &mut |warn, line| {
        console(if warn { Level::Warn } else { Level::Info }, &line)
    })?;
    Ok(Rc::new(node))
}

/// Without the feature, Zenoh is refused with how to get it (the type only has to be a
/// middleware: it is never made).
#[cfg(not(feature = "zenoh"))]
pub fn zenoh_node(_: &RosConfig) -> Result<Rc<RosNode>, LiveError> {
    Err(LiveError::ZenohNotBuilt)
}

/// Runs the loop on the source `open` makes; `open_now` is false for a managed node (it
/// opens on configure). Returns the report and the source (the demo joins its board).
pub fn run<S: Source>(
    mut cfg: LiveConfig,
    open: impl FnOnce(&LinkSettings, bool) -> Result<S, LiveError>,
) -> Result<(RunReport, S), LiveError> {
    let settings = cfg.params.settings();
    if settings.ros.use_sim_time {
        if !cfg.publish {
            return Err(LiveError::SimTimeWithoutRos);
        }
        cfg.ros.use_sim_time = true;
    }
    cfg.ros.apply_params(&cfg.params);
    // Managed node: nothing is opened, published or recorded until ~/change_state says
    // so (README "Managed node").
    let managed = settings.ros.lifecycle;
    if managed && !cfg.publish {
        return Err(LiveError::LifecycleWithoutRos);
    }
    // The node first: a Zenoh session may wait for its router
    // (ZENOH_ROUTER_CHECK_ATTEMPTS), and an open port would fill meanwhile (a serial
    // port's buffer overflows; the virtual board's writes time out).
    let mut sinks: Vec<Box<dyn Sink>> = Vec::new();
    let mut endpoints: Vec<Box<dyn Endpoint>> = Vec::new();
    let mut clock: Box<dyn StampClock> = Box::new(HostClock);
    if cfg.publish {
        let transport = Transport::select(
            cfg.transport,
            &settings.ros.transport,
            std::env::var("RMW_IMPLEMENTATION").ok().as_deref(),
        );
        let mut parts = Parts {
            sinks: &mut sinks,
            endpoints: &mut endpoints,
            clock: &mut clock,
            managed,
            use_sim_time: cfg.ros.use_sim_time,
        };
        match transport {
            Transport::Dds => parts.attach(Rc::new(RosNode::new(&cfg.ros)?)),
            Transport::Zenoh => {
                if managed {
                    return Err(LiveError::LifecycleOnZenoh);
                }
                parts.attach(zenoh_node(&cfg.ros)?)
            }
        }
    }
    let mut source = open(&settings.link, !managed)?;
    let pipeline = setup::pipeline(
        &cfg.params,
        source.baud(),
        cfg.calibration
            .as_ref()
            .map(|(file, calibration)| LoadedCalibration { file, calibration }),
    )?;
    let port = source.name().to_string();
    sinks.extend(setup::output_sinks(
        &cfg.outputs,
        RecordingOf {
            params: &cfg.params,
            names: TopicNames::resolve(&cfg.ros.namespace, &cfg.ros.remaps),
            source: &port,
            baud: source.baud(),
            with_truth: source.has_truth(),
            calibration: cfg.calibration.as_ref().map(|(_, c)| c),
        },
    )?);
    if source.has_truth() {
        sinks.push(Box::new(TruthScorer::default()));
    }
    let report = RunLoop {
        pipeline,
        params: cfg.params,
        source: &mut source,
        sinks,
        endpoints,
        clock,
        options: Options {
            on_sink_failure: OnSinkFailure::Drop,
            standstill_hint: true,
            start_inactive: managed,
        },
        device: settings
            .device_commands
            .then(|| crate::core::device::Device::new(settings.device)),
    }
    .run()?;
    Ok((report, source))
}
