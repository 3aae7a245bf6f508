//! `trifuse filter`: the fusion as a ROS 2 filter node for another driver's data, a
//! drop-in for imu_filter_madgwick. Subscribes the catalogue's raw-IMU and field topics
//! (sensor-data QoS, names relative to the namespace, remappable) and publishes its
//! orientation topic, as the node names them; the work is `iface::filter_stage` (pure).
//! Runs until SIGINT/SIGTERM, on DDS or on Zenoh (`zenoh::node::ZenohFilterIo`, the
//! same topics on rmw_zenoh's keys).

use crate::edge::signals;
use crate::iface::catalogue::{topic, TopicId};
use crate::iface::filter_stage::FilterStage;
use crate::iface::msgs::{Imu, MagneticField};
use crate::params::Params;
use crate::ros::node::{dds_topic, open_node, RosConfig, RosError};
use std::time::Duration;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum FilterModeError {
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error("creating {what}: {reason}")]
    Create { what: String, reason: String },
    #[error("{0}")]
    View(String),
    #[error("this trifuse was built without Zenoh: build it with `cargo build --release --features zenoh`, or choose --transport dds")]
    ZenohNotBuilt,
    #[cfg(feature = "zenoh")]
    #[error(transparent)]
    Zenoh(#[from] crate::zenoh::node::ZenohError),
}

/// What the filter reads and writes, whatever carries it.
trait FilterIo {
    fn take_mag(&mut self) -> Option<MagneticField>;
    fn take_raw(&mut self) -> Option<Imu>;
    /// False when the write failed.
    fn publish(&mut self, m: &Imu) -> bool;
}

/// The DDS side: ros2-client subscriptions and publisher.
struct DdsIo {
    raw: ros2_client::Subscription<Imu>,
    mag: ros2_client::Subscription<MagneticField>,
    out: ros2_client::Publisher<Imu>,
    _node: ros2_client::Node,
    _context: ros2_client::Context,
}

impl FilterIo for DdsIo {
    fn take_mag(&mut self) -> Option<MagneticField> {
        self.mag.take().ok().flatten().map(|(m, _)| m)
    }
    fn take_raw(&mut self) -> Option<Imu> {
        self.raw.take().ok().flatten().map(|(m, _)| m)
    }
    fn publish(&mut self, m: &Imu) -> bool {
        self.out.publish(m.clone()).is_ok()
    }
}

#[cfg(feature = "zenoh")]
impl FilterIo for crate::zenoh::node::ZenohFilterIo {
    fn take_mag(&mut self) -> Option<MagneticField> {
        crate::zenoh::node::ZenohFilterIo::take_mag(self)
    }
    fn take_raw(&mut self) -> Option<Imu> {
        crate::zenoh::node::ZenohFilterIo::take_raw(self)
    }
    fn publish(&mut self, m: &Imu) -> bool {
        crate::zenoh::node::ZenohFilterIo::publish(self, m)
    }
}

/// The filter's I/O on `transport`.
fn open_io(
    ros: &RosConfig,
    transport: crate::app::middleware::Transport,
) -> Result<Box<dyn FilterIo>, FilterModeError> {
    match transport {
        crate::app::middleware::Transport::Dds => Ok(Box::new(dds_io(ros)?)),
        #[cfg(feature = "zenoh")]
        crate::app::middleware::Transport::Zenoh => {
            use crate::edge::logging::{console, Level};
            Ok(Box::new(crate::zenoh::node::ZenohFilterIo::new(
                ros,
                &mut |warn, line| console(if warn { Level::Warn } else { Level::Info }, &line),
            )?))
        }
        #[cfg(not(feature = "zenoh"))]
        crate::app::middleware::Transport::Zenoh => Err(FilterModeError::ZenohNotBuilt),
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FilterSummary {
    pub imu_in: u64,
    pub mag_in: u64,
    pub published: u64,
    pub restarts: u64,
    pub dropped: u64,
}

fn create<T>(what: &str, r: Result<T, impl std::fmt::Debug>) -> Result<T, FilterModeError> {
    r.map_err(|e| FilterModeError::Create {
        what: what.into(),
        reason: format!("{e:?}"),
    })
}

/// Runs the filter node; `view`: the Foxglove live view's address (its `imu/data`).
pub fn run(
    params: &Params,
    ros: &RosConfig,
    view: Option<std::net::SocketAddr>,
    transport: crate::app::middleware::Transport,
) -> Result<FilterSummary, FilterModeError> {
    let mut view = view
        .map(|addr| {
            crate::app::setup::foxglove(
                addr,
                params,
                crate::iface::catalogue::TopicNames::resolve(&ros.namespace, &ros.remaps),
            )
        })
        .transpose()
        .map_err(|e| FilterModeError::View(e.to_string()))?;
    let mut io = open_io(ros, transport)?;
    let mut stage = FilterStage::new(
        params.filter_config().build(),
        params.settings().output.orientation_stddev,
    );
    let mut s = FilterSummary::default();
    while !signals::stop_requested() {
        let mut idle = true;
        while let Some(m) = io.take_mag() {
            s.mag_in += 1;
            stage.mag(&m);
            idle = false;
        }
        while let Some(m) = io.take_raw() {
            s.imu_in += 1;
            idle = false;
            if let Some(o) = stage.imu(&m) {
                if let Some(v) = view.as_mut() {
                    v.log(TopicId::Imu, crate::iface::catalogue::MsgRef::Imu(&o));
                }
                // Best effort: a failed write is counted as not published.
                if io.publish(&o) {
                    s.published += 1;
                }
            }
        }
        if idle {
            // Polling: 0.2 ms is far below the 5 ms of a 200 Hz IMU.
            std::thread::sleep(Duration::from_micros(200));
        }
    }
    s.restarts = stage.restarts();
    s.dropped = stage.dropped();
    Ok(s)
}

/// The DDS side: the node's raw-IMU and field topics in (sensor-data QoS), its
/// orientation topic out.
fn dds_io(ros: &RosConfig) -> Result<DdsIo, FilterModeError> {
    let (context, mut node, _security) = open_node(ros)?;
    use crate::ros::qos::{publisher_qos, sensor_subscription_qos};
    // The node's own topics, read from another driver and written as the node would.
    let (raw_in, mag_in, out) = (
        topic(TopicId::ImuRaw),
        topic(TopicId::Mag),
        topic(TopicId::Imu),
    );
    let sub = sensor_subscription_qos();
    let t_raw = dds_topic(&mut node, ros, raw_in, &sub)?;
    let t_mag = dds_topic(&mut node, ros, mag_in, &sub)?;
    let out_name = out.resolve(&ros.namespace, &ros.remaps);
    let t_out = dds_topic(
        &mut node,
        ros,
        out,
        &publisher_qos(out.qos, &out_name, &ros.qos_overrides),
    )?;
    let raw = create(
        &format!("{} subscription", raw_in.name),
        node.create_subscription::<Imu>(&t_raw, None),
    )?;
    let mag = create(
        &format!("{} subscription", mag_in.name),
        node.create_subscription::<MagneticField>(&t_mag, None),
    )?;
    let out = create(
        &format!("{out_name} publisher"),
        node.create_publisher::<Imu>(&t_out, None),
    )?;
    Ok(DdsIo {
        raw,
        mag,
        out,
        _node: node,
        _context: context,
    })
}
