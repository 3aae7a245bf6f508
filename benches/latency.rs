//! End-to-end latency and load of the live node (issue 8, items 3b and 3c).
//!
//! The virtual board writes one frame at a time into a pseudo-terminal at 819.2
//! frames/s; `trifuse run` reads it, fuses and publishes; a DDS subscriber in this
//! process (ros2-client, sensor-data QoS) takes `imu/data_raw`. Latency = the message's
//! arrival minus the moment the frame's last byte was written. A pseudo-terminal has no
//! line time, so the figure is all ours (pty read, pipeline, DDS, loopback UDP); a real
//! 460800-baud line adds 41 x 10 / 460800 = 0.89 ms before the last byte arrives.
//! Over the same window the node's CPU time and peak RSS are read from /proc.
//!
//! DDS discovery is multicast: this program re-executes itself in a private network
//! namespace (`unshare -n`, loopback with multicast) and refuses to run otherwise.
//! Usage: `cargo bench --bench latency [-- SECONDS]` (default 20 s of frames).
//!
//! The floor (issue 26.1): with `TRIFUSE_LATENCY_FLOOR=PATH` the node is replaced by the
//! minimal reader `benches/floor_reader.c` built at PATH, which reads the same pty,
//! finds the frame boundaries and sends each frame twice over loopback UDP (one
//! `sendto` per message trifuse publishes for a frame) to this process. Its frames are
//! matched by their counter, and its CPU, RSS and latency are measured the same way.
//!
//! Over Zenoh (issue 24.6, a build with `--features zenoh`): with
//! `TRIFUSE_LATENCY_ZENOH=1` this process is the Zenoh router (tcp/127.0.0.1:7447, where
//! rmw_zenoh's session looks) and subscribes to `imu/data_raw` on rmw_zenoh's key; the
//! node runs with `--transport zenoh`. Same frames, same measurement.
//!
//! Under SROS2 (issue 25, a build with `--features security`): with
//! `TRIFUSE_LATENCY_SECURE=1` a keystore is made with `trifuse security` in a temporary
//! directory, the node runs in enclave /trifuse (Enforce) and this process's subscriber
//! in its own enclave, with the keystore's governance (submessages encrypted, RTPS
//! messages signed).

use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions};
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use trifuse::core::board::BoardModel;
use trifuse::core::wire::{encode_frame, Decoder, NOMINAL_FRAME_RATE_HZ};
use trifuse::iface::msgs::Imu;
use trifuse::iface::schema::RosType;
use trifuse::sim::scenario::by_name;
use trifuse::sim::{SensorModel, VirtualBoard};

fn in_private_netns() -> bool {
    std::fs::read_to_string("/proc/self/net/dev").is_ok_and(|s| {
        s.lines()
            .skip(2)
            .filter_map(|l| l.split(':').next())
            .all(|i| i.trim() == "lo")
    })
}

fn reexec_in_netns() -> ! {
    if std::env::var_os("TRIFUSE_IN_NETNS").is_some() {
        eprintln!("latency: re-executed but still not in a private network namespace; refusing to open DDS");
        std::process::exit(2);
    }
    let exe = std::env::current_exe().expect("own path");
    let setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let status = Command::new("unshare")
        .env("TRIFUSE_IN_NETNS", "1")
        .args(["-n", "sh", "-c", setup])
        .arg(&exe)
        .args(std::env::args_os().skip(1))
        .status();
    match status {
        Ok(s) => std::process::exit(s.code().unwrap_or(1)),
        Err(e) => {
            eprintln!("latency: unshare (util-linux, root) is needed for a private network namespace: {e}");
            std::process::exit(2);
        }
    }
}

fn proc_cpu_s(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the command name (which may hold spaces): utime is the 12th, stime 13th.
    let rest = s.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11).and_then(|v| v.parse().ok()).unwrap_or(0.0)
        + f.get(12).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // SAFETY: sysconf has no preconditions.
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

fn proc_kib(pid: u32, key: &str) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

enum Arrival {
    Stamp(f64),
    Counter(u16),
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn main() {
    // `cargo bench` passes `--bench`; the first number is the duration. Under
    // `cargo test --all-targets` (no `--bench`) it is a 2 s smoke run of the live path.
    let bench = std::env::args().any(|a| a == "--bench");
    let secs: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(if bench { 20.0 } else { 2.0 });
    if !in_private_netns() {
        reexec_in_netns();
    }
    let (mut master, slave) = serialport::TTYPort::pair().expect("pseudo-terminal");
    let port = serialport::SerialPort::name(&slave).expect("pty name");
    let log = std::env::temp_dir().join(format!("trifuse-latency-{}.log", std::process::id()));
    // TRIFUSE_LATENCY_ARGS: extra arguments for the node (e.g. `--ros-args -p k:=v`), to
    // measure a configuration against the default one.
    let extra: Vec<String> = std::env::var("TRIFUSE_LATENCY_ARGS")
        .map(|a| a.split_whitespace().map(String::from).collect())
        .unwrap_or_default();
    let floor = std::env::var_os("TRIFUSE_LATENCY_FLOOR");
    let udp = std::net::UdpSocket::bind("127.0.0.1:0").expect("UDP socket");
    udp.set_nonblocking(true).expect("non-blocking UDP");
    let udp_port = udp.local_addr().expect("UDP address").port().to_string();
    // The Zenoh router and subscriber, before the node starts (its router check).
    #[cfg(feature = "zenoh")]
    let zenoh_sub = std::env::var_os("TRIFUSE_LATENCY_ZENOH").map(|_| {
        use zenoh::Wait;
        let mut c = zenoh::Config::default();
        for (k, v) in [
            ("mode", r#""router""#),
            ("listen/endpoints", r#"["tcp/127.0.0.1:7447"]"#),
            ("scouting/multicast/enabled", "false"),
        ] {
            c.insert_json5(k, v).expect("zenoh configuration");
        }
        let session = zenoh::open(c).wait().expect("zenoh router");
        let sub = session
            .declare_subscriber("0/imu/data_raw/sensor_msgs::msg::dds_::Imu_/*")
            .wait()
            .expect("zenoh subscriber");
        (session, sub)
    });
    #[cfg(feature = "zenoh")]
    let extra = if zenoh_sub.is_some() {
        let mut e = vec!["--transport".to_string(), "zenoh".to_string()];
        e.extend(extra);
        e
    } else {
        extra
    };
    #[cfg(not(feature = "zenoh"))]
    if std::env::var_os("TRIFUSE_LATENCY_ZENOH").is_some() {
        eprintln!("latency: TRIFUSE_LATENCY_ZENOH needs `cargo bench --features zenoh`");
        std::process::exit(2);
    }
    // SROS2: a fresh keystore, the node's enclave and this probe's.
    let secure_dir = std::env::var_os("TRIFUSE_LATENCY_SECURE").map(|_| {
        let ks = std::env::temp_dir().join(format!("trifuse-latency-ks-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&ks);
        let tool = |args: &[&str]| {
            let ok = Command::new(env!("CARGO_BIN_EXE_trifuse"))
                .arg("security")
                .args(args)
                .stdout(Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
            assert!(
                ok,
                "trifuse security {args:?} (a build with --features security)"
            );
        };
        let k = ks.to_str().expect("temporary path").to_string();
        tool(&["create-keystore", &k]);
        tool(&["create-enclave", &k, "/trifuse"]);
        tool(&["create-enclave", &k, "/latency_probe"]);
        ks
    });
    let mut cmd = match &floor {
        Some(path) => {
            let mut c = Command::new(path);
            c.args([port.as_str(), udp_port.as_str(), "2"]);
            c
        }
        None => {
            let mut c = Command::new(env!("CARGO_BIN_EXE_trifuse"));
            c.args(["run", "--port", &port]).args(&extra);
            if let Some(ks) = &secure_dir {
                c.env("ROS_SECURITY_ENABLE", "true")
                    .env("ROS_SECURITY_STRATEGY", "Enforce")
                    .env("ROS_SECURITY_KEYSTORE", ks)
                    .env("ROS_SECURITY_ENCLAVE_OVERRIDE", "/trifuse");
            }
            c
        }
    };
    let mut node_proc = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).expect("log file"))
        .spawn()
        .expect("start trifuse run (or the floor reader)");
    let pid = node_proc.id();
    // TRIFUSE_LATENCY_FOXGLOVE=ws://HOST:PORT: one Foxglove client (Foxglove's npm
    // libraries, tests/peers/foxglove) subscribed to every channel of the node's live view
    // (pass `--foxglove HOST:PORT` in TRIFUSE_LATENCY_ARGS), for its CPU and latency cost;
    // with TRIFUSE_LATENCY_FOXGLOVE_STALL=1 the client subscribes and then reads nothing.
    let view_client = std::env::var("TRIFUSE_LATENCY_FOXGLOVE").ok().map(|url| {
        std::thread::sleep(Duration::from_millis(500));
        let mut c = Command::new("node");
        c.arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/peers/foxglove/client.mjs"
        ))
        .args([url.as_str(), &format!("{}", secs + 40.0), "/dev/null"])
        .stdout(Stdio::null());
        if std::env::var_os("TRIFUSE_LATENCY_FOXGLOVE_STALL").is_some() {
            c.arg("--stall");
        }
        c.spawn().expect("node: the Foxglove client")
    });

    let ctx = match &secure_dir {
        #[cfg(feature = "security")]
        Some(ks) => Context::with_options(
            ros2_client::ContextOptions::new()
                .enable_security(ks.join("enclaves/latency_probe"), String::new()),
        )
        .expect("secured DDS context"),
        #[cfg(not(feature = "security"))]
        Some(_) => {
            eprintln!("latency: TRIFUSE_LATENCY_SECURE needs `cargo bench --features security`");
            std::process::exit(2);
        }
        None => Context::new().expect("DDS context"),
    };
    let mut node = ctx
        .new_node(
            NodeName::new("/", "latency_probe").expect("name"),
            NodeOptions::new().enable_rosout(false),
        )
        .expect("node");
    let qos = trifuse::ros::qos::sensor_subscription_qos();
    let topic = node
        .create_topic(
            &Name::new("/imu", "data_raw").expect("topic name"),
            MessageTypeName::new(Imu::NAME.0, Imu::NAME.1),
            &qos,
        )
        .expect("topic");
    let sub = node
        .create_subscription::<Imu>(&topic, None)
        .expect("subscription");

    // What arrived: a DDS message's stamp, or the floor's datagram's frame counter.
    let mut datagram = [0u8; 64];
    let mut take = || -> Option<Arrival> {
        if floor.is_some() {
            let n = udp.recv(&mut datagram).ok()?;
            let mut d = Decoder::new();
            let f = d.push(&datagram[..n]).find_map(|e| e.frame())?;
            return Some(Arrival::Counter(f.frame.counter));
        }
        #[cfg(feature = "zenoh")]
        if let Some((_, zs)) = &zenoh_sub {
            let s = zs.try_recv().ok().flatten()?;
            let m: Imu = trifuse::iface::cdr::from_cdr(&s.payload().to_bytes()).ok()?;
            return Some(Arrival::Stamp(m.header.stamp.as_secs_f64()));
        }
        match sub.take() {
            Ok(Some((m, _))) => Some(Arrival::Stamp(m.header.stamp.as_secs_f64())),
            _ => None,
        }
    };

    let sc = by_name("seed_tilt").expect("scenario");
    let mut vb = VirtualBoard::new(sc, SensorModel::default(), BoardModel::default(), 7);
    let period = Duration::from_secs_f64(1.0 / NOMINAL_FRAME_RATE_HZ);
    let dt = 1.0 / NOMINAL_FRAME_RATE_HZ;
    let frames = (secs * NOMINAL_FRAME_RATE_HZ) as usize;

    // Discovery and start-up: stream until messages flow, then one more second.
    // Paced by the board's own clock, as a real board is, so the node's clock mapping
    // sees one consistent rate from the start.
    let start = Instant::now();
    let mut flowing: Option<Instant> = None;
    let mut warm = 0u32;
    while flowing.is_none_or(|t| t.elapsed() < Duration::from_secs(1)) {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no imu/data_raw from trifuse run within 30 s (log: {})",
            log.display()
        );
        master
            .write_all(&encode_frame(&vb.next_frame().frame))
            .expect("pty write");
        warm += 1;
        if let Some(w) = (start + period * warm).checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
        while take().is_some() {
            flowing.get_or_insert_with(Instant::now);
        }
    }

    // Measurement: write a frame at its due time, then take messages until the next
    // one is due. A message is matched to its frame by its stamp: the node maps the
    // board's sample clock to host time, so consecutive frames are `dt` apart and the
    // first message is matched to the frame written nearest its stamp.
    let cpu0 = proc_cpu_s(pid);
    let t_window = start + period * warm;
    let mut written: Vec<Instant> = Vec::with_capacity(frames);
    let mut written_epoch: Vec<f64> = Vec::with_capacity(frames);
    // Frame counter -> index in the window (the floor's datagrams name their frame).
    let mut by_counter = std::collections::HashMap::with_capacity(frames);
    let mut received = vec![false; frames];
    let mut lat_us: Vec<f64> = Vec::with_capacity(frames);
    // (stamp, frame index) of the previous matched message.
    let mut last: Option<(f64, i64)> = None;
    let epoch_s = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64())
    };
    for k in 0..frames {
        let due = t_window + period.mul_f64(k as f64);
        if let Some(w) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
        let frame = vb.next_frame().frame;
        by_counter.insert(frame.counter, k as i64);
        master.write_all(&encode_frame(&frame)).expect("pty write");
        written.push(Instant::now());
        written_epoch.push(epoch_s());
        let next_due = due + period.mul_f64(if k + 1 == frames { 20.0 } else { 0.9 });
        while Instant::now() < next_due {
            match take() {
                Some(Arrival::Counter(c)) => {
                    let arrived = Instant::now();
                    // The first of the frame's datagrams counts (as the DDS message does).
                    if let Some(&idx) = by_counter.get(&c) {
                        let i = idx as usize;
                        if i < written.len() && !received[i] {
                            received[i] = true;
                            lat_us.push((arrived - written[i]).as_secs_f64() * 1e6);
                        }
                    }
                }
                Some(Arrival::Stamp(s)) => {
                    let arrived = Instant::now();
                    // Consecutive stamps step by dt (the mapping may slew its rate
                    // slightly, never by half a frame between two messages).
                    let idx = match last {
                        Some((s_prev, i_prev)) => i_prev + ((s - s_prev) / dt).round() as i64,
                        None => (0..written_epoch.len())
                            .min_by(|&a, &b| {
                                (written_epoch[a] - s)
                                    .abs()
                                    .total_cmp(&(written_epoch[b] - s).abs())
                            })
                            .unwrap_or(0) as i64,
                    };
                    last = Some((s, idx));
                    if idx >= 0 && (idx as usize) < written.len() && !received[idx as usize] {
                        received[idx as usize] = true;
                        lat_us.push((arrived - written[idx as usize]).as_secs_f64() * 1e6);
                    }
                }
                None => std::thread::yield_now(),
            }
        }
    }
    let lost = received.iter().filter(|r| !**r).count();
    let window_s = t_window.elapsed().as_secs_f64();
    let cpu_s = proc_cpu_s(pid) - cpu0;
    let hwm = proc_kib(pid, "VmHWM:");
    let rss = proc_kib(pid, "VmRSS:");
    // SAFETY: plain kill(2) of our own child.
    unsafe { libc::kill(pid as i32, libc::SIGINT) };
    let _ = node_proc.wait();
    if let Some(mut c) = view_client {
        let _ = c.kill();
        let _ = c.wait();
    }
    let _ = std::fs::remove_file(&log);

    lat_us.sort_by(f64::total_cmp);
    assert!(!lat_us.is_empty(), "no message was matched to a frame");
    // Loopback best effort loses nothing in practice; more than 1 % is a fault.
    assert!(
        lost * 100 <= frames,
        "{lost} of {frames} frames never reached the subscriber"
    );
    println!("| measurement | value |");
    println!("|---|---|");
    println!("| frames written | {frames} at 819.2 frames/s ({window_s:.1} s) |");
    println!(
        "| messages matched | {} ({} frames without a message) |",
        lat_us.len(),
        lost
    );
    println!("| latency p50 | {:.0} us |", percentile(&lat_us, 0.5));
    println!("| latency p99 | {:.0} us |", percentile(&lat_us, 0.99));
    println!("| latency max | {:.0} us |", lat_us[lat_us.len() - 1]);
    println!(
        "| trifuse run CPU | {:.2} % of one core |",
        cpu_s / window_s * 100.0
    );
    println!(
        "| trifuse run RSS | {:.1} MiB (peak {:.1} MiB) |",
        rss / 1024.0,
        hwm / 1024.0
    );
    // Machine-readable line for scripts/bench.sh.
    println!(
        "LATENCY p50_us={:.1} p99_us={:.1} max_us={:.1} cpu_pct={:.3} rss_mib={:.2} hwm_mib={:.2} matched={} lost={lost}",
        percentile(&lat_us, 0.5),
        percentile(&lat_us, 0.99),
        lat_us[lat_us.len() - 1],
        cpu_s / window_s * 100.0,
        rss / 1024.0,
        hwm / 1024.0,
        lat_us.len()
    );
    if let Some(ks) = &secure_dir {
        let _ = std::fs::remove_dir_all(ks);
    }
}
