// The trifuse command line: parses, and dispatches to one file per subcommand. Library
// errors are typed; here they get context and one exit policy: 0 on success, 1 on any
// error (message on stderr), 2 on bad usage (clap, a bad --ros-args).
// (No inner doc comments: `src/bin/trifuse_node.rs` includes this module by path.)

mod allan;
mod bag;
mod calibrate;
mod context;
mod demo;
mod eval;
mod filter;
mod info;
mod log;
mod replay;
mod run;
mod security;
mod sim;
mod smooth;

use clap::{Parser, Subcommand};
use context::Ctx;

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
    Filter(filter::Args),
    /// Read a board on a serial port, publish ROS 2 topics, optionally record a bag.
    Run(run::Args),
    /// The virtual board: write the byte stream a board would send.
    Sim(sim::Args),
    /// Virtual board on a pseudo-terminal, the node reading it as a real port, topics
    /// published (loopback only), a bag recorded, accuracy printed.
    Demo(demo::Args),
    /// Feed a bag's recorded serial bytes through the pipeline again.
    Replay(replay::Args),
    /// Topics, types, counts, duration, rates and frame errors of a bag.
    Info(info::Args),
    /// Offline smoothing of a recorded bag: a copy whose imu/data carries the smoother's
    /// orientation and covariance (forward and backward Kalman filters; ENU bags).
    Smooth(smooth::Args),
    /// Score a filter on trial files with ground truth (the BROAD format and metric).
    Eval(eval::Args),
    /// Overlapping Allan deviation of the gyro and accelerometer axes of a still
    /// recording (bag, or a trial file in the BROAD format): random walk, bias
    /// instability and the best averaging time for the gyro offset (seed section 2).
    Allan(allan::Args),
    /// Calibration from recorded bags, written to a calibration file the node reads.
    Calibrate {
        #[command(subcommand)]
        cmd: calibrate::Cmd,
    },
    /// SROS2 keystores: create-keystore, create-enclave, create-permission (README
    /// "Security").
    Security {
        #[command(subcommand)]
        cmd: security::Cmd,
    },
    /// Bag maintenance.
    Bag {
        #[command(subcommand)]
        cmd: bag::Cmd,
    },
}

/// Prints the error chain (without the repeats of errors that already quote their
/// source) and exits 1.
fn fail(e: anyhow::Error) -> ! {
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

pub fn main() {
    // A closed stdout (`trifuse info bag | head`) ends the program quietly, as for other
    // Unix tools, instead of a panic in println!.
    // SAFETY: setting a signal disposition to its default has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    log::init();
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
    // ROS arguments follow `--ros-args` (as `ros2 run` passes them); the rest is ours.
    let (ours, ros) = match argv.iter().position(|a| a == "--ros-args") {
        Some(i) => (argv[..i].to_vec(), argv[i + 1..].to_vec()),
        None => (argv, Vec::new()),
    };
    let ctx = match Ctx::from_ros_args(&ros) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("trifuse: error: {e}");
            std::process::exit(2);
        }
    };
    let cli = Cli::parse_from(ours);
    // Parameters mean nothing to `info` (it reads what the bag holds) nor to `sim` (the
    // virtual board has no parameters): refuse them there rather than drop them.
    if ctx.params_given() {
        let what = match &cli.cmd {
            Cmd::Info(_) => Some("info reads what the bag holds"),
            Cmd::Sim(_) => Some("the virtual board has no parameters"),
            _ => None,
        };
        if let Some(why) = what {
            eprintln!("trifuse: error: --ros-args -p/--params-file mean nothing here: {why}");
            std::process::exit(2);
        }
    }
    let r = match cli.cmd {
        Cmd::Run(a) => run::run(&ctx, a),
        Cmd::Filter(a) => filter::run(&ctx, a),
        Cmd::Sim(a) => sim::run(a),
        Cmd::Demo(a) => demo::run(&ctx, a),
        Cmd::Replay(a) => replay::run(&ctx, a),
        Cmd::Info(a) => info::run(a),
        Cmd::Smooth(a) => smooth::run(&ctx, a),
        Cmd::Calibrate { cmd } => calibrate::run(&ctx, cmd),
        Cmd::Allan(a) => allan::run(&ctx, a),
        Cmd::Eval(a) => eval::run(&ctx, a),
        Cmd::Bag { cmd } => bag::run(cmd),
        Cmd::Security { cmd } => security::run(cmd),
    };
    if let Err(e) = r {
        fail(e);
    }
}
