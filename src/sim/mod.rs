//! The virtual board: frames a real board would send for a motion scenario, with the
//! sensor errors of [`SensorModel`], and the true orientation for each frame.
//! Pure: the edges decide where the bytes go (pseudo-terminal, file, pipeline).

pub mod device;
pub mod io;

pub mod scenario;
mod sensor_model;
pub mod testkit;

pub use crate::core::rng::Rng;
pub use scenario::{Scenario, Trajectory, TrueState};
pub use sensor_model::{default_acc_temp_coeff, default_gyr_temp_coeff, SensorModel};

use crate::core::board::{adis16350, BoardModel};
use crate::core::wire::{Frame, MagPhases, StatusFlags, NOMINAL_FRAME_RATE_HZ, SAMPLE_CLOCK_HZ};
use nalgebra::{UnitQuaternion, Vector3};

// The board's magnetometer cadence and latency (facts of the board, `board::hmc1043`).
pub use crate::core::board::hmc1043::{FRAMES_PER_MAG, MAG_LATENCY_FRAMES};

/// The ADIS16350's default SENS_AVG taps code (4 taps) [U]: the sensor model's noise is
/// specified with it.
pub const DEFAULT_TAPS_CODE: u8 = 2;

/// Gravity vector in ENU, m/s^2.
const GRAVITY_WORLD: Vector3<f64> = Vector3::new(0.0, 0.0, -adis16350::STANDARD_GRAVITY_M_S2);

/// What the virtual board produced for one sample period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimFrame {
    pub frame: Frame,
    /// Frame index since start (not wrapped).
    pub index: u64,
    /// True time of the sample, s since start.
    pub t_s: f64,
    /// True body-to-world (ENU) orientation at the sample.
    pub truth: UnitQuaternion<f64>,
}

/// The virtual board.
#[derive(Debug, Clone)]
pub struct VirtualBoard {
    trajectory: Trajectory,
    model: SensorModel,
    board: BoardModel,
    rng: Rng,
    index: u64,
    gyr_walk: Vector3<f64>,
    mag_counter: u8,
    mag: Option<MagPhases>,
    frame_rate_hz: f64,
    /// Protocol version of the frames: 1, or 2 for a board that takes commands.
    protocol: u8,
    /// Extra status bits (v2: reset cause, BUSY), set by the device model.
    status_extra: u8,
    /// Time and frame index where the current rate began (a rate change rebases them,
    /// so a constant rate gives exactly `k / rate`).
    rate_base: (f64, u64),
    /// Frames per magnetometer sample at the current rates.
    frames_per_mag: u64,
    /// Gyro offset nulled by an auto-null, rad/s (sensor axes).
    nulled_rad_s: Vector3<f64>,
    /// Frame index at the last restart: the counter counts from there.
    counter_base: u64,
    /// SENS_AVG taps code (2^code taps); the sensor model's noise is that of the part's
    /// default, 4 taps (code 2).
    taps_code: u8,
    /// The last samples, for the longer filters (more than 4 taps).
    history: std::collections::VecDeque<(Vector3<f64>, Vector3<f64>)>,
}

impl VirtualBoard {
    pub fn new(scenario: Scenario, mut model: SensorModel, board: BoardModel, seed: u64) -> Self {
        if let Some(iron) = scenario.iron {
            model.hard_iron_t = Vector3::from(iron.hard_t);
            model.soft_iron = nalgebra::Matrix3::from_row_slice(&iron.soft);
        }
        VirtualBoard {
            trajectory: Trajectory::new(scenario),
            model,
            board,
            rng: Rng::new(seed),
            index: 0,
            gyr_walk: Vector3::zeros(),
            mag_counter: 0,
            mag: None,
            frame_rate_hz: NOMINAL_FRAME_RATE_HZ,
            protocol: crate::core::wire::PROTOCOL_VERSION,
            status_extra: 0,
            rate_base: (0.0, 0),
            frames_per_mag: FRAMES_PER_MAG,
            nulled_rad_s: Vector3::zeros(),
            counter_base: 0,
            taps_code: DEFAULT_TAPS_CODE,
            history: std::collections::VecDeque::new(),
        }
    }

    /// A board sending at another rate (e.g. the UART's limit of 1123.9 frames/s).
    pub fn with_frame_rate(mut self, hz: f64) -> Self {
        self.frame_rate_hz = hz;
        self
    }

    /// A board speaking `protocol` (2: it takes commands, `sim::device`).
    pub fn with_protocol(mut self, protocol: u8) -> Self {
        self.protocol = protocol;
        self
    }

    /// Time of the next frame, s since start.
    pub fn next_t_s(&self) -> f64 {
        // `k * (1 / rate)`, as before rate changes existed, so streams stay bit-identical.
        self.rate_base.0 + (self.index - self.rate_base.1) as f64 * (1.0 / self.frame_rate_hz)
    }

    /// A new sample rate from the next frame on (SMPL_PRD); `mag_adc_hz` is the AD7706
    /// update rate. The magnetometer keeps the firmware's cadence: one sample per six
    /// conversions with settling, and at most one conversion per frame.
    pub fn set_rates(&mut self, frame_rate_hz: f64, mag_adc_hz: f64) {
        self.rate_base = (self.next_t_s(), self.index);
        self.frame_rate_hz = frame_rate_hz;
        let mag_hz = mag_adc_hz
            * crate::core::wire::MAG_ADC_RATES_HZ[3].recip()
            * (NOMINAL_FRAME_RATE_HZ / FRAMES_PER_MAG as f64);
        self.frames_per_mag = ((frame_rate_hz / mag_hz).round() as u64).max(6);
    }

    /// The gyro range the words are scaled to (SENS_AVG), from the next frame on.
    pub fn set_gyro_range(&mut self, range: adis16350::GyroRange) {
        self.board.gyro_range = range;
    }

    /// The ADIS16350's FIR length from the next frame on (SENS_AVG bits 2:0; 2^code taps).
    pub fn set_filter_taps(&mut self, code: u8) {
        self.taps_code = code.min(6);
        self.history.clear();
    }

    /// Noise relative to the default filter's: fewer taps average less (white noise:
    /// sqrt of the tap ratio); more taps are the moving average of [`Self::average`].
    fn noise_scale(&self) -> f64 {
        if self.taps_code < DEFAULT_TAPS_CODE {
            f64::from(1u32 << (DEFAULT_TAPS_CODE - self.taps_code)).sqrt()
        } else {
            1.0
        }
    }

    /// With more taps than the default: the mean of the last 2^(code - 2) samples (the
    /// longer filter's lower noise and its delay of (n - 1) / 2 samples).
    fn average(&mut self, gyr: Vector3<f64>, acc: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        if self.taps_code <= DEFAULT_TAPS_CODE {
            return (gyr, acc);
        }
        let n = 1usize << (self.taps_code - DEFAULT_TAPS_CODE);
        self.history.push_back((gyr, acc));
        while self.history.len() > n {
            self.history.pop_front();
        }
        let k = self.history.len() as f64;
        let (g, a) = self
            .history
            .iter()
            .fold((Vector3::zeros(), Vector3::zeros()), |(g, a), (x, y)| {
                (g + x, a + y)
            });
        (g / k, a / k)
    }

    /// Status bits a v2 board adds (reset cause, BUSY).
    pub fn set_status_extra(&mut self, bits: u8) {
        self.status_extra = bits;
    }

    /// Auto-null: the gyro's current constant error (bias and walk) is removed from now on.
    pub fn autonull(&mut self) {
        self.nulled_rad_s = self.model.gyr_bias_rad_s + self.gyr_walk;
    }

    /// A restart of the board: the frame counter starts again at 0; time and the frame
    /// index (which the truth follows) go on.
    pub fn restart_counter(&mut self) {
        self.counter_base = self.index;
    }

    pub fn frame_rate_hz(&self) -> f64 {
        self.frame_rate_hz
    }

    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// Frames needed to cover `duration_s`.
    pub fn frames_for(duration_s: f64) -> u64 {
        (duration_s * NOMINAL_FRAME_RATE_HZ).round() as u64
    }

    fn noise3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal()) * sigma
    }

    /// A copy whose noise comes from another seed (for an independent field sampler).
    pub fn reseeded(&self, seed: u64) -> Self {
        VirtualBoard {
            rng: Rng::new(seed),
            ..self.clone()
        }
    }

    /// AD7706 codes of the three bridges after SET and after RESET for the field at
    /// time `t_s` (noise included): what the bridges read at that moment.
    pub fn mag_codes_at(&mut self, t_s: f64, temp_c: f64) -> MagPhases {
        let m = &self.model;
        let chain = self.board.mag_chain;
        let st = self.trajectory.state(t_s);
        let to_mag = self.board.axes.mag_to_body.transpose();
        let b_world = m.earth_field_world_t + st.mag_dist_world_t;
        let b_sensor =
            m.soft_iron * (to_mag * (st.q_body_to_world.inverse() * b_world)) + m.hard_iron_t;
        let offset = m.mag_offset_v + m.mag_offset_temp_v_per_c * (temp_c - 25.0);
        let noise = m.mag_noise_t;
        let mut p = MagPhases::default();
        for i in 0..3 {
            let h = (b_sensor[i] + self.rng.normal() * noise) * chain.v_per_tesla();
            p.set[i] = chain.code(offset[i] + h);
            p.reset[i] = chain.code(offset[i] - h);
        }
        p
    }

    /// Produces the next frame.
    pub fn next_frame(&mut self) -> SimFrame {
        let dt = 1.0 / self.frame_rate_hz;
        let k = self.index;
        let t = self.next_t_s();
        let st = self.trajectory.state(t);
        let m = self.model.clone();
        let dtemp = st.temp_c - 25.0;
        let q = st.q_body_to_world;
        // Sensor axes from body axes: the inverse of the mapping the host applies.
        let to_imu = self.board.axes.imu_to_body.transpose();

        let walk = self.noise3(m.gyr_bias_walk_rad_s_sqrt_s * dt.sqrt());
        self.gyr_walk += walk;
        let gyr = to_imu * st.gyr_rad_s + m.gyr_bias_rad_s + self.gyr_walk - self.nulled_rad_s
            + m.gyr_temp_coeff_rad_s_per_c * dtemp
            + self.noise3(m.gyr_noise_rad_s * self.noise_scale());
        let f_world = st.lin_acc_world_m_s2 - GRAVITY_WORLD;
        let acc = to_imu * (q.inverse() * f_world)
            + m.acc_bias_m_s2
            + m.acc_temp_coeff_m_s2_per_c * dtemp
            + self.noise3(m.acc_noise_m_s2 * self.noise_scale());
        let (gyr, acc) = self.average(gyr, acc);

        if k % self.frames_per_mag == self.frames_per_mag - 1 {
            let then = (t - MAG_LATENCY_FRAMES as f64 * dt).max(0.0);
            self.mag = Some(self.mag_codes_at(then, st.temp_c));
            self.mag_counter = self.mag_counter.wrapping_add(1);
        }

        let mut status = StatusFlags::ADIS_READY;
        // The mag fields stay zero until the first complete SET/RESET cycle.
        if self.mag.is_some() {
            status |= StatusFlags::MAG_VALID;
        }
        let range = self.board.gyro_range;
        let ticks = t * f64::from(SAMPLE_CLOCK_HZ) * (1.0 + m.clock_ppm * 1e-6);
        let frame = Frame {
            version: self.protocol,
            status: StatusFlags(status | self.status_extra),
            counter: (k - self.counter_base) as u16,
            sample_clock: (ticks.round() as u64 & 0xFFFF_FFFF) as u32,
            gyro_words: [0, 1, 2].map(|i| adis16350::gyro_word(gyr[i], range)),
            accel_words: [0, 1, 2].map(|i| adis16350::accel_word(acc[i])),
            temp_word: adis16350::temp_word(st.temp_c),
            diag_stat: 0,
            mag_counter: self.mag_counter,
            mag: self.mag.unwrap_or_default(),
        };
        self.index += 1;
        SimFrame {
            frame,
            index: k,
            t_s: t,
            truth: q,
        }
    }
}

impl Iterator for VirtualBoard {
    type Item = SimFrame;
    fn next(&mut self) -> Option<SimFrame> {
        Some(self.next_frame())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_board_reads_one_g_up_and_field_north() {
        let model = SensorModel {
            gyr_noise_rad_s: 0.0,
            acc_noise_m_s2: 0.0,
            acc_bias_m_s2: Vector3::zeros(),
            acc_temp_coeff_m_s2_per_c: Vector3::zeros(),
            mag_noise_t: 0.0,
            ..SensorModel::default()
        };
        let sc = scenario::by_name("temperature_ramp").unwrap();
        let board = BoardModel::default();
        let mut vb = VirtualBoard::new(sc, model, board, 1);
        let frames: Vec<SimFrame> = (0..40).map(|_| vb.next_frame()).collect();
        let f = frames.last().unwrap().frame;
        let imu = board.imu(&f);
        assert!((imu.acc_m_s2.z - 9.80665).abs() < 0.03);
        assert!(imu.acc_m_s2.xy().norm() < 0.03);
        let mag = board.mag(&f);
        // Level, yaw 0 (x east): the horizontal field points along body +y (north).
        assert!((mag.mag_t.y - 49e-6 * 65f64.to_radians().cos()).abs() < 2e-8);
        assert!(mag.mag_t.x.abs() < 2e-8);
        assert_eq!(f.mag_counter, 1);
        assert_eq!(
            frames[1].frame.sample_clock - frames[0].frame.sample_clock,
            2250
        );
    }

    /// SENS_AVG's taps: fewer taps are noisier, more are smoother, the default is the
    /// sensor model as specified.
    #[test]
    fn the_filter_taps_set_the_noise() {
        let spread = |code: u8| {
            let mut b = VirtualBoard::new(
                scenario::by_name("standstill").unwrap(),
                SensorModel::default(),
                BoardModel::default(),
                9,
            );
            b.set_filter_taps(code);
            let x: Vec<f64> = (0..4000)
                .map(|_| f64::from(adis16350::data14(b.next_frame().frame.gyro_words[0])))
                .collect();
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
        };
        let (two, four, sixty_four) = (spread(1), spread(DEFAULT_TAPS_CODE), spread(6));
        assert!(
            two > 1.3 * four && sixty_four < 0.4 * four,
            "{two} {four} {sixty_four}"
        );
    }
}
