//! A service endpoint of the run loop: requests from outside (ROS 2 services, a managed
//! node's transitions; a Zenoh endpoint next) that act on the running loop.
//!
//! A new endpoint is a new file implementing [`Endpoint`]; what it may do to the loop is
//! [`Control`], the same for every endpoint.

use super::source::{Source, SourceError};
use crate::core::device::{Device, Outcome, Request, RequestId};
use crate::core::pipeline::{Pipeline, RecalibrationError};
use crate::params::Params;
use nalgebra::Vector3;

/// The loop's state that endpoints change.
#[derive(Debug, Default)]
pub(super) struct Switches {
    pub active: bool,
    pub shutdown: bool,
    pub params_changed: bool,
    /// The stream was restarted (an activation): the bag marks it.
    pub stream_break: bool,
}

/// What an endpoint may do to the running loop.
pub struct Control<'a> {
    pub(super) pipeline: &'a mut Pipeline,
    pub(super) params: &'a mut Params,
    pub(super) source: &'a mut dyn Source,
    pub(super) switches: &'a mut Switches,
    /// The board's command side (live runs; `None` in replay).
    pub(super) device: Option<&'a mut Device>,
}

impl Control<'_> {
    /// Restarts the orientation filter (`~/reset`).
    pub fn reset_filter(&mut self) {
        self.pipeline.reset_filter();
    }

    /// Starts a gyro offset measurement unless one runs; true if this call started it.
    /// Its result reaches every endpoint through [`Endpoint::gyro_calibration_done`].
    pub fn calibrate_gyro(&mut self) -> bool {
        if self.pipeline.gyro_calibration_pending() {
            return false;
        }
        self.pipeline.start_gyro_calibration();
        true
    }

    /// Asks the board for `req` (a v2 board); its outcome reaches every endpoint through
    /// [`Endpoint::device_done`] under the id. `None`: this run has no board to ask
    /// (replay).
    pub fn device_request(&mut self, req: Request) -> Option<RequestId> {
        self.device.as_deref_mut().map(|d| d.request(req))
    }

    /// Whether a v2 board is connected and takes commands (a parameter set then waits for
    /// its answer).
    pub fn device_takes_commands(&self) -> bool {
        use crate::core::device::DeviceState as S;
        self.device
            .as_deref()
            .is_some_and(|d| matches!(d.state(), S::Configuring | S::Configured | S::Failed))
    }

    /// The board stands still, as the filter's rest detection says (`~/gyro_autonull`).
    pub fn at_rest(&self) -> bool {
        self.pipeline.at_rest()
    }

    /// Changes the parameters (the run-time settable ones: `params::Spec::runtime`);
    /// `f` returns what it changed, and the message parameters follow.
    pub fn set_params<T>(&mut self, f: impl FnOnce(&mut Params) -> Vec<T>) -> Vec<T> {
        let changed = f(self.params);
        if !changed.is_empty() {
            self.switches.params_changed = true;
        }
        changed
    }

    /// [`Self::set_params`] for a set that may change what the board is set to: `f` gets
    /// `ask`, which hands a new board configuration to a v2 board (the id its answer
    /// comes under, through [`Endpoint::device_done`]) or, with no such board, keeps it
    /// for the next connect and returns `None` (the set applies at once).
    pub fn set_params_via_device<T>(
        &mut self,
        f: impl FnOnce(
            &mut Params,
            &mut dyn FnMut(crate::core::wire::DeviceConfig) -> Option<RequestId>,
        ) -> Vec<T>,
    ) -> Vec<T> {
        let takes = self.device_takes_commands();
        let device = &mut self.device;
        let mut ask = |c: crate::core::wire::DeviceConfig| {
            let d = device.as_deref_mut()?;
            if takes {
                Some(d.request(Request::Configure(c)))
            } else {
                d.set_target(c);
                None
            }
        };
        let changed = f(self.params, &mut ask);
        if !changed.is_empty() {
            self.switches.params_changed = true;
        }
        changed
    }

    /// A managed node's configure: the device is opened.
    pub fn open_source(&mut self) -> Result<String, SourceError> {
        self.source.open()
    }

    /// A managed node's cleanup: the device is closed.
    pub fn close_source(&mut self) -> String {
        self.source.close()
    }

    /// Publishing and recording start; the decoder restarts (bytes read while inactive
    /// were dropped), and the bag marks it as a reconnect.
    pub fn activate(&mut self) {
        self.pipeline.reset_stream();
        self.switches.active = true;
        self.switches.stream_break = true;
    }

    /// Publishing and recording stop; the device stays open and is read.
    pub fn deactivate(&mut self) {
        self.switches.active = false;
    }

    /// The run ends after this turn.
    pub fn shutdown(&mut self) {
        self.switches.active = false;
        self.switches.shutdown = true;
    }
}

pub trait Endpoint {
    /// Serves the requests that arrived; called once per turn of the loop.
    fn serve(&mut self, ctl: &mut Control<'_>);

    /// A gyro offset measurement finished (the offset, or why it failed).
    fn gyro_calibration_done(&mut self, _result: &Result<Vector3<f64>, RecalibrationError>) {}

    /// Board requests ended (every endpoint sees all; each answers its own ids).
    fn device_done(&mut self, _ctl: &mut Control<'_>, _done: &[(RequestId, Outcome)]) {}

    /// Once a second of host time while active: lines worth a warning (another node of
    /// this name on the graph).
    fn tick(&mut self) -> Vec<String> {
        Vec::new()
    }
}
