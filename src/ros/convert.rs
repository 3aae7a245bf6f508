//! Pipeline output -> ROS messages (REP-145 conventions).

use super::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, Imu, KeyValue, MagneticField, Quaternion, Time,
    Vector3,
};
use crate::params::Params;
use crate::pipeline::Output;

/// What the conversion needs from the parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageConfig {
    pub frame_id: String,
    pub angular_velocity_stddev: f64,
    pub linear_acceleration_stddev: f64,
    pub magnetic_field_stddev: f64,
    pub orientation_stddev: f64,
    /// diagnostic_msgs hardware_id: the serial port.
    pub hardware_id: String,
}

impl MessageConfig {
    pub fn from_params(p: &Params) -> Self {
        MessageConfig {
            frame_id: p.str("frame_id").to_string(),
            angular_velocity_stddev: p.double("angular_velocity_stddev"),
            linear_acceleration_stddev: p.double("linear_acceleration_stddev"),
            magnetic_field_stddev: p.double("magnetic_field_stddev"),
            orientation_stddev: p.double("orientation_stddev"),
            hardware_id: String::new(),
        }
    }
}

fn diag(stddev: f64) -> [f64; 9] {
    let v = stddev * stddev;
    [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]
}

/// The messages of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Messages {
    pub imu_raw: Imu,
    pub imu: Option<Imu>,
    pub mag: Option<MagneticField>,
    pub diagnostics: Option<DiagnosticArray>,
}

pub fn messages(o: &Output, c: &MessageConfig) -> Messages {
    let header = Header {
        stamp: Time::from_secs_f64(o.time.stamp_s),
        frame_id: c.frame_id.clone(),
    };
    let mut not_reported = [0.0; 9];
    not_reported[0] = -1.0;
    let imu_raw = Imu {
        header: header.clone(),
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        },
        orientation_covariance: not_reported,
        angular_velocity: o.imu.gyr_rad_s.into(),
        angular_velocity_covariance: diag(c.angular_velocity_stddev),
        linear_acceleration: o.imu.acc_m_s2.into(),
        linear_acceleration_covariance: diag(c.linear_acceleration_stddev),
    };
    let imu = o.orientation.map(|q| Imu {
        orientation: q.into(),
        orientation_covariance: diag(c.orientation_stddev),
        ..imu_raw.clone()
    });
    let mag = o.mag.map(|m| MagneticField {
        header,
        magnetic_field: Vector3::from(m.mag_t),
        magnetic_field_covariance: diag(c.magnetic_field_stddev),
    });
    let diagnostics = o.report.as_ref().map(|r| {
        let stamp = Time::from_secs_f64(r.stamp_s);
        diagnostic_array(
            stamp,
            r.level as u8,
            "trifuse: board",
            &r.message,
            &c.hardware_id,
            &r.values,
        )
    });
    Messages {
        imu_raw,
        imu,
        mag,
        diagnostics,
    }
}

/// A one-status diagnostic_msgs/DiagnosticArray.
pub fn diagnostic_array(
    stamp: Time,
    level: u8,
    name: &str,
    message: &str,
    hardware_id: &str,
    values: &[(String, String)],
) -> DiagnosticArray {
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: name.into(),
            message: message.into(),
            hardware_id: hardware_id.into(),
            values: values
                .iter()
                .map(|(k, v)| KeyValue {
                    key: k.clone(),
                    value: v.clone(),
                })
                .collect(),
        }],
    }
}
