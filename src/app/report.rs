//! What a run did: the loop's own figures, and each sink's part (`Sink::report`), kept
//! by type so the report knows no sink: a configuration asks for the part of the sink it
//! chose (`report.part::<Golden>()`).

use crate::core::output::PipelineStats;
use nalgebra::Vector3;
use std::any::Any;

#[derive(Debug, Default)]
pub struct RunReport {
    pub stats: PipelineStats,
    pub samples: u64,
    pub reconnects: u64,
    /// The sinks the run went on without, a line each (a recording that failed).
    pub sink_failures: Vec<String>,
    /// Gyro offset the pipeline ended with, rad/s.
    pub gyro_offset_rad_s: Option<Vector3<f64>>,
    /// Wall time of the loop, s (the set-up before it and the sinks' finishing after it
    /// are not included).
    pub process_s: f64,
    /// The sinks' parts, one per type ([`RunReport::put`]).
    pub parts: Parts,
}

/// The sinks' parts of a report, kept by type.
#[derive(Default)]
pub struct Parts(Vec<Box<dyn Any>>);

impl std::fmt::Debug for Parts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} parts", self.0.len())
    }
}

impl RunReport {
    /// Adds a sink's part; one of the same type is replaced.
    pub fn put<T: Any>(&mut self, part: T) {
        self.parts.0.retain(|p| !p.is::<T>());
        self.parts.0.push(Box::new(part));
    }

    /// The part of type `T`, if a sink of the run gave one.
    pub fn part<T: Any>(&self) -> Option<&T> {
        self.parts.0.iter().find_map(|p| p.downcast_ref::<T>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_kept_by_type_and_replaced() {
        #[derive(Debug, PartialEq)]
        struct A(u32);
        #[derive(Debug, PartialEq)]
        struct B(&'static str);
        let mut r = RunReport::default();
        assert_eq!(r.part::<A>(), None);
        r.put(A(1));
        r.put(B("x"));
        r.put(A(2));
        assert_eq!(r.part::<A>(), Some(&A(2)));
        assert_eq!(r.part::<B>(), Some(&B("x")));
    }
}
