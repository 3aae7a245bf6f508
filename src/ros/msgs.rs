//! ROS 2 message types as serde structs (fields in .msg order, see `msg_mapping/msg/`),
//! their `ros2msg` schema text, and CDR encoding identical to what DDS sends.

use serde::{Deserialize, Serialize};

macro_rules! msg_text {
    ($pkg:literal, $name:literal) => {
        include_str!(concat!("../../msg_mapping/msg/", $pkg, "/", $name, ".msg"))
    };
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From seconds; negative or huge values saturate (stamps are host times, so positive).
    pub fn from_secs_f64(t: f64) -> Self {
        let t = if t.is_finite() {
            t.clamp(0.0, f64::from(i32::MAX))
        } else {
            0.0
        };
        let mut sec = t.floor();
        let mut ns = ((t - sec) * 1e9).round();
        if ns >= 1e9 {
            sec += 1.0;
            ns -= 1e9;
        }
        Time {
            sec: sec as i32,
            nanosec: ns as u32,
        }
    }
    /// Seconds as f64; replay uses the same expression, so a stored stamp maps back to
    /// the very value the live pipeline saw.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
    pub fn as_nanos(&self) -> u64 {
        (self.sec.max(0) as u64) * 1_000_000_000 + u64::from(self.nanosec)
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<nalgebra::Vector3<f64>> for Vector3 {
    fn from(v: nalgebra::Vector3<f64>) -> Self {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}
impl From<nalgebra::UnitQuaternion<f64>> for Quaternion {
    fn from(q: nalgebra::UnitQuaternion<f64>) -> Self {
        Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MagneticField {
    pub header: Header,
    pub magnetic_field: Vector3,
    pub magnetic_field_covariance: [f64; 9],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Temperature {
    pub header: Header,
    /// degC.
    pub temperature: f64,
    /// degC^2; 0 = unknown.
    pub variance: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

/// tf2_msgs/TFMessage (the `/tf` topic).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct QuaternionStamped {
    pub header: Header,
    pub quaternion: Quaternion,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SerialChunk {
    pub header: Header,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct DiagnosticStatus {
    /// 0 OK, 1 WARN, 2 ERROR, 3 STALE.
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

/// std_srvs/Trigger request (empty; DDS types carry one placeholder byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}

/// std_srvs/Trigger response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}

impl ros2_client::Message for TriggerRequest {}
impl ros2_client::Message for TriggerResponse {}

/// lifecycle_msgs/State.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct LifecycleState {
    pub id: u8,
    pub label: String,
}

/// lifecycle_msgs/Transition.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct LifecycleTransition {
    pub id: u8,
    pub label: String,
}

/// lifecycle_msgs/TransitionDescription.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TransitionDescription {
    pub transition: LifecycleTransition,
    pub start_state: LifecycleState,
    pub goal_state: LifecycleState,
}

/// lifecycle_msgs/TransitionEvent (`~/transition_event`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TransitionEvent {
    /// Host time, ns.
    pub timestamp: u64,
    pub transition: LifecycleTransition,
    pub start_state: LifecycleState,
    pub goal_state: LifecycleState,
}

/// lifecycle_msgs/ChangeState request and response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct ChangeStateRequest {
    pub transition: LifecycleTransition,
}
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct ChangeStateResponse {
    pub success: bool,
}

/// The empty request of GetState, GetAvailableStates and GetAvailableTransitions
/// (rosidl gives an empty structure one uint8 member).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct EmptyRequest {
    pub structure_needs_at_least_one_member: u8,
}
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct GetStateResponse {
    pub current_state: LifecycleState,
}
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct GetAvailableStatesResponse {
    pub available_states: Vec<LifecycleState>,
}
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct GetAvailableTransitionsResponse {
    pub available_transitions: Vec<TransitionDescription>,
}

impl ros2_client::Message for TransitionEvent {}
impl ros2_client::Message for ChangeStateRequest {}
impl ros2_client::Message for ChangeStateResponse {}
impl ros2_client::Message for EmptyRequest {}
impl ros2_client::Message for GetStateResponse {}
impl ros2_client::Message for GetAvailableStatesResponse {}
impl ros2_client::Message for GetAvailableTransitionsResponse {}

/// rosgraph_msgs/Clock: the time source under `use_sim_time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Clock {
    pub clock: Time,
}

impl ros2_client::Message for Clock {}
impl ros2_client::Message for DiagnosticArray {}
impl ros2_client::Message for Imu {}
impl ros2_client::Message for MagneticField {}
impl ros2_client::Message for Temperature {}
impl ros2_client::Message for TfMessage {}
impl ros2_client::Message for QuaternionStamped {}
impl ros2_client::Message for SerialChunk {}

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

/// CDR (little endian) with the 4-byte encapsulation header, byte-equal to what RustDDS
/// puts on the wire (`super::cdr`).
pub fn to_cdr<T: super::cdr::CdrEncode>(msg: &T) -> Vec<u8> {
    msg.to_cdr_vec()
}

/// Inverse of [`to_cdr`] (replay, tests).
pub fn from_cdr<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, cdr_encoding::Error> {
    if bytes.len() < 4 || bytes[..2] != [0x00, 0x01] {
        return Err(cdr_encoding::Error::Message(
            "not little-endian CDR (encapsulation header)".into(),
        ));
    }
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&bytes[4..]).map(|(v, _)| v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imu_cdr_layout() {
        let m = Imu {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "imu_link".into(),
            },
            ..Imu::default()
        };
        let b = to_cdr(&m);
        // Alignment counts from the body, after the 4-byte encapsulation: stamp 8, string
        // length 4, "imu_link\0" 9 = 21, padded to 24; then 4 + 9 + 3 + 9 + 3 + 9 = 37 doubles.
        assert_eq!(b.len(), 4 + 24 + 37 * 8);
        assert_eq!(&b[4..12], &[1, 0, 0, 0, 2, 0, 0, 0]);
        assert_eq!(from_cdr::<Imu>(&b).unwrap(), m);
    }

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

    #[test]
    fn time_rounding() {
        assert_eq!(
            Time::from_secs_f64(1.9999999999),
            Time { sec: 2, nanosec: 0 }
        );
        assert_eq!(Time::from_secs_f64(-3.0), Time { sec: 0, nanosec: 0 });
    }
}
