//! The ROS 2 services as a run-loop endpoint: `~/reset`, `~/calibrate_gyro`, the
//! rcl_interfaces parameter services (run-time settable parameters), the lifecycle_msgs
//! interface of a managed node (`lifecycle: true`; README "Managed node"), and the
//! graph watch for another node of this name.
//!
//! Neither a service call nor a parameter set is recorded: replay of such a run is not
//! byte-exact.

use crate::app::endpoint::{Control, Endpoint};
use crate::app::middleware::Middleware;
use crate::core::device::{Outcome, Request, RequestId};
use crate::core::lifecycle::{Lifecycle, Work};
use crate::core::pipeline::RecalibrationError;
use crate::edge::logging::{console, Level};
use crate::ros::lifecycle_services::Changed;
use crate::ros::node::Service;
use nalgebra::Vector3;
use std::rc::Rc;

pub struct RosEndpoint<M: Middleware> {
    node: Rc<M>,
    /// The managed node's state machine (`lifecycle: true`).
    lifecycle: Option<Lifecycle>,
    /// `~/calibrate_gyro` calls waiting for the measurement to end.
    calibrate_calls: Vec<M::Call>,
    /// `~/self_test` and `~/gyro_autonull` calls waiting for the board.
    device_calls: Vec<(RequestId, M::Call)>,
}

/// A line on the console and in `/rosout` (`warn`: WARN, else INFO).
fn say(node: &impl Middleware, warn: bool, line: &str) {
    console(Level::Info, line);
    node.log(warn, line);
}

fn lifecycle_line(c: &Changed) -> String {
    match c {
        Changed::Refused { reason, .. } => format!("lifecycle: refused: {reason}"),
        Changed::Ran {
            label,
            from,
            to,
            outcome: Ok(note),
        } => format!(
            "lifecycle: {label}: {} -> {} ({note})",
            from.label(),
            to.label()
        ),
        Changed::Ran {
            label,
            to,
            outcome: Err(e),
            ..
        } => format!("lifecycle: {label} failed, back to {}: {e}", to.label()),
    }
}

impl<M: Middleware> RosEndpoint<M> {
    pub fn new(node: Rc<M>, managed: bool) -> Self {
        RosEndpoint {
            node,
            lifecycle: managed.then(Lifecycle::default),
            calibrate_calls: Vec::new(),
            device_calls: Vec::new(),
        }
    }

    fn parameters(&mut self, ctl: &mut Control<'_>) {
        let node = &self.node;
        for (name, value) in ctl.set_params_via_device(|p, ask| node.serve_parameters(p, ask)) {
            say(&**node, false, &format!("parameter {name} set to {value}"));
        }
    }

    fn triggers(&mut self, ctl: &mut Control<'_>) {
        for call in self.node.poll_services() {
            match M::service(&call) {
                Service::Reset => {
                    ctl.reset_filter();
                    say(&*self.node, false, "~/reset: filter restarted");
                    self.node.respond(call, true, "filter restarted".into());
                }
                Service::SelfTest | Service::GyroAutonull => self.device_call(ctl, call),
                Service::CalibrateGyro => {
                    if ctl.calibrate_gyro() {
                        console(
                            Level::Info,
                            "~/calibrate_gyro: measuring the gyro offset; keep the board still",
                        );
                    }
                    self.calibrate_calls.push(call);
                }
            }
        }
    }

    /// `~/self_test` and `~/gyro_autonull`: to the board; answered when it has answered.
    fn device_call(&mut self, ctl: &mut Control<'_>, call: M::Call) {
        let service = M::service(&call);
        let (req, name) = match service {
            Service::SelfTest => (Request::SelfTest, "~/self_test"),
            _ => (Request::GyroAutonull, "~/gyro_autonull"),
        };
        if service == Service::GyroAutonull && !ctl.at_rest() {
            let msg = "refused: the board is not standing still (auto-null needs standstill; hold it still for 1 s)";
            say(&*self.node, true, &format!("{name}: {msg}"));
            self.node.respond(call, false, msg.into());
            return;
        }
        match ctl.device_request(req) {
            Some(id) => self.device_calls.push((id, call)),
            None => {
                let msg = "no board to ask: this run does not talk to the device";
                self.node.respond(call, false, msg.into());
            }
        }
    }

    /// Each requested transition's work, done on the loop.
    fn transitions(&mut self, ctl: &mut Control<'_>) {
        let Some(lc) = self.lifecycle.as_mut() else {
            return;
        };
        let changes = self.node.serve_lifecycle(lc, &mut |work| match work {
            Work::Configure => ctl.open_source().map_err(Into::into),
            Work::Activate => {
                ctl.activate();
                Ok("publishing and recording".into())
            }
            Work::Deactivate => {
                ctl.deactivate();
                Ok("publishing stopped; the port stays open".into())
            }
            Work::Cleanup => Ok(ctl.close_source()),
            Work::Shutdown => {
                ctl.shutdown();
                Ok("shutting down".into())
            }
        });
        for c in changes {
            say(&*self.node, !c.ok(), &lifecycle_line(&c));
        }
    }
}

impl<M: Middleware> Endpoint for RosEndpoint<M> {
    fn serve(&mut self, ctl: &mut Control<'_>) {
        self.parameters(ctl);
        self.triggers(ctl);
        self.transitions(ctl);
    }

    fn gyro_calibration_done(&mut self, result: &Result<Vector3<f64>, RecalibrationError>) {
        let (ok, msg) = match result {
            Ok(o) => (
                true,
                format!("gyro offset [{:.6}, {:.6}, {:.6}] rad/s", o.x, o.y, o.z),
            ),
            Err(e) => (false, e.to_string()),
        };
        say(&*self.node, !ok, &format!("~/calibrate_gyro: {msg}"));
        for call in self.calibrate_calls.drain(..) {
            self.node.respond(call, ok, msg.clone());
        }
    }

    fn device_done(&mut self, ctl: &mut Control<'_>, done: &[(RequestId, Outcome)]) {
        let node = &self.node;
        for (name, value) in ctl.set_params(|p| node.complete_sets(p, done)) {
            say(
                &**node,
                false,
                &format!("parameter {name} set to {value} (the board agreed)"),
            );
        }
        for (id, outcome) in done {
            let Some(at) = self.device_calls.iter().position(|(i, _)| i == id) else {
                continue;
            };
            let (_, call) = self.device_calls.remove(at);
            let service = M::service(&call);
            let (ok, msg) = match (outcome, service) {
                (Outcome::Done(r), Service::SelfTest) => {
                    let failed = r.detail & crate::core::device::DIAG_SELF_TEST_FAILED != 0;
                    (
                        !failed,
                        format!(
                            "self-test {} (DIAG_STAT {:#06x})",
                            if failed { "FAILED" } else { "passed" },
                            r.detail
                        ),
                    )
                }
                (Outcome::Done(_), _) => (true, "gyro auto-null done".to_string()),
                (Outcome::Failed(why), _) => (false, why.clone()),
            };
            let name = if service == Service::SelfTest {
                "~/self_test"
            } else {
                "~/gyro_autonull"
            };
            say(&**node, !ok, &format!("{name}: {msg}"));
            node.respond(call, ok, msg);
        }
    }

    fn tick(&mut self) -> Vec<String> {
        self.node.duplicate_names()
    }
}
