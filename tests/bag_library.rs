//! The bag library (bags/) drives these tests: accuracy against ground truth per bag,
//! golden replay, decoder counters on the corrupted link, calibration from the standstill
//! and temperature-ramp bags, and re-fusing with other parameters. No DDS here.

mod common;

use std::path::PathBuf;
use trifuse::app::replay::{replay, ParamsSource, ReplayOptions, ReplayReport};
use trifuse::bag::chunks::serial_chunks;
use trifuse::bag::reader::BagReader;
use trifuse::core::board::BoardModel;
use trifuse::core::wire::Decoder;
use trifuse::params::{Params, Value};
use trifuse::sim::SensorModel;

fn bag(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(name)
}

fn run(name: &str, params: Option<Params>) -> ReplayReport {
    replay(
        &bag(name),
        ReplayOptions {
            params,
            rate: None,
            publish: None,
            transport: None,
            outputs: Default::default(),
        },
    )
    .unwrap_or_else(|e| panic!("replay of {name}: {e}"))
}

/// Measured RMSE (deg) of the filter each bag was recorded with (the complementary
/// filter, and the Kalman filter for kalman_tilt), plus a margin; see bags/README.md.
const LIBRARY: &[(&str, f64)] = &[
    ("standstill", 0.6),
    ("seed_tilt", 0.4),
    ("fast_rotation", 0.5),
    ("shaking", 1.6),
    ("mag_disturbance", 0.4),
    ("temperature_ramp", 0.5),
    ("corrupted_link", 2.2),
    ("kalman_tilt", 0.5),
];

#[test]
fn every_bag_replays_golden_and_within_its_accuracy() {
    for (name, max_deg) in LIBRARY {
        let r = run(name, None);
        assert_eq!(
            r.params_source,
            ParamsSource::Bag,
            "{name}: parameters stored in the bag"
        );
        assert!(
            r.golden.is_exact(),
            "{name}: golden replay differs: {:?}",
            r.golden
        );
        assert!(
            r.golden.recorded > 10_000,
            "{name}: only {} outputs",
            r.golden.recorded
        );
        let (total, _, _) = r
            .rmse_deg
            .unwrap_or_else(|| panic!("{name}: no ground truth"));
        eprintln!("{name}: RMSE {total:.3} deg (limit {max_deg})");
        assert!(
            total <= *max_deg,
            "{name}: RMSE {total:.3} deg above {max_deg}"
        );
        // The counters the live session stored equal the replay's.
        let rec = r
            .recorded_stats
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: no stored stats"));
        let d = r.stats.decoder;
        for (k, v) in [
            ("frames_ok", d.frames_ok),
            ("crc_errors", d.crc_errors),
            ("lost_frames", d.lost_frames),
            ("skipped_bytes", d.skipped_bytes),
        ] {
            assert_eq!(
                rec.get(k).map(String::as_str),
                Some(v.to_string().as_str()),
                "{name}: {k}"
            );
        }
    }
}

#[test]
fn corrupted_link_bag_shows_every_kind_of_damage() {
    let r = run("corrupted_link", None);
    let d = r.stats.decoder;
    assert!(
        d.crc_errors > 0 && d.lost_frames > 400 && d.skipped_bytes > 0 && d.framing_errors > 0,
        "{d:?}"
    );
    // Two 0.5 s outages while the board turns fast (the rate changed by 210 and 240
    // deg/s across them): 30 and 35 deg of attitude uncertainty, beyond
    // `GAP_LOST_RAD`, so the filter restarted after each, by the stated rule.
    assert_eq!((r.stats.gaps_bridged, r.stats.gap_restarts), (0, 2));
    // Frames are lost, none invented: ok + lost = the frame span of the session.
    let clean = run("seed_tilt", None).stats.decoder;
    assert!(d.frames_ok + d.lost_frames <= clean.frames_ok + clean.lost_frames + 1);
}

#[test]
fn standstill_bag_gives_the_gyro_offset() {
    let r = run("standstill", None);
    let off = r.gyro_offset_rad_s.expect("offset measured");
    let truth = SensorModel::default().gyr_bias_rad_s;
    let err_dps = (off - truth).abs().max().to_degrees();
    eprintln!("gyro offset error {err_dps:.4} deg/s");
    // Standard error of a 2 s mean of 0.6 deg/s noise: 0.015 deg/s; plus the bias walk.
    assert!(err_dps < 0.05, "offset off by {err_dps} deg/s");
}

#[test]
fn temperature_ramp_bag_gives_the_coefficients() {
    let reader = BagReader::open(&bag("temperature_ramp")).unwrap();
    let msgs = reader.messages(false).unwrap();
    let board = BoardModel::default();
    let mut d = Decoder::new();
    let mut samples = Vec::new();
    for c in serial_chunks(&reader, &msgs).unwrap() {
        for f in d.push(&c.data).filter_map(|e| e.frame()) {
            let s = board.imu(&f.frame);
            samples.push((s.temp_c, s.gyr_rad_s, s.acc_m_s2));
        }
    }
    let fit = trifuse::core::calib::temperature::fit(&samples).expect("ramp spans enough degrees");
    let truth = SensorModel::default();
    let rel = |a: nalgebra::Vector3<f64>, b: nalgebra::Vector3<f64>| (a - b).norm() / b.norm();
    let eg = rel(
        fit.coefficients.gyr_rad_s_per_c,
        truth.gyr_temp_coeff_rad_s_per_c,
    );
    let ea = rel(
        fit.coefficients.acc_m_s2_per_c,
        truth.acc_temp_coeff_m_s2_per_c,
    );
    eprintln!(
        "temperature fit over {:?} degC: gyro {eg:.3}, accel {ea:.3} relative error",
        fit.span_c
    );
    assert!(eg < 0.1 && ea < 0.25, "gyro {eg}, accel {ea}");
}

#[test]
fn other_parameters_re_fuse_the_data() {
    // The bag's filter (complementary), with another time constant.
    let mut p = Params::default();
    p.set("filter", &Value::Str("complementary".into()))
        .unwrap();
    p.set("complementary_tilt_tau_s", &Value::Double(0.2))
        .unwrap();
    let r = run("shaking", Some(p));
    assert_eq!(r.params_source, ParamsSource::Given);
    assert!(
        !r.golden.is_exact(),
        "other parameters must change the outputs"
    );
    assert_eq!(
        r.golden.replayed, r.golden.recorded,
        "same samples, other values"
    );
    let base = run("shaking", None).rmse_deg.unwrap().0;
    let fast = r.rmse_deg.unwrap().0;
    // A 0.2 s time constant trusts the shaken accelerometer: worse than the default.
    assert!(fast > base, "tau 0.2 s: {fast} vs default {base}");
}

fn diagnostics(name: &str) -> Vec<trifuse::iface::msgs::DiagnosticArray> {
    let reader = BagReader::open(&bag(name)).unwrap();
    reader
        .messages(false)
        .unwrap()
        .iter()
        .filter(|m| m.topic == "/diagnostics")
        .map(|m| {
            trifuse::iface::cdr::from_cdr::<trifuse::iface::msgs::DiagnosticArray>(&m.data).unwrap()
        })
        .filter(|d| d.status[0].name == "trifuse: board")
        .collect()
}

fn value<'a>(d: &'a trifuse::iface::msgs::DiagnosticArray, key: &str) -> &'a str {
    &d.status[0]
        .values
        .iter()
        .find(|kv| kv.key == key)
        .unwrap_or_else(|| panic!("no {key}"))
        .value
}

#[test]
fn diagnostics_reflect_link_faults_calibration_and_disturbance() {
    // Clean link: one report per second; OK once the gyro offset is known.
    let clean = diagnostics("seed_tilt");
    assert!(
        (12..=15).contains(&clean.len()),
        "{} reports in 14 s",
        clean.len()
    );
    assert_eq!(
        clean[0].status[0].level, 1,
        "first report: still calibrating"
    );
    assert!(clean[0].status[0].message.contains("gyro offset"));
    assert!(
        clean[3..].iter().all(|d| d.status[0].level == 0),
        "clean link must report OK"
    );
    let rate: f64 = value(&clean[5], "frame_rate_hz").parse().unwrap();
    assert!((rate - 819.2).abs() < 2.0, "frame rate {rate}");
    let jitter: f64 = value(&clean[5], "stamp_jitter_us").parse().unwrap();
    assert!(jitter < 50.0, "stamp jitter {jitter} us");
    // Corrupted link: warnings naming link errors, counters rising.
    let bad = diagnostics("corrupted_link");
    assert!(bad
        .iter()
        .any(|d| d.status[0].level == 1 && d.status[0].message.contains("link errors")));
    let last = bad.last().unwrap();
    assert!(value(last, "crc_errors").parse::<u64>().unwrap() > 0);
    assert!(value(last, "lost_frames").parse::<u64>().unwrap() > 400);
    // Magnet: the disturbance flag is raised during it.
    let mag = diagnostics("mag_disturbance");
    assert!(mag
        .iter()
        .any(|d| value(d, "magnetic_disturbance") == "true"));
    assert_eq!(value(mag.last().unwrap(), "magnetic_disturbance"), "false");
}

fn trifuse_cmd() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_trifuse"))
}

#[test]
fn calibrate_commands_write_a_file_the_node_uses() {
    let dir = std::env::temp_dir().join(format!("trifuse-cal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cal = dir.join("cal.yaml");
    let out = trifuse_cmd()
        .args(["calibrate", "gyro"])
        .arg(bag("standstill"))
        .arg("--out")
        .arg(&cal)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The averaging time comes from the Allan deviation (15 s of standstill: its curve
    // still falls at its end, half the recording, so all 15 s are averaged).
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("Allan deviation still falls") && said.contains("from the last 15.0 s"),
        "{said}"
    );
    let out = trifuse_cmd()
        .args(["calibrate", "temp"])
        .arg(bag("temperature_ramp"))
        .arg("--out")
        .arg(&cal)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c = trifuse::edge::files::load_calibration(&cal).unwrap();
    let truth = SensorModel::default();
    let g = c.gyro_offset_rad_s.as_ref().unwrap();
    let off = nalgebra::Vector3::new(g[0], g[1], g[2]);
    assert!((off - truth.gyr_bias_rad_s).abs().max().to_degrees() < 0.05);
    let t = c.gyro_temp_coeff_rad_s_per_c.as_ref().unwrap();
    let tc = nalgebra::Vector3::new(t[0], t[1], t[2]);
    assert!(
        (tc - truth.gyr_temp_coeff_rad_s_per_c).norm() / truth.gyr_temp_coeff_rad_s_per_c.norm()
            < 0.1
    );
    // A moving bag is refused with the reason.
    let out = trifuse_cmd()
        .args(["calibrate", "gyro"])
        .arg(bag("seed_tilt"))
        .arg("--out")
        .arg(dir.join("x.yaml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1) && err.contains("seed_tilt") && err.contains("moved"),
        "{err}"
    );

    // The node uses the file: no start-up wait (imu/data from the first frame), and the
    // calibration travels in the bag, so the golden replay still holds.
    let params = params_naming_calibration(&dir, &cal);
    let rec = dir.join("calibrated.mcap");
    let out = trifuse_cmd()
        .args(["demo", "--no-publish", "--duration", "3", "--params-file"])
        .arg(&params)
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = replay(
        &rec,
        ReplayOptions {
            params: None,
            rate: None,
            publish: None,
            transport: None,
            outputs: Default::default(),
        },
    )
    .unwrap();
    assert!(r.golden.is_exact(), "{:?}", r.golden);
    let reader = BagReader::open(&rec).unwrap();
    let msgs = reader.messages(false).unwrap();
    let raw = msgs.iter().filter(|m| m.topic == "/imu/data_raw").count();
    let data = msgs.iter().filter(|m| m.topic == "/imu/data").count();
    assert_eq!(
        raw, data,
        "with a stored offset every frame has an orientation"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trifuse calibrate mag` on a recording of a board with iron turned through every
/// orientation (the virtual board's iron_tumble, recorded through the pty): the fit finds
/// the simulated hard and soft iron, a board that did not turn is refused with the
/// reason, and the node using the file gets its heading back (19 deg RMSE without).
#[test]
fn calibrate_mag_recovers_the_iron_and_fixes_the_heading() {
    use trifuse::core::board::BoardModel;
    let dir = std::env::temp_dir().join(format!("trifuse-calmag-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("tumble.mcap");
    let demo = |params: Option<&std::path::Path>, out: &std::path::Path| {
        let mut c = trifuse_cmd();
        c.args([
            "demo",
            "--no-publish",
            "--speed",
            "0",
            "--scenario",
            "iron_tumble",
            "--duration",
            "25",
        ]);
        if let Some(p) = params {
            c.arg("--params-file").arg(p);
        }
        let o = c.arg("--record").arg(out).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let before = demo(None, &rec);
    let cal = dir.join("cal.yaml");
    let out = trifuse_cmd()
        .args(["calibrate", "mag"])
        .arg(&rec)
        .arg("--out")
        .arg(&cal)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}");
    let c = trifuse::edge::files::load_calibration(&cal).unwrap();
    // The simulated iron acts in sensor axes; in the body frame it is M h and M S M^T.
    let m = BoardModel::default().axes.mag_to_body;
    let iron = trifuse::sim::scenario::IRON;
    let h_true = m * nalgebra::Vector3::from(iron.hard_t);
    let s_true = m * nalgebra::Matrix3::from_row_slice(&iron.soft) * m.transpose();
    let h = c.mag_hard_iron_t.as_ref().unwrap();
    let h = nalgebra::Vector3::new(h[0], h[1], h[2]);
    assert!((h - h_true).norm() < 0.2e-6, "hard iron {h} vs {h_true}");
    let s = nalgebra::Matrix3::from_row_slice(c.mag_soft_iron.as_ref().unwrap());
    let err = (s * s_true / s_true.determinant().cbrt() - nalgebra::Matrix3::identity()).norm();
    assert!(err < 0.01, "soft iron {s}: error {err}");

    // A still board is refused, naming the bag and the reason.
    let out = trifuse_cmd()
        .args(["calibrate", "mag"])
        .arg(bag("standstill"))
        .arg("--out")
        .arg(dir.join("x.yaml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1) && err.contains("standstill") && err.contains("orientations"),
        "{err}"
    );

    // With the calibration the heading is right again.
    let params = params_naming_calibration(&dir, &cal);
    let after = demo(Some(&params), &dir.join("calibrated.mcap"));
    let rmse = |s: &str| -> f64 {
        s.split("orientation RMSE ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no RMSE in {s}"))
    };
    let (b, a) = (rmse(&before), rmse(&after));
    eprintln!("iron_tumble RMSE {b} deg uncalibrated, {a} deg calibrated");
    assert!(b > 5.0 && a < 1.0, "RMSE {b} -> {a} deg");
    // The same file checked on the uncalibrated recording: replay honours it.
    let replayed = trifuse_cmd()
        .arg("replay")
        .arg(&rec)
        .arg("--params-file")
        .arg(&params)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&replayed.stdout).to_string();
    assert!(
        replayed.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&replayed.stderr)
    );
    let r = rmse(&said);
    eprintln!("iron_tumble replayed with the calibration file: {r} deg");
    assert!(r < 1.0, "replay ignored calibration_file: {r} deg");
    // A calibration file that is not there is an error naming it.
    let missing = params_naming_calibration(&dir, &dir.join("no_such_cal.yaml"));
    let o = trifuse_cmd()
        .arg("replay")
        .arg(&rec)
        .arg("--params-file")
        .arg(&missing)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no_such_cal.yaml"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trifuse allan` on the standstill bag: the angle and velocity random walk it reads
/// off equal the virtual board's white noise (0.6 deg/s and 35 mg rms per sample at
/// 819.2 Hz), the log-log plots are written, and a missing input is a clear error.
#[test]
fn allan_reads_the_simulated_noise_off_a_bag() {
    let dir = std::env::temp_dir().join(format!("trifuse-allan-{}", std::process::id()));
    let out = trifuse_cmd()
        .arg("allan")
        .arg(bag("standstill"))
        .arg("--plots")
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}");
    let m = SensorModel::default();
    let tau0 = 1.0 / trifuse::core::wire::NOMINAL_FRAME_RATE_HZ;
    let arw = m.gyr_noise_rad_s.to_degrees() * tau0.sqrt() * 60.0;
    let vrw = m.acc_noise_m_s2 * tau0.sqrt() * 60.0;
    let value = |row: &str| -> f64 {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("| {row} |")))
            .unwrap_or_else(|| panic!("no row {row}"));
        line.split('|')
            .nth(2)
            .unwrap()
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    for ax in ["x", "y", "z"] {
        let g = value(&format!("gyro {ax}"));
        assert!(
            (g / arw - 1.0).abs() < 0.05,
            "gyro {ax}: ARW {g} vs {arw} deg/sqrt(h)"
        );
        let a = value(&format!("accel {ax}"));
        assert!(
            (a / vrw - 1.0).abs() < 0.05,
            "accel {ax}: VRW {a} vs {vrw} m/s/sqrt(h)"
        );
    }
    for f in ["allan_gyro.svg", "allan_accel.svg"] {
        let svg = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.matches("<polyline").count() == 3,
            "{f}"
        );
    }
    let out = trifuse_cmd()
        .args(["allan", "no/such/bag.mcap"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(1) && err.contains("no/such/bag.mcap"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A parameter file in `dir` that sets `calibration_file` to `cal`.
fn params_naming_calibration(dir: &std::path::Path, cal: &std::path::Path) -> PathBuf {
    common::write_params(dir, &format!("    calibration_file: {}\n", cal.display()))
}

/// RMSE (deg) of a bag's imu/data against its ground truth, matched by stamp.
fn imu_data_rmse_deg(bag: &std::path::Path) -> (f64, usize) {
    use trifuse::iface::cdr::from_cdr;
    use trifuse::iface::msgs::{Imu, QuaternionStamped};
    let r = trifuse::bag::reader::BagReader::open(bag).unwrap();
    let msgs = r.messages(false).unwrap();
    let mut truth = std::collections::HashMap::new();
    for m in msgs.iter().filter(|m| m.topic.ends_with("ground_truth")) {
        let q: QuaternionStamped = from_cdr(&m.data).unwrap();
        let t = q.quaternion;
        truth.insert(
            q.header.stamp.as_nanos(),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                t.w, t.x, t.y, t.z,
            )),
        );
    }
    let (mut sum, mut n) = (0.0, 0);
    for m in msgs.iter().filter(|m| m.topic == "/imu/data") {
        let i: Imu = from_cdr(&m.data).unwrap();
        let o = i.orientation;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            o.w, o.x, o.y, o.z,
        ));
        if let Some(t) = truth.get(&i.header.stamp.as_nanos()) {
            sum += q.angle_to(t).powi(2);
            n += 1;
        }
    }
    ((sum / n as f64).sqrt().to_degrees(), n)
}

/// `trifuse smooth`: the smoothed bag's imu/data is closer to the truth than the recorded
/// (causal) one, every message is kept, and an existing output is refused.
#[test]
fn smooth_makes_a_bag_closer_to_the_truth() {
    let dir = std::env::temp_dir().join(format!("trifuse-smooth-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let input = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/kalman_tilt");
    let out = dir.join("smoothed");
    let run = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .arg("smooth")
            .arg(&input)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (before, n0) = imu_data_rmse_deg(&input);
    let (after, n1) = imu_data_rmse_deg(&out);
    eprintln!("kalman_tilt imu/data RMSE: recorded {before:.3} deg, smoothed {after:.3} deg");
    assert_eq!(n0, n1, "every imu/data message is kept");
    assert!(
        after < 0.8 * before,
        "smoothed {after} vs recorded {before} deg"
    );
    let count = |b: &std::path::Path| {
        trifuse::bag::reader::BagReader::open(b)
            .unwrap()
            .messages(false)
            .unwrap()
            .len()
    };
    assert_eq!(count(&input), count(&out));
    let again = run();
    assert!(
        !again.status.success()
            && String::from_utf8_lossy(&again.stderr).contains("already exists"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
