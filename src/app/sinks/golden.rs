//! The golden comparator as a run-loop sink: each replayed output message, encoded to
//! CDR, against the recorded one at the same place (replay with the bag's parameters
//! reproduces them byte for byte). The order is the catalogue's, as the recorder writes.
//! The recorded ones stream in with the bag (`sources/bag.rs`), each dropped once
//! compared.

use crate::app::report::RunReport;
use crate::app::sink::{Sample, Sink, SinkError};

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

/// Where the recorded outputs come from, in the recorder's order.
pub trait RecordedOutputs {
    fn next_output(&mut self) -> Option<Vec<u8>>;
    /// How many there are (read when the run has ended).
    fn total(&self) -> u64;
    /// Takes back an output's buffer once compared.
    fn recycle(&mut self, _: Vec<u8>) {}
}

/// The replay's bag feed (`sources/bag.rs`), shared with the source.
impl RecordedOutputs for std::rc::Rc<std::cell::RefCell<crate::app::sources::bag::BagFeed>> {
    fn next_output(&mut self) -> Option<Vec<u8>> {
        self.borrow_mut().next_output()
    }

    fn total(&self) -> u64 {
        self.borrow().outputs_total()
    }

    fn recycle(&mut self, v: Vec<u8>) {
        self.borrow_mut().recycle(v);
    }
}

pub struct GoldenComparator<R: RecordedOutputs> {
    recorded: R,
    golden: Golden,
}

impl<R: RecordedOutputs> GoldenComparator<R> {
    pub fn new(recorded: R) -> Self {
        GoldenComparator {
            golden: Golden::default(),
            recorded,
        }
    }
}

impl<R: RecordedOutputs> Sink for GoldenComparator<R> {
    fn name(&self) -> &'static str {
        "golden comparator"
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), SinkError> {
        let (g, recorded) = (&mut self.golden, &mut self.recorded);
        s.recorded_cdr(|topic, cdr, _| {
            let i = g.replayed;
            g.replayed += 1;
            let r = recorded.next_output();
            match &r {
                Some(r) if r == cdr => g.identical += 1,
                _ => {
                    g.first_difference
                        .get_or_insert((i, topic.name.to_string()));
                }
            }
            if let Some(r) = r {
                recorded.recycle(r);
            }
            Ok::<(), std::convert::Infallible>(())
        })
        .unwrap_or_else(|never| match never {});
        Ok(())
    }

    fn report(&self, r: &mut RunReport) {
        let mut g = self.golden.clone();
        g.recorded = self.recorded.total();
        r.put(g);
    }
}
