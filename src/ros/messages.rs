//! The DDS side of the message types: ros2-client's `Message` marker for each
//! `iface::msgs` struct the node publishes, subscribes or serves (the structs themselves
//! stay transport-neutral).

use crate::iface::msgs::{
    ChangeStateRequest, ChangeStateResponse, Clock, DiagnosticArray, EmptyRequest,
    GetAvailableStatesResponse, GetAvailableTransitionsResponse, GetStateResponse, Imu,
    MagneticField, QuaternionStamped, SerialChunk, Temperature, TfMessage, TransitionEvent,
    TriggerRequest, TriggerResponse,
};

impl ros2_client::Message for TriggerRequest {}
impl ros2_client::Message for TriggerResponse {}
impl ros2_client::Message for TransitionEvent {}
impl ros2_client::Message for ChangeStateRequest {}
impl ros2_client::Message for ChangeStateResponse {}
impl ros2_client::Message for EmptyRequest {}
impl ros2_client::Message for GetStateResponse {}
impl ros2_client::Message for GetAvailableStatesResponse {}
impl ros2_client::Message for GetAvailableTransitionsResponse {}
impl ros2_client::Message for Clock {}
impl ros2_client::Message for DiagnosticArray {}
impl ros2_client::Message for Imu {}
impl ros2_client::Message for MagneticField {}
impl ros2_client::Message for Temperature {}
impl ros2_client::Message for TfMessage {}
impl ros2_client::Message for QuaternionStamped {}
impl ros2_client::Message for SerialChunk {}
