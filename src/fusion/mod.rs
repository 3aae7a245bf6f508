//! Orientation filters (pure). One file per filter; parameters independent of the rate.

pub mod absolute;
pub mod complementary;

pub use complementary::{Complementary, ComplementaryParams};
