// `trifuse filter`: another driver's imu/data_raw + imu/mag -> imu/data.

use super::context::Ctx;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// ROS 2 parameter file.
    #[arg(long)]
    params_file: Option<PathBuf>,
    /// Serve a live view to Foxglove (WebSocket) on ADDR:PORT; alone, 127.0.0.1:8765
    /// (another interface only when given, as with DDS); overrides `foxglove_port`.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = trifuse::app::sinks::foxglove::DEFAULT_ADDR,
          value_parser = super::context::foxglove_addr)]
    foxglove: Option<std::net::SocketAddr>,
    /// The middleware: dds or zenoh; overrides the `transport` parameter and
    /// RMW_IMPLEMENTATION.
    #[arg(long, value_parser = super::context::transport)]
    transport: Option<trifuse::app::middleware::Transport>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let params = ctx.load_params(a.params_file.as_ref())?;
    let mut ros = ctx.ros_config()?;
    ros.qos_overrides = params.qos_overrides();
    trifuse::edge::signals::install();
    use trifuse::iface::catalogue::{topic, TopicId};
    let name = |id| topic(id).resolve(&ros.namespace, &ros.remaps);
    eprintln!(
        "trifuse: filter node: {} + {} -> {} ({} filter), domain {}",
        name(TopicId::ImuRaw),
        name(TopicId::Mag),
        name(TopicId::Imu),
        params.settings().pipeline.filter.kind.name(),
        ros.domain_id
    );
    let view = trifuse::app::setup::Outputs {
        foxglove: a.foxglove,
        ..Default::default()
    }
    .foxglove_addr(&params);
    let transport = trifuse::app::middleware::Transport::select(
        a.transport,
        &params.settings().ros.transport,
        std::env::var("RMW_IMPLEMENTATION").ok().as_deref(),
    );
    let s =
        trifuse::app::filter_node::run(&params, &ros, view, transport).context("filter node")?;
    eprintln!(
        "trifuse: filter: {} {} and {} {} in, {} {} out, {} restarts, {} dropped",
        s.imu_in,
        topic(TopicId::ImuRaw).name,
        s.mag_in,
        topic(TopicId::Mag).name,
        s.published,
        topic(TopicId::Imu).name,
        s.restarts,
        s.dropped
    );
    Ok(())
}
