// `trifuse replay`: a bag's recorded serial bytes through the run loop again.

use super::context::Ctx;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use trifuse::app::replay::{replay, ParamsSource, ReplayOptions};
use trifuse::app::setup::Outputs;

#[derive(clap::Args)]
pub struct Args {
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
    #[command(flatten)]
    outputs: super::context::OutputArgs,
    /// Re-fuse with these parameters instead of the ones stored in the bag.
    #[arg(long)]
    params_file: Option<PathBuf>,
    /// Fail unless the outputs equal the recorded ones byte for byte.
    #[arg(long)]
    verify: bool,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    if let Some(r) = &a.record {
        trifuse::bag::writer::prepare_new(r, a.overwrite).context("--record")?;
    }
    if let Some(r) = a.rate {
        if !(r.is_finite() && r > 0.0) {
            bail!("--rate {r}: the playback rate must be a positive finite number (1 = the recorded timing; leave it out for as fast as possible)");
        }
    }
    // Re-fuse with other parameters when any are given: a file, or --ros-args -p or
    // --params-file (none of them is dropped silently).
    let params = ctx.given_params(a.params_file.as_ref())?;
    let publish = if a.publish {
        Some(ctx.ros_config()?)
    } else {
        None
    };
    trifuse::edge::signals::install();
    let r = replay(
        &a.bag,
        ReplayOptions {
            params,
            rate: a.rate,
            publish,
            transport: a.outputs.transport,
            outputs: Outputs {
                record: a.record.clone(),
                csv: a.outputs.csv.clone(),
                foxglove: a.outputs.foxglove,
            },
        },
    )
    .with_context(|| format!("replaying {}", a.bag.display()))?;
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
    if a.rate.is_none() && r.process_s > 0.0 {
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
        if a.verify {
            bail!("--verify: the replay differs from the recording");
        }
    }
    if let Some(out) = a.record {
        println!("replay: recorded {}", out.display());
    }
    Ok(())
}
