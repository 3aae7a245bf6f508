//! Orientation filters (pure). One file per filter; parameters independent of the rate.

pub mod absolute;
pub mod complementary;
pub mod kalman;

pub use complementary::{Complementary, ComplementaryParams};
pub use kalman::{Kalman, KalmanParams};
