//! The datasets beyond BROAD (issue 27), on the excerpts the suite carries
//! (tests/data/tyrex: three phones, three IMUs and rates; the full tables are
//! scripts/eval_datasets.sh's). The Rasteiro robot-arm set is not redistributed (its
//! licence terms conflict: docs/datasets.md), so it runs only in the script.

use std::path::PathBuf;
use std::process::Command;

/// The running-hand excerpt has a test of its own.
const RUNNING: &str = "Jakob_iPhone4S_NoDist_RunningHand";

/// The three excerpts of the regression bounds (one per phone).
fn tyrex() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/tyrex");
    let mut f: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".csv.gz"))
        .filter(|p| !p.to_string_lossy().contains(RUNNING))
        .collect();
    f.sort();
    assert_eq!(f.len(), 3, "{f:?}");
    f
}

/// A phone in a running hand (2 g of mean force, up to 400 deg/s) starts 53 deg off in
/// tilt: its first sample is no gravity. The low-passed force then stays outside the
/// norm gate; until session 10 it was rejected for the whole trial and the tilt stayed
/// 42 deg off (6D 42.8 deg on this excerpt). Used after two low-pass time constants,
/// with the low-pass turned along with the corrections, it brings the excerpt to 18.4
/// deg (bound: + 10 %; VQF 14.7 on it, which never gates its force). In 9D the field's
/// reference is taken again once the tilt is corrected: 47.3 -> 28.1 deg (VQF 32.3).
#[test]
fn a_running_phone_recovers_its_tilt() {
    let f = vec![PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/tyrex")
        .join(format!("{RUNNING}.csv.gz"))];
    let six = mean(&eval(&f, true, None));
    let nine = mean(&eval(&f, false, None));
    eprintln!("running hand: 6D {six:.2}, 9D {nine:.2} deg");
    assert!(six <= 1.1 * 18.36, "6D {six}");
    assert!(nine <= 1.1 * 28.08, "9D {nine}");
}

/// `trifuse eval --json` (Kalman, defaults unless `params` is a parameter file's
/// text): the per-trial total RMSE, by name.
fn eval(files: &[PathBuf], six_d: bool, params: Option<&str>) -> Vec<(String, f64)> {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trifuse"));
    c.args(["eval", "--json", "--filter", "kalman"]);
    if six_d {
        c.arg("--6d");
    }
    // One file per call: the tests of this binary run in parallel in one process.
    static CALLS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = std::env::temp_dir().join(format!("trifuse-ds-{}-{call}.yaml", std::process::id()));
    if let Some(text) = params {
        std::fs::write(&tmp, text).unwrap();
        c.arg("--params-file").arg(&tmp);
    }
    let out = c.args(files).output().unwrap();
    let _ = std::fs::remove_file(&tmp);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_yaml::Value = serde_yaml::from_slice(&out.stdout).unwrap();
    j["trials"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["name"].as_str().unwrap().to_string(),
                t["total_deg"].as_f64().unwrap(),
            )
        })
        .collect()
}

fn mean(v: &[(String, f64)]) -> f64 {
    v.iter().map(|x| x.1).sum::<f64>() / v.len() as f64
}

/// Regression bounds on each excerpt (measured in session 8 + 10 %): 9D iPhone 5 AR
/// 5.84, Nexus 5 texting 4.77, iPhone 4S swinging 17.32; 6D 3.56, 3.41, 4.04 deg.
#[test]
fn phone_excerpts_score_within_their_bounds() {
    let files = tyrex();
    for (six_d, bounds) in [(false, [5.84, 4.77, 17.32]), (true, [3.56, 3.41, 4.04])] {
        let got = eval(&files, six_d, None);
        eprintln!("6D {six_d}: {got:?}");
        for ((name, g), b) in got.iter().zip(bounds) {
            assert!(*g <= 1.1 * b, "6D {six_d} {name}: {g} deg against {b}");
        }
    }
}

/// A phone swung by the arm accelerates across gravity: the shaking test on the whole
/// force vector keeps the bias from learning it (6D 4.0 deg on the excerpt); without
/// the test the heading drifts.
#[test]
fn a_swinging_phone_keeps_its_heading_in_6d() {
    let files: Vec<PathBuf> = tyrex()
        .into_iter()
        .filter(|p| p.to_string_lossy().contains("Swinging"))
        .collect();
    let with = mean(&eval(&files, true, None));
    let without = mean(&eval(
        &files,
        true,
        Some("/**:\n  ros__parameters:\n    kalman_bias_acc_max_m_s2: 0.0\n"),
    ));
    eprintln!("swinging 6D: {with:.2} deg, without the shaking test {without:.2} deg");
    assert!(with < 4.5 && without > 1.5 * with, "{with} / {without}");
}

/// VQF (Python `vqf`, defaults) on the same excerpts in the same run: the Kalman filter
/// is not behind it on their mean, 9D or 6D (measured: 9.31 against 10.89, 3.67
/// against 4.44 deg). On the full phone sets it still is (docs/fusion.md).
#[test]
#[ignore = "needs the interop venv (vqf): scripts/test.sh runs it"]
fn phone_excerpts_against_vqf() {
    let files = tyrex();
    let python = std::env::var_os("TRIFUSE_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    for six_d in [false, true] {
        let k = mean(&eval(&files, six_d, None));
        let mut c = Command::new(&python);
        c.arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/vqf_eval.py"));
        if six_d {
            c.arg("--6d");
        }
        let out = c.args(&files).output().expect("vqf_eval.py");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let j: serde_yaml::Value = serde_yaml::from_slice(&out.stdout).unwrap();
        let v = j["mean_total_deg"].as_f64().unwrap();
        eprintln!("6D {six_d}: kalman {k:.2}, vqf {v:.2} deg");
        assert!(k <= v, "6D {six_d}: kalman {k} behind vqf {v}");
    }
}
