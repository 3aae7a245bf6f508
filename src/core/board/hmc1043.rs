//! HMC1043 bridges read through an in-amp and the AD7706 ADC, with SET/RESET flipping.
//!
//! After a SET pulse a bridge reads `Vset = OS + H`, after RESET `Vrst = OS - H`
//! (Honeywell HMC1001/2 datasheet, AN213). So the offset `OS = (Vset + Vrst)/2` holds the
//! bridge, in-amp and ADC offsets and their temperature drift, and the field term is
//! `H = (Vset - Vrst)/2`. ADC mapping (AD7706, bipolar, offset binary):
//! `V_adc = (code - 32768)/32768 * VREF/G_pga`; bridge voltage `V_adc / G_ia`.

/// Frames per magnetometer sample: six AD7706 conversions with settling take about 40 ms
/// (board.md section 3), so the board completes one every 33 frames (24.8 Hz).
pub const FRAMES_PER_MAG: u64 = 33;

/// Age of a magnetometer sample when its frame is sent: the six conversions are spread
/// over the cycle, so the field is effectively that of mid-cycle (16 frames, 19.5 ms).
pub const MAG_LATENCY_FRAMES: u64 = FRAMES_PER_MAG / 2;

use serde::{Deserialize, Serialize};

/// Analogue chain from bridge to ADC code. Defaults follow ../shared/docs/board.md
/// section 3 ("gain suggestion"): 7.6 nT per LSB.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MagChain {
    /// AD7706 reference voltage, V. Default 2.5.
    pub vref_v: f64,
    /// AD7706 PGA gain (1..128, powers of two). Default 1.
    pub pga_gain: f64,
    /// Instrumentation-amplifier gain. Default 200.
    pub inamp_gain: f64,
    /// Bridge supply voltage, V. Default 5.0.
    pub bridge_supply_v: f64,
    /// Bridge sensitivity, mV per V of supply per gauss [U: HMC1043 datasheet not reached].
    /// Default 1.0.
    pub sensitivity_mv_per_v_per_gauss: f64,
}

impl Default for MagChain {
    fn default() -> Self {
        MagChain {
            vref_v: 2.5,
            pga_gain: 1.0,
            inamp_gain: 200.0,
            bridge_supply_v: 5.0,
            sensitivity_mv_per_v_per_gauss: 1.0,
        }
    }
}

/// Gauss to tesla.
const TESLA_PER_GAUSS: f64 = 1e-4;

impl MagChain {
    /// Bridge voltage (V) for an ADC code.
    pub fn bridge_v(&self, code: u16) -> f64 {
        (f64::from(code) - 32768.0) / 32768.0 * self.vref_v / self.pga_gain / self.inamp_gain
    }
    /// Volts of bridge output per tesla.
    pub fn v_per_tesla(&self) -> f64 {
        self.sensitivity_mv_per_v_per_gauss * 1e-3 * self.bridge_supply_v / TESLA_PER_GAUSS
    }
    /// Field (T) and offset (V, at the bridge) from one SET and one RESET code.
    pub fn field_and_offset(&self, set: u16, reset: u16) -> (f64, f64) {
        let vs = self.bridge_v(set);
        let vr = self.bridge_v(reset);
        ((vs - vr) / 2.0 / self.v_per_tesla(), (vs + vr) / 2.0)
    }
    /// Board side (virtual board): the ADC code for a bridge voltage, clamped to the rails.
    pub fn code(&self, bridge_v: f64) -> u16 {
        let c = bridge_v * self.inamp_gain * self.pga_gain / self.vref_v * 32768.0 + 32768.0;
        c.round().clamp(0.0, 65535.0) as u16
    }
    /// Tesla per LSB of the field term (resolution).
    pub fn tesla_per_lsb(&self) -> f64 {
        self.vref_v / self.pga_gain / self.inamp_gain / 32768.0 / self.v_per_tesla()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datasheet_gain_example() {
        let m = MagChain::default();
        // board.md: G_total 200, VREF 2.5 V: 0.381 uV/LSB and 7.6 nT/LSB.
        assert!((m.bridge_v(32769) - 0.381_47e-6).abs() < 1e-10);
        assert!((m.tesla_per_lsb() * 1e9 - 7.629).abs() < 1e-3);
        // 65 uT -> 3.25 mV at the bridge (board.md: "matches the paper's ~3 mV").
        assert!((65e-6 * m.v_per_tesla() - 3.25e-3).abs() < 1e-12);
    }

    #[test]
    fn set_reset_cancels_offset() {
        let m = MagChain::default();
        let (h, os) = (20e-6 * m.v_per_tesla(), 2.1e-3);
        let (b, off) = m.field_and_offset(m.code(os + h), m.code(os - h));
        assert!((b - 20e-6).abs() < m.tesla_per_lsb());
        assert!((off - os).abs() < 1e-6);
    }
}
