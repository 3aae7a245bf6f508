//! The golden comparator as a run-loop sink: each replayed output message, encoded to
//! CDR, against the recorded one at the same place (replay with the bag's parameters
//! reproduces them byte for byte).

use crate::app::run_loop::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};
use crate::ros::cdr::CdrEncode;

/// Comparison of the replayed outputs with the recorded ones.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Golden {
    pub recorded: u64,
    pub replayed: u64,
    pub identical: u64,
    /// First differing message: (index, topic).
    pub first_difference: Option<(u64, String)>,
}

impl Golden {
    pub fn is_exact(&self) -> bool {
        self.recorded == self.replayed
            && self.identical == self.recorded
            && self.first_difference.is_none()
    }
}

pub struct GoldenComparator<'a> {
    /// The recorded output messages' CDR, in the recorder's order (borrowed from the
    /// bag read before the run: nothing is copied or freed while it runs).
    recorded: Vec<&'a [u8]>,
    golden: Golden,
    cdr_buf: Vec<u8>,
}

impl<'a> GoldenComparator<'a> {
    pub fn new(recorded: Vec<&'a [u8]>) -> Self {
        GoldenComparator {
            golden: Golden {
                recorded: recorded.len() as u64,
                ..Golden::default()
            },
            recorded,
            cdr_buf: Vec::with_capacity(1024),
        }
    }

    fn check(&mut self, topic: &str, msg: &dyn CdrEncode) {
        msg.encode_into(&mut self.cdr_buf);
        let g = &mut self.golden;
        let i = g.replayed as usize;
        g.replayed += 1;
        match self.recorded.get(i) {
            Some(r) if *r == self.cdr_buf.as_slice() => g.identical += 1,
            _ => {
                g.first_difference
                    .get_or_insert((i as u64, topic.to_string()));
            }
        }
    }
}

impl Sink for GoldenComparator<'_> {
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        let m = s.messages;
        // The recorder's order: data_raw, data, mag, temperature, diagnostics.
        self.check("imu/data_raw", &m.imu_raw);
        if let Some(i) = &m.imu {
            self.check("imu/data", i);
        }
        if let Some(mg) = &m.mag {
            self.check("imu/mag", mg);
        }
        if let Some(t) = &m.temperature {
            self.check("imu/temperature", t);
        }
        if let Some(d) = &m.diagnostics {
            self.check("diagnostics", d);
        }
        Ok(())
    }

    fn report(&self, r: &mut RunReport) {
        r.golden = Some(self.golden.clone());
    }
}
