// trifuse command line. Library errors are typed; here they get context and one exit
// policy: 0 on success, 1 on any error (message on stderr), 2 on bad usage (clap).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use trifuse::board::BoardModel;
use trifuse::params::Params;
use trifuse::ros::node::RosConfig;
use trifuse::session::{self, SessionConfig};
use trifuse::sim::{scenario, SensorModel, VirtualBoard};
use trifuse::wire::BAUD_RATE;

const NODE_NAME: &str = "trifuse";

#[derive(Parser)]
#[command(
    name = "trifuse",
    version,
    about = "ROS 2 driver and fusion node for the ADIS16350 + HMC1043 board"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Filter node for another driver: subscribe imu/data_raw and imu/mag, publish imu/data
    /// (a drop-in for imu_filter_madgwick; `filter` parameter selects the filter).
    Filter {
        /// ROS 2 parameter file.
        #[arg(long)]
        params_file: Option<PathBuf>,
    },
    /// Read a board on a serial port, publish ROS 2 topics, optionally record a bag.
    Run {
        /// Serial device, e.g. /dev/ttyUSB0 (or a pseudo-terminal from `trifuse sim --pty`);
        /// overrides the `port` parameter.
        #[arg(long)]
        port: Option<String>,
        /// UART baud rate (the firmware sends at 460800); overrides the `baud` parameter.
        #[arg(long)]
        baud: Option<u32>,
        /// ROS 2 parameter file (default: built-in defaults, as in config/trifuse.yaml).
        #[arg(long)]
        params_file: Option<PathBuf>,
        /// Record a bag: a .mcap file, or else a rosbag2 directory; overrides `record`.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Replace an existing bag at the --record path (never a folder that is not a bag).
        #[arg(long)]
        overwrite: bool,
        /// Record only: open no DDS participant; overrides `no_publish`.
        #[arg(long)]
        no_publish: bool,
    },
    /// The virtual board: write the byte stream a board would send.
    Sim {
        /// Motion scenario (see --list).
        #[arg(long, default_value = "seed_tilt")]
        scenario: String,
        /// Seconds of data (default: the scenario's length).
        #[arg(long)]
        duration: Option<f64>,
        /// List the scenarios and exit.
        #[arg(long)]
        list: bool,
        /// Create a pseudo-terminal and print its path.
        #[arg(long, conflicts_with = "out")]
        pty: bool,
        /// Write the byte stream to this file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Pace: 1 = real time, 0 = as fast as possible (default 1 for --pty, 0 for --out).
        #[arg(long)]
        speed: Option<f64>,
        /// Noise seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Corrupt the link: bit errors, dropped bytes, noise bursts, outages.
        #[arg(long)]
        corrupt: bool,
        /// Write the firmware-in-the-loop stimulus instead: one line per sample with the
        /// ADIS16350 words (gyro xyz, accel xyz, temp, diag) and the SET and RESET codes.
        #[arg(long, conflicts_with_all = ["pty", "out"])]
        stimulus: Option<PathBuf>,
        /// Frames per second of the board (819.2; the 460800-baud line carries 1123.9).
        #[arg(long, default_value_t = trifuse::wire::NOMINAL_FRAME_RATE_HZ)]
        frame_rate: f64,
    },
    /// Virtual board on a pseudo-terminal, the node reading it as a real port, topics
    /// published (loopback only), a bag recorded, accuracy printed.
    Demo(DemoArgs),
    /// Feed a bag's recorded serial bytes through the pipeline again.
    Replay {
        /// Bag (.mcap file or rosbag2 directory).
        bag: PathBuf,
        /// Playback rate, 1 = original timing (default: as fast as possible).
        #[arg(long, conflicts_with = "max")]
        rate: Option<f64>,
        /// As fast as possible (the default).
        #[arg(long)]
        max: bool,
        /// Publish the outputs on ROS 2.
        #[arg(long)]
        publish: bool,
        /// Record the replay's outputs to a new bag.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Replace an existing bag at the --record path (never a folder that is not a bag).
        #[arg(long)]
        overwrite: bool,
        /// Re-fuse with these parameters instead of the ones stored in the bag.
        #[arg(long)]
        params_file: Option<PathBuf>,
        /// Fail unless the outputs equal the recorded ones byte for byte.
        #[arg(long)]
        verify: bool,
    },
    /// Topics, types, counts, duration, rates and frame errors of a bag.
    Info { bag: PathBuf },
    /// Offline smoothing of a recorded bag: a copy whose imu/data carries the smoother's
    /// orientation and covariance (forward and backward Kalman filters; ENU bags).
    Smooth {
        /// The recorded bag (.mcap or rosbag2 directory).
        bag: PathBuf,
        /// The new bag (must not exist).
        #[arg(long)]
        out: PathBuf,
        /// ROS 2 parameter file (the kalman_* parameters; default: the bag's own).
        #[arg(long)]
        params_file: Option<PathBuf>,
    },
    /// Score a filter on trial files with ground truth (the BROAD format and metric).
    Eval {
        /// Filter: kalman or complementary (the seed's); default: the `filter` parameter
        /// (kalman unless --params-file says otherwise); parameters from --params-file.
        #[arg(long)]
        filter: Option<String>,
        /// Gyro + accelerometer only; one heading offset per trial is removed.
        #[arg(long = "6d")]
        six_d: bool,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Score the offline smoother (forward and backward Kalman filters: it uses the
        /// future too), for recordings.
        #[arg(long)]
        offline: bool,
        /// Write an error-over-time SVG per trial into this folder.
        #[arg(long)]
        plots: Option<PathBuf>,
        /// Write each trial's estimate as DIR/<trial>.csv (w,x,y,z per input sample).
        #[arg(long)]
        export: Option<PathBuf>,
        /// ROS 2 parameter file (the filter parameters).
        #[arg(long)]
        params_file: Option<PathBuf>,
        #[arg(required = true)]
        trials: Vec<PathBuf>,
    },
    /// Overlapping Allan deviation of the gyro and accelerometer axes of a still
    /// recording (bag, or a trial file in the BROAD format): random walk, bias
    /// instability and the best averaging time for the gyro offset (seed section 2).
    Allan {
        /// Bag (.mcap or rosbag2 directory) or trial file (.csv / .csv.gz).
        input: PathBuf,
        /// Write allan_gyro.svg and allan_accel.svg (log-log plots) into this folder.
        #[arg(long)]
        plots: Option<PathBuf>,
        #[arg(long)]
        params_file: Option<PathBuf>,
    },
    /// Calibration from recorded bags, written to a calibration file the node reads.
    Calibrate {
        #[command(subcommand)]
        cmd: CalibrateCmd,
    },
    /// Bag maintenance.
    Bag {
        #[command(subcommand)]
        cmd: BagCmd,
    },
}

#[derive(Subcommand)]
enum CalibrateCmd {
    /// Gyro offset from a standstill recording (seed section 2): the mean over the
    /// averaging time that minimises the gyro's Allan deviation, at the recording's end.
    Gyro {
        bag: PathBuf,
        /// Average the last this many seconds instead, s.
        #[arg(long)]
        window: Option<f64>,
        /// Calibration file to write (updated if it exists).
        #[arg(long, default_value = "trifuse_calibration.yaml")]
        out: PathBuf,
        #[arg(long)]
        params_file: Option<PathBuf>,
    },
    /// Temperature coefficients (seed eq. 1 and 3) from a still warm-up or cool-down.
    Temp {
        bag: PathBuf,
        #[arg(long, default_value = "trifuse_calibration.yaml")]
        out: PathBuf,
        #[arg(long)]
        params_file: Option<PathBuf>,
    },
    /// Magnetometer hard and soft iron (ellipsoid fit) from a recording turned through
    /// every orientation (try `trifuse demo --scenario iron_tumble`).
    Mag {
        bag: PathBuf,
        #[arg(long, default_value = "trifuse_calibration.yaml")]
        out: PathBuf,
        #[arg(long)]
        params_file: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum BagCmd {
    /// Salvage every complete chunk of a bag that was cut off (power loss, SIGKILL).
    Recover { input: PathBuf, output: PathBuf },
}

fn load_params(file: Option<&PathBuf>) -> Result<Params> {
    let ros = ros_args();
    let node = ros.node_name.as_deref().unwrap_or(NODE_NAME);
    let ns = ros.namespace.as_deref().unwrap_or("/");
    let mut p = Params::default();
    // Order as rclcpp: the files (ours, then --ros-args --params-file), then each -p.
    for f in file.into_iter().chain(ros.params_files.iter()) {
        p.load_file(f, node, ns).context("loading parameters")?;
    }
    for (k, v) in &ros.params {
        p.set_yaml(k, v)
            .map_err(|reason| anyhow::anyhow!("--ros-args -p {k}: {reason}"))?;
    }
    Ok(p)
}

/// The arguments after `--ros-args`, parsed once in `main`.
static ROS_ARGS: std::sync::OnceLock<trifuse::ros_args::RosArgs> = std::sync::OnceLock::new();

fn ros_args() -> &'static trifuse::ros_args::RosArgs {
    ROS_ARGS.get_or_init(Default::default)
}

/// The node's place on the graph: environment, then `--ros-args -r` overrides.
fn ros_config() -> Result<RosConfig> {
    let a = ros_args();
    let mut c = RosConfig::from_env(a.node_name.as_deref().unwrap_or(NODE_NAME))?;
    if let Some(ns) = &a.namespace {
        c.namespace = ns.clone();
    }
    c.remaps = a.remaps.clone();
    Ok(c)
}

/// The calibration file the parameters name, loaded and checked.
fn load_calibration(p: &Params) -> Result<Option<(PathBuf, trifuse::calib::Calibration)>> {
    let Some(path) = p.settings().calibration_file else {
        return Ok(None);
    };
    let cal = trifuse::calib::Calibration::load(&path)
        .context("loading the calibration (parameter calibration_file)")?;
    Ok(Some((path, cal)))
}

fn find_scenario(name: &str) -> Result<scenario::Scenario> {
    match scenario::by_name(name) {
        Some(s) => Ok(s),
        None => {
            let names: Vec<&str> = scenario::all().iter().map(|s| s.name).collect();
            bail!("unknown scenario '{name}'; scenarios: {}", names.join(", "))
        }
    }
}

fn cmd_run(
    port: Option<String>,
    baud: Option<u32>,
    params_file: Option<PathBuf>,
    record: Option<PathBuf>,
    overwrite: bool,
    no_publish: bool,
) -> Result<()> {
    let params = load_params(params_file.as_ref())?;
    // The CLI flags win over the parameters (`port`, `baud`, `record`, `no_publish`).
    let settings = params.settings();
    let port = port.unwrap_or(settings.link.port);
    let baud = baud.unwrap_or(settings.link.baud);
    let record = record.or(settings.record.path);
    let no_publish = no_publish || settings.record.no_publish;
    if let Some(r) = &record {
        trifuse::bag::prepare_new(r, overwrite).context("--record")?;
    }
    let calibration = load_calibration(&params)?;
    let ros = ros_config()?;
    trifuse::signals::install();
    eprintln!(
        "trifuse: reading {port} at {baud} baud, domain {}",
        ros.domain_id
    );
    let s = session::run(SessionConfig {
        port: port.clone(),
        baud,
        params,
        ros: Some(ros),
        publish: !no_publish,
        record,
        truth: None,
        source_done: None,
        quiet: Duration::from_millis(300),
        calibration,
    })
    .with_context(|| format!("session on {port}"))?;
    let d = s.stats.decoder;
    eprintln!(
        "trifuse: {} frames, {} lost, {} CRC errors, {} bytes skipped, {} reconnects",
        d.frames_ok, d.lost_frames, d.crc_errors, d.skipped_bytes, s.reconnects
    );
    Ok(())
}

fn cmd_filter(params_file: Option<PathBuf>) -> Result<()> {
    let params = load_params(params_file.as_ref())?;
    let mut ros = ros_config()?;
    ros.qos_overrides = params.qos_overrides();
    trifuse::signals::install();
    eprintln!(
        "trifuse: filter node: {} + {} -> {} ({} filter), domain {}",
        ros.topic_name("imu/data_raw"),
        ros.topic_name("imu/mag"),
        ros.topic_name("imu/data"),
        params.settings().pipeline.filter.name(),
        ros.domain_id
    );
    let s = trifuse::filter_mode::run(&params, &ros).context("filter node")?;
    eprintln!(
        "trifuse: filter: {} imu/data_raw and {} imu/mag in, {} imu/data out, {} restarts, {} dropped",
        s.imu_in, s.mag_in, s.published, s.restarts, s.dropped
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_sim(
    scenario: String,
    duration: Option<f64>,
    list: bool,
    pty: bool,
    out: Option<PathBuf>,
    speed: Option<f64>,
    seed: u64,
    corrupt: bool,
    frame_rate: f64,
    stimulus: Option<PathBuf>,
) -> Result<()> {
    let faults = corrupt.then(trifuse::sim_io::LinkFaults::corrupted);
    if !(1.0..=5000.0).contains(&frame_rate) {
        bail!("--frame-rate {frame_rate}: must be within 1..5000 frames/s");
    }
    if list {
        for s in scenario::all() {
            println!("{:<18} {}", s.name, s.description);
        }
        return Ok(());
    }
    let sc = find_scenario(&scenario)?;
    let mut vb = VirtualBoard::new(sc, SensorModel::default(), BoardModel::default(), seed)
        .with_frame_rate(frame_rate);
    let frames = (duration.unwrap_or(vb.trajectory().duration_s()) * frame_rate).round() as u64;
    trifuse::signals::install();
    if let Some(path) = stimulus {
        let f =
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        trifuse::sim_io::write_stimulus(&mut vb, frames, &mut std::io::BufWriter::new(f))
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!(
            "sim: {frames} samples of stimulus written to {}",
            path.display()
        );
        return Ok(());
    }
    if let Some(path) = out {
        let f =
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        let n =
            trifuse::sim_io::stream(&mut vb, frames, speed.unwrap_or(0.0), &mut w, None, faults)
                .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("sim: {n} frames written to {}", path.display());
        return Ok(());
    }
    if !pty {
        bail!("give --pty or --out FILE");
    }
    let (mut master, slave) = serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
    let name = serialport::SerialPort::name(&slave).unwrap_or_default();
    println!("{name}");
    eprintln!(
        "sim: virtual board on {name}: trifuse run --port {name} (it keeps sending until Ctrl-C or --duration, whether anyone reads)"
    );
    // A write that cannot go out at once is dropped (nobody reads): keep the pace.
    serialport::SerialPort::set_timeout(&mut master, Duration::from_millis(1))
        .context("setting the pseudo-terminal's timeout")?;
    let mut out = trifuse::sim_io::Unheard::new(master);
    let n = trifuse::sim_io::stream(
        &mut vb,
        frames,
        speed.unwrap_or(1.0),
        &mut out,
        None,
        faults,
    )
    .context("writing to the pseudo-terminal")?;
    eprintln!(
        "sim: {n} frames sent, {} bytes dropped while nobody read",
        out.dropped_bytes
    );
    // Let the reader drain before the terminal disappears.
    std::thread::sleep(Duration::from_millis(500));
    drop(slave);
    Ok(())
}

#[derive(clap::Args)]
struct DemoArgs {
    /// Seconds of simulated data.
    #[arg(long, default_value_t = 30.0)]
    duration: f64,
    /// Bag to record (default demo.mcap, which each demo replaces; another existing
    /// path is refused unless --overwrite).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replace an existing bag at the --record path (never a folder that is not a bag).
    #[arg(long)]
    overwrite: bool,
    /// Motion scenario.
    #[arg(long, default_value = "seed_tilt")]
    scenario: String,
    /// Pace of the virtual board: 1 = real time.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Use every network interface for DDS instead of loopback only.
    #[arg(long)]
    all_interfaces: bool,
    /// ROS 2 parameter file.
    #[arg(long)]
    params_file: Option<PathBuf>,
    /// Record only: open no DDS participant.
    #[arg(long)]
    no_publish: bool,
    /// Noise seed of the virtual board.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Corrupt the link between board and node (see `trifuse sim --corrupt`).
    #[arg(long)]
    corrupt: bool,
}

fn cmd_demo(a: DemoArgs) -> Result<()> {
    let DemoArgs {
        duration,
        record,
        overwrite,
        scenario,
        speed,
        all_interfaces,
        params_file,
        no_publish,
        seed,
        corrupt,
    } = a;
    let faults = corrupt.then(trifuse::sim_io::LinkFaults::corrupted);
    // The default bag is the demo's own: replaced each time; a path given is refused if
    // it exists, unless --overwrite.
    let (record, overwrite) = match record {
        Some(r) => (r, overwrite),
        None => (PathBuf::from("demo.mcap"), true),
    };
    trifuse::bag::prepare_new(&record, overwrite).context("--record")?;
    let params = load_params(params_file.as_ref())?;
    let calibration = load_calibration(&params)?;
    let sc = find_scenario(&scenario)?;
    let (mut master, slave) = serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
    let port = serialport::SerialPort::name(&slave).context("pseudo-terminal has no name")?;
    eprintln!(
        "demo: virtual board '{}' on {port}, {duration} s, recording {}",
        sc.name,
        record.display()
    );
    trifuse::signals::install();
    let (tx, rx) = std::sync::mpsc::channel();
    let done = Arc::new(AtomicBool::new(false));
    let frames = VirtualBoard::frames_for(duration);
    let sim_done = done.clone();
    let sim = std::thread::spawn(move || {
        let mut vb = VirtualBoard::new(sc, SensorModel::default(), BoardModel::default(), seed);
        let r = trifuse::sim_io::stream(&mut vb, frames, speed, &mut master, Some(&tx), faults);
        sim_done.store(true, Ordering::SeqCst);
        // Keep the terminal open until the node has drained it.
        (r, master, slave)
    });
    let mut ros = ros_config()?;
    ros.localhost_only = ros.localhost_only || !all_interfaces;
    let result = session::run(SessionConfig {
        port: port.clone(),
        baud: BAUD_RATE,
        params,
        ros: Some(ros),
        publish: !no_publish,
        record: Some(record.clone()),
        truth: Some(rx),
        source_done: Some(done),
        quiet: Duration::from_millis(300),
        calibration,
    });
    let (sent, _, _) = sim
        .join()
        .map_err(|_| anyhow::anyhow!("virtual board thread panicked"))?;
    let sent = sent.context("virtual board writing to the pseudo-terminal")?;
    let s = result.with_context(|| format!("node reading {port}"))?;
    let d = s.stats.decoder;
    // Lost = frames the board sent that did not arrive intact (link faults included).
    let lost = sent.saturating_sub(d.frames_ok);
    eprintln!(
        "demo: bag {} ({} samples; decoder: {} CRC errors, {} bytes skipped)",
        record.display(),
        s.samples,
        d.crc_errors,
        d.skipped_bytes
    );
    match s.rmse_deg {
        Some((total, heading, incl)) => {
            eprintln!("demo: heading RMSE {heading:.2} deg, inclination RMSE {incl:.2} deg over {} samples", s.scored);
            println!(
                "demo: {} frames, {lost} lost, orientation RMSE {total:.2} deg vs ground truth",
                d.frames_ok
            );
        }
        None => bail!(
            "demo: {} frames, {lost} lost, but no orientation to score (too short?)",
            d.frames_ok
        ),
    }
    Ok(())
}

fn cmd_replay(
    bag: PathBuf,
    rate: Option<f64>,
    publish: bool,
    (record, overwrite): (Option<PathBuf>, bool),
    params_file: Option<PathBuf>,
    verify: bool,
) -> Result<()> {
    use trifuse::replay::{replay, ParamsSource, ReplayOptions};
    if let Some(r) = &record {
        trifuse::bag::prepare_new(r, overwrite).context("--record")?;
    }
    if let Some(r) = rate {
        if !(r.is_finite() && r > 0.0) {
            bail!("--rate {r}: the playback rate must be a positive finite number (1 = the recorded timing; leave it out for as fast as possible)");
        }
    }
    // Re-fuse with other parameters when any are given: a file, or --ros-args -p or
    // --params-file (none of them is dropped silently).
    let a = ros_args();
    let given = params_file.is_some() || !a.params.is_empty() || !a.params_files.is_empty();
    let params = given
        .then(|| load_params(params_file.as_ref()))
        .transpose()?;
    let publish = if publish { Some(ros_config()?) } else { None };
    trifuse::signals::install();
    let r = replay(
        &bag,
        ReplayOptions {
            params,
            rate,
            publish,
            record: record.clone(),
        },
    )
    .with_context(|| format!("replaying {}", bag.display()))?;
    let d = r.stats.decoder;
    let src = match r.params_source {
        ParamsSource::Bag => "the bag's parameters",
        ParamsSource::Given => "the given parameters",
        ParamsSource::Defaults => "default parameters (the bag stores none)",
    };
    println!(
        "replay: {} samples with {src}; {} frames, {} lost, {} CRC errors, {} bytes skipped",
        r.samples, d.frames_ok, d.lost_frames, d.crc_errors, d.skipped_bytes
    );
    if rate.is_none() && r.process_s > 0.0 {
        println!(
            "replay: processed {} frames in {:.3} s: {:.0} frames/s",
            d.frames_ok,
            r.process_s,
            d.frames_ok as f64 / r.process_s
        );
    }
    if let Some((t, h, i)) = r.rmse_deg {
        println!("replay: orientation RMSE {t:.3} deg (heading {h:.3}, inclination {i:.3}) vs ground truth over {} samples", r.scored);
    }
    let g = &r.golden;
    if g.is_exact() {
        println!(
            "replay: golden: all {} recorded output messages reproduced byte for byte",
            g.recorded
        );
    } else {
        println!(
            "replay: golden: {} of {} recorded output messages identical ({} replayed){}",
            g.identical,
            g.recorded,
            g.replayed,
            g.first_difference
                .as_ref()
                .map_or(String::new(), |(i, t)| format!(
                    "; first difference at message {i} ({t})"
                ))
        );
        if verify {
            bail!("--verify: the replay differs from the recording");
        }
    }
    if let Some(out) = record {
        println!("replay: recorded {}", out.display());
    }
    Ok(())
}

fn cmd_info(bag: PathBuf) -> Result<()> {
    let i = trifuse::replay::info(&bag).with_context(|| format!("reading {}", bag.display()))?;
    println!("file:     {}", i.file.display());
    println!("duration: {:.3} s", i.duration_s);
    println!("start:    {:.9} s (unix)", i.start_ns as f64 * 1e-9);
    println!(
        "params:   {}",
        if i.has_params {
            "stored (replay uses them)"
        } else {
            "not stored"
        }
    );
    println!("topics:");
    for (t, ty, n, rate) in &i.topics {
        println!("  {t:<28} {ty:<36} {n:>8} msgs {rate:>9.2} Hz");
    }
    if let Some(d) = i.decoder {
        println!(
            "frames:   {} ok, {} lost, {} CRC errors, {} framing errors, {} out of order, {} bytes skipped of {}",
            d.frames_ok, d.lost_frames, d.crc_errors, d.framing_errors, d.out_of_order, d.skipped_bytes, d.bytes_in
        );
    }
    Ok(())
}

fn cmd_allan(input: PathBuf, plots: Option<PathBuf>, params_file: Option<PathBuf>) -> Result<()> {
    use trifuse::calib::allan::{allan_deviation, svg_loglog, AllanCurve};
    let name = input.to_string_lossy();
    let is_trial = name.ends_with(".csv") || name.ends_with(".csv.gz");
    let (rate_hz, gyr, acc): (
        f64,
        Vec<nalgebra::Vector3<f64>>,
        Vec<nalgebra::Vector3<f64>>,
    ) = if is_trial {
        let t = trifuse::trial::load(&input)
            .with_context(|| format!("reading the trial {}", input.display()))?;
        (
            t.rate_hz,
            t.samples.iter().map(|s| s.gyr_rad_s).collect(),
            t.samples.iter().map(|s| s.acc_m_s2).collect(),
        )
    } else {
        let params = load_params(params_file.as_ref())?;
        let s = trifuse::calibrate::samples(&input, &params)
            .with_context(|| format!("reading {}", input.display()))?;
        (
            trifuse::wire::NOMINAL_FRAME_RATE_HZ,
            s.iter().map(|x| x.1).collect(),
            s.iter().map(|x| x.2).collect(),
        )
    };
    if gyr.len() < 100 {
        bail!(
            "{}: {} samples; the Allan deviation needs a still recording of some seconds at least",
            input.display(),
            gyr.len()
        );
    }
    let tau0 = 1.0 / rate_hz;
    let axis = |v: &[nalgebra::Vector3<f64>], i: usize| -> AllanCurve {
        let x: Vec<f64> = v.iter().map(|s| s[i]).collect();
        allan_deviation(&x, tau0, 10)
    };
    let g: Vec<AllanCurve> = (0..3).map(|i| axis(&gyr, i)).collect();
    let a: Vec<AllanCurve> = (0..3).map(|i| axis(&acc, i)).collect();
    println!(
        "allan: {} samples at {rate_hz} Hz ({:.0} s) from {}",
        gyr.len(),
        gyr.len() as f64 * tau0,
        input.display()
    );
    println!("| axis | random walk | bias instability | best averaging time |");
    println!("|---|---|---|---|");
    for (i, c) in g.iter().enumerate() {
        if let Some(f) = c.figures() {
            // rad/s*sqrt(s) -> deg/sqrt(h); rad/s -> deg/h.
            println!(
                "| gyro {} | {:.4} deg/sqrt(h) | {:.2} deg/h | {:.1} s |",
                ["x", "y", "z"][i],
                f.random_walk.to_degrees() * 60.0,
                f.bias_instability.to_degrees() * 3600.0,
                f.best_tau_s
            );
        }
    }
    for (i, c) in a.iter().enumerate() {
        if let Some(f) = c.figures() {
            // m/s^2*sqrt(s) -> m/s/sqrt(h); m/s^2 -> mg.
            println!(
                "| accel {} | {:.4} m/s/sqrt(h) | {:.3} mg | {:.1} s |",
                ["x", "y", "z"][i],
                f.random_walk * 60.0,
                f.bias_instability / 9.80665e-3,
                f.best_tau_s
            );
        }
    }
    if let Some(best) = g
        .iter()
        .filter_map(|c| c.figures())
        .map(|f| f.best_tau_s)
        .reduce(f64::max)
    {
        // A minimum below a second is motion, not the bias: no averaging time to give.
        if best < 1.0 {
            bail!(
                "{}: the gyro's Allan deviation is smallest at {best:.2} s, so the recording is not at rest (motion dominates); record the board still for minutes and run allan again",
                input.display()
            );
        }
        println!(
            "allan: average the gyro offset for about {best:.0} s (gyro_offset_window_s); the recording sets the upper limit ({:.0} s)",
            gyr.len() as f64 * tau0 / 2.0
        );
    }
    if let Some(dir) = plots {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let deg: Vec<AllanCurve> = g
            .iter()
            .map(|c| AllanCurve {
                points: c.points.iter().map(|(t, d)| (*t, d.to_degrees())).collect(),
            })
            .collect();
        let title = format!("Allan deviation, gyro ({})", input.display());
        let svg = svg_loglog(
            &title,
            "deg/s",
            &[("x", &deg[0]), ("y", &deg[1]), ("z", &deg[2])],
        );
        let p = dir.join("allan_gyro.svg");
        std::fs::write(&p, svg).with_context(|| format!("writing {}", p.display()))?;
        let title = format!("Allan deviation, accelerometer ({})", input.display());
        let svg = svg_loglog(&title, "m/s^2", &[("x", &a[0]), ("y", &a[1]), ("z", &a[2])]);
        let p2 = dir.join("allan_accel.svg");
        std::fs::write(&p2, svg).with_context(|| format!("writing {}", p2.display()))?;
        println!("allan: wrote {} and {}", p.display(), p2.display());
    }
    Ok(())
}

fn cmd_calibrate(cmd: CalibrateCmd) -> Result<()> {
    use trifuse::calib::Calibration;
    let (bag, out, params_file) = match &cmd {
        CalibrateCmd::Gyro {
            bag,
            out,
            params_file,
            ..
        }
        | CalibrateCmd::Temp {
            bag,
            out,
            params_file,
        }
        | CalibrateCmd::Mag {
            bag,
            out,
            params_file,
        } => (bag, out, params_file),
    };
    let params = load_params(params_file.as_ref())?;
    let mut cal = if out.exists() {
        Calibration::load(out).context("updating the calibration file")?
    } else {
        Calibration::new()
    };
    let v = |x: nalgebra::Vector3<f64>| vec![x.x, x.y, x.z];
    match cmd {
        CalibrateCmd::Gyro { window, .. } => {
            let g = trifuse::calibrate::gyro_offset(bag, &params, window)
                .with_context(|| format!("calibrating the gyro from {}", bag.display()))?;
            let why = match g.best_tau_s {
                // The curve ends at half the recording: a minimum there means the
                // deviation was still falling.
                Some(t) if t >= 0.4 * g.recording_s => format!(
                    "the Allan deviation still falls at {t:.1} s, its longest time: all of it is averaged, and a longer standstill gives a better offset"
                ),
                Some(t) => format!("the Allan deviation's minimum at {t:.1} s"),
                None => "--window".to_string(),
            };
            println!(
                "calibrate gyro: offset {:.5} {:.5} {:.5} deg/s (standard error {:.5} deg/s) from the last {:.1} s ({} samples; {why})",
                g.offset_rad_s.x.to_degrees(),
                g.offset_rad_s.y.to_degrees(),
                g.offset_rad_s.z.to_degrees(),
                g.standard_error_rad_s.max().to_degrees(),
                g.window_s,
                g.samples
            );
            cal.gyro_offset_rad_s = Some(v(g.offset_rad_s));
        }
        CalibrateCmd::Temp { .. } => {
            let f = trifuse::calibrate::temperature(bag, &params).with_context(|| {
                format!("fitting temperature coefficients from {}", bag.display())
            })?;
            let c = f.coefficients;
            println!(
                "calibrate temp: over {:.1}..{:.1} degC: gyro {:.5} {:.5} {:.5} deg/s/degC, accel {:.4} {:.4} {:.4} mg/degC; gyro fit residual {:.4} deg/s rms",
                f.span_c.0,
                f.span_c.1,
                c.gyr_rad_s_per_c.x.to_degrees(),
                c.gyr_rad_s_per_c.y.to_degrees(),
                c.gyr_rad_s_per_c.z.to_degrees(),
                c.acc_m_s2_per_c.x / 9.80665e-3,
                c.acc_m_s2_per_c.y / 9.80665e-3,
                c.acc_m_s2_per_c.z / 9.80665e-3,
                f.gyr_residual_rms_rad_s.max().to_degrees()
            );
            cal.gyro_temp_coeff_rad_s_per_c = Some(v(c.gyr_rad_s_per_c));
            cal.accel_temp_coeff_m_s2_per_c = Some(v(c.acc_m_s2_per_c));
        }
        CalibrateCmd::Mag { .. } => {
            let f = trifuse::calibrate::magnetometer(bag, &params)
                .with_context(|| format!("fitting the magnetometer iron from {}", bag.display()))?;
            let h = f.hard_iron_t * 1e6;
            println!(
                "calibrate mag: {} samples (coverage {:.2}): hard iron {:.3} {:.3} {:.3} uT, field {:.2} uT, fit residual {:.3} % rms",
                f.samples,
                f.coverage,
                h.x,
                h.y,
                h.z,
                f.radius_t * 1e6,
                f.residual_rms * 100.0
            );
            println!("calibrate mag: soft iron {:.5}", f.soft_iron);
            cal.mag_hard_iron_t = Some(v(f.hard_iron_t));
            cal.mag_soft_iron = Some(f.soft_iron.transpose().as_slice().to_vec());
        }
    }
    cal.save(out).context("writing the calibration file")?;
    println!(
        "calibrate: wrote {} (set calibration_file to use it)",
        out.display()
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_eval(
    filter: Option<String>,
    offline: bool,
    six_d: bool,
    json: bool,
    plots: Option<PathBuf>,
    export: Option<PathBuf>,
    params_file: Option<PathBuf>,
    trials: Vec<PathBuf>,
) -> Result<()> {
    use std::io::Write;
    use trifuse::eval::{report_json, report_table, svg_plot, TrialReport};
    let mut params = load_params(params_file.as_ref())?;
    // The filter is chosen as the node chooses it: the `filter` parameter.
    if let Some(f) = &filter {
        params
            .set("filter", &trifuse::params::Value::Str(f.clone()))
            .map_err(|e| anyhow::anyhow!("--filter {f}: {e}"))?;
    }
    if offline && filter.as_deref().is_some_and(|f| f != "kalman") {
        bail!(
            "--offline smooths with the Kalman filter; --filter {} cannot be smoothed",
            filter.unwrap_or_default()
        );
    }
    let filter = if offline {
        "offline_kalman".to_string()
    } else {
        params.settings().pipeline.filter.name().to_string()
    };
    let cfg = params.pipeline_config();
    for d in plots.iter().chain(export.iter()) {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let mut reports = Vec::new();
    for (i, path) in trials.iter().enumerate() {
        eprint!(
            "\reval: [{}/{}] {:<60}",
            i + 1,
            trials.len(),
            path.display()
        );
        let t = trifuse::trial::load(path)
            .with_context(|| format!("reading trial {}", path.display()))?;
        let est = if offline {
            trifuse::eval::run_offline(&t, cfg.kalman, six_d)
        } else {
            trifuse::eval::run(&t, trifuse::pipeline::build_filter(&cfg), six_d)
        };
        if let Some(d) = &export {
            let f = d.join(format!("{}.csv", t.name));
            let mut w = std::io::BufWriter::new(
                std::fs::File::create(&f).with_context(|| format!("creating {}", f.display()))?,
            );
            writeln!(w, "w,x,y,z")?;
            for q in &est.orientation {
                writeln!(w, "{},{},{},{}", q.w, q.i, q.j, q.k)?;
            }
        }
        let r = TrialReport::from_estimate(&t, &est, six_d);
        if let Some(d) = &plots {
            let f = d.join(format!("{}.svg", t.name));
            std::fs::write(&f, svg_plot(&r.score))
                .with_context(|| format!("writing {}", f.display()))?;
        }
        reports.push(r);
    }
    eprintln!();
    for w in reports.iter().flat_map(|r| r.warnings()) {
        eprintln!("trifuse: warning: {w}");
    }
    if json {
        println!("{}", report_json(&filter, six_d, &reports));
    } else {
        println!("{}", report_table(&reports));
    }
    let unscored: Vec<&str> = reports
        .iter()
        .filter(|r| r.unscored())
        .map(|r| r.score.name.as_str())
        .collect();
    if !unscored.is_empty() {
        bail!(
            "no score for {} (no ground truth while moving)",
            unscored.join(", ")
        );
    }
    Ok(())
}

fn cmd_smooth(bag: PathBuf, out: PathBuf, params_file: Option<PathBuf>) -> Result<()> {
    // The bag's own parameters unless a file (or -p) is given, as replay does.
    let given = params_file.is_some() || !ros_args().params.is_empty();
    let params = given
        .then(|| load_params(params_file.as_ref()))
        .transpose()?;
    let t = std::time::Instant::now();
    let r = trifuse::smooth_bag::smooth_bag(&bag, &out, params.as_ref())
        .with_context(|| format!("smoothing {}", bag.display()))?;
    println!(
        "smooth: {} samples, {} imu/data rewritten, {} messages copied, {} written in {:.2} s",
        r.samples,
        r.rewritten,
        r.copied,
        out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

fn main() {
    // A closed stdout (`trifuse info bag | head`) ends the program quietly, as for other
    // Unix tools, instead of a panic in println!.
    // SAFETY: setting a signal disposition to its default has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // ROS arguments follow `--ros-args` (as `ros2 run` passes them); the rest is ours.
    let mut argv: Vec<String> = std::env::args().collect();
    // `trifuse_node` (ros2 run trifuse trifuse_node --ros-args ...) is `trifuse run`
    // driven by parameters alone (src/bin/trifuse_node.rs).
    let exe = argv.first().map(std::path::Path::new);
    if exe
        .and_then(|p| p.file_stem())
        .is_some_and(|n| n == "trifuse_node")
    {
        argv.insert(1, "run".into());
    }
    let (ours, ros) = match argv.iter().position(|a| a == "--ros-args") {
        Some(i) => (argv[..i].to_vec(), argv[i + 1..].to_vec()),
        None => (argv, Vec::new()),
    };
    match trifuse::ros_args::parse(&ros) {
        Ok(r) => {
            trifuse::logging::configure(r.log());
            for n in r.notes() {
                trifuse::logging::console(trifuse::logging::Level::Info, &n);
            }
            let _ = ROS_ARGS.set(r);
        }
        Err(e) => {
            eprintln!("trifuse: error: {e}");
            std::process::exit(2);
        }
    }
    let cli = Cli::parse_from(ours);
    // Parameters mean nothing to `info` (it reads what the bag holds) nor to `sim` (the
    // virtual board has no parameters): refuse them there rather than drop them.
    let a = ros_args();
    if !a.params.is_empty() || !a.params_files.is_empty() {
        let what = match &cli.cmd {
            Cmd::Info { .. } => Some("info reads what the bag holds"),
            Cmd::Sim { .. } => Some("the virtual board has no parameters"),
            _ => None,
        };
        if let Some(why) = what {
            eprintln!("trifuse: error: --ros-args -p/--params-file mean nothing here: {why}");
            std::process::exit(2);
        }
    }
    let r = match cli.cmd {
        Cmd::Run {
            port,
            baud,
            params_file,
            record,
            overwrite,
            no_publish,
        } => cmd_run(port, baud, params_file, record, overwrite, no_publish),
        Cmd::Filter { params_file } => cmd_filter(params_file),
        Cmd::Sim {
            scenario,
            duration,
            list,
            pty,
            out,
            speed,
            seed,
            corrupt,
            frame_rate,
            stimulus,
        } => cmd_sim(
            scenario, duration, list, pty, out, speed, seed, corrupt, frame_rate, stimulus,
        ),
        Cmd::Demo(a) => cmd_demo(a),
        Cmd::Replay {
            bag,
            rate,
            max: _,
            publish,
            record,
            overwrite,
            params_file,
            verify,
        } => cmd_replay(bag, rate, publish, (record, overwrite), params_file, verify),
        Cmd::Info { bag } => cmd_info(bag),
        Cmd::Smooth {
            bag,
            out,
            params_file,
        } => cmd_smooth(bag, out, params_file),
        Cmd::Calibrate { cmd } => cmd_calibrate(cmd),
        Cmd::Allan {
            input,
            plots,
            params_file,
        } => cmd_allan(input, plots, params_file),
        Cmd::Eval {
            filter,
            offline,
            six_d,
            json,
            plots,
            export,
            params_file,
            trials,
        } => cmd_eval(
            filter,
            offline,
            six_d,
            json,
            plots,
            export,
            params_file,
            trials,
        ),
        Cmd::Bag {
            cmd: BagCmd::Recover { input, output },
        } => trifuse::bag_read::recover(&input, &output)
            .map(|(n, bad)| {
                println!("recover: {n} messages saved to {}", output.display());
                if bad > 0 {
                    println!("recover: {bad} chunks kept although their CRC disagrees: a message in each may be damaged");
                }
            })
            .with_context(|| format!("recovering {}", input.display())),
    };
    if let Err(e) = r {
        // The chain, without the repeats of errors that already quote their source.
        let mut parts: Vec<String> = Vec::new();
        for cause in e.chain() {
            let s = cause.to_string();
            if !parts.last().is_some_and(|p| p.contains(&s)) {
                parts.push(s);
            }
        }
        eprintln!("trifuse: error: {}", parts.join(": "));
        std::process::exit(1);
    }
}
