//! QoS, transport-neutral: what each topic's delivery is meant to be (its intent, in the
//! catalogue), the policies as values, and rclcpp's override parameters
//! (`qos_overrides./<topic>.publisher.<policy>`) applied to them. Each transport maps a
//! [`Qos`] to its own profile (`ros::qos` for DDS); the bag describes it in rosbag2's
//! `offered_qos_profiles` (`bag::writer::qos_yaml`).
//!
//! The sensor topics' default, **reliable, volatile, keep last [`SENSOR_DEPTH`]**, and
//! why: a reliable writer matches both reliable readers (rclcpp's default subscription,
//! imu_complementary_filter) and best-effort ones (SensorDataQoS, robot_localization); a
//! best-effort writer matches only the latter. Keep-last bounds what a slow reader can
//! hold back. Depth 10 is rclcpp's default depth: at 819.2 Hz it holds 12 ms of samples
//! for repairing a lost packet, several loopback or LAN round trips. (DDS adds that a
//! full send window fails the write instead of waiting: `ros::qos`.)
//!
//! The override values use rclcpp's names (`reliable|best_effort`,
//! `volatile|transient_local`, `keep_last|keep_all`, depth > 0; `system_default` means
//! the topic's default). The topic in the name is the fully resolved one after
//! remapping (`/robot1/imu/data`), as rclcpp resolves it. The parameter's text is parsed
//! in `params` (it owns the value types); this module holds what a parsed one means.

/// History depth of the sensor topics' writers (see the module header).
pub const SENSOR_DEPTH: usize = 10;

/// How many samples a writer keeps for late or repairing readers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    KeepLast(usize),
    KeepAll,
}

/// The policies that matter to a reader's match and to rosbag2's record of the topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliable: bool,
    pub transient_local: bool,
    pub history: History,
}

/// What a topic's delivery is for; its default [`Qos`] follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosIntent {
    /// `imu/*`: the module header's default; the override parameters may change it.
    Sensor,
    /// `/diagnostics`: reliable, keep last 10, as diagnostic_updater publishes it.
    Diagnostics,
    /// `/tf`: reliable, keep last 100, as tf2_ros's TransformBroadcaster.
    Tf,
    /// Recorded only (the serial bytes, the ground truth): described in the bag as the
    /// sensor default, since nobody subscribes.
    Internal,
}

impl QosIntent {
    /// The default policies of the intent.
    pub const fn qos(self) -> Qos {
        let depth = match self {
            QosIntent::Sensor | QosIntent::Internal | QosIntent::Diagnostics => SENSOR_DEPTH,
            QosIntent::Tf => 100,
        };
        Qos {
            reliable: true,
            transient_local: false,
            history: History::KeepLast(depth),
        }
    }

    /// Whether `qos_overrides.` parameters may change it (the sensor topics only, as
    /// rclcpp nodes declare them per publisher).
    pub const fn overridable(self) -> bool {
        matches!(self, QosIntent::Sensor)
    }
}

/// The policies an override parameter may set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    Reliability,
    Durability,
    History,
    Depth,
}

impl Policy {
    /// The policy names of the parameters, and the keyword values each accepts (depth:
    /// an integer instead).
    pub const ALL: [(&'static str, Policy, &'static [&'static str]); 4] = [
        (
            "reliability",
            Policy::Reliability,
            &["reliable", "best_effort", "system_default"],
        ),
        (
            "durability",
            Policy::Durability,
            &["volatile", "transient_local", "system_default"],
        ),
        (
            "history",
            Policy::History,
            &["keep_last", "keep_all", "system_default"],
        ),
        ("depth", Policy::Depth, &[]),
    ];
}

/// Prefix of every override parameter.
pub const PREFIX: &str = "qos_overrides.";

/// One `qos_overrides.` parameter, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// Fully resolved topic name, e.g. `/imu/data`.
    pub topic: String,
    pub policy: Policy,
    /// The value: a policy keyword, or the depth as decimal text.
    pub value: String,
}

/// `base` with the overrides for `topic` applied (others are ignored).
pub fn apply(base: Qos, topic: &str, overrides: &[Override]) -> Qos {
    let mut q = base;
    let mut depth = match base.history {
        History::KeepLast(d) => d,
        History::KeepAll => SENSOR_DEPTH,
    };
    let mut keep_all = base.history == History::KeepAll;
    for o in overrides.iter().filter(|o| o.topic == topic) {
        match (o.policy, o.value.as_str()) {
            (Policy::Reliability, "reliable") => q.reliable = true,
            (Policy::Reliability, "best_effort") => q.reliable = false,
            (Policy::Reliability, _) => q.reliable = base.reliable,
            (Policy::Durability, "transient_local") => q.transient_local = true,
            (Policy::Durability, "volatile") => q.transient_local = false,
            (Policy::Durability, _) => q.transient_local = base.transient_local,
            (Policy::History, "keep_all") => keep_all = true,
            (Policy::History, "keep_last") => keep_all = false,
            (Policy::History, _) => keep_all = base.history == History::KeepAll,
            (Policy::Depth, d) => depth = d.parse().unwrap_or(depth),
        }
    }
    q.history = if keep_all {
        History::KeepAll
    } else {
        History::KeepLast(depth)
    };
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o(topic: &str, policy: Policy, value: &str) -> Override {
        Override {
            topic: topic.into(),
            policy,
            value: value.into(),
        }
    }

    #[test]
    fn the_sensor_default_is_reliable_volatile_keep_last_10() {
        assert_eq!(
            QosIntent::Sensor.qos(),
            Qos {
                reliable: true,
                transient_local: false,
                history: History::KeepLast(10)
            }
        );
    }

    #[test]
    fn overrides_apply_to_their_topic_only() {
        let ov = vec![
            o("/imu/data", Policy::Reliability, "best_effort"),
            o("/imu/data", Policy::Depth, "1"),
            o("/imu/mag", Policy::Durability, "transient_local"),
            o("/imu/mag", Policy::History, "keep_all"),
        ];
        let base = QosIntent::Sensor.qos();
        let d = apply(base, "/imu/data", &ov);
        assert!(!d.reliable);
        assert_eq!(d.history, History::KeepLast(1));
        assert!(!d.transient_local);
        let m = apply(base, "/imu/mag", &ov);
        assert!(m.transient_local);
        assert_eq!(m.history, History::KeepAll);
        assert_eq!(apply(base, "/imu/data_raw", &ov), base);
        // system_default goes back to the topic's default.
        let back = [
            o("/imu/data", Policy::Reliability, "best_effort"),
            o("/imu/data", Policy::Reliability, "system_default"),
        ];
        assert_eq!(apply(base, "/imu/data", &back), base);
    }
}
