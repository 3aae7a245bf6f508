//! Orientation filters (pure). One file per filter; parameters independent of the rate.

pub mod absolute;
pub mod complementary;
pub mod driver;
pub mod kalman;
pub mod mag_gate;
pub mod rest;
pub mod smoother;

pub use complementary::{Complementary, ComplementaryParams};
pub use driver::{FilterDriver, Sample};
pub use kalman::{Kalman, KalmanParams};

use nalgebra::{UnitQuaternion, Vector3};

/// The `filter` parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterKind {
    /// The seed's complementary filter, on quaternions.
    Complementary,
    /// The multiplicative EKF (the default; docs/fusion.md).
    Kalman,
}

impl FilterKind {
    /// The `filter` parameter's values, in the order of [`Self::ALL`].
    pub const NAMES: [&'static str; 2] = ["kalman", "complementary"];
    pub const ALL: [FilterKind; 2] = [FilterKind::Kalman, FilterKind::Complementary];

    /// The `filter` parameter's value for it.
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Complementary => "complementary",
            FilterKind::Kalman => "kalman",
        }
    }

    /// From the parameter's value; an unknown name is `None`.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// Which filter runs, and both filters' parameters (the settings' filter concern).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterConfig {
    pub kind: FilterKind,
    pub complementary: ComplementaryParams,
    /// The Kalman filter's parameters (`kalman_*`; declination shared).
    pub kalman: KalmanParams,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            kind: FilterKind::Kalman,
            complementary: ComplementaryParams::default(),
            kalman: KalmanParams::default(),
        }
    }
}

impl FilterConfig {
    /// The filter `kind` names, with its parameters (the pipeline's, `trifuse filter`'s
    /// and `eval`'s).
    pub fn build(&self) -> Fusion {
        match self.kind {
            FilterKind::Complementary => {
                Fusion::Complementary(Complementary::new(self.complementary))
            }
            FilterKind::Kalman => Fusion::Kalman(Box::new(Kalman::new(self.kalman))),
        }
    }
}

/// The filter the node (by the `filter` parameter) and `trifuse eval` run. Dispatch is a match, not a
/// trait object: the hot loop stays free of indirection.
// One filter per pipeline, never in a collection: the variants' sizes do not matter,
// and the complementary filter's history ring stays inline.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Fusion {
    Complementary(Complementary),
    Kalman(Box<Kalman>),
}

impl Fusion {
    pub fn initialise(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        match self {
            Fusion::Complementary(f) => f.initialise(acc, mag),
            Fusion::Kalman(f) => f.initialise(acc, mag),
        }
    }
    pub fn reset(&mut self) {
        match self {
            Fusion::Complementary(f) => f.reset(),
            Fusion::Kalman(f) => f.reset(),
        }
    }
    /// Starts again after a gap that lost the state, as [`Self::reset`]. A filter that
    /// has no heading from a field (6D), or whose field is gone (`no_field`: the driver
    /// found the magnetometer dead), starts with the heading it held before the gap.
    /// Without a field the heading's reference is the one the filter started on; the
    /// hidden rotation is unknown, and the heading held is the likeliest after it, where
    /// yaw 0 would put the heading back on the first sample's, an error of any size.
    /// With a live field the next field sample gives the heading, as before: keeping
    /// the heading there too cost a complementary trial with a magnet 12 deg
    /// (docs/fusion.md, "Session 17"). The tilt comes from the next force sample.
    pub fn restart_after_gap(&mut self, no_field: bool) {
        let has_field = match self {
            Fusion::Complementary(f) => f.has_field_heading(),
            Fusion::Kalman(f) => f.has_field_heading(),
        };
        let yaw_rad = self
            .orientation()
            .filter(|_| no_field || !has_field)
            .map(|q| q.euler_angles().2)
            .filter(|y| y.is_finite())
            .unwrap_or(0.0);
        match self {
            Fusion::Complementary(f) => f.restart_at_yaw(yaw_rad),
            Fusion::Kalman(f) => f.restart_at_yaw(yaw_rad),
        }
    }
    /// Gyro + accelerometer step; `trust_acc` false for clipped samples (gyro only).
    pub fn update_imu(
        &mut self,
        gyr: &Vector3<f64>,
        acc: &Vector3<f64>,
        dt_s: f64,
        trust_acc: bool,
    ) {
        match self {
            Fusion::Complementary(f) if trust_acc => f.update_imu(gyr, acc, dt_s),
            Fusion::Complementary(f) => f.propagate(gyr, dt_s),
            // The Kalman filter gates a clipped force by its norm and innovation itself.
            Fusion::Kalman(f) => f.update_imu(gyr, acc, dt_s),
        }
    }
    /// Bridges a gap of `gap_s` (`fusion::driver`): the rate along the line from
    /// `gyr_from` to `gyr_to`, and (Kalman) the attitude covariance grown by
    /// `sigma_rad` per axis. Bias, scale and magnetic reference stay.
    pub fn bridge(
        &mut self,
        gyr_from: &Vector3<f64>,
        gyr_to: &Vector3<f64>,
        gap_s: f64,
        sigma_rad: f64,
    ) {
        match self {
            Fusion::Complementary(f) => f.bridge(gyr_from, gyr_to, gap_s, sigma_rad),
            Fusion::Kalman(f) => f.bridge(gyr_from, gyr_to, gap_s, sigma_rad),
        }
    }
    /// The gyro clipped on the last sample (the Kalman filter opens its attitude
    /// covariance; the complementary filter has none).
    pub fn gyro_clipped(&mut self, gyr: &Vector3<f64>, dt_s: f64) {
        if let Fusion::Kalman(f) = self {
            f.gyro_clipped(gyr, dt_s);
        }
    }
    /// Magnetometer step; `age_s` is the sample's latency.
    pub fn update_mag(&mut self, mag: &Vector3<f64>, dt_s: f64, age_s: f64) {
        match self {
            Fusion::Complementary(f) => f.update_mag(mag, dt_s, age_s),
            Fusion::Kalman(f) => f.update_mag(mag, dt_s, age_s),
        }
    }
    pub fn record(&mut self, t_s: f64) {
        if let Fusion::Complementary(f) = self {
            f.record(t_s);
        }
    }
    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        match self {
            Fusion::Complementary(f) => f.orientation(),
            Fusion::Kalman(f) => f.orientation(),
        }
    }
    /// Orientation error covariance about the world (ENU) axes, rad^2, where the filter
    /// has one (Kalman); the complementary filter has none (`orientation_stddev` then).
    pub fn orientation_covariance(&self) -> Option<nalgebra::Matrix3<f64>> {
        match self {
            Fusion::Complementary(_) => None,
            Fusion::Kalman(f) => f.orientation().map(|_| f.orientation_covariance_world()),
        }
    }
    /// The gyro errors the filter estimates in motion, where it does (Kalman): the
    /// bias left after the pipeline's offset, rad/s, and the scale-factor errors.
    pub fn gyro_estimates(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        match self {
            Fusion::Complementary(_) => None,
            Fusion::Kalman(f) => f.orientation().map(|_| (f.bias(), f.gyr_scale())),
        }
    }
    pub fn mag_disturbed(&self) -> bool {
        match self {
            Fusion::Complementary(f) => f.mag_disturbed(),
            Fusion::Kalman(f) => f.mag_disturbed(),
        }
    }
}
