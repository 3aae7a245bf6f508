//! Device sample clock -> host time.
//!
//! The board stamps each sample with a 32-bit tick counter; the host receives it some
//! variable latency later. The latency has a hard lower bound (line time of one frame),
//! so the offset `receive - device` is tracked by its lower envelope: it follows any
//! sample that arrives earlier than predicted at once, and otherwise rises slowly
//! (`max_drift_ppm`) so a clock that runs slow or fast is followed too. The stamp is
//! `device + offset`: the latency jitter of the USB/serial path does not reach it.

use crate::wire::SAMPLE_CLOCK_HZ;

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
}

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
        }
    }

    /// Forget the device clock (reconnect or board restart); stamps stay monotonic.
    pub fn reset(&mut self) {
        self.last_ticks = None;
        self.offset_s = None;
    }

    pub fn map(&mut self, ticks: u32, receive_s: f64) -> SampleTime {
        let step = match self.last_ticks {
            Some(last) => ticks.wrapping_sub(last),
            None => 0,
        };
        self.last_ticks = Some(ticks);
        self.device_ticks += u64::from(step);
        let device_s = self.device_ticks as f64 / f64::from(SAMPLE_CLOCK_HZ);
        let dt_s = device_s - self.last_device_s;
        self.last_device_s = device_s;
        let raw = receive_s - device_s;
        let offset = match self.offset_s {
            Some(o) => (o + dt_s * self.max_drift_ppm * 1e-6).min(raw),
            None => raw,
        };
        self.offset_s = Some(offset);
        let stamp = match self.source {
            TimestampSource::Device => device_s + offset,
            TimestampSource::Receive => receive_s,
        };
        // Monotonic by construction of the envelope, but a reset may step back: clamp.
        let stamp_s = stamp.max(self.last_stamp_s + 1e-9);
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
    use crate::sim::Rng;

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
            let st = c.map(k.wrapping_mul(period).wrapping_add(u32::MAX - 5000), recv);
            assert!(st.stamp_s > prev);
            prev = st.stamp_s;
            if k > 2000 {
                worst = worst.max((st.stamp_s - (true_t + 1e-3)).abs());
            }
        }
        assert!(worst < 0.3e-3, "stamp error {worst}");
    }
}
