//! Stamps on a board whose clock is off by +-100 ppm (a cheap crystal): the published
//! stamps follow the host's time, not the board's, stay monotonic, and keep the serial
//! latency jitter out. Also: a lost run of frames does not disturb them.

use trifuse::core::board::BoardModel;
use trifuse::core::pipeline::{Pipeline, PipelineConfig};
use trifuse::core::wire::encode_frame;
use trifuse::sim::scenario::by_name;
use trifuse::sim::{Rng, SensorModel, VirtualBoard};

struct Run {
    /// (true sample time, stamp) per output.
    stamps: Vec<(f64, f64)>,
}

/// `seconds` of the standstill scenario with the board clock `ppm` off; each frame
/// arrives 1 ms (line + USB) plus up to 3 ms of jitter after its sample; frames in
/// `drop` never arrive.
fn run(ppm: f64, seconds: f64, drop: std::ops::Range<u64>) -> Run {
    let model = SensorModel {
        clock_ppm: ppm,
        ..SensorModel::default()
    };
    let mut vb = VirtualBoard::new(
        by_name("standstill").expect("scenario"),
        model,
        BoardModel::default(),
        3,
    );
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut rng = Rng::new(11);
    let t0 = 1.7e9;
    let mut stamps = Vec::new();
    for _ in 0..VirtualBoard::frames_for(seconds) {
        let sf = vb.next_frame();
        if drop.contains(&sf.index) {
            continue;
        }
        let recv = t0 + sf.t_s + 1e-3 + 3e-3 * rng.uniform();
        p.push_bytes(&encode_frame(&sf.frame), recv, &mut |o| {
            stamps.push((t0 + sf.t_s, o.time.stamp_s));
        });
    }
    Run { stamps }
}

fn check(r: &Run, label: &str) {
    assert!(
        r.stamps.len() > 50_000,
        "{label}: {} outputs",
        r.stamps.len()
    );
    for w in r.stamps.windows(2) {
        assert!(w[1].1 > w[0].1, "{label}: stamps not monotonic");
    }
    // After the envelope has settled (10 s), the stamp is the sample time plus the
    // 1 ms minimum latency, within the envelope's resolution.
    let settled: Vec<f64> = r
        .stamps
        .iter()
        .filter(|(t, _)| t - r.stamps[0].0 > 10.0)
        .map(|(t, s)| s - t - 1e-3)
        .collect();
    let worst = settled.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    eprintln!(
        "{label}: worst stamp error {:.1} us over {} samples",
        worst * 1e6,
        settled.len()
    );
    assert!(
        worst < 0.3e-3,
        "{label}: stamp error {worst} s (3 ms of jitter injected)"
    );
    // The stamp rate is the host's: over the settled span the stamps advance by the true
    // time, not by the board's (which is 100 ppm = 6 ms per minute off).
    let (a, b) = (r.stamps[r.stamps.len() / 4], r.stamps[r.stamps.len() - 1]);
    let rate_ppm = ((b.1 - a.1) / (b.0 - a.0) - 1.0) * 1e6;
    eprintln!("{label}: stamp rate {rate_ppm:+.2} ppm vs host");
    assert!(
        rate_ppm.abs() < 5.0,
        "{label}: stamps drift {rate_ppm} ppm from host time"
    );
}

#[test]
fn a_clock_100_ppm_fast_is_tracked() {
    check(&run(100.0, 80.0, 0..0), "+100 ppm");
}

#[test]
fn a_clock_100_ppm_slow_is_tracked() {
    check(&run(-100.0, 80.0, 0..0), "-100 ppm");
}

#[test]
fn lost_frames_do_not_disturb_the_stamps() {
    // 0.2 s of frames lost at 30 s (beyond the 0.1 s gap that restarts the filter).
    check(&run(100.0, 80.0, 24_576..24_740), "+100 ppm with a gap");
}
