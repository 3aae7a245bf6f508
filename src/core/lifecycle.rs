//! The managed-node state machine of ROS 2 (design article "Managed nodes"; rcl_lifecycle's
//! default state machine), without I/O: which transitions each state offers, where they
//! lead, and the ids and labels of lifecycle_msgs/msg/State and Transition.
//!
//! The session performs the work of a transition (open the port, start publishing, ...)
//! and reports whether it succeeded; [`Lifecycle::finish`] then settles the state: on
//! success the goal state, on failure the state the transition started from (rcl's
//! `on_*` returning FAILURE). trifuse has no error-processing work of its own, so a
//! transition's work can fail but not raise an error.

/// lifecycle_msgs/msg/State ids (primary states, then transition states).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Unconfigured = 1,
    Inactive = 2,
    Active = 3,
    Finalized = 4,
    Configuring = 10,
    CleaningUp = 11,
    ShuttingDown = 12,
    Activating = 13,
    Deactivating = 14,
}

impl State {
    pub fn id(self) -> u8 {
        self as u8
    }
    /// rcl_lifecycle's labels.
    pub fn label(self) -> &'static str {
        match self {
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
            State::Configuring => "configuring",
            State::CleaningUp => "cleaningup",
            State::ShuttingDown => "shuttingdown",
            State::Activating => "activating",
            State::Deactivating => "deactivating",
        }
    }
    /// Every state, as `~/get_available_states` lists them.
    pub const ALL: [State; 9] = [
        State::Unconfigured,
        State::Inactive,
        State::Active,
        State::Finalized,
        State::Configuring,
        State::CleaningUp,
        State::ShuttingDown,
        State::Activating,
        State::Deactivating,
    ];
}

/// The work a transition asks of the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Work {
    /// Open and check the port.
    Configure,
    /// Close the port.
    Cleanup,
    /// Start publishing (and recording).
    Activate,
    /// Stop publishing; keep the port.
    Deactivate,
    /// Close everything and end the process.
    Shutdown,
}

/// One transition a primary state offers (lifecycle_msgs/msg/Transition id and label).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    pub id: u8,
    pub label: &'static str,
    pub start: State,
    /// The transition state it passes through.
    pub via: State,
    /// The primary state it ends in on success.
    pub goal: State,
    pub work: Work,
}

// lifecycle_msgs/msg/Transition constants.
pub const TRANSITION_CONFIGURE: u8 = 1;
pub const TRANSITION_CLEANUP: u8 = 2;
pub const TRANSITION_ACTIVATE: u8 = 3;
pub const TRANSITION_DEACTIVATE: u8 = 4;
pub const TRANSITION_UNCONFIGURED_SHUTDOWN: u8 = 5;
pub const TRANSITION_INACTIVE_SHUTDOWN: u8 = 6;
pub const TRANSITION_ACTIVE_SHUTDOWN: u8 = 7;
/// The second half of a transition, in `~/transition_event` (rcl's `transition_success`).
pub const TRANSITION_CALLBACK_SUCCESS: u8 = 97;
pub const TRANSITION_CALLBACK_FAILURE: u8 = 98;

const fn t(
    id: u8,
    label: &'static str,
    start: State,
    via: State,
    goal: State,
    work: Work,
) -> Transition {
    Transition {
        id,
        label,
        start,
        via,
        goal,
        work,
    }
}

/// The default state machine's external transitions.
pub const TRANSITIONS: [Transition; 7] = [
    t(
        TRANSITION_CONFIGURE,
        "configure",
        State::Unconfigured,
        State::Configuring,
        State::Inactive,
        Work::Configure,
    ),
    t(
        TRANSITION_UNCONFIGURED_SHUTDOWN,
        "shutdown",
        State::Unconfigured,
        State::ShuttingDown,
        State::Finalized,
        Work::Shutdown,
    ),
    t(
        TRANSITION_CLEANUP,
        "cleanup",
        State::Inactive,
        State::CleaningUp,
        State::Unconfigured,
        Work::Cleanup,
    ),
    t(
        TRANSITION_ACTIVATE,
        "activate",
        State::Inactive,
        State::Activating,
        State::Active,
        Work::Activate,
    ),
    t(
        TRANSITION_INACTIVE_SHUTDOWN,
        "shutdown",
        State::Inactive,
        State::ShuttingDown,
        State::Finalized,
        Work::Shutdown,
    ),
    t(
        TRANSITION_DEACTIVATE,
        "deactivate",
        State::Active,
        State::Deactivating,
        State::Inactive,
        Work::Deactivate,
    ),
    t(
        TRANSITION_ACTIVE_SHUTDOWN,
        "shutdown",
        State::Active,
        State::ShuttingDown,
        State::Finalized,
        Work::Shutdown,
    ),
];

/// Why a transition's work failed (the device would not open, say): the layer that
/// does the work gives its own error.
pub type WorkError = Box<dyn std::error::Error + Send + Sync>;

/// Why a change_state request was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error(
        "transition {id} '{label}' is not available in state '{state}' (available: {available})"
    )]
    NotAvailable {
        id: u8,
        label: String,
        state: &'static str,
        available: String,
    },
}

/// The node's lifecycle state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lifecycle {
    state: State,
}

impl Default for Lifecycle {
    fn default() -> Self {
        Lifecycle {
            state: State::Unconfigured,
        }
    }
}

impl Lifecycle {
    pub fn state(&self) -> State {
        self.state
    }

    /// The transitions the current state offers.
    pub fn available(&self) -> Vec<Transition> {
        TRANSITIONS
            .iter()
            .filter(|t| t.start == self.state)
            .copied()
            .collect()
    }

    /// Starts the transition a request names, by id or (when the id is 0) by label, as
    /// rclcpp's change_state service reads it. The state is then the transition state.
    pub fn begin(&mut self, id: u8, label: &str) -> Result<Transition, Refused> {
        let found = self.available().into_iter().find(|t| {
            if id != 0 {
                t.id == id
            } else {
                t.label == label
            }
        });
        let Some(t) = found else {
            let available = self
                .available()
                .iter()
                .map(|t| format!("{} '{}'", t.id, t.label))
                .collect::<Vec<_>>()
                .join(", ");
            return Err(Refused::NotAvailable {
                id,
                label: label.into(),
                state: self.state.label(),
                available: if available.is_empty() {
                    "none".into()
                } else {
                    available
                },
            });
        };
        self.state = t.via;
        Ok(t)
    }

    /// Ends `t` after its work: the goal state on success, else back where it began.
    pub fn finish(&mut self, t: &Transition, ok: bool) -> State {
        self.state = if ok { t.goal } else { t.start };
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walks_the_default_state_machine() {
        let mut l = Lifecycle::default();
        assert_eq!(l.state(), State::Unconfigured);
        let c = l.begin(TRANSITION_CONFIGURE, "").unwrap();
        assert_eq!(l.state(), State::Configuring);
        assert_eq!(l.finish(&c, true), State::Inactive);
        let a = l.begin(0, "activate").unwrap();
        assert_eq!(l.finish(&a, true), State::Active);
        let d = l.begin(TRANSITION_DEACTIVATE, "").unwrap();
        assert_eq!(l.finish(&d, true), State::Inactive);
        let c = l.begin(TRANSITION_CLEANUP, "").unwrap();
        assert_eq!(l.finish(&c, true), State::Unconfigured);
        let s = l.begin(0, "shutdown").unwrap();
        assert_eq!(s.id, TRANSITION_UNCONFIGURED_SHUTDOWN);
        assert_eq!(l.finish(&s, true), State::Finalized);
        assert!(l.available().is_empty());
    }

    #[test]
    fn refuses_what_the_state_does_not_offer_and_failure_goes_back() {
        let mut l = Lifecycle::default();
        let e = l.begin(TRANSITION_ACTIVATE, "").unwrap_err();
        assert!(
            e.to_string()
                .contains("not available in state 'unconfigured'"),
            "{e}"
        );
        assert!(e.to_string().contains("1 'configure'"), "{e}");
        assert_eq!(l.state(), State::Unconfigured, "a refusal changes nothing");
        assert!(l.begin(0, "bogus").is_err());
        let c = l.begin(TRANSITION_CONFIGURE, "").unwrap();
        assert_eq!(
            l.finish(&c, false),
            State::Unconfigured,
            "a failed configure"
        );
        // Shutdown from each primary state is its own transition id.
        for (setup, id) in [
            (vec![], TRANSITION_UNCONFIGURED_SHUTDOWN),
            (vec![TRANSITION_CONFIGURE], TRANSITION_INACTIVE_SHUTDOWN),
            (
                vec![TRANSITION_CONFIGURE, TRANSITION_ACTIVATE],
                TRANSITION_ACTIVE_SHUTDOWN,
            ),
        ] {
            let mut l = Lifecycle::default();
            for s in setup {
                let t = l.begin(s, "").unwrap();
                l.finish(&t, true);
            }
            assert_eq!(l.begin(0, "shutdown").unwrap().id, id);
        }
    }

    #[test]
    fn every_state_has_a_distinct_id_and_label() {
        let ids: std::collections::BTreeSet<_> = State::ALL.iter().map(|s| s.id()).collect();
        let labels: std::collections::BTreeSet<_> = State::ALL.iter().map(|s| s.label()).collect();
        assert_eq!(ids.len(), State::ALL.len());
        assert_eq!(labels.len(), State::ALL.len());
    }
}
