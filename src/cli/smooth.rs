// `trifuse smooth`: a bag's imu/data replaced by the offline smoother's.

use super::context::Ctx;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The recorded bag (.mcap or rosbag2 directory).
    bag: PathBuf,
    /// The new bag (must not exist).
    #[arg(long)]
    out: PathBuf,
    /// ROS 2 parameter file (the kalman_* parameters; default: the bag's own).
    #[arg(long)]
    params_file: Option<PathBuf>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    // The bag's own parameters unless others are given, as replay does.
    let params = ctx.given_params(a.params_file.as_ref())?;
    let t = std::time::Instant::now();
    let r = trifuse::offline::smooth::smooth_bag(&a.bag, &a.out, params.as_ref())
        .with_context(|| format!("smoothing {}", a.bag.display()))?;
    println!(
        "smooth: {} samples, {} imu/data rewritten, {} messages copied, {} written in {:.2} s",
        r.samples,
        r.rewritten,
        r.copied,
        a.out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
