//! `trifuse filter`: the fusion as a ROS 2 filter node for another driver's data, a
//! drop-in for imu_filter_madgwick. Subscribes `imu/data_raw` and `imu/mag`
//! (sensor-data QoS, names relative to the namespace, remappable) and publishes
//! `imu/data`; the work is `ros::filter_stage` (pure). Runs until SIGINT/SIGTERM.

use crate::edge::signals;
use crate::params::Params;
use crate::ros::filter_stage::FilterStage;
use crate::ros::msgs::{Imu, MagneticField, RosType};
use crate::ros::node::{open_node, sensor_topic, RosConfig, RosError};
use std::time::Duration;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum FilterModeError {
    #[error(transparent)]
    Ros(#[from] RosError),
    #[error("creating {what}: {reason}")]
    Create { what: String, reason: String },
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

pub fn run(params: &Params, ros: &RosConfig) -> Result<FilterSummary, FilterModeError> {
    let (_context, mut node) = open_node(ros)?;
    use crate::ros::qos::{sensor_publisher_qos, sensor_subscription_qos};
    let sub = sensor_subscription_qos;
    let t_raw = sensor_topic(&mut node, ros, "imu/data_raw", Imu::NAME, sub())?;
    let t_mag = sensor_topic(&mut node, ros, "imu/mag", MagneticField::NAME, sub())?;
    let t_out = sensor_topic(
        &mut node,
        ros,
        "imu/data",
        Imu::NAME,
        sensor_publisher_qos(),
    )?;
    let raw = create(
        "imu/data_raw subscription",
        node.create_subscription::<Imu>(&t_raw, None),
    )?;
    let mag = create(
        "imu/mag subscription",
        node.create_subscription::<MagneticField>(&t_mag, None),
    )?;
    let out = create(
        "imu/data publisher",
        node.create_publisher::<Imu>(&t_out, None),
    )?;
    let mut stage = FilterStage::new(
        params.filter_config().build(),
        params.settings().output.orientation_stddev,
    );
    let mut s = FilterSummary::default();
    while !signals::stop_requested() {
        let mut idle = true;
        while let Ok(Some((m, _))) = mag.take() {
            s.mag_in += 1;
            stage.mag(&m);
            idle = false;
        }
        while let Ok(Some((m, _))) = raw.take() {
            s.imu_in += 1;
            idle = false;
            if let Some(o) = stage.imu(&m) {
                // Best effort: a failed write is counted as not published.
                if out.publish(o).is_ok() {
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
