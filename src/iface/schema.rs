//! The `ros2msg` schema text of each message type (the .msg files in `msg_mapping/msg/`
//! followed by their dependencies, rosbag2's layout), its names, and its REP-2011 hash.

use super::msgs::{
    Clock, DiagnosticArray, Imu, MagneticField, QuaternionStamped, SerialChunk, Temperature,
    TfMessage, TransitionEvent,
};

macro_rules! msg_text {
    ($pkg:literal, $name:literal) => {
        include_str!(concat!("../../msg_mapping/msg/", $pkg, "/", $name, ".msg"))
    };
}

/// A message type's names and schema.
pub trait RosType {
    /// `pkg`, `Type`.
    const NAME: (&'static str, &'static str);
    /// The .msg text of the type followed by its dependencies (rosbag2 `ros2msg` layout).
    fn schema() -> String;
    /// `pkg/msg/Type`.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::NAME.0, Self::NAME.1)
    }
    /// The REP-2011 hash of the type (`RIHS01_…`), from [`Self::schema`].
    fn type_hash() -> Result<String, super::type_hash::TypeHashError> {
        super::type_hash::rihs01(&Self::type_name(), &Self::schema())
    }
    /// `name == Self::type_name()` without building the string (per-message filters).
    fn is(name: &str) -> bool {
        name.strip_prefix(Self::NAME.0)
            .and_then(|r| r.strip_prefix("/msg/"))
            == Some(Self::NAME.1)
    }
}

const TIME: (&str, &str) = (
    "builtin_interfaces/Time",
    msg_text!("builtin_interfaces", "Time"),
);
const HEADER: (&str, &str) = ("std_msgs/Header", msg_text!("std_msgs", "Header"));
const QUAT: (&str, &str) = (
    "geometry_msgs/Quaternion",
    msg_text!("geometry_msgs", "Quaternion"),
);
const VEC3: (&str, &str) = (
    "geometry_msgs/Vector3",
    msg_text!("geometry_msgs", "Vector3"),
);

fn schema(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, text) in deps {
        s.push_str(&"=".repeat(80));
        s.push_str(&format!("\nMSG: {name}\n{text}"));
    }
    s
}

impl RosType for Imu {
    const NAME: (&'static str, &'static str) = ("sensor_msgs", "Imu");
    fn schema() -> String {
        schema(msg_text!("sensor_msgs", "Imu"), &[HEADER, TIME, QUAT, VEC3])
    }
}
impl RosType for MagneticField {
    const NAME: (&'static str, &'static str) = ("sensor_msgs", "MagneticField");
    fn schema() -> String {
        schema(
            msg_text!("sensor_msgs", "MagneticField"),
            &[HEADER, TIME, VEC3],
        )
    }
}
impl RosType for Temperature {
    const NAME: (&'static str, &'static str) = ("sensor_msgs", "Temperature");
    fn schema() -> String {
        schema(msg_text!("sensor_msgs", "Temperature"), &[HEADER, TIME])
    }
}
impl RosType for TfMessage {
    const NAME: (&'static str, &'static str) = ("tf2_msgs", "TFMessage");
    fn schema() -> String {
        schema(
            msg_text!("tf2_msgs", "TFMessage"),
            &[
                (
                    "geometry_msgs/TransformStamped",
                    msg_text!("geometry_msgs", "TransformStamped"),
                ),
                HEADER,
                TIME,
                (
                    "geometry_msgs/Transform",
                    msg_text!("geometry_msgs", "Transform"),
                ),
                VEC3,
                QUAT,
            ],
        )
    }
}
impl RosType for QuaternionStamped {
    const NAME: (&'static str, &'static str) = ("geometry_msgs", "QuaternionStamped");
    fn schema() -> String {
        schema(
            msg_text!("geometry_msgs", "QuaternionStamped"),
            &[HEADER, TIME, QUAT],
        )
    }
}
impl RosType for SerialChunk {
    const NAME: (&'static str, &'static str) = ("trifuse_msgs", "SerialChunk");
    fn schema() -> String {
        schema(msg_text!("trifuse_msgs", "SerialChunk"), &[HEADER, TIME])
    }
}

impl RosType for DiagnosticArray {
    const NAME: (&'static str, &'static str) = ("diagnostic_msgs", "DiagnosticArray");
    fn schema() -> String {
        schema(
            msg_text!("diagnostic_msgs", "DiagnosticArray"),
            &[
                HEADER,
                TIME,
                (
                    "diagnostic_msgs/DiagnosticStatus",
                    msg_text!("diagnostic_msgs", "DiagnosticStatus"),
                ),
                (
                    "diagnostic_msgs/KeyValue",
                    msg_text!("diagnostic_msgs", "KeyValue"),
                ),
            ],
        )
    }
}

impl RosType for Clock {
    const NAME: (&'static str, &'static str) = ("rosgraph_msgs", "Clock");
    fn schema() -> String {
        schema(msg_text!("rosgraph_msgs", "Clock"), &[TIME])
    }
}
impl RosType for TransitionEvent {
    const NAME: (&'static str, &'static str) = ("lifecycle_msgs", "TransitionEvent");
    fn schema() -> String {
        schema(
            msg_text!("lifecycle_msgs", "TransitionEvent"),
            &[
                (
                    "lifecycle_msgs/Transition",
                    msg_text!("lifecycle_msgs", "Transition"),
                ),
                ("lifecycle_msgs/State", msg_text!("lifecycle_msgs", "State")),
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_lists_dependencies() {
        let s = Imu::schema();
        assert!(s.starts_with("# Inertial"));
        assert!(s.contains(&format!("{}\nMSG: std_msgs/Header\n", "=".repeat(80))));
        assert_eq!(Imu::type_name(), "sensor_msgs/msg/Imu");
        assert!(Imu::is("sensor_msgs/msg/Imu"));
        assert!(!Imu::is("sensor_msgs/msg/MagneticField"));
        assert!(!Imu::is("sensor_msgs/Imu"));
        assert!(!Imu::is("sensor_msgs/msg/Imu2"));
    }
}
