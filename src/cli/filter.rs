// `trifuse filter`: another driver's imu/data_raw + imu/mag -> imu/data.

use super::context::Ctx;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// ROS 2 parameter file.
    #[arg(long)]
    params_file: Option<PathBuf>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let params = ctx.load_params(a.params_file.as_ref())?;
    let mut ros = ctx.ros_config()?;
    ros.qos_overrides = params.qos_overrides();
    trifuse::edge::signals::install();
    eprintln!(
        "trifuse: filter node: {} + {} -> {} ({} filter), domain {}",
        ros.topic_name("imu/data_raw"),
        ros.topic_name("imu/mag"),
        ros.topic_name("imu/data"),
        params.settings().pipeline.filter.kind.name(),
        ros.domain_id
    );
    let s = trifuse::app::filter_node::run(&params, &ros).context("filter node")?;
    eprintln!(
        "trifuse: filter: {} imu/data_raw and {} imu/mag in, {} imu/data out, {} restarts, {} dropped",
        s.imu_in, s.mag_in, s.published, s.restarts, s.dropped
    );
    Ok(())
}
