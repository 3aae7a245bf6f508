//! The golden comparator as a run-loop sink: each replayed output message, encoded to
//! CDR, against the recorded one at the same place (replay with the bag's parameters
//! reproduces them byte for byte). The order is the catalogue's, as the recorder writes.

use crate::app::report::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};
use crate::iface::cdr::CdrEncode;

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
}

impl Sink for GoldenComparator<'_> {
    fn name(&self) -> &'static str {
        "golden comparator"
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        for (topic, msg) in s.messages.recorded() {
            msg.encode_into(&mut self.cdr_buf);
            let g = &mut self.golden;
            let i = g.replayed as usize;
            g.replayed += 1;
            match self.recorded.get(i) {
                Some(r) if *r == self.cdr_buf.as_slice() => g.identical += 1,
                _ => {
                    g.first_difference
                        .get_or_insert((i as u64, topic.name.to_string()));
                }
            }
        }
        Ok(())
    }

    fn report(&self, r: &mut RunReport) {
        r.put(self.golden.clone());
    }
}
