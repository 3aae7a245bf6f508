// `trifuse demo`: the virtual board on a pseudo-terminal, read by the run loop as a port;
// topics published (loopback only), a bag recorded, accuracy against the truth printed.

use super::context::{find_scenario, load_calibration, Ctx};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use trifuse::app::live::{self, LiveConfig, LiveError};
use trifuse::app::setup::Outputs;
use trifuse::app::sinks::truth::TruthScore;
use trifuse::app::sources::pty::{BoardPlan, PtySource};
use trifuse::core::board::BoardModel;
use trifuse::sim::io::LinkFaults;
use trifuse::sim::{SensorModel, VirtualBoard};

#[derive(clap::Args)]
pub struct Args {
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
    #[command(flatten)]
    outputs: super::context::OutputArgs,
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

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    // The default bag is the demo's own: replaced each time; a path given is refused if
    // it exists, unless --overwrite.
    let (record, overwrite) = match a.record {
        Some(r) => (r, a.overwrite),
        None => (PathBuf::from("demo.mcap"), true),
    };
    trifuse::bag::writer::prepare_new(&record, overwrite).context("--record")?;
    let params = ctx.load_params(a.params_file.as_ref())?;
    let calibration = load_calibration(&params)?;
    let sc = find_scenario(&a.scenario)?;
    let mut ros = ctx.ros_config()?;
    ros.localhost_only = ros.localhost_only || !a.all_interfaces;
    trifuse::edge::signals::install();
    let plan = BoardPlan {
        frames: VirtualBoard::frames_for(a.duration),
        speed: a.speed,
        faults: a.corrupt.then(LinkFaults::corrupted),
    };
    let (name, seed, duration) = (sc.name, a.seed, a.duration);
    let shown = record.display().to_string();
    let mut port = String::new();
    let result = live::run(
        LiveConfig {
            params,
            ros,
            publish: !a.no_publish,
            outputs: Outputs {
                record: Some(record.clone()),
                csv: a.outputs.csv.clone(),
                foxglove: a.outputs.foxglove,
            },
            calibration,
            transport: a.outputs.transport,
        },
        |link, open_now| {
            let make =
                move || VirtualBoard::new(sc, SensorModel::default(), BoardModel::default(), seed);
            let src = PtySource::start(make, plan, link, open_now).map_err(LiveError::Source)?;
            port = trifuse::app::source::Source::name(&src).to_string();
            eprintln!("demo: virtual board '{name}' on {port}, {duration} s, recording {shown}");
            Ok(src)
        },
    );
    let (s, source) = result.with_context(|| format!("node reading {port}"))?;
    let sent = source.join()?;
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
    let score = s.part::<TruthScore>().copied().unwrap_or_default();
    match score.rmse_deg {
        Some((total, heading, incl)) => {
            eprintln!(
                "demo: heading RMSE {heading:.2} deg, inclination RMSE {incl:.2} deg over {} samples",
                score.scored
            );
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
