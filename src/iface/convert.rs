//! Pipeline output -> ROS messages (REP-145 conventions), with the output frames.
//!
//! Frames. Inside the pipeline everything is in the board frame (REP-103: x forward,
//! y left, z up, after `msg_mapping/mapping.yaml`) and the world is ENU. Two parameters
//! change only what is published:
//! - `mounting_rpy_deg`: the board's orientation on the robot body, roll-pitch-yaw
//!   (fixed axes x, y, z, as URDF's `rpy`): `v_body = R(rpy) v_board`. Vectors are
//!   rotated into the body frame and the orientation becomes that of the body,
//!   `q_world_body = q_world_board * R^T`.
//! - `world_frame: ned`: orientation relative to north-east-down and the body in the
//!   aerospace convention, forward-right-down (as MicroStrain's `use_enu_frame: false`):
//!   `q_ned_frd = q_ned_enu * q_enu_flu * q_flu_frd`, vectors `(x, -y, -z)`. At rest
//!   the specific force is then (0, 0, -9.81).
//!
//! With the defaults (no mounting rotation, ENU) the values pass through untouched.

use super::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, Imu, KeyValue, MagneticField, Quaternion,
    Temperature, TfMessage, Time, Transform, TransformStamped, Vector3,
};
use crate::core::board::adis16350::TEMP_C_PER_LSB;
use crate::core::pipeline::Output;
use nalgebra::{UnitQuaternion, Vector3 as V3};

/// The rotations between the pipeline's frames and the published ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputFrames {
    /// World (published) from ENU.
    pub world_from_enu: UnitQuaternion<f64>,
    /// Board from published body: `q_out = world_from_enu * q_board * board_from_body`.
    pub board_from_body: UnitQuaternion<f64>,
    /// Both identity: skip the arithmetic (outputs bit-identical to the pipeline's).
    pub identity: bool,
}

impl Default for OutputFrames {
    fn default() -> Self {
        Self::new([0.0; 3], false)
    }
}

impl OutputFrames {
    /// `mount_rpy_rad`: board-to-body roll, pitch, yaw (fixed axes); `ned`: NED/FRD output.
    pub fn new(mount_rpy_rad: [f64; 3], ned: bool) -> Self {
        let [r, p, y] = mount_rpy_rad;
        // nalgebra's from_euler_angles is R = Rz(yaw) Ry(pitch) Rx(roll), URDF's rpy.
        let body_from_board = UnitQuaternion::from_euler_angles(r, p, y);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let (world_from_enu, flu_from_frd) = if ned {
            (
                // x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu: 180 deg about (1, 1, 0)/sqrt 2.
                UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(0.0, h, h, 0.0)),
                // 180 deg about x.
                UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(0.0, 1.0, 0.0, 0.0)),
            )
        } else {
            (UnitQuaternion::identity(), UnitQuaternion::identity())
        };
        OutputFrames {
            world_from_enu,
            board_from_body: body_from_board.inverse() * flu_from_frd,
            identity: !ned && mount_rpy_rad == [0.0; 3],
        }
    }
    fn vector(&self, v: &V3<f64>) -> Vector3 {
        if self.identity {
            (*v).into()
        } else {
            self.board_from_body.inverse_transform_vector(v).into()
        }
    }
    fn orientation(&self, q: &UnitQuaternion<f64>) -> Quaternion {
        if self.identity {
            (*q).into()
        } else {
            (self.world_from_enu * q * self.board_from_body).into()
        }
    }
}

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
    pub frames: OutputFrames,
    /// Parent frame of the `/tf` transform (`fixed_frame`); `None`: no TF (`publish_tf`).
    pub tf_parent: Option<String>,
}

/// `/tf` is sent with every 8th orientation (102.4 Hz): tf2 interpolates, and 819 Hz
/// would flood every listener's buffer.
pub const TF_DECIMATION: u64 = 8;

fn diag(stddev: f64) -> [f64; 9] {
    let v = stddev * stddev;
    [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]
}

/// The messages of one sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Messages {
    pub imu_raw: Imu,
    pub imu: Option<Imu>,
    pub mag: Option<MagneticField>,
    pub diagnostics: Option<DiagnosticArray>,
    pub temperature: Option<Temperature>,
    /// World -> body transform for `/tf` (`publish_tf`), every [`TF_DECIMATION`] samples.
    pub tf: Option<TfMessage>,
}

/// Variance reported with `imu/temperature`: the reading's quantisation, LSB^2 / 12
/// (the ADIS16350 states no temperature noise; averaging correlated readings of a slow
/// quantity does not shrink it).
pub const TEMPERATURE_VARIANCE_C2: f64 = TEMP_C_PER_LSB * TEMP_C_PER_LSB / 12.0;

pub fn messages(o: &Output, c: &MessageConfig) -> Messages {
    let mut m = Messages::default();
    messages_into(o, c, &mut m);
    m
}

/// [`messages`] into `m`, reusing its messages: the frame ids are copied into the strings
/// already there, so a stream of samples allocates nothing per sample for them (each
/// clone was a malloc and a free, about 4 % of a replay: docs/profile.md).
pub fn messages_into(o: &Output, c: &MessageConfig, m: &mut Messages) {
    let stamp = Time::from_secs_f64(o.time.stamp_s);
    let set_header = |h: &mut Header| {
        h.stamp = stamp;
        h.frame_id.clone_from(&c.frame_id);
    };
    let mut not_reported = [0.0; 9];
    not_reported[0] = -1.0;
    let raw = &mut m.imu_raw;
    set_header(&mut raw.header);
    raw.orientation = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 0.0,
    };
    raw.orientation_covariance = not_reported;
    raw.angular_velocity = c.frames.vector(&o.imu.gyr_rad_s);
    raw.angular_velocity_covariance = diag(c.angular_velocity_stddev);
    raw.linear_acceleration = c.frames.vector(&o.imu.acc_m_s2);
    raw.linear_acceleration_covariance = diag(c.linear_acceleration_stddev);
    m.tf = match (&c.tf_parent, o.orientation) {
        (Some(parent), Some(q)) if o.seq.is_multiple_of(TF_DECIMATION) => Some(TfMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp,
                    frame_id: parent.clone(),
                },
                child_frame_id: c.frame_id.clone(),
                transform: Transform {
                    translation: Vector3::default(),
                    rotation: c.frames.orientation(&q),
                },
            }],
        }),
        _ => None,
    };
    match o.orientation {
        Some(q) => {
            let imu = m.imu.get_or_insert_with(Imu::default);
            set_header(&mut imu.header);
            imu.orientation = c.frames.orientation(&q);
            imu.orientation_covariance = match o.orientation_cov {
                // The filter's own, about the published world axes.
                Some(p) => {
                    let w = c.frames.world_from_enu.to_rotation_matrix();
                    let r = w.matrix() * p * w.matrix().transpose();
                    std::array::from_fn(|i| r[(i / 3, i % 3)])
                }
                None => diag(c.orientation_stddev),
            };
            let raw = &m.imu_raw;
            imu.angular_velocity = raw.angular_velocity;
            imu.angular_velocity_covariance = raw.angular_velocity_covariance;
            imu.linear_acceleration = raw.linear_acceleration;
            imu.linear_acceleration_covariance = raw.linear_acceleration_covariance;
        }
        None => m.imu = None,
    }
    match o.temperature_c {
        Some(t) => {
            let msg = m.temperature.get_or_insert_with(Temperature::default);
            set_header(&mut msg.header);
            msg.temperature = t;
            msg.variance = TEMPERATURE_VARIANCE_C2;
        }
        None => m.temperature = None,
    }
    match o.mag {
        Some(f) => {
            let msg = m.mag.get_or_insert_with(MagneticField::default);
            set_header(&mut msg.header);
            msg.magnetic_field = c.frames.vector(&f.mag_t);
            msg.magnetic_field_covariance = diag(c.magnetic_field_stddev);
        }
        None => m.mag = None,
    }
    m.diagnostics = o.report.as_ref().map(|r| {
        diagnostic_array(
            Time::from_secs_f64(r.stamp_s),
            r.level as u8,
            "trifuse: board",
            &r.message,
            &c.hardware_id,
            &r.values,
        )
    });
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

#[cfg(test)]
mod tests {
    use super::*;

    fn v(m: &Vector3) -> V3<f64> {
        V3::new(m.x, m.y, m.z)
    }
    fn q(m: &Quaternion) -> UnitQuaternion<f64> {
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(m.w, m.x, m.y, m.z))
    }

    /// Whatever the mounting and world frame, a measured vector means the same world
    /// direction: `q_out * v_out` equals `world_from_enu * (q_board * v_board)`.
    #[test]
    fn published_frames_preserve_world_vectors() {
        let q_board = UnitQuaternion::from_euler_angles(0.3, -0.7, 2.1);
        let v_board = V3::new(0.2, -1.5, 9.4);
        for ned in [false, true] {
            for rpy in [
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 90.0],
                [180.0, 0.0, 0.0],
                [10.0, -35.0, 120.0],
            ] {
                let f = OutputFrames::new(rpy.map(f64::to_radians), ned);
                let world = f.world_from_enu * (q_board * v_board);
                let got = q(&f.orientation(&q_board)) * v(&f.vector(&v_board));
                assert!(
                    (got - world).norm() < 1e-12,
                    "ned {ned} rpy {rpy:?}: {got} vs {world}"
                );
            }
        }
    }

    #[test]
    fn ned_is_forward_right_down_in_north_east_down() {
        let f = OutputFrames::new([0.0; 3], true);
        // At rest the specific force points up: -z in FRD.
        let a = f.vector(&V3::new(0.0, 0.0, 9.81));
        assert!((v(&a) - V3::new(0.0, 0.0, -9.81)).norm() < 1e-12);
        // Level, facing east in ENU (identity): forward is east, right is south, down is down.
        let o = q(&f.orientation(&UnitQuaternion::identity()));
        assert!((o * V3::x() - V3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((o * V3::y() - V3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((o * V3::z() - V3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn mounting_yaw_turns_the_board_axes_into_the_body() {
        // Board turned 90 deg left on the body: its x axis is the body's y axis.
        let f = OutputFrames::new([0.0, 0.0, 90f64.to_radians()], false);
        let b = f.vector(&V3::new(1.0, 0.0, 0.0));
        assert!((v(&b) - V3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn defaults_pass_values_through_bit_for_bit() {
        let f = OutputFrames::default();
        assert!(f.identity);
        let x = V3::new(0.1, -0.2, 9.806_65);
        let g = f.vector(&x);
        assert_eq!([g.x, g.y, g.z], [x.x, x.y, x.z]);
    }
}
