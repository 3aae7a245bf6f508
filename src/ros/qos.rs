//! The DDS profile of each QoS intent (`iface::qos`): what the catalogue's topics are
//! offered with on DDS, overrides applied.
//!
//! One DDS-only choice: a reliable sensor writer uses `WhenFull::Fail`. When the
//! reliable send window is full (a reader that stopped acknowledging, e.g. a suspended
//! process), the write fails at once and is counted instead of stalling the pipeline for
//! ros2-client's default 100 ms per message. The pipeline's timing never depends on a
//! reader. `/diagnostics` and `/tf` keep ros2-client's publisher default (1 Hz and
//! 102.4 Hz, far from filling a window).

use crate::iface::qos::{apply, History, Override, Qos, QosIntent};
use ros2_client::qos::{Durability, History as DdsHistory, Reliability, WhenFull};
use ros2_client::QosProfile;

/// The DDS writer profile of a topic of intent `intent`, with the overrides for its
/// resolved name `topic` applied.
pub fn publisher_qos(intent: QosIntent, topic: &str, overrides: &[Override]) -> QosProfile {
    let q = apply(intent.qos(), topic, overrides);
    let reliability = match (q.reliable, intent) {
        (false, _) => Reliability::BestEffort,
        (true, QosIntent::Sensor | QosIntent::Internal) => Reliability::Reliable {
            when_full: WhenFull::Fail,
        },
        (true, QosIntent::Diagnostics | QosIntent::Tf) => {
            QosProfile::publisher_default().reliability
        }
    };
    profile(QosProfile::publisher_default(), reliability, &q)
}

fn profile(base: QosProfile, reliability: Reliability, q: &Qos) -> QosProfile {
    base.reliability(reliability)
        .durability(if q.transient_local {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(match q.history {
            History::KeepLast(depth) => DdsHistory::KeepLast { depth },
            History::KeepAll => DdsHistory::KeepAll,
        })
}

/// The reader QoS for other drivers' sensor topics (`trifuse filter`): best effort,
/// which matches reliable and best-effort writers alike (rmw_qos_profile_sensor_data).
pub fn sensor_subscription_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(DdsHistory::KeepLast { depth: 5 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::iface::qos::Policy;

    #[test]
    fn the_sensor_default_is_reliable_keep_last_and_never_waits() {
        let q = publisher_qos(QosIntent::Sensor, "/imu/data", &[]);
        assert_eq!(
            q.reliability,
            Reliability::Reliable {
                when_full: WhenFull::Fail
            }
        );
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.history, DdsHistory::KeepLast { depth: 10 });
    }

    #[test]
    fn overrides_reach_the_dds_profile() {
        let ov = [
            Override {
                topic: "/imu/data".into(),
                policy: Policy::Reliability,
                value: "best_effort".into(),
            },
            Override {
                topic: "/imu/data".into(),
                policy: Policy::History,
                value: "keep_all".into(),
            },
        ];
        let q = publisher_qos(QosIntent::Sensor, "/imu/data", &ov);
        assert_eq!(q.reliability, Reliability::BestEffort);
        assert_eq!(q.history, DdsHistory::KeepAll);
        let d = publisher_qos(QosIntent::Diagnostics, "/diagnostics", &[]);
        assert_eq!(d.history, DdsHistory::KeepLast { depth: 10 });
        assert_eq!(
            publisher_qos(QosIntent::Tf, "/tf", &[]).history,
            DdsHistory::KeepLast { depth: 100 }
        );
    }
}
