//! The pipeline end to end on the virtual board's frames: accuracy, temperature
//! averaging, the gyro offset on request, saturation, bad values, a dead magnetometer,
//! clock jumps, the Kalman filter's covariance and diagnostics, iron calibration. (Here
//! and not beside the code: the core's own tests use nothing outside the core.)

use nalgebra::Vector3;
use trifuse::core::board::BoardModel;
use trifuse::core::calib::MagCalibration;
use trifuse::core::fusion::{FilterConfig, FilterKind};
use trifuse::core::output::Output;
use trifuse::core::pipeline::{GyroOffsetMode, Pipeline, PipelineConfig, TEMPERATURE_PERIOD_S};
use trifuse::core::wire::{Frame, NOMINAL_FRAME_RATE_HZ};

/// The messages as the node converts them by default.
fn message_config() -> trifuse::iface::convert::MessageConfig {
    trifuse::params::Params::default()
        .settings()
        .output
        .message_config()
}

/// The default configuration with the filter `kind`.
fn with_filter(kind: FilterKind) -> PipelineConfig {
    PipelineConfig {
        filter: FilterConfig {
            kind,
            ..FilterConfig::default()
        },
        ..PipelineConfig::default()
    }
}

use trifuse::core::metrics::{errors, Rmse};
use trifuse::core::wire::encode_frame;
use trifuse::sim::{scenario, SensorModel, VirtualBoard};

fn run_scenario(name: &str, cfg: PipelineConfig) -> (f64, u64, Pipeline) {
    let mut vb = VirtualBoard::new(
        scenario::by_name(name).unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        42,
    );
    let mut p = Pipeline::new(cfg);
    let mut rmse = Rmse::default();
    let n = VirtualBoard::frames_for(vb.trajectory().duration_s());
    for _ in 0..n {
        let sf = vb.next_frame();
        let bytes = encode_frame(&sf.frame);
        p.push_bytes(&bytes, sf.t_s + 0.001, &mut |o| {
            if let Some(q) = o.orientation {
                rmse.push(errors(&q, &sf.truth));
            }
        });
    }
    assert!(rmse.count() > n - 3000);
    (rmse.degrees().unwrap().0, n, p)
}

#[test]
fn seed_tilt_scenario_beats_the_seed() {
    // The seed's prototype reached about 2 deg; the goal is 0.5 deg, for both filters
    // (session 4: complementary 0.42, Kalman 0.35).
    for filter in [FilterKind::Complementary, FilterKind::Kalman] {
        let cfg = with_filter(filter);
        let (total, n, p) = run_scenario("seed_tilt", cfg);
        eprintln!("seed_tilt {filter:?} RMSE {total:.3} deg");
        assert!(total < 0.5, "{filter:?}: RMSE {total} deg");
        assert_eq!(p.stats().decoder.frames_ok, n);
    }
}

/// Frames of the standstill scenario, with a hook to damage them.
fn frames(n: u64, mut damage: impl FnMut(u64, &mut Frame)) -> Vec<(u64, Frame)> {
    let mut vb = VirtualBoard::new(
        scenario::by_name("standstill").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        9,
    );
    (0..n)
        .map(|k| {
            let mut f = vb.next_frame().frame;
            damage(k, &mut f);
            (k, f)
        })
        .collect()
}

fn run_frames(cfg: PipelineConfig, fs: &[(u64, Frame)]) -> (Pipeline, Vec<Output>) {
    let mut p = Pipeline::new(cfg);
    let outs = fs
        .iter()
        .filter_map(|(k, f)| p.process(*k, f, 100.0 + *k as f64 / 819.2))
        .collect();
    (p, outs)
}

fn all_finite(o: &Output) -> bool {
    let m = trifuse::iface::convert::messages(o, &message_config());
    let imu_ok = |i: &trifuse::iface::msgs::Imu| {
        [
            i.orientation.x,
            i.orientation.y,
            i.orientation.z,
            i.orientation.w,
            i.angular_velocity.x,
            i.linear_acceleration.z,
        ]
        .iter()
        .all(|v| v.is_finite())
    };
    imu_ok(&m.imu_raw)
        && m.imu.as_ref().is_none_or(imu_ok)
        && m.mag
            .as_ref()
            .is_none_or(|g| g.magnetic_field.x.is_finite())
}

#[test]
fn temperature_is_averaged_at_10_hz() {
    let fs = frames(8192, |_, _| {});
    let (_, outs) = run_frames(PipelineConfig::default(), &fs);
    let temps: Vec<(f64, f64)> = outs
        .iter()
        .filter_map(|o| o.temperature_c.map(|t| (o.time.device_s, t)))
        .collect();
    // 10 s of data: 100 periods (the last one may still be open).
    assert!(
        (99..=100).contains(&temps.len()),
        "{} temperatures",
        temps.len()
    );
    for w in temps.windows(2) {
        let dt = w[1].0 - w[0].0;
        assert!(
            (dt - TEMPERATURE_PERIOD_S).abs() < 1.5 / NOMINAL_FRAME_RATE_HZ,
            "{dt}"
        );
    }
    // The standstill scenario sits at its start temperature; the mean of the
    // readings lies within one LSB of it.
    let truth = scenario::Trajectory::new(scenario::by_name("standstill").unwrap())
        .state(5.0)
        .temp_c;
    for (_, t) in &temps {
        assert!(
            (t - truth).abs() < trifuse::core::board::adis16350::TEMP_C_PER_LSB,
            "{t} vs {truth}"
        );
    }
}

#[test]
fn gyro_offset_is_measured_again_on_request() {
    // Standstill: a second measurement (as ~/calibrate_gyro asks) finishes after its
    // window and gives the same offset within noise; the filter keeps running.
    let fs = frames(8192, |_, _| {});
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut first = None;
    let mut done_at = None;
    for (k, f) in &fs {
        let o = p.process(*k, f, 100.0 + *k as f64 / 819.2).unwrap();
        if *k == 4000 {
            first = p.gyro_offset();
            p.start_gyro_calibration();
            assert!(p.gyro_calibration_pending());
        }
        if *k > 4000 {
            assert!(o.orientation.is_some(), "the filter stopped at frame {k}");
        }
        if let Some(r) = p.take_gyro_calibration() {
            let new = r.expect("standstill offset");
            assert!((new - first.unwrap()).norm() < 0.002, "{new} vs {first:?}");
            done_at = Some(*k);
        }
    }
    // 2 s window = 1638 frames.
    let k = done_at.expect("the measurement never finished");
    assert!((5600..5700).contains(&k), "finished at frame {k}");
}

/// A request that arrives in the turn the window ends (before the outcome is taken)
/// must not start a new measurement: that dropped the outcome its callers waited for,
/// and a client that resends every second hit it at the 2 s window's end (found as
/// `~/calibrate_gyro` answered late or never, tests/ros_services.rs).
#[test]
fn an_outcome_not_yet_taken_keeps_the_measurement_pending() {
    let fs = frames(6000, |_, _| {});
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut outcome = None;
    for (k, f) in &fs {
        p.process(*k, f, 100.0 + *k as f64 / 819.2).unwrap();
        if *k == 3000 {
            p.start_gyro_calibration();
        }
        // The window has ended when a pending measurement has no estimator left; its
        // outcome waits to be taken, and the measurement still counts as pending.
        if *k > 3000 && outcome.is_none() && k % 97 == 0 {
            assert!(p.gyro_calibration_pending(), "frame {k}");
        }
        if *k == 5000 {
            assert!(
                p.gyro_calibration_pending(),
                "an untaken outcome is pending"
            );
            outcome = p.take_gyro_calibration();
            assert!(!p.gyro_calibration_pending(), "taken: no longer pending");
        }
    }
    assert!(outcome.expect("an outcome by frame 5000").is_ok());
}

#[test]
fn gyro_offset_request_fails_when_the_board_moves() {
    let mut vb = VirtualBoard::new(
        scenario::by_name("fast_rotation").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        2,
    );
    let mut p = Pipeline::new(PipelineConfig {
        gyro_offset: GyroOffsetMode::Stored(Vector3::zeros()),
        ..PipelineConfig::default()
    });
    let mut outcome = None;
    for k in 0..(16.0 * 819.2) as u64 {
        let sf = vb.next_frame();
        p.process(k, &sf.frame, 100.0 + sf.t_s);
        // Asked for after the 3 s rest at the start, while the board turns until 15 s.
        if k == 2900 {
            p.start_gyro_calibration();
        }
        if let Some(r) = p.take_gyro_calibration() {
            outcome = Some(r);
            break;
        }
    }
    let err = outcome.expect("no outcome within 16 s").unwrap_err();
    assert!(err.to_string().contains("did not stand still"), "{err}");
    assert_eq!(
        p.gyro_offset(),
        Some(Vector3::zeros()),
        "the old offset is kept"
    );
}

#[test]
fn saturated_sensors_are_flagged_and_the_filter_holds() {
    use trifuse::core::board::adis16350::WORD_ND;
    // 2 s of clipped accelerometer z (a knock) after start-up.
    let fs = frames(8000, |k, f| {
        if (4000..5600).contains(&k) {
            f.accel_words[2] = WORD_ND | 0x1FFF;
        }
    });
    let (_, outs) = run_frames(PipelineConfig::default(), &fs);
    assert!(outs[4500].imu.saturated && !outs[3000].imu.saturated);
    assert!(outs.iter().all(all_finite));
    let report = outs[4000..5700]
        .iter()
        .find_map(|o| o.report.clone())
        .unwrap();
    assert!(report
        .values
        .iter()
        .any(|(k, v)| k == "saturated" && v == "true"));
    // The tilt stayed put through the clipped samples (gyro only, no accel correction).
    let truth = VirtualBoard::new(
        scenario::by_name("standstill").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        9,
    )
    .next_frame()
    .truth;
    let err = errors(&outs[5590].orientation.unwrap(), &truth)
        .inclination_rad
        .to_degrees();
    assert!(err < 1.0, "inclination error {err} deg while saturated");
}

#[test]
fn non_finite_and_zero_fields_are_dropped_never_published() {
    // A chain whose sensitivity is 0 makes every field infinite after scaling.
    let mut cfg = PipelineConfig::default();
    cfg.board.mag_chain.sensitivity_mv_per_v_per_gauss = 0.0;
    let (p, outs) = run_frames(cfg, &frames(3000, |_, _| {}));
    assert!(outs.iter().all(|o| o.mag.is_none()) && outs.iter().all(all_finite));
    assert!(p.stats().implausible_mag > 80);
    // A dead bridge: SET and RESET read the same, so the field is zero.
    let (p, outs) = run_frames(
        PipelineConfig::default(),
        &frames(3000, |_, f| f.mag.reset = f.mag.set),
    );
    assert!(outs.iter().all(|o| o.mag.is_none()));
    assert!(p.stats().implausible_mag > 80 && p.stats().mag_samples == 0);
    assert!(
        outs.last().unwrap().orientation.is_some(),
        "tilt still estimated"
    );
    // Not finite after scaling: an absurd temperature coefficient overflows.
    let mut cfg = PipelineConfig::default();
    cfg.temp.gyr_rad_s_per_c.x = f64::MAX;
    let (p, outs) = run_frames(cfg, &frames(100, |_, f| f.temp_word = 0x8000 | 0x7FF));
    assert!(outs.is_empty() && p.stats().implausible_samples == 100);
}

/// A magnetometer that reads a field no place on Earth has (a wrong gain: 3 uT) for
/// 5 s is taken as dead: withheld, and flagged in /diagnostics.
#[test]
fn a_dead_magnetometer_is_flagged_in_diagnostics() {
    let mut cfg = PipelineConfig::default();
    cfg.board.mag_chain.sensitivity_mv_per_v_per_gauss *= 15.0;
    let (_, outs) = run_frames(cfg, &frames(9000, |_, _| {}));
    assert!(outs.last().unwrap().mag_dead);
    let r = outs.iter().rev().find_map(|o| o.report.clone()).unwrap();
    assert!(
        r.values
            .iter()
            .any(|(k, v)| k == "magnetometer_dead" && v == "true"),
        "{:?}",
        r.values
    );
    assert!(r.message.contains("magnetometer dead"), "{}", r.message);
    // A healthy one is not, and adds no key.
    let (_, outs) = run_frames(PipelineConfig::default(), &frames(9000, |_, _| {}));
    let r = outs.iter().rev().find_map(|o| o.report.clone()).unwrap();
    assert!(!r.values.iter().any(|(k, _)| k == "magnetometer_dead"));
}

#[test]
fn clock_jumps_keep_stamps_monotonic_and_the_filter_running() {
    let fs = frames(6000, |k, f| {
        if k >= 3000 {
            f.sample_clock = f.sample_clock.wrapping_sub(80_000_000); // board clock jumps back 43 s
        }
    });
    let (p, outs) = run_frames(PipelineConfig::default(), &fs);
    assert_eq!(p.stats().clock_jumps, 1);
    assert_eq!(p.stats().gap_restarts, 0, "a clock jump is not a data gap");
    assert!(outs
        .windows(2)
        .all(|w| w[1].time.stamp_s > w[0].time.stamp_s));
    assert!(outs.iter().all(|o| o.time.dt_s < 0.01));
    assert!(outs.iter().all(all_finite));
}

#[test]
fn kalman_filter_runs_in_the_pipeline() {
    let cfg = with_filter(FilterKind::Kalman);
    let (total, _, _) = run_scenario("seed_tilt", cfg);
    eprintln!("seed_tilt kalman RMSE {total:.3} deg");
    // Measured 0.35 deg (session 8, seed 42); the goal is 0.5 deg (docs/fusion.md).
    assert!(total < 0.5, "RMSE {total} deg");
}

/// The seed's test shaken (3 m/s^2, 2 Hz, 8 s): the Kalman filter keeps the bias out
/// of it (`bias_acc_max_m_s2`); measured 0.45 deg, and 1.02 deg when the bias may
/// learn the shaking.
#[test]
fn kalman_filter_is_not_taught_by_shaking() {
    let run = |bias_acc_max_m_s2: f64| {
        let cfg = PipelineConfig {
            filter: FilterConfig {
                kind: FilterKind::Kalman,
                kalman: trifuse::core::fusion::KalmanParams {
                    bias_acc_max_m_s2,
                    ..trifuse::core::fusion::KalmanParams::default()
                },
                ..FilterConfig::default()
            },
            ..PipelineConfig::default()
        };
        run_scenario("shaking", cfg).0
    };
    let (with, without) = (run(0.5), run(0.0));
    eprintln!("shaking: kalman {with:.3} deg, {without:.3} deg learning the bias");
    // Session 4 (rest detection on the variation): 0.43 deg with the rule, 0.52
    // without (session 3, rest on the size: 0.45 and 1.02).
    assert!(with < 0.5, "RMSE {with} deg");
    assert!(without > 1.1 * with, "{without} deg without the test");
}

/// With the Kalman filter, imu/data carries the filter's covariance (REP-145: known,
/// so not a made-up diagonal): symmetric, positive, a fraction of a degree at rest.
#[test]
fn kalman_covariance_reaches_imu_data() {
    let cfg = with_filter(FilterKind::Kalman);
    let fs = frames(6000, |_, _| {});
    let (_, outs) = run_frames(cfg, &fs);
    let mc = message_config();
    let last = outs.last().unwrap();
    let imu = trifuse::iface::convert::messages(last, &mc)
        .imu
        .expect("imu/data");
    let c = imu.orientation_covariance;
    let v = 0.01f64 * 0.01; // orientation_stddev^2, the default diagonal
    assert!(c[0] != v, "the default diagonal was published");
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        assert!((c[i * 3 + j] - c[j * 3 + i]).abs() < 1e-15);
    }
    // About the world axes: tilt (x, y) is known well after 7 s at rest; heading (z)
    // converges slower (magnetometer time constant 37 s) from its 5 deg start.
    let sd = |k: usize| c[k].sqrt().to_degrees();
    assert!(c[0] > 0.0 && c[4] > 0.0 && c[8] > 0.0);
    assert!(
        sd(0) < 1.0 && sd(4) < 1.0,
        "tilt stddev {} {} deg",
        sd(0),
        sd(4)
    );
    assert!(sd(8) < 5.0 && sd(8) > sd(0), "heading stddev {} deg", sd(8));
    // The complementary filter has none: the parameter's diagonal.
    let comp = with_filter(FilterKind::Complementary);
    let (_, outs) = run_frames(comp, &fs);
    let imu = trifuse::iface::convert::messages(outs.last().unwrap(), &mc)
        .imu
        .unwrap();
    assert_eq!(imu.orientation_covariance[0], v);
}

/// /diagnostics carries the Kalman filter's gyro estimates; with the complementary
/// filter the report keeps its keys (and the recorded bags their bytes).
#[test]
fn diagnostics_carry_the_kalman_gyro_estimates() {
    let fs = frames(6000, |_, _| {});
    let key = |outs: &[Output], k: &str| -> Option<f64> {
        let r = outs.iter().rev().find_map(|o| o.report.clone())?;
        r.values.iter().find(|(n, _)| n == k)?.1.parse().ok()
    };
    let cfg = with_filter(FilterKind::Kalman);
    let (_, outs) = run_frames(cfg, &fs);
    // At rest after the start-up offset: the residual bias is small, the scale unmoved.
    let b = key(&outs, "filter_gyro_bias_z_rad_s").expect("bias in the report");
    assert!(b.abs() < 0.01, "residual bias {b} rad/s");
    let s = key(&outs, "filter_gyro_scale_x").expect("scale in the report");
    assert!(s.abs() <= 0.003, "scale {s}");
    let comp = with_filter(FilterKind::Complementary);
    let (_, outs) = run_frames(comp, &fs);
    assert!(key(&outs, "filter_gyro_bias_z_rad_s").is_none());
    assert!(key(&outs, "frames_ok").is_some());
}

#[test]
fn iron_is_removed_by_the_calibration_parameters() {
    let (uncal, _, _) = run_scenario("iron", PipelineConfig::default());
    let iron = scenario::IRON;
    let soft = nalgebra::Matrix3::from_row_slice(&iron.soft);
    let cfg = PipelineConfig {
        mag_cal: MagCalibration {
            hard_iron_t: Vector3::from(iron.hard_t),
            soft_iron: soft.try_inverse().unwrap(),
        },
        ..PipelineConfig::default()
    };
    let (cal, _, _) = run_scenario("iron", cfg);
    let (clean, _, _) = run_scenario("seed_tilt", PipelineConfig::default());
    eprintln!("iron: uncalibrated {uncal:.2} deg, calibrated {cal:.2} deg, no iron {clean:.2} deg");
    assert!(uncal > 3.0 * clean, "iron should hurt: {uncal} vs {clean}");
    assert!(
        (cal - clean).abs() < 0.05,
        "calibrated {cal} vs clean {clean}"
    );
}

/// The seed's scenario with the frames of `[t0, t0 + gap_s)` lost (`restart`: the
/// filter is restarted on the first frame after them, as the rule before session 8
/// did): the RMS error, deg, over the samples outside `[t0, t0 + 1 s)` (the same set
/// for every gap), and the pipeline.
fn seed_tilt_with_gap(t0: f64, gap_s: f64, restart: bool) -> (f64, Pipeline) {
    let mut vb = VirtualBoard::new(
        scenario::by_name("seed_tilt").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        42,
    );
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut rmse = Rmse::default();
    let mut restart_due = restart;
    for _ in 0..VirtualBoard::frames_for(vb.trajectory().duration_s()) {
        let sf = vb.next_frame();
        if (t0..t0 + gap_s).contains(&sf.t_s) {
            continue;
        }
        if restart_due && sf.t_s >= t0 {
            p.reset_filter();
            restart_due = false;
        }
        let bytes = encode_frame(&sf.frame);
        p.push_bytes(&bytes, sf.t_s + 0.001, &mut |o| {
            if let Some(q) = o.orientation.filter(|_| !(t0..t0 + 1.0).contains(&sf.t_s)) {
                rmse.push(errors(&q, &sf.truth));
            }
        });
    }
    (rmse.degrees().unwrap().0, p)
}

/// Issue 27: a gap of lost frames is bridged. 0.1 s lost while the board turns slowly
/// (5 to 30 deg/s, truth) changes the score by at most 0.05 deg; 1 s lost costs less
/// than a restart at the same place.
#[test]
fn lost_frames_are_bridged_not_restarted() {
    let mut vb = VirtualBoard::new(
        scenario::by_name("seed_tilt").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        42,
    );
    // The first 0.1 s after 10 s with the true rate between 5 and 30 deg/s throughout.
    let (mut prev, mut slow_since) = (vb.next_frame(), None);
    let t0 = loop {
        let sf = vb.next_frame();
        let rate_dps = (prev.truth.inverse() * sf.truth).angle().to_degrees() / (sf.t_s - prev.t_s);
        let slow = (5.0..30.0).contains(&rate_dps) && sf.t_s > 10.0;
        slow_since = if slow {
            slow_since.or(Some(sf.t_s))
        } else {
            None
        };
        if let Some(t) = slow_since.filter(|t| sf.t_s - t >= 0.1) {
            break t;
        }
        prev = sf;
    };
    let (clean, _) = seed_tilt_with_gap(t0, 0.0, false);
    let (short, p) = seed_tilt_with_gap(t0, 0.1, false);
    assert_eq!((p.stats().gaps_bridged, p.stats().gap_restarts), (1, 0));
    let (long, _) = seed_tilt_with_gap(t0, 1.0, false);
    let (restarted, _) = seed_tilt_with_gap(t0, 1.0, true);
    eprintln!(
        "gap at {t0:.2} s: none {clean:.4}, 0.1 s {short:.4}, 1 s {long:.4}, 1 s restarted {restarted:.4} deg"
    );
    assert!(
        (short - clean).abs() <= 0.05,
        "0.1 s gap: {short} against {clean} deg"
    );
    assert!(
        long < restarted,
        "1 s gap bridged {long}, restarted {restarted} deg"
    );
}

/// The standstill that `~/gyro_autonull` asks for: a board standing still is at rest
/// once it has been for the rest time (1 s), noisy gyro and all; a turning one (true
/// rate above 10 deg/s for 0.1 s) never is.
#[test]
fn standstill_is_seen_only_when_the_board_stands_still() {
    let run = |name: &str, seconds: f64| {
        let mut vb = VirtualBoard::new(
            scenario::by_name(name).unwrap(),
            SensorModel::default(),
            BoardModel::default(),
            4,
        );
        let mut p = Pipeline::new(PipelineConfig::default());
        let mut seen = Vec::new();
        for _ in 0..VirtualBoard::frames_for(seconds) {
            let sf = vb.next_frame();
            p.push_bytes(&encode_frame(&sf.frame), sf.t_s, &mut |_| {});
            let turning = [0.0, 0.05, 0.1].iter().all(|back| {
                let t = (sf.t_s - back).max(0.0);
                vb.trajectory().state(t).gyr_rad_s.norm() > 10f64.to_radians()
            });
            seen.push((p.at_rest(), turning));
        }
        seen
    };
    let still = run("standstill", 3.0);
    let first = still
        .iter()
        .position(|r| r.0)
        .expect("at rest at some point");
    let t = first as f64 / NOMINAL_FRAME_RATE_HZ;
    assert!((1.0..1.3).contains(&t), "at rest after {t} s");
    assert!(still[first..].iter().all(|r| r.0), "stays at rest");
    let moving = run("fast_rotation", 10.0);
    let turning = moving.iter().filter(|r| r.1).count();
    assert!(turning > 2000, "the scenario turns ({turning} frames)");
    assert!(
        moving.iter().all(|(rest, turning)| !(*rest && *turning)),
        "a turning board was taken as standing still"
    );
}

/// A read full of board replies (the shortest frames) and data frames, in one push, at
/// any split: every reply reaches `take_replies`, every frame an output, no panic.
#[test]
fn a_read_of_many_replies_is_taken_whole() {
    use trifuse::core::wire::{encode_reply, DeviceConfig, DeviceIdentity, Reply, ReplyResult};
    let reply = |seq| Reply {
        seq,
        command: 1,
        result: ReplyResult::Ack,
        config: DeviceConfig::default(),
        flags: 0,
        identity: DeviceIdentity::default(),
        detail: 0,
    };
    let mut vb = VirtualBoard::new(
        scenario::by_name("standstill").unwrap(),
        SensorModel::default(),
        BoardModel::default(),
        2,
    );
    let mut bytes = Vec::new();
    for k in 0..400u16 {
        bytes.extend_from_slice(&encode_reply(&reply(k as u8)));
        if k % 4 == 0 {
            bytes.extend_from_slice(&encode_frame(&vb.next_frame().frame));
        }
    }
    for split in [bytes.len(), 4096, 1000, 29] {
        let mut p = Pipeline::new(PipelineConfig::default());
        let mut outputs = 0;
        for (i, c) in bytes.chunks(split).enumerate() {
            p.push_bytes(c, 1.0 + i as f64 * 0.01, &mut |_| outputs += 1);
        }
        assert_eq!(p.take_replies().len(), 400, "split {split}");
        assert_eq!(outputs, 100, "split {split}");
    }
}
