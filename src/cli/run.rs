// `trifuse run` (and `trifuse_node`): a board on a serial port -> the run loop.

use super::context::{load_calibration, Ctx};
use anyhow::{Context, Result};
use std::path::PathBuf;
use trifuse::app::live::{self, LiveConfig};
use trifuse::app::setup::Outputs;
use trifuse::app::sources::serial::SerialSource;

#[derive(clap::Args)]
pub struct Args {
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
    #[command(flatten)]
    outputs: super::context::OutputArgs,
    /// Record only: open no DDS participant; overrides `no_publish`.
    #[arg(long)]
    no_publish: bool,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let params = ctx.load_params(a.params_file.as_ref())?;
    // The CLI flags win over the parameters (`port`, `baud`, `record`, `no_publish`).
    let settings = params.settings();
    let port = a.port.unwrap_or(settings.link.port);
    let baud = a.baud.unwrap_or(settings.link.baud);
    let record = a.record.or(settings.record.path);
    let no_publish = a.no_publish || settings.record.no_publish;
    if let Some(r) = &record {
        trifuse::bag::writer::prepare_new(r, a.overwrite).context("--record")?;
    }
    let calibration = load_calibration(&params)?;
    let ros = ctx.ros_config()?;
    trifuse::edge::signals::install();
    eprintln!(
        "trifuse: reading {port} at {baud} baud, domain {}",
        ros.domain_id
    );
    let (s, _) = live::run(
        LiveConfig {
            params,
            ros,
            publish: !no_publish,
            outputs: Outputs {
                record,
                csv: a.outputs.csv,
                foxglove: a.outputs.foxglove,
            },
            calibration,
            transport: a.outputs.transport,
        },
        |link, open_now| Ok(SerialSource::new(&port, baud, link, open_now)?),
    )
    .with_context(|| format!("session on {port}"))?;
    let d = s.stats.decoder;
    eprintln!(
        "trifuse: {} frames, {} lost, {} CRC errors, {} bytes skipped, {} reconnects",
        d.frames_ok, d.lost_frames, d.crc_errors, d.skipped_bytes, s.reconnects
    );
    Ok(())
}
