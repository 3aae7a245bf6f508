//! ADIS16350 output words <-> SI. Scale factors from the ADIS16350 Rev. PrG datasheet and
//! the Linux adis16400 driver (../shared/docs/board.md section 1).
//!
//! Word format: bit 15 ND (new data), bit 14 EA (error/alarm), then two's-complement data:
//! 14 bits for gyro and accelerometer, 12 bits for temperature.

use serde::{Deserialize, Serialize};

/// Standard gravity (3rd CGPM, 1901), m/s^2.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;
/// Accelerometer scale: 2.522 mg per LSB [V].
pub const ACCEL_MG_PER_LSB: f64 = 2.522;
/// Temperature scale: 0.1453 degC per LSB, 0 LSB = 25 degC [V].
pub const TEMP_C_PER_LSB: f64 = 0.1453;
/// Temperature at code 0.
pub const TEMP_ZERO_C: f64 = 25.0;
/// ND bit: the register holds a sample not read before.
pub const WORD_ND: u16 = 1 << 15;
/// EA bit: an alarm or error condition; DIAG_STAT has the cause.
pub const WORD_EA: u16 = 1 << 14;

/// DIAG_STAT bits [V].
pub mod diag {
    pub const SUPPLY_LOW: u16 = 1 << 0;
    pub const SUPPLY_HIGH: u16 = 1 << 1;
    pub const SPI_FAIL: u16 = 1 << 3;
    pub const OVERRANGE: u16 = 1 << 4;
}

/// Gyro dynamic range (SENS_AVG bits 10:8). The scale halves per step down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum GyroRange {
    /// +-75 deg/s, 0.01832 deg/s/LSB [F].
    Dps75,
    /// +-150 deg/s, 0.03663 deg/s/LSB [F].
    Dps150,
    /// +-300 deg/s, 0.07326 deg/s/LSB [V]; the power-on default.
    #[default]
    Dps300,
}

impl GyroRange {
    pub fn from_dps(dps: i64) -> Option<Self> {
        match dps {
            75 => Some(GyroRange::Dps75),
            150 => Some(GyroRange::Dps150),
            300 => Some(GyroRange::Dps300),
            _ => None,
        }
    }
    /// deg/s per LSB.
    pub fn dps_per_lsb(self) -> f64 {
        match self {
            GyroRange::Dps75 => 0.01832,
            GyroRange::Dps150 => 0.03663,
            GyroRange::Dps300 => 0.07326,
        }
    }
    /// rad/s per LSB.
    pub fn rad_s_per_lsb(self) -> f64 {
        self.dps_per_lsb().to_radians()
    }
}

/// Sign-extends the low `bits` of `word`.
fn signed(word: u16, bits: u32) -> i32 {
    let mask = (1u32 << bits) - 1;
    let v = u32::from(word) & mask;
    if v & (1 << (bits - 1)) != 0 {
        v as i32 - (1 << bits)
    } else {
        v as i32
    }
}

/// Signed 14-bit data of a gyro or accelerometer word.
pub fn data14(word: u16) -> i32 {
    signed(word, 14)
}
/// Signed 12-bit data of a temperature word.
pub fn data12(word: u16) -> i32 {
    signed(word, 12)
}

/// Largest positive 14-bit code; a reading at either end is treated as saturated.
pub const DATA14_MAX: i32 = 8191;
/// Largest positive 12-bit code.
pub const DATA12_MAX: i32 = 2047;

pub fn gyro_rad_s(word: u16, range: GyroRange) -> f64 {
    f64::from(data14(word)) * range.rad_s_per_lsb()
}
pub fn accel_m_s2(word: u16) -> f64 {
    f64::from(data14(word)) * ACCEL_MG_PER_LSB * 1e-3 * STANDARD_GRAVITY_M_S2
}
pub fn temp_c(word: u16) -> f64 {
    f64::from(data12(word)) * TEMP_C_PER_LSB + TEMP_ZERO_C
}

/// Packs a signed code into a word with ND set, clamping at the rails like the part does.
fn word(code: f64, bits: u32) -> u16 {
    let max = f64::from((1i32 << (bits - 1)) - 1);
    let c = code.round().clamp(-max - 1.0, max) as i32;
    let mask = (1u32 << bits) - 1;
    WORD_ND | (c as u32 & mask) as u16
}
/// Board side (virtual board): rad/s to a gyro word.
pub fn gyro_word(rad_s: f64, range: GyroRange) -> u16 {
    word(rad_s / range.rad_s_per_lsb(), 14)
}
/// Board side: m/s^2 to an accelerometer word.
pub fn accel_word(m_s2: f64) -> u16 {
    word(m_s2 / (ACCEL_MG_PER_LSB * 1e-3 * STANDARD_GRAVITY_M_S2), 14)
}
/// Board side: degC to a temperature word.
pub fn temp_word(c: f64) -> u16 {
    word((c - TEMP_ZERO_C) / TEMP_C_PER_LSB, 12)
}

/// The board's gyro temperature coefficients, rad/s per degC (about 0.1 deg/s/degC [U]):
/// the default of `gyr_temp_coeff_rad_s_per_c`, and the virtual board's drift.
pub fn default_gyr_temp_coeff() -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(0.10, -0.08, 0.06) * 1f64.to_radians()
}

/// The board's accelerometer temperature coefficients, m/s^2 per degC (0.3..0.5
/// mg/degC [U]): the default of `acc_temp_coeff_m_s2_per_c`, and the virtual board's.
pub fn default_acc_temp_coeff() -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(0.5, -0.4, 0.3) * 9.80665e-3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datasheet_values_by_hand() {
        // +4095 LSB = +300 deg/s at the +-300 range (datasheet: 0.07326 deg/s/LSB).
        let w = WORD_ND | 4095;
        assert!((gyro_rad_s(w, GyroRange::Dps300).to_degrees() - 299.9997).abs() < 1e-3);
        // -1 LSB: 14-bit two's complement 0x3FFF.
        assert!((gyro_rad_s(0x3FFF, GyroRange::Dps300).to_degrees() + 0.07326).abs() < 1e-9);
        // 1 g = 1000 / 2.522 = 396.5 LSB; 397 LSB = 1001.234 mg = 9.818752 m/s^2.
        assert!((accel_m_s2(397) - 9.818_752).abs() < 1e-5);
        // Temperature: 0 = 25 degC; -1 LSB (0xFFF) = 24.8547 degC; +100 LSB = 39.53 degC.
        assert!((temp_c(0) - 25.0).abs() < 1e-12);
        assert!((temp_c(0x0FFF) - 24.8547).abs() < 1e-9);
        assert!((temp_c(100) - 39.53).abs() < 1e-9);
    }

    #[test]
    fn flag_bits_do_not_leak_into_data() {
        assert_eq!(data14(WORD_ND | WORD_EA | 5), 5);
        assert_eq!(data12(WORD_ND | 0x0800), -2048);
    }

    #[test]
    fn words_roundtrip_within_half_lsb() {
        for x in [-5.0, -0.01, 0.0, 0.3, 5.2] {
            let r = GyroRange::Dps300;
            assert!((gyro_rad_s(gyro_word(x, r), r) - x).abs() <= r.rad_s_per_lsb() / 2.0 + 1e-12);
        }
        assert_eq!(data14(gyro_word(100.0, GyroRange::Dps300)), DATA14_MAX);
        assert!((temp_c(temp_word(31.0)) - 31.0).abs() <= TEMP_C_PER_LSB / 2.0);
    }
}
