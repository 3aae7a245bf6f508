//! Device sample clock -> host time.
//!
//! The board stamps each sample with a 32-bit tick counter; the host receives it some
//! variable latency later. The latency has a hard lower bound (line time of one frame),
//! so the offset `receive - device` is tracked by its lower envelope: it follows any
//! sample that arrives earlier than predicted at once, and otherwise rises slowly
//! (`max_drift_ppm`) so a clock that runs slow or fast is followed too. The stamp is
//! `device + offset`: the latency jitter of the USB/serial path does not reach it.

use crate::core::wire::SAMPLE_CLOCK_HZ;

/// Which clock the published stamps come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimestampSource {
    /// Device sample clock mapped to host time (default).
    Device,
    /// Host time when the frame's last byte was read.
    Receive,
}

#[derive(Debug, Clone)]
pub struct ClockMapper {
    source: TimestampSource,
    /// Largest clock-rate difference followed, parts per million.
    max_drift_ppm: f64,
    last_ticks: Option<u32>,
    device_ticks: u64,
    offset_s: Option<f64>,
    last_device_s: f64,
    last_stamp_s: f64,
    clock_jumps: u64,
    host_jumps: u64,
    host_behind: bool,
    ticks_per_frame: Option<f64>,
    rejected_in_a_row: u32,
}

/// A receive-minus-device offset that moves by more than this means the host clock jumped.
const HOST_JUMP_S: f64 = 1.0;

/// Device and host time of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleTime {
    /// Seconds since the first sample, by the device clock.
    pub device_s: f64,
    /// Device clock advance since the previous sample, s.
    pub dt_s: f64,
    /// Best estimate of when the sample was taken, host clock, s.
    pub stamp_s: f64,
}

impl ClockMapper {
    pub fn new(source: TimestampSource, max_drift_ppm: f64) -> Self {
        ClockMapper {
            source,
            max_drift_ppm,
            last_ticks: None,
            device_ticks: 0,
            offset_s: None,
            last_device_s: 0.0,
            last_stamp_s: f64::NEG_INFINITY,
            clock_jumps: 0,
            host_jumps: 0,
            host_behind: false,
            ticks_per_frame: None,
            rejected_in_a_row: 0,
        }
    }

    /// Forget the device clock (reconnect or board restart); stamps stay monotonic.
    pub fn reset(&mut self) {
        self.last_ticks = None;
        self.offset_s = None;
        self.ticks_per_frame = None;
    }

    /// Host clock steps of more than 1 s seen.
    pub fn host_jumps(&self) -> u64 {
        self.host_jumps
    }

    /// Device clock jumps seen (steps that disagreed with the frame counter).
    pub fn clock_jumps(&self) -> u64 {
        self.clock_jumps
    }

    /// Maps one sample. `frames_advanced` is the frame-counter step since the previous
    /// sample (1 normally, more after lost frames). The clock ticks per frame are learned
    /// (the board's rate is a firmware setting); a clock step that disagrees with the
    /// counter's by more than 10 % (a jump back or forward, a corrupt clock) is replaced
    /// by the counter's step and counted. After 50 such steps in a row the new step is
    /// taken as the board's new rate.
    pub fn map(&mut self, ticks: u32, frames_advanced: u64, receive_s: f64) -> SampleTime {
        let step = match (self.last_ticks, frames_advanced) {
            (Some(last), n) if n > 0 => {
                let s = f64::from(ticks.wrapping_sub(last));
                let tpf = *self.ticks_per_frame.get_or_insert(s / n as f64);
                let expected = tpf * n as f64;
                if (s - expected).abs() > 0.1 * expected + 0.5 * tpf {
                    self.clock_jumps += 1;
                    self.rejected_in_a_row += 1;
                    if self.rejected_in_a_row >= 50 {
                        self.ticks_per_frame = Some(s / n as f64);
                        self.rejected_in_a_row = 0;
                    }
                    expected.round() as u64
                } else {
                    self.rejected_in_a_row = 0;
                    // Slow average: follows a drifting rate, not the jitter of one step.
                    self.ticks_per_frame = Some(tpf + 0.01 * (s / n as f64 - tpf));
                    s as u64
                }
            }
            _ => 0,
        };
        self.last_ticks = Some(ticks);
        self.device_ticks += step;
        let device_s = self.device_ticks as f64 / f64::from(SAMPLE_CLOCK_HZ);
        let dt_s = device_s - self.last_device_s;
        self.last_device_s = device_s;
        let raw = receive_s - device_s;
        let offset = match self.offset_s {
            // The host clock was stepped forward (NTP, a user): follow it.
            Some(o) if raw - o > HOST_JUMP_S => {
                self.host_jumps += 1;
                self.host_behind = false;
                raw
            }
            // Stepped back: stamps must stay monotonic, so keep the old timeline (the
            // stamps then run ahead of the host clock by the step; flagged).
            Some(o) if o - raw > HOST_JUMP_S => {
                if !self.host_behind {
                    self.host_jumps += 1;
                    self.host_behind = true;
                }
                o
            }
            Some(o) => (o + dt_s * self.max_drift_ppm * 1e-6).min(raw),
            None => raw,
        };
        self.offset_s = Some(offset);
        let stamp = match self.source {
            TimestampSource::Device => device_s + offset,
            TimestampSource::Receive => receive_s,
        };
        // Monotonic by construction of the envelope, but a reset may step back: clamp.
        // next_up: at today's epoch seconds a 1 ns increment is below f64 resolution.
        let stamp_s = stamp.max((self.last_stamp_s + 1e-9).max(self.last_stamp_s.next_up()));
        self.last_stamp_s = stamp_s;
        SampleTime {
            device_s,
            dt_s,
            stamp_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::rng::Rng;

    #[test]
    fn jitter_is_filtered_and_stamps_monotonic() {
        let mut c = ClockMapper::new(TimestampSource::Device, 200.0);
        let mut r = Rng::new(5);
        let period = 2250u32;
        let mut prev = f64::NEG_INFINITY;
        let mut worst: f64 = 0.0;
        for k in 0..20_000u32 {
            let true_t = 100.0 + f64::from(k) * period as f64 / f64::from(SAMPLE_CLOCK_HZ);
            // 1 ms minimum latency plus up to 4 ms of jitter.
            let recv = true_t + 1e-3 + 4e-3 * r.uniform();
            let st = c.map(
                k.wrapping_mul(period).wrapping_add(u32::MAX - 5000),
                1,
                recv,
            );
            assert!(st.stamp_s > prev);
            prev = st.stamp_s;
            if k > 2000 {
                worst = worst.max((st.stamp_s - (true_t + 1e-3)).abs());
            }
        }
        assert!(worst < 0.3e-3, "stamp error {worst}");
        assert_eq!(c.clock_jumps(), 0);
    }

    #[test]
    fn device_and_host_clock_jumps_are_absorbed() {
        let mut c = ClockMapper::new(TimestampSource::Device, 200.0);
        let dt = 1.0 / 819.2;
        let mut prev = f64::NEG_INFINITY;
        let mut ticks = 0u32;
        for k in 0..3000u32 {
            ticks = match k {
                1000 => ticks.wrapping_sub(5_000_000), // board clock jumps back
                2000 => ticks.wrapping_add(90_000_000), // and forward 49 s
                _ => ticks.wrapping_add(2250),
            };
            let host = 50.0 + f64::from(k) * dt - if k >= 2500 { 30.0 } else { 0.0 }
                + if k >= 2800 { 60.0 } else { 0.0 };
            let st = c.map(ticks, u64::from(k > 0), host + 0.001);
            assert!(st.stamp_s > prev, "not monotonic at {k}");
            assert!(
                (st.dt_s - if k > 0 { dt } else { 0.0 }).abs() < 1e-6,
                "dt {} at {k}",
                st.dt_s
            );
            // Back step held (stamps stay on the old timeline), forward step followed.
            if k == 2700 {
                assert!((st.stamp_s - (50.0 + 2700.0 * dt + 0.001)).abs() < 0.01);
            }
            if k == 2999 {
                assert!((st.stamp_s - (host + 0.001)).abs() < 0.01);
            }
            prev = st.stamp_s;
        }
        assert_eq!(c.clock_jumps(), 2);
        assert_eq!(c.host_jumps(), 2);
    }
}
