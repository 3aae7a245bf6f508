//! Motion scenarios: a true orientation (body to ENU world) and body angular rate at any
//! time, plus optional linear-acceleration and magnetic disturbances.
//!
//! A scenario is a list of moves. Each move rotates from the current attitude to a target
//! (yaw, pitch, roll; ZYX, degrees) about a fixed body axis with a raised-cosine speed
//! profile, so q(t) = q_a * exp(s(t) v / 2) and the body rate s'(t) v are exact: the
//! simulated gyro and the ground truth agree by construction.

use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// One scripted move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// Target yaw, pitch, roll (ZYX Euler, ENU, degrees).
    pub target_ypr_deg: [f64; 3],
    /// Time to reach the target, s (0 = jump, only for the first move).
    pub move_s: f64,
    /// Time to hold it afterwards, s.
    pub hold_s: f64,
}

/// A linear-acceleration burst (shaking), world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shake {
    pub start_s: f64,
    pub end_s: f64,
    /// Peak acceleration, m/s^2, per world axis.
    pub amplitude_m_s2: [f64; 3],
    pub frequency_hz: f64,
}

/// An extra magnetic field (a magnet nearby), world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagDisturbance {
    pub start_s: f64,
    pub end_s: f64,
    pub field_t: [f64; 3],
}

/// Environment temperature profile: `start_c + rise_c * (1 - exp(-t / tau_s))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempProfile {
    pub start_c: f64,
    pub rise_c: f64,
    pub tau_s: f64,
}

/// Iron on the board itself (moves with it): `m = soft * b + hard`, sensor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iron {
    pub hard_t: [f64; 3],
    /// Row-major 3x3.
    pub soft: [f64; 9],
}

#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: &'static str,
    pub description: &'static str,
    pub moves: Vec<Move>,
    pub shakes: Vec<Shake>,
    pub mag_disturbances: Vec<MagDisturbance>,
    pub temperature: TempProfile,
    /// Overrides the sensor model's hard/soft iron when set.
    pub iron: Option<Iron>,
}

/// True state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    /// Body-to-world (ENU) orientation.
    pub q_body_to_world: UnitQuaternion<f64>,
    /// Body angular rate, rad/s.
    pub gyr_rad_s: Vector3<f64>,
    /// Linear acceleration of the body, world frame, m/s^2.
    pub lin_acc_world_m_s2: Vector3<f64>,
    /// Disturbing magnetic field, world frame, T.
    pub mag_dist_world_t: Vector3<f64>,
    /// Board temperature, degC.
    pub temp_c: f64,
}

fn ypr(ypr_deg: [f64; 3]) -> UnitQuaternion<f64> {
    let [y, p, r] = ypr_deg.map(f64::to_radians);
    UnitQuaternion::from_euler_angles(r, p, y)
}

/// Precomputed move segment.
#[derive(Debug, Clone, Copy)]
struct Segment {
    t0: f64,
    move_s: f64,
    q_start: UnitQuaternion<f64>,
    /// Rotation vector in the start body frame, rad.
    v: Vector3<f64>,
}

/// Scenario with its segments laid out in time.
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub scenario: Scenario,
    segments: Vec<Segment>,
    duration_s: f64,
}

impl Trajectory {
    pub fn new(scenario: Scenario) -> Self {
        let mut segments = Vec::new();
        let mut t = 0.0;
        let mut q = ypr(scenario
            .moves
            .first()
            .map_or([0.0; 3], |m| m.target_ypr_deg));
        for m in &scenario.moves {
            let target = ypr(m.target_ypr_deg);
            let v = (q.inverse() * target).scaled_axis();
            segments.push(Segment {
                t0: t,
                move_s: m.move_s,
                q_start: q,
                v: if m.move_s > 0.0 { v } else { Vector3::zeros() },
            });
            t += m.move_s + m.hold_s;
            q = if m.move_s > 0.0 { target } else { q };
        }
        Trajectory {
            scenario,
            segments,
            duration_s: t,
        }
    }

    /// Length of the scripted motion, s. After it the board holds still.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    pub fn state(&self, t: f64) -> TrueState {
        let (q, w) = self.attitude(t);
        let sc = &self.scenario;
        let mut lin = Vector3::zeros();
        for s in sc.shakes.iter().filter(|s| t >= s.start_s && t < s.end_s) {
            let ph = 2.0 * PI * s.frequency_hz * (t - s.start_s);
            // Different phase per axis so the disturbance is not along one line.
            for (i, a) in s.amplitude_m_s2.iter().enumerate() {
                lin[i] += a * (ph + i as f64 * 2.1).sin();
            }
        }
        let mut md = Vector3::zeros();
        for d in sc
            .mag_disturbances
            .iter()
            .filter(|d| t >= d.start_s && t < d.end_s)
        {
            md += Vector3::from(d.field_t);
        }
        let tp = sc.temperature;
        TrueState {
            q_body_to_world: q,
            gyr_rad_s: w,
            lin_acc_world_m_s2: lin,
            mag_dist_world_t: md,
            temp_c: tp.start_c + tp.rise_c * (1.0 - (-t / tp.tau_s).exp()),
        }
    }

    fn attitude(&self, t: f64) -> (UnitQuaternion<f64>, Vector3<f64>) {
        let Some(first) = self.segments.first() else {
            return (UnitQuaternion::identity(), Vector3::zeros());
        };
        let seg = self
            .segments
            .iter()
            .rev()
            .find(|s| t >= s.t0)
            .unwrap_or(first);
        let tau = t - seg.t0;
        if seg.move_s <= 0.0 || tau >= seg.move_s {
            return (
                seg.q_start * UnitQuaternion::from_scaled_axis(seg.v),
                Vector3::zeros(),
            );
        }
        let x = (tau / seg.move_s).max(0.0);
        let s = 0.5 * (1.0 - (PI * x).cos());
        let ds = 0.5 * PI / seg.move_s * (PI * x).sin();
        (
            seg.q_start * UnitQuaternion::from_scaled_axis(seg.v * s),
            seg.v * ds,
        )
    }
}

fn hold(ypr: [f64; 3], move_s: f64, hold_s: f64) -> Move {
    Move {
        target_ypr_deg: ypr,
        move_s,
        hold_s,
    }
}

const ROOM: TempProfile = TempProfile {
    start_c: 27.0,
    rise_c: 4.0,
    tau_s: 120.0,
};

/// The seed's test: tilts up to 45 degrees in pitch and roll at every azimuth (45-degree steps).
fn seed_tilt() -> Scenario {
    let mut moves = vec![hold([0.0; 3], 0.0, 3.0)];
    for k in 0..8 {
        let az = 45.0 * k as f64;
        moves.push(hold([az, 0.0, 0.0], 2.0, 0.5));
        for (p, r) in [
            (45.0, 0.0),
            (-45.0, 0.0),
            (0.0, 45.0),
            (0.0, -45.0),
            (30.0, 30.0),
            (0.0, 0.0),
        ] {
            moves.push(hold([az, p, r], 1.5, 0.8));
        }
    }
    moves.push(hold([0.0; 3], 2.0, 2.0));
    Scenario {
        name: "seed_tilt",
        description: "the seed's test: pitch and roll to +-45 deg at 8 azimuths (default)",
        moves,
        shakes: vec![],
        mag_disturbances: vec![],
        temperature: ROOM,
        iron: None,
    }
}

/// The seed's test compressed in time (14.1 s, tilt rates up to about 240 deg/s), so a
/// bag of all eight azimuths stays under 2 MiB.
fn seed_tilt_quick() -> Scenario {
    let mut moves = vec![hold([0.0; 3], 0.0, 2.5)];
    for k in 0..8 {
        let az = 45.0 * k as f64;
        moves.push(hold([az, 0.0, 0.0], 0.4, 0.0));
        for (p, r) in [(45.0, 0.0), (0.0, -45.0), (0.0, 0.0)] {
            moves.push(hold([az, p, r], 0.3, 0.05));
        }
    }
    Scenario {
        name: "seed_tilt_quick",
        description: "the seed's test in 14.1 s: tilt to 45 deg at 8 azimuths, fast",
        moves,
        shakes: vec![],
        mag_disturbances: vec![],
        temperature: ROOM,
        iron: None,
    }
}

fn standstill() -> Scenario {
    Scenario {
        name: "standstill",
        description: "level and still: gyro offset, Allan deviation",
        moves: vec![hold([30.0, 0.0, 0.0], 0.0, 600.0)],
        shakes: vec![],
        mag_disturbances: vec![],
        temperature: TempProfile {
            start_c: 25.0,
            rise_c: 0.0,
            tau_s: 1.0,
        },
        iron: None,
    }
}

fn fast_rotation() -> Scenario {
    let mut moves = vec![hold([0.0; 3], 0.0, 3.0)];
    for k in 0..6 {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        moves.push(hold([s * 170.0, 20.0 * s, -30.0 * s], 0.8, 0.2));
        moves.push(hold([0.0, -40.0 * s, 40.0 * s], 0.8, 0.2));
    }
    moves.push(hold([0.0; 3], 1.0, 2.0));
    Scenario {
        name: "fast_rotation",
        description: "rotations up to about 300 deg/s",
        moves,
        shakes: vec![],
        mag_disturbances: vec![],
        temperature: ROOM,
        iron: None,
    }
}

fn shaking() -> Scenario {
    let mut sc = seed_tilt();
    sc.name = "shaking";
    sc.description = "the seed's test with 3 m/s^2, 2 Hz shaking from 4 s to 12 s";
    sc.shakes = vec![Shake {
        start_s: 4.0,
        end_s: 12.0,
        amplitude_m_s2: [3.0, 3.0, 1.5],
        frequency_hz: 2.0,
    }];
    sc
}

fn mag_disturbance() -> Scenario {
    let mut sc = seed_tilt();
    sc.name = "mag_disturbance";
    sc.description = "the seed's test with a 30 uT magnet nearby from 6 s to 11 s";
    sc.mag_disturbances = vec![MagDisturbance {
        start_s: 6.0,
        end_s: 11.0,
        field_t: [25e-6, -10e-6, 12e-6],
    }];
    sc
}

fn temperature_ramp() -> Scenario {
    Scenario {
        name: "temperature_ramp",
        description: "still, board warming from 15 to 45 degC (time-compressed: tau 6 s)",
        moves: vec![hold([0.0; 3], 0.0, 600.0)],
        shakes: vec![],
        mag_disturbances: vec![],
        temperature: TempProfile {
            start_c: 15.0,
            rise_c: 30.0,
            tau_s: 6.0,
        },
        iron: None,
    }
}

/// The iron of the `iron` scenario (a steel screw near the sensor, say).
pub const IRON: Iron = Iron {
    hard_t: [6e-6, -4e-6, 9e-6],
    soft: [1.06, 0.03, 0.0, 0.03, 0.95, 0.02, 0.0, 0.02, 1.01],
};

fn iron() -> Scenario {
    let mut sc = seed_tilt();
    sc.name = "iron";
    sc.description = "the seed's test on a board with hard and soft iron (scenario::IRON)";
    sc.iron = Some(IRON);
    sc
}

/// Turned through every orientation (36 of them: pitch 0/+-60, roll 0/90/180/-90, yaw
/// 0/120/240) on a board with `IRON`: the recording `trifuse calibrate mag` needs.
fn iron_tumble() -> Scenario {
    let mut moves = vec![hold([0.0; 3], 0.0, 3.0)];
    for yaw in [0.0, 120.0, 240.0] {
        for pitch in [0.0, 60.0, -60.0] {
            for roll in [0.0, 90.0, 180.0, -90.0] {
                moves.push(hold([yaw, pitch, roll], 0.5, 0.1));
            }
        }
    }
    Scenario {
        name: "iron_tumble",
        description:
            "turned through 36 orientations on a board with hard and soft iron (for calibrate mag)",
        moves,
        shakes: vec![],
        mag_disturbances: vec![],
        temperature: ROOM,
        iron: Some(IRON),
    }
}

/// Every built-in scenario, the default first.
pub fn all() -> Vec<Scenario> {
    vec![
        seed_tilt(),
        seed_tilt_quick(),
        standstill(),
        fast_rotation(),
        shaking(),
        mag_disturbance(),
        temperature_ramp(),
        iron(),
        iron_tumble(),
    ]
}

/// A built-in scenario by name.
pub fn by_name(name: &str) -> Option<Scenario> {
    all().into_iter().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_integrates_to_truth() {
        // Integrating the scenario's body rate reproduces its attitude: gyro and truth agree.
        let tr = Trajectory::new(seed_tilt());
        let dt = 1.0 / 819.2;
        let mut q = tr.state(0.0).q_body_to_world;
        let n = (tr.duration_s() / dt) as usize;
        for k in 0..n {
            let w = tr.state((k as f64 + 0.5) * dt).gyr_rad_s;
            q *= UnitQuaternion::from_scaled_axis(w * dt);
        }
        let err = (q.inverse() * tr.state(n as f64 * dt).q_body_to_world).angle();
        assert!(err.to_degrees() < 0.05, "drift {} deg", err.to_degrees());
    }

    #[test]
    fn seed_tilt_reaches_45_at_every_azimuth() {
        let tr = Trajectory::new(seed_tilt());
        let mut max_tilt: f64 = 0.0;
        let mut azimuths = std::collections::BTreeSet::new();
        let mut t = 0.0;
        while t < tr.duration_s() {
            let q = tr.state(t).q_body_to_world;
            let z = q * Vector3::z();
            max_tilt = max_tilt.max(z.z.clamp(-1.0, 1.0).acos().to_degrees());
            let (_, _, y) = q.euler_angles();
            azimuths.insert((y.to_degrees().rem_euclid(360.0) / 45.0).round() as i64 % 8);
            t += 0.05;
        }
        assert!(
            (max_tilt - 45.0).abs() < 0.5 || max_tilt > 45.0,
            "max tilt {max_tilt}"
        );
        assert_eq!(azimuths.len(), 8);
    }
}
