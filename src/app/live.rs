//! The live configurations of the run loop: `trifuse run` (a serial port) and `trifuse
//! demo` (the virtual board on a pseudo-terminal): a live source, the ROS 2 sink and
//! endpoint (unless `--no-publish`), the recorder, and the truth scorer when the source
//! knows the truth.

use super::endpoint::Endpoint;
use super::endpoints::ros::RosEndpoint;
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
    /// Open a DDS participant and publish (false: record only).
    pub publish: bool,
    /// The files the run writes (bag, CSV).
    pub outputs: Outputs,
    /// A loaded calibration file (path, contents), applied over the parameters.
    pub calibration: Option<(PathBuf, Calibration)>,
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
    let mut source = open(&settings.link, !managed)?;
    let pipeline = setup::pipeline(
        &cfg.params,
        source.baud(),
        cfg.calibration
            .as_ref()
            .map(|(file, calibration)| LoadedCalibration { file, calibration }),
    )?;
    let node = cfg
        .publish
        .then(|| RosNode::new(&cfg.ros))
        .transpose()?
        .map(Rc::new);
    let mut sinks: Vec<Box<dyn Sink>> = Vec::new();
    let mut endpoints: Vec<Box<dyn Endpoint>> = Vec::new();
    let mut clock: Box<dyn StampClock> = Box::new(HostClock);
    if let Some(n) = &node {
        sinks.push(Box::new(RosSink::new(n.clone())));
        endpoints.push(Box::new(RosEndpoint::new(n.clone(), managed)));
        if cfg.ros.use_sim_time {
            clock = Box::new(RosClock::new(n.clone()));
        }
    }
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
