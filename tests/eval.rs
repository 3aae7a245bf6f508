//! `trifuse eval` on real data with ground truth (BROAD trials in ../shared/data/broad):
//! the JSON report's shape, the export and the plots, and a regression bound for the
//! seed's complementary filter on two undisturbed trials (measured 2.24 and 2.12 deg).

use std::path::PathBuf;
use std::process::Command;

fn broad(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/broad")
        .join(name)
}

#[test]
fn eval_reports_json_exports_and_plots() {
    let trials = [
        broad("01_undisturbed_slow_rotation_A.csv.gz"),
        broad("10_undisturbed_slow_translation_A.csv.gz"),
    ];
    assert!(
        trials.iter().all(|t| t.exists()),
        "BROAD trials not found beside the repository (../shared)"
    );
    let dir = std::env::temp_dir().join(format!("trifuse-eval-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(["eval", "--json", "--plots"])
        .arg(dir.join("plots"))
        .arg("--export")
        .arg(dir.join("export"))
        .args(&trials)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8_lossy(&out.stdout);
    for key in [
        "\"filter\":\"complementary\"",
        "\"six_d\":false",
        "\"trials\":[",
        "\"name\":\"01_undisturbed_slow_rotation_A\"",
        "\"total_deg\":",
        "\"heading_deg\":",
        "\"inclination_deg\":",
        "\"mean_total_deg\":",
    ] {
        assert!(json.contains(key), "{key} missing in {json}");
    }
    let mean: f64 = json
        .rsplit("\"mean_total_deg\":")
        .next()
        .unwrap()
        .trim_end()
        .trim_end_matches('}')
        .parse()
        .unwrap();
    assert!(
        mean <= 2.4,
        "complementary filter regressed on BROAD 01/10: {mean} deg (measured 2.18)"
    );
    // Export: a header and one row per input sample.
    let csv =
        std::fs::read_to_string(dir.join("export/01_undisturbed_slow_rotation_A.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("w,x,y,z"));
    let rows = lines.count();
    let n = flate2::read::GzDecoder::new(std::fs::File::open(&trials[0]).unwrap());
    let inputs = std::io::BufRead::lines(std::io::BufReader::new(n)).count() - 2;
    assert_eq!(rows, inputs);
    assert!(
        std::fs::read_to_string(dir.join("plots/10_undisturbed_slow_translation_A.svg"))
            .unwrap()
            .contains("<polyline")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_trial_files_are_named() {
    let dir = std::env::temp_dir().join(format!("trifuse-evalbad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("broken.csv");
    std::fs::write(&f, "not,a,trial\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .arg("eval")
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1) && err.contains("broken.csv") && err.contains("line 1"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn kalman_filter_regression_on_two_broad_trials() {
    // A fast translation (15) and an attached magnet (33), 9D and 6D. Measured with the
    // defaults (docs/fusion.md, session 3): 9D 2.15 and 1.32 deg (VQF 2.31, 3.75), 6D
    // 1.65 and 1.13 deg (VQF 1.51, 2.31). Bounds: measured + 0.1 deg.
    let trials = [
        broad("15_undisturbed_fast_translation_A.csv.gz"),
        broad("33_disturbed_attached_magnet_2cm.csv.gz"),
    ];
    let run = |six_d: bool| -> Vec<f64> {
        let mut c = Command::new(env!("CARGO_BIN_EXE_trifuse"));
        c.args(["eval", "--filter", "kalman", "--json"]);
        if six_d {
            c.arg("--6d");
        }
        let out = c.args(&trials).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(json.contains("\"filter\":\"kalman\""), "{json}");
        json.split("\"total_deg\":")
            .skip(1)
            .map(|s| s.split(',').next().unwrap().parse().unwrap())
            .collect()
    };
    for (six_d, bounds) in [(false, [2.25, 1.42]), (true, [1.75, 1.23])] {
        let got = run(six_d);
        assert_eq!(got.len(), 2);
        for (g, b) in got.iter().zip(bounds) {
            assert!(
                *g <= b,
                "Kalman filter regressed (6D {six_d}): {got:?} vs bounds {bounds:?}"
            );
        }
    }
}

/// The Kalman filter's parameters are densities and time constants, so a trial taken at
/// a third of its rate scores the same. The slower trial is what an IMU at 95 Hz would
/// send: each gyro sample the rotation of its three fine samples (delta angle, so no
/// coning error enters), the accelerometer and magnetometer the block's last sample (a
/// block mean would lag by a sample and a half).
#[test]
fn kalman_scores_do_not_depend_on_the_sample_rate() {
    use nalgebra::UnitQuaternion;
    use trifuse::eval::{estimate, score, FilterChoice};
    use trifuse::fusion::KalmanParams;
    for name in [
        "08_undisturbed_fast_rotation_with_breaks_A.csv.gz",
        "33_disturbed_attached_magnet_2cm.csv.gz",
    ] {
        let fine = trifuse::trial::load(&broad(name)).unwrap();
        let dt = 1.0 / fine.rate_hz;
        let mut coarse = trifuse::trial::Trial {
            rate_hz: fine.rate_hz / 3.0,
            samples: Vec::new(),
            ..fine.clone()
        };
        for block in fine.samples.chunks_exact(3) {
            let q = block.iter().fold(UnitQuaternion::identity(), |q, s| {
                q * UnitQuaternion::from_scaled_axis(s.gyr_rad_s * dt)
            });
            let mut s = block[2];
            s.gyr_rad_s = q.scaled_axis() / (3.0 * dt);
            coarse.samples.push(s);
        }
        for six_d in [false, true] {
            let f = FilterChoice::Kalman(KalmanParams::default());
            let a = score(&fine, &estimate(&fine, f, six_d), six_d).total_deg;
            let b = score(&coarse, &estimate(&coarse, f, six_d), six_d).total_deg;
            eprintln!("{name} 6D {six_d}: {a:.3} deg at 285.7 Hz, {b:.3} deg at 95.2 Hz");
            assert!(
                (a - b).abs() < 0.1 * a.max(1.0),
                "{name} (6D {six_d}): {a} deg at the full rate, {b} at a third"
            );
        }
    }
}
