//! The offline smoother over a long recording (issue: a 1 h recording at 819.2 Hz in
//! under a minute on one core, in bounded memory). Streams synthetic samples of a body
//! turning and tilting (exact rates plus ADIS16350-like noise, a field sample every 33
//! frames) through `fusion::smoother::Smoother`, one thread, and prints
//! `SMOOTH hours=.. samples=.. secs=.. ns_per_sample=.. hwm_mib=..` (peak RSS, VmHWM).
//! Usage: `cargo bench --bench smoother [-- HOURS]` (default 1); under `cargo test` (no
//! `--bench`) a 60 s smoke run.

use nalgebra::{UnitQuaternion, Vector3};
use trifuse::core::fusion::smoother::{SmoothInput, Smoother};
use trifuse::core::fusion::KalmanParams;

fn hwm_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let bench = std::env::args().any(|a| a == "--bench");
    let hours: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(1.0);
    let secs = if bench { hours * 3600.0 } else { 60.0 };
    let rate = 819.2;
    let n = (secs * rate) as u64;
    let mut rng = trifuse::sim::Rng::new(7);
    let g = Vector3::new(0.0, 0.0, 9.81);
    let b = Vector3::new(0.0, 20e-6, -40e-6);
    let mut sm = Smoother::new(KalmanParams::default());
    let mut q = UnitQuaternion::identity();
    let mut outputs = 0u64;
    let start = std::time::Instant::now();
    for k in 0..n {
        let t = k as f64 / rate;
        let w = Vector3::new(
            0.6 * (0.31 * t).sin(),
            0.5 * (0.23 * t).cos(),
            0.4 * (0.05 * t).sin(),
        );
        q *= UnitQuaternion::from_scaled_axis(w / rate);
        let mut noise = |s: f64| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * s;
        let s = SmoothInput {
            t_s: t,
            gyr_rad_s: w + noise(0.0105),
            acc_m_s2: q.inverse() * g + noise(0.343),
            mag_t: (k % 33 == 0).then(|| (q.inverse() * b + noise(1e-7), 0.0)),
        };
        outputs += sm.push(s).len() as u64;
    }
    outputs += sm.finish().len() as u64;
    let took = start.elapsed().as_secs_f64();
    assert_eq!(outputs, n, "one output per sample");
    println!(
        "SMOOTH hours={:.3} samples={n} secs={took:.2} ns_per_sample={:.0} hwm_mib={:.1}",
        secs / 3600.0,
        took / n as f64 * 1e9,
        hwm_mib()
    );
}
