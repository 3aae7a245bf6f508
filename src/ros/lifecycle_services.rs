//! The managed-node interface of lifecycle_msgs, served when the `lifecycle` parameter is
//! true: `~/change_state`, `~/get_state`, `~/get_available_states`,
//! `~/get_available_transitions`, `~/get_transition_graph`, and `~/transition_event`
//! (reliable, keep last 10, as rclcpp's lifecycle node). The state machine is
//! `crate::core::lifecycle`; the session does each transition's work.

use super::node::{create, server, RosConfig, RosError};
use crate::core::lifecycle::{
    Lifecycle, Refused, State, Transition, Work, WorkError, TRANSITIONS,
    TRANSITION_CALLBACK_FAILURE, TRANSITION_CALLBACK_SUCCESS,
};
use crate::iface::msgs::{
    ChangeStateRequest, ChangeStateResponse, EmptyRequest, GetAvailableStatesResponse,
    GetAvailableTransitionsResponse, GetStateResponse, LifecycleState, LifecycleTransition,
    TransitionDescription, TransitionEvent,
};
use crate::iface::schema::RosType;
use ros2_client::{qos::History, MessageTypeName, Name, Node, Publisher, QosProfile, Server};

pub struct LifecycleServers {
    change_state: Server<ChangeStateRequest, ChangeStateResponse>,
    get_state: Server<EmptyRequest, GetStateResponse>,
    get_available_states: Server<EmptyRequest, GetAvailableStatesResponse>,
    get_available_transitions: Server<EmptyRequest, GetAvailableTransitionsResponse>,
    get_transition_graph: Server<EmptyRequest, GetAvailableTransitionsResponse>,
    transition_event: Publisher<TransitionEvent>,
}

fn state_msg(s: State) -> LifecycleState {
    LifecycleState {
        id: s.id(),
        label: s.label().into(),
    }
}

fn description(t: &Transition) -> TransitionDescription {
    // rcl reports a transition as going from its primary state to its transition state.
    TransitionDescription {
        transition: LifecycleTransition {
            id: t.id,
            label: t.label.into(),
        },
        start_state: state_msg(t.start),
        goal_state: state_msg(t.via),
    }
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// What one change_state request did.
#[derive(Debug)]
pub enum Changed {
    /// A request the state machine refused (the transition is not available now).
    Refused { state: State, reason: Refused },
    /// A transition that ran: what its work did, or why it failed.
    Ran {
        label: &'static str,
        from: State,
        to: State,
        outcome: Result<String, WorkError>,
    },
}

impl Changed {
    /// Whether the request succeeded (the response's `success`).
    pub fn ok(&self) -> bool {
        matches!(self, Changed::Ran { outcome: Ok(_), .. })
    }
}

impl LifecycleServers {
    pub fn new(node: &mut Node, cfg: &RosConfig, node_path: &str) -> Result<Self, RosError> {
        // rmw_qos_profile_services_default: reliable, volatile, keep last 10.
        let q = &QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
        let lc = |t| ("lifecycle_msgs", t);
        let event_name = format!("{node_path}/transition_event");
        let topic = create(
            &event_name,
            node.create_topic(
                &Name::new(node_path, "transition_event").map_err(|e| RosError::Name {
                    name: event_name.clone(),
                    reason: format!("{e:?}"),
                })?,
                MessageTypeName::new(TransitionEvent::NAME.0, TransitionEvent::NAME.1),
                q,
            ),
        )?;
        Ok(LifecycleServers {
            change_state: server(node, cfg, node_path, "change_state", lc("ChangeState"), q)?,
            get_state: server(node, cfg, node_path, "get_state", lc("GetState"), q)?,
            get_available_states: server(
                node,
                cfg,
                node_path,
                "get_available_states",
                lc("GetAvailableStates"),
                q,
            )?,
            get_available_transitions: server(
                node,
                cfg,
                node_path,
                "get_available_transitions",
                lc("GetAvailableTransitions"),
                q,
            )?,
            get_transition_graph: server(
                node,
                cfg,
                node_path,
                "get_transition_graph",
                lc("GetAvailableTransitions"),
                q,
            )?,
            transition_event: create(
                "transition_event publisher",
                node.create_publisher(&topic, None),
            )?,
        })
    }

    fn event(&self, transition: (u8, &str), start: State, goal: State) {
        // A failed send only loses an event no one may be listening to.
        let _ = self.transition_event.publish(TransitionEvent {
            timestamp: now_ns(),
            transition: LifecycleTransition {
                id: transition.0,
                label: transition.1.into(),
            },
            start_state: state_msg(start),
            goal_state: state_msg(goal),
        });
    }

    /// Answers the queries, and performs the requested transitions through `work`
    /// (Ok: done, with a note; Err: the reason it failed). Returns what changed.
    pub fn serve(
        &self,
        lc: &mut Lifecycle,
        mut work: impl FnMut(Work) -> Result<String, WorkError>,
    ) -> Vec<Changed> {
        // A failed send means the client left; nothing to do about it.
        while let Ok(Some((id, _))) = self.get_state.receive_request() {
            let current_state = state_msg(lc.state());
            let _ = self
                .get_state
                .send_response(id, GetStateResponse { current_state });
        }
        while let Ok(Some((id, _))) = self.get_available_states.receive_request() {
            let available_states = State::ALL.iter().map(|s| state_msg(*s)).collect();
            let _ = self
                .get_available_states
                .send_response(id, GetAvailableStatesResponse { available_states });
        }
        while let Ok(Some((id, _))) = self.get_available_transitions.receive_request() {
            let available_transitions = lc.available().iter().map(description).collect();
            let _ = self.get_available_transitions.send_response(
                id,
                GetAvailableTransitionsResponse {
                    available_transitions,
                },
            );
        }
        while let Ok(Some((id, _))) = self.get_transition_graph.receive_request() {
            let available_transitions = TRANSITIONS.iter().map(description).collect();
            let _ = self.get_transition_graph.send_response(
                id,
                GetAvailableTransitionsResponse {
                    available_transitions,
                },
            );
        }
        let mut changed = Vec::new();
        while let Ok(Some((id, req))) = self.change_state.receive_request() {
            let from = lc.state();
            let c = match lc.begin(req.transition.id, &req.transition.label) {
                Err(reason) => Changed::Refused {
                    state: from,
                    reason,
                },
                Ok(t) => {
                    self.event((t.id, t.label), t.start, t.via);
                    let r = work(t.work);
                    let to = lc.finish(&t, r.is_ok());
                    let (code, label) = if r.is_ok() {
                        (TRANSITION_CALLBACK_SUCCESS, "transition_success")
                    } else {
                        (TRANSITION_CALLBACK_FAILURE, "transition_failure")
                    };
                    self.event((code, label), t.via, to);
                    Changed::Ran {
                        label: t.label,
                        from,
                        to,
                        outcome: r,
                    }
                }
            };
            let _ = self
                .change_state
                .send_response(id, ChangeStateResponse { success: c.ok() });
            changed.push(c);
        }
        changed
    }
}
