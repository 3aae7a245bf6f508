//! A live view without ROS: a Foxglove WebSocket server (`--foxglove [ADDR:PORT]`, the
//! `foxglove_port` parameter) as a run-loop sink, speaking `foxglove.sdk.v1` through the
//! Foxglove SDK (its own runtime threads; loopback unless an address is given).
//!
//! Channels:
//! - every published topic of the catalogue (`iface::catalogue`), encoding `cdr` with its
//!   `ros2msg` schema: the same bytes as on DDS;
//! - the catalogue's `/tf` topic always (the board's pose, every
//!   [`TF_DECIMATION`]th sample, `fixed_frame` -> `frame_id`), so the 3D panel draws the
//!   board whether or not `publish_tf` sends it on DDS;
//! - `/trifuse/rpy` (JSON): the fused orientation and the raw one from the absolute
//!   sensors (tilt from the accelerometer, heading from the tilt-compensated field), as
//!   roll, pitch, yaw in degrees, for plotting (`config/foxglove_layout.json`).
//!
//! A message is encoded only for a channel that a client subscribes to, and the server
//! queues per client and drops for a client that does not read: a client that connects
//! and reads nothing costs the pipeline nothing (`RawChannel::has_sinks`).

use crate::app::sink::{Sample, Sink, SinkError};
use crate::core::fusion::absolute::{heading_rad, tilt_rad};
use crate::core::output::PipelineStats;
use crate::iface::catalogue::{topic, MsgRef, TopicId, TopicNames, CATALOGUE, TOPICS};
use crate::iface::cdr::CdrEncode;
use crate::iface::convert::TF_DECIMATION;
use crate::iface::msgs::{
    DiagnosticArray, Header, TfMessage, Transform, TransformStamped, Vector3 as MsgVector3,
};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::net::SocketAddr;
use std::sync::Arc;
use thiserror::Error;

/// The default address: loopback only, Foxglove's port.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

#[derive(Debug, Error)]
pub enum FoxgloveError {
    #[error("--foxglove {0}: expected ADDR:PORT, e.g. 127.0.0.1:8765")]
    Address(String),
    #[error("Foxglove WebSocket server on {addr}: {reason}")]
    Server { addr: SocketAddr, reason: String },
}

/// Parses `ADDR:PORT` (`--foxglove`).
pub fn parse_addr(s: &str) -> Result<SocketAddr, FoxgloveError> {
    s.parse().map_err(|_| FoxgloveError::Address(s.into()))
}

/// What the live view shows, besides the messages.
#[derive(Debug, Clone)]
pub struct ViewConfig {
    /// Every topic's resolved name (the node's).
    pub names: TopicNames,
    /// Parent and child frame of the pose (`fixed_frame`, `frame_id`).
    pub fixed_frame: String,
    pub frame_id: String,
    /// Declination for the raw heading, rad.
    pub declination_rad: f64,
}

const RPY_SCHEMA: &str = r#"{"type":"object","title":"trifuse roll, pitch, yaw (deg)","properties":{"stamp_s":{"type":"number"},"fused":{"type":"object","properties":{"roll_deg":{"type":"number"},"pitch_deg":{"type":"number"},"yaw_deg":{"type":"number"}}},"raw":{"type":"object","properties":{"roll_deg":{"type":"number"},"pitch_deg":{"type":"number"},"yaw_deg":{"type":"number"}}}}}"#;

/// The name of the roll/pitch/yaw view channel (a view of the live sink, not a topic).
pub const RPY_CHANNEL: &str = "/trifuse/rpy";

pub struct FoxgloveSink {
    _context: Arc<Context>,
    server: Option<foxglove::WebSocketServerHandle>,
    /// A channel per catalogue topic shown, by `TopicId`.
    channels: [Option<Arc<RawChannel>>; TOPICS],
    rpy: Arc<RawChannel>,
    view: ViewConfig,
    /// The newest field (published frame), for the raw heading.
    last_mag: Option<MsgVector3>,
    buf: Vec<u8>,
    addr: SocketAddr,
}

impl FoxgloveSink {
    /// Starts the server on `addr` with a channel per published topic (`publish_tf`: the
    /// DDS choice; the pose channel is there regardless).
    pub fn start(addr: SocketAddr, view: ViewConfig) -> Result<Self, FoxgloveError> {
        let ctx = Context::new();
        let err = |e: foxglove::FoxgloveError| FoxgloveError::Server {
            addr,
            reason: e.to_string(),
        };
        let mut channels: [Option<Arc<RawChannel>>; TOPICS] = Default::default();
        for t in CATALOGUE.iter().filter(|t| t.is_published(true)) {
            let (pkg, ty) = t.msg.name;
            let ch = ChannelBuilder::new(view.names.of(t.id))
                .message_encoding("cdr")
                .schema(Schema::new(
                    format!("{pkg}/msg/{ty}"),
                    "ros2msg",
                    t.msg.schema().into_bytes(),
                ))
                .context(&ctx)
                .build_raw()
                .map_err(err)?;
            channels[t.id as usize] = Some(ch);
        }
        let rpy = ChannelBuilder::new(RPY_CHANNEL)
            .message_encoding("json")
            .schema(Schema::new(
                "trifuse.RollPitchYaw",
                "jsonschema",
                RPY_SCHEMA.as_bytes(),
            ))
            .context(&ctx)
            .build_raw()
            .map_err(err)?;
        let server = WebSocketServer::new()
            .name(concat!("trifuse ", env!("CARGO_PKG_VERSION")))
            .bind(addr.ip().to_string(), addr.port())
            .context(&ctx)
            .start_blocking()
            .map_err(err)?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(FoxgloveSink {
            _context: ctx,
            server: Some(server),
            channels,
            rpy,
            view,
            last_mag: None,
            buf: Vec::with_capacity(1024),
            addr,
        })
    }

    /// Where the server listens (the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Sends one message on its topic's channel, if a client subscribed to it.
    pub fn log(&mut self, id: TopicId, msg: MsgRef<'_>) {
        let Some(ch) = &self.channels[id as usize] else {
            return;
        };
        if !ch.has_sinks() {
            return;
        }
        msg.encode_into(&mut self.buf);
        ch.log_with_meta(
            &self.buf,
            PartialMetadata {
                log_time: Some(msg.stamp_ns()),
            },
        );
    }

    /// The pose for the 3D panel: the sample's `/tf` if DDS sends one, else one made from
    /// its orientation at the same rate.
    fn pose(&mut self, s: &Sample<'_>) {
        if s.messages.tf.is_some() || !s.output.seq.is_multiple_of(TF_DECIMATION) {
            return;
        }
        let Some(imu) = &s.messages.imu else { return };
        let tf = TfMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp: imu.header.stamp,
                    frame_id: self.view.fixed_frame.clone(),
                },
                child_frame_id: self.view.frame_id.clone(),
                transform: Transform {
                    translation: MsgVector3::default(),
                    rotation: imu.orientation,
                },
            }],
        };
        self.log(TopicId::Tf, MsgRef::Tf(&tf));
    }

    /// Roll, pitch, yaw of the fused orientation and of the absolute sensors, deg.
    fn rpy(&mut self, s: &Sample<'_>) {
        if let Some(m) = &s.messages.mag {
            self.last_mag = Some(m.magnetic_field);
        }
        if !self.rpy.has_sinks() {
            return;
        }
        let raw = &s.messages.imu_raw;
        let a = &raw.linear_acceleration;
        let (roll, pitch) = tilt_rad(&nalgebra::Vector3::new(a.x, a.y, a.z));
        let yaw = self.last_mag.map(|m| {
            heading_rad(
                &nalgebra::Vector3::new(m.x, m.y, m.z),
                roll,
                pitch,
                self.view.declination_rad,
            )
        });
        let deg = |x: f64| x.to_degrees();
        let num = |x: Option<f64>| x.map_or("null".to_string(), |v| format!("{}", deg(v)));
        let fused = s.messages.imu.as_ref().map(|i| {
            let o = &i.orientation;
            nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z))
                .euler_angles()
        });
        let json = format!(
            r#"{{"stamp_s":{},"fused":{{"roll_deg":{},"pitch_deg":{},"yaw_deg":{}}},"raw":{{"roll_deg":{},"pitch_deg":{},"yaw_deg":{}}}}}"#,
            raw.header.stamp.as_secs_f64(),
            num(fused.map(|f| f.0)),
            num(fused.map(|f| f.1)),
            num(fused.map(|f| f.2)),
            num(Some(roll)),
            num(Some(pitch)),
            num(yaw),
        );
        self.rpy.log_with_meta(
            json.as_bytes(),
            PartialMetadata {
                log_time: Some(raw.header.stamp.as_nanos()),
            },
        );
    }

    fn stop(&mut self) {
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
    }
}

impl Sink for FoxgloveSink {
    fn name(&self) -> &'static str {
        "foxglove"
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        for (t, msg) in s.messages.iter() {
            self.log(t.id, msg);
        }
        self.pose(s);
        self.rpy(s);
        Ok(())
    }

    fn status(&mut self, d: &DiagnosticArray, _: f64, _: bool) -> Result<(), SinkError> {
        self.log(TopicId::Diagnostics, MsgRef::Diagnostics(d));
        Ok(())
    }

    fn finish(&mut self, _: &PipelineStats, _: bool) -> Result<(), SinkError> {
        self.stop();
        Ok(())
    }

    fn fail(&mut self, e: &SinkError) -> (String, &'static str) {
        self.stop();
        (
            format!("the Foxglove view on {} failed: {}", self.addr, e.source),
            "trifuse: foxglove",
        )
    }
}

impl Drop for FoxgloveSink {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The name of the pose channel (the catalogue's `/tf`), for the layout and tests.
pub fn pose_channel() -> &'static str {
    topic(TopicId::Tf).name
}
