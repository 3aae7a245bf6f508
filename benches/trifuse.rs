//! Criterion benchmarks of every stage (issue 8), with the crates.io peer filters run in
//! the same process on the same data.
//!
//! Data: 20 s of the virtual board's seed scenario (16 384 frames at 819.2 frames/s),
//! encoded on the wire and decoded by the real pipeline, so every stage sees the bytes,
//! frames and SI samples the node sees. Each benchmark processes a whole sequence per
//! iteration and declares its length as the throughput, so criterion's "thrpt" is
//! elements (or bytes) per second and `scripts/bench.sh` divides the time by it.
//!
//! "9D" feeds a magnetometer sample with every gyro/accelerometer sample to every filter
//! (the peers' `update(gyr, acc, mag)`), the worst case; the board itself delivers a new
//! magnetometer sample every 30th frame.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::{Duration, Instant};
use trifuse::bag::recorder::{Recorder, RecorderConfig};
use trifuse::bag::writer::{BagWriter, Compression};
use trifuse::core::board::BoardModel;
use trifuse::core::fusion::{Complementary, ComplementaryParams, Kalman, KalmanParams};
use trifuse::core::pipeline::{Output, Pipeline, PipelineConfig};
use trifuse::core::wire::{
    crc16_bitwise, crc16_ccitt_false, encode_frame, Decoder, Event, Frame, NOMINAL_FRAME_RATE_HZ,
    WIRE_FRAME_LEN,
};
use trifuse::iface::cdr::to_cdr;
use trifuse::iface::cdr::CdrEncode;
use trifuse::iface::convert::messages;
use trifuse::iface::msgs::{Imu, Time};
use trifuse::params::Params;
use trifuse::sim::scenario::by_name;
use trifuse::sim::{SensorModel, VirtualBoard};

const FRAMES: usize = 16_384;
/// Bytes per recorded serial read: the virtual board writes 4 frames at a time.
const READ_BYTES: usize = 4 * WIRE_FRAME_LEN;
const DT_S: f64 = 1.0 / NOMINAL_FRAME_RATE_HZ;

struct Data {
    bytes: Vec<u8>,
    frames: Vec<Frame>,
    outputs: Vec<Output>,
    /// Compensated samples once the filter runs: gyro rad/s, accel m/s^2, the newest
    /// magnetometer sample T (held between samples).
    samples: Vec<(Vector3<f64>, Vector3<f64>, Vector3<f64>)>,
}

fn data() -> Data {
    let sc = by_name("seed_tilt").expect("seed_tilt scenario");
    let mut vb = VirtualBoard::new(sc, SensorModel::default(), BoardModel::default(), 1);
    let mut bytes = Vec::with_capacity(FRAMES * WIRE_FRAME_LEN);
    let mut frames = Vec::with_capacity(FRAMES);
    for _ in 0..FRAMES {
        let f = vb.next_frame().frame;
        bytes.extend_from_slice(&encode_frame(&f));
        frames.push(f);
    }
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut outputs = Vec::with_capacity(FRAMES);
    for (i, c) in bytes.chunks(READ_BYTES).enumerate() {
        p.push_bytes(c, 1.0e9 + i as f64 * 4.0 * DT_S, &mut |o| {
            outputs.push(o.clone())
        });
    }
    let mut mag = None;
    let mut samples = Vec::new();
    for o in &outputs {
        if let Some(m) = o.mag {
            mag = Some(m.mag_t);
        }
        if let (Some(m), Some(_)) = (mag, o.orientation) {
            samples.push((o.imu.gyr_rad_s, o.imu.acc_m_s2, m));
        }
    }
    assert!(samples.len() > FRAMES / 2, "the filter never started");
    Data {
        bytes,
        frames,
        outputs,
        samples,
    }
}

fn decoder(c: &mut Criterion, d: &Data) {
    let mut g = c.benchmark_group("decoder");
    g.throughput(Throughput::Bytes(d.bytes.len() as u64));
    g.bench_function("wire_bytes", |b| {
        b.iter(|| {
            let mut dec = Decoder::new();
            let mut n = 0u64;
            for c in d.bytes.chunks(READ_BYTES) {
                for e in dec.push(c) {
                    if let Event::Frame(f) = e {
                        n += u64::from(f.frame.counter);
                    }
                }
            }
            black_box(n)
        })
    });
    g.finish();
    // The CRC alone over each frame's 37 checked bytes: ours (slicing-by-16, 8, 4, 1) against the
    // `crc` crate's slice-by-16 table and the firmware's bitwise loop (issue 26.2).
    let payloads: Vec<[u8; 37]> = d
        .frames
        .iter()
        .map(|f| f.to_payload()[..37].try_into().unwrap())
        .collect();
    let mut g = c.benchmark_group("crc16");
    g.throughput(Throughput::Bytes(37 * payloads.len() as u64));
    let crate_crc = crc::Crc::<u16, crc::Table<16>>::new(&crc::CRC_16_IBM_3740);
    let run = |b: &mut criterion::Bencher, f: &dyn Fn(&[u8]) -> u16| {
        b.iter(|| payloads.iter().fold(0u16, |a, p| a ^ f(black_box(&p[..]))))
    };
    g.bench_function("ours", |b| run(b, &crc16_ccitt_false));
    g.bench_function("crc_crate_slice16", |b| run(b, &|p| crate_crc.checksum(p)));
    g.bench_function("bitwise", |b| run(b, &crc16_bitwise));
    g.finish();
}

fn board(c: &mut Criterion, d: &Data) {
    let model = BoardModel::default();
    let mut g = c.benchmark_group("board_model");
    g.throughput(Throughput::Elements(d.frames.len() as u64));
    g.bench_function("imu_and_mag", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for f in &d.frames {
                acc += model.imu(f).gyr_rad_s.x + model.mag(f).mag_t.x;
            }
            black_box(acc)
        })
    });
    g.finish();
}

/// One filter under test: a fresh instance per sequence.
fn run_filter(name: &str, nine_d: bool, s: &[(Vector3<f64>, Vector3<f64>, Vector3<f64>)]) -> f64 {
    let (g0, a0, m0) = s[0];
    match name {
        "trifuse_complementary" => {
            let mut f = Complementary::new(ComplementaryParams::default());
            f.initialise(&a0, nine_d.then_some(&m0));
            for (g, a, m) in s {
                f.update_imu(g, a, DT_S);
                if nine_d {
                    f.update_mag(m, DT_S, 0.0);
                }
            }
            f.orientation().map_or(0.0, |q| q.w)
        }
        "trifuse_kalman" => {
            let mut f = Kalman::new(KalmanParams::default());
            f.initialise(&a0, nine_d.then_some(&m0));
            for (g, a, m) in s {
                f.update_imu(g, a, DT_S);
                if nine_d {
                    f.update_mag(m, DT_S, 0.0);
                }
            }
            f.orientation().map_or(0.0, |q| q.w)
        }
        "vqf_rs" => {
            let mut f = vqf_rs::VQF::new(DT_S, None, None, None);
            for (g, a, m) in s {
                let mag = nine_d.then(|| [m.x * 1e6, m.y * 1e6, m.z * 1e6]);
                f.update([g.x, g.y, g.z], [a.x, a.y, a.z], mag);
            }
            if nine_d {
                f.quat_9d().0
            } else {
                f.quat_6d().0
            }
        }
        "imu_fusion" => {
            use imu_fusion::{Fusion, FusionAhrsSettings, FusionConvention, FusionVector};
            let mut settings = FusionAhrsSettings::new();
            settings.convention = FusionConvention::ENU;
            settings.acc_rejection = 10.0;
            settings.mag_rejection = 10.0;
            settings.recovery_trigger_period = 5 * 819;
            let mut f = Fusion::new(819, settings);
            let dt = DT_S as f32;
            let _ = g0;
            for (g, a, m) in s {
                let gyr = FusionVector::new(
                    g.x.to_degrees() as f32,
                    g.y.to_degrees() as f32,
                    g.z.to_degrees() as f32,
                );
                let k = 1.0 / 9.806_65;
                let acc = FusionVector::new((a.x * k) as f32, (a.y * k) as f32, (a.z * k) as f32);
                if nine_d {
                    let mag = FusionVector::new(
                        (m.x * 1e6) as f32,
                        (m.y * 1e6) as f32,
                        (m.z * 1e6) as f32,
                    );
                    f.update_by_duration_seconds(gyr, acc, mag, dt);
                } else {
                    f.update_no_mag_by_duration_seconds(gyr, acc, dt);
                }
            }
            f64::from(f.quaternion().w)
        }
        "ahrs_madgwick" | "ahrs_mahony" => {
            use ahrs::Ahrs;
            use nalgebra034::Vector3 as V;
            let mut f: Box<dyn Ahrs<f64>> = if name == "ahrs_madgwick" {
                Box::new(ahrs::Madgwick::new(DT_S, 0.1))
            } else {
                Box::new(ahrs::Mahony::new(DT_S, 0.5, 0.0))
            };
            for (g, a, m) in s {
                let gyr = V::new(g.x, g.y, g.z);
                let acc = V::new(a.x, a.y, a.z);
                let q = if nine_d {
                    f.update(&gyr, &acc, &V::new(m.x, m.y, m.z))
                } else {
                    f.update_imu(&gyr, &acc)
                };
                black_box(q.is_ok());
            }
            0.0
        }
        other => unreachable!("unknown filter {other}"),
    }
}

/// The filters, ours first; the ids appear in the bench report.
const FILTERS: [&str; 6] = [
    "trifuse_complementary",
    "trifuse_kalman",
    "vqf_rs",
    "imu_fusion",
    "ahrs_madgwick",
    "ahrs_mahony",
];

fn filters(c: &mut Criterion, d: &Data) {
    for nine_d in [false, true] {
        let mut g = c.benchmark_group(if nine_d { "filter_9d" } else { "filter_6d" });
        g.throughput(Throughput::Elements(d.samples.len() as u64));
        for name in FILTERS {
            g.bench_with_input(BenchmarkId::from_parameter(name), &name, |b, name| {
                b.iter(|| black_box(run_filter(name, nine_d, &d.samples)))
            });
        }
        g.finish();
    }
}

fn cdr(c: &mut Criterion, d: &Data) {
    let cfg = Params::default().settings().output.message_config();
    let msgs: Vec<_> = d.outputs.iter().map(|o| messages(o, &cfg)).collect();
    let imu: Vec<_> = msgs.iter().filter_map(|m| m.imu.clone()).collect();
    let mag: Vec<_> = msgs.iter().filter_map(|m| m.mag.clone()).collect();
    let diag: Vec<_> = msgs.iter().filter_map(|m| m.diagnostics.clone()).collect();
    let mut g = c.benchmark_group("cdr");
    macro_rules! each {
        ($id:literal, $v:expr) => {
            g.throughput(Throughput::Elements($v.len() as u64));
            g.bench_function($id, |b| {
                // Into a reused buffer, as the bag writer does.
                let mut buf = Vec::with_capacity(1024);
                b.iter(|| {
                    let mut n = 0;
                    for m in $v.iter() {
                        m.encode_into(&mut buf);
                        n += buf.len();
                    }
                    black_box(n)
                })
            });
        };
    }
    each!("imu", imu);
    each!("magnetic_field", mag);
    each!("diagnostic_array", diag);
    g.finish();
}

fn mcap_write(c: &mut Criterion, d: &Data) {
    let cfg = Params::default().settings().output.message_config();
    let imu: Vec<Vec<u8>> = d
        .outputs
        .iter()
        .filter_map(|o| messages(o, &cfg).imu)
        .map(|m| to_cdr(&m))
        .collect();
    let dir = std::env::temp_dir().join(format!("trifuse-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bench.mcap");
    let mut g = c.benchmark_group("mcap_write");
    g.throughput(Throughput::Elements(imu.len() as u64));
    for (id, comp) in [
        ("imu_zstd", Compression::Zstd),
        ("imu_lz4", Compression::Lz4),
        ("imu_none", Compression::None),
    ] {
        g.bench_function(id, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let mut w = BagWriter::create_with(&path, comp).expect("bag");
                    let ch = w
                        .add_topic::<Imu>(
                            "imu/data",
                            &trifuse::bag::writer::qos_yaml(
                                &trifuse::iface::qos::QosIntent::Sensor.qos(),
                            ),
                        )
                        .expect("topic");
                    let t0 = Instant::now();
                    for (i, m) in imu.iter().enumerate() {
                        let t = 1_000_000_000 + i as u64 * 1_220_703;
                        w.write_cdr_to(ch, m, t, t).expect("write");
                    }
                    total += t0.elapsed();
                    w.finish().expect("finish");
                }
                total
            })
        });
    }
    // The mcap crate's writer used well, as trifuse used it until session 15: a known
    // channel, 256 KiB chunks, compression on the writing thread, zstd level 1, one
    // write per chunk to the unbuffered file. Ours must beat it by 2x (issue 26.3).
    for (id, comp, level) in [
        ("crate_imu_zstd", Some(mcap::Compression::Zstd), 1),
        ("crate_imu_lz4", Some(mcap::Compression::Lz4), 0),
        ("crate_imu_none", None, 0),
    ] {
        g.bench_function(id, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let f = std::fs::File::create(&path).expect("bag");
                    let mut w = mcap::WriteOptions::new()
                        .profile("ros2")
                        .compression(comp)
                        .chunk_size(Some(256 * 1024))
                        .compression_threads(0)
                        .compression_level(level)
                        .disable_seeking(true)
                        .create(f)
                        .expect("writer");
                    let schema = w
                        .add_schema("sensor_msgs/msg/Imu", "ros2msg", b"")
                        .expect("schema");
                    let ch = w
                        .add_channel(schema, "imu/data", "cdr", &Default::default())
                        .expect("channel");
                    let t0 = Instant::now();
                    for (i, m) in imu.iter().enumerate() {
                        let t = 1_000_000_000 + i as u64 * 1_220_703;
                        let header = mcap::records::MessageHeader {
                            channel_id: ch,
                            sequence: i as u32,
                            log_time: t,
                            publish_time: t,
                        };
                        w.write_to_known_channel(&header, m).expect("write");
                    }
                    total += t0.elapsed();
                    w.finish().expect("finish");
                }
                total
            })
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bytes -> frames -> SI -> filter -> messages (-> CDR, -> MCAP), per frame.
fn pipeline(c: &mut Criterion, d: &Data) {
    let params = Params::default();
    let cfg = params.settings().output.message_config();
    let mut g = c.benchmark_group("pipeline");
    g.throughput(Throughput::Elements(FRAMES as u64));
    g.bench_function("to_messages", |b| {
        b.iter(|| {
            let mut p = Pipeline::new(PipelineConfig::default());
            let mut n = 0usize;
            for (i, c) in d.bytes.chunks(READ_BYTES).enumerate() {
                p.push_bytes(c, 1.0e9 + i as f64 * 4.0 * DT_S, &mut |o| {
                    let m = messages(o, &cfg);
                    n += m.imu.is_some() as usize;
                });
            }
            black_box(n)
        })
    });
    g.bench_function("to_cdr", |b| {
        b.iter(|| {
            let mut p = Pipeline::new(PipelineConfig::default());
            let mut n = 0usize;
            for (i, c) in d.bytes.chunks(READ_BYTES).enumerate() {
                p.push_bytes(c, 1.0e9 + i as f64 * 4.0 * DT_S, &mut |o| {
                    let m = messages(o, &cfg);
                    n += to_cdr(&m.imu_raw).len();
                    if let Some(i) = &m.imu {
                        n += to_cdr(i).len();
                    }
                    if let Some(mg) = &m.mag {
                        n += to_cdr(mg).len();
                    }
                });
            }
            black_box(n)
        })
    });
    let dir = std::env::temp_dir().join(format!("trifuse-bench-p{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("pipeline.mcap");
    // What `trifuse replay --record` does per read: the serial chunk and every output.
    for comp in ["zstd", "none"] {
        let mut params = params.clone();
        params
            .set("bag_compression", &trifuse::params::Value::Str(comp.into()))
            .expect("bag_compression");
        g.bench_function(format!("to_mcap_{comp}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let settings = params.settings();
                    let mut rec = Recorder::create(
                        &path,
                        RecorderConfig {
                            names: trifuse::iface::catalogue::TopicNames::resolve("/", &[]),
                            with_truth: false,
                            compression: settings.record.compression,
                            split: settings.record.split,
                            params_yaml: params.to_yaml(),
                            qos_overrides: &settings.ros.qos_overrides,
                            source: "bench",
                            baud: 460_800,
                        },
                    )
                    .expect("bag");
                    let mut p = Pipeline::new(PipelineConfig::default());
                    let t0 = Instant::now();
                    for (i, c) in d.bytes.chunks(READ_BYTES).enumerate() {
                        let t = 1.0e9 + i as f64 * 4.0 * DT_S;
                        rec.serial_chunk("bench", c, Time::from_secs_f64(t))
                            .expect("chunk");
                        p.push_bytes(c, t, &mut |o| {
                            rec.messages(&messages(o, &cfg), t).expect("write");
                        });
                    }
                    total += t0.elapsed();
                    rec.finish(&p.stats()).expect("finish");
                }
                total
            })
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn all(c: &mut Criterion) {
    let d = data();
    decoder(c, &d);
    board(c, &d);
    filters(c, &d);
    cdr(c, &d);
    mcap_write(c, &d);
    pipeline(c, &d);
}

criterion_group! {
    name = benches;
    // Short runs: the whole suite stays around two minutes on 2 cores.
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    targets = all
}
criterion_main!(benches);
