//! Publisher QoS of the node's sensor topics, and rclcpp's QoS override parameters
//! (`qos_overrides./<topic>.publisher.<policy>`).
//!
//! Default for `imu/data_raw`, `imu/data`, `imu/mag` and `imu/temperature`: **reliable,
//! volatile, keep last [`SENSOR_DEPTH`]**, writes that never wait. Why:
//! - a reliable writer matches both reliable readers (rclcpp's
//!   `create_subscription(topic, 10, cb)`, imu_complementary_filter) and best-effort ones
//!   (SensorDataQoS, robot_localization); a best-effort writer matches only the latter;
//! - keep-last bounds what a slow reader can hold back: the writer keeps the newest
//!   samples for repair and never the whole backlog;
//! - `WhenFull::Fail`: when the reliable send window is full (a reader that stopped
//!   acknowledging, e.g. a suspended process), the write fails at once and is counted
//!   instead of stalling the pipeline for ros2-client's default 100 ms per message. The
//!   pipeline's timing never depends on a reader.
//!
//! Depth 10 ([`SENSOR_DEPTH`]): rclcpp's default depth, so a reader that asks for the
//! common `10` sees the same history the writer keeps. At 819.2 Hz it holds 12 ms of
//! samples for repairing a lost packet, several loopback or LAN round trips;
//! imu_filter_madgwick's 5 would hold 6 ms, phidgets' 1 nothing but the newest. A longer
//! history would only serve readers that are too slow for a 1 ms sample period anyway.
//!
//! The override parameters use rclcpp's names and values (`reliable|best_effort`,
//! `volatile|transient_local`, `keep_last|keep_all`, depth > 0; `system_default` means
//! the node's default). The topic in the name is the fully resolved one after remapping
//! (`/robot1/imu/data`), as rclcpp resolves it.

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;

/// History depth of the sensor topics' writers (see the module header).
pub const SENSOR_DEPTH: usize = 10;

/// The policies an override parameter may set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    Reliability,
    Durability,
    History,
    Depth,
}

impl Policy {
    const ALL: [(&'static str, Policy); 4] = [
        ("reliability", Policy::Reliability),
        ("durability", Policy::Durability),
        ("history", Policy::History),
        ("depth", Policy::Depth),
    ];
}

/// One `qos_overrides.` parameter, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// Fully resolved topic name, e.g. `/imu/data`.
    pub topic: String,
    pub policy: Policy,
    /// The value: a policy keyword, or the depth as decimal text.
    pub value: String,
}

/// Prefix of every override parameter.
pub const PREFIX: &str = "qos_overrides.";

/// Parses and checks `qos_overrides.<topic>.publisher.<policy>` with its value (a
/// string, or an integer for `depth`). The error says what is wrong.
pub fn parse_override(name: &str, value: &crate::params::Value) -> Result<Override, String> {
    use crate::params::Value;
    let rest = name.strip_prefix(PREFIX).ok_or_else(|| {
        format!("not a QoS override (expected '{PREFIX}<topic>.publisher.<policy>')")
    })?;
    let (head, policy_name) = rest
        .rsplit_once('.')
        .ok_or_else(|| "expected qos_overrides.<topic>.publisher.<policy>".to_string())?;
    let (topic, entity) = head
        .rsplit_once('.')
        .ok_or_else(|| "expected qos_overrides.<topic>.publisher.<policy>".to_string())?;
    if entity != "publisher" {
        return Err(format!(
            "'{entity}': this node only publishes these topics (expected '.publisher.')"
        ));
    }
    if !topic.starts_with('/') {
        return Err(format!(
            "topic '{topic}' must be the fully resolved name (starting with '/')"
        ));
    }
    let policy = Policy::ALL
        .iter()
        .find(|(n, _)| *n == policy_name)
        .map(|(_, p)| *p)
        .ok_or_else(|| {
            format!(
                "policy '{policy_name}' cannot be overridden here (reliability, durability, history or depth)"
            )
        })?;
    let allowed: &[&str] = match policy {
        Policy::Reliability => &["reliable", "best_effort", "system_default"],
        Policy::Durability => &["volatile", "transient_local", "system_default"],
        Policy::History => &["keep_last", "keep_all", "system_default"],
        Policy::Depth => &[],
    };
    let value = match (policy, value) {
        (Policy::Depth, Value::Int(d)) if (1..=100_000).contains(d) => d.to_string(),
        (Policy::Depth, Value::Int(d)) => {
            return Err(format!("depth {d} is outside [1, 100000]"));
        }
        (Policy::Depth, v) => return Err(format!("depth must be an integer, got {v}")),
        (_, Value::Str(s)) if allowed.contains(&s.as_str()) => s.clone(),
        (_, v) => return Err(format!("{v} is not one of {allowed:?}")),
    };
    Ok(Override {
        topic: topic.to_string(),
        policy,
        value,
    })
}

/// The default writer QoS of the sensor topics (module header).
pub fn sensor_publisher_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: SENSOR_DEPTH,
        })
}

/// The reader QoS for other drivers' sensor topics (`trifuse filter`): best effort,
/// which matches reliable and best-effort writers alike (rmw_qos_profile_sensor_data).
pub fn sensor_subscription_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// `base` with the overrides for `topic` applied (others are ignored).
pub fn apply(base: QosProfile, topic: &str, overrides: &[Override]) -> QosProfile {
    let default = base.clone();
    let mut q = base;
    let mut depth = match q.history {
        History::KeepLast { depth } => depth,
        History::KeepAll => SENSOR_DEPTH,
    };
    let mut keep_all = matches!(q.history, History::KeepAll);
    for o in overrides.iter().filter(|o| o.topic == topic) {
        match (o.policy, o.value.as_str()) {
            (Policy::Reliability, "reliable") => {
                q.reliability = Reliability::Reliable {
                    when_full: WhenFull::Fail,
                }
            }
            (Policy::Reliability, "best_effort") => q.reliability = Reliability::BestEffort,
            (Policy::Reliability, _) => q.reliability = default.reliability,
            (Policy::Durability, "transient_local") => q.durability = Durability::TransientLocal,
            (Policy::Durability, "volatile") => q.durability = Durability::Volatile,
            (Policy::Durability, _) => q.durability = default.durability,
            (Policy::History, "keep_all") => keep_all = true,
            (Policy::History, "keep_last") => keep_all = false,
            (Policy::History, _) => keep_all = matches!(default.history, History::KeepAll),
            (Policy::Depth, d) => depth = d.parse().unwrap_or(depth),
        }
    }
    q.history = if keep_all {
        History::KeepAll
    } else {
        History::KeepLast { depth }
    };
    q
}

/// rosbag2's `offered_qos_profiles` YAML for `q` (what a recorded topic was offered with).
pub fn bag_yaml(q: &QosProfile) -> String {
    crate::bag::writer::qos_yaml(
        matches!(q.reliability, Reliability::Reliable { .. }),
        q.durability == Durability::TransientLocal,
        match q.history {
            History::KeepLast { depth } => Some(depth),
            History::KeepAll => None,
        },
    )
}

/// `/diagnostics`' writer QoS: reliable, keep last 10, as diagnostic_updater publishes it.
pub fn diagnostics_qos() -> QosProfile {
    QosProfile::publisher_default().history(History::KeepLast { depth: 10 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Value;

    fn o(name: &str, v: Value) -> Result<Override, String> {
        parse_override(name, &v)
    }

    #[test]
    fn the_default_is_reliable_keep_last_and_never_waits() {
        let q = sensor_publisher_qos();
        assert_eq!(
            q.reliability,
            Reliability::Reliable {
                when_full: WhenFull::Fail
            }
        );
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.history, History::KeepLast { depth: 10 });
    }

    #[test]
    fn overrides_apply_to_their_topic_only() {
        let ov = vec![
            o(
                "qos_overrides./imu/data.publisher.reliability",
                Value::Str("best_effort".into()),
            )
            .unwrap(),
            o("qos_overrides./imu/data.publisher.depth", Value::Int(1)).unwrap(),
            o(
                "qos_overrides./imu/mag.publisher.durability",
                Value::Str("transient_local".into()),
            )
            .unwrap(),
            o(
                "qos_overrides./imu/mag.publisher.history",
                Value::Str("keep_all".into()),
            )
            .unwrap(),
        ];
        let d = apply(sensor_publisher_qos(), "/imu/data", &ov);
        assert_eq!(d.reliability, Reliability::BestEffort);
        assert_eq!(d.history, History::KeepLast { depth: 1 });
        assert_eq!(d.durability, Durability::Volatile);
        let m = apply(sensor_publisher_qos(), "/imu/mag", &ov);
        assert_eq!(m.durability, Durability::TransientLocal);
        assert_eq!(m.history, History::KeepAll);
        assert_eq!(
            apply(sensor_publisher_qos(), "/imu/data_raw", &ov),
            sensor_publisher_qos()
        );
    }

    #[test]
    fn bad_overrides_say_why() {
        for (name, v, why) in [
            (
                "qos_overrides./imu/data.publisher.reliability",
                Value::Str("sometimes".into()),
                "not one of",
            ),
            (
                "qos_overrides./imu/data.publisher.depth",
                Value::Int(0),
                "outside",
            ),
            (
                "qos_overrides./imu/data.publisher.depth",
                Value::Str("5".into()),
                "integer",
            ),
            (
                "qos_overrides./imu/data.subscription.depth",
                Value::Int(5),
                "only publishes",
            ),
            (
                "qos_overrides.imu/data.publisher.depth",
                Value::Int(5),
                "fully resolved",
            ),
            (
                "qos_overrides./imu/data.publisher.deadline",
                Value::Int(5),
                "cannot be overridden",
            ),
            ("qos_overrides.depth", Value::Int(5), "expected"),
        ] {
            let e = o(name, v).unwrap_err();
            assert!(e.contains(why), "{name}: {e}");
        }
    }
}
