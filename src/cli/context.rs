// What every subcommand shares: the `--ros-args` of this invocation (parsed once in
// `main` and passed down, not kept in a global), and from them the parameters and the
// node's place on the graph.

use anyhow::{Context, Result};
use std::path::PathBuf;
use trifuse::params::Params;
use trifuse::ros::args::RosArgs;
use trifuse::ros::node::RosConfig;

/// The node's name unless `-r __node:=` says otherwise.
pub const NODE_NAME: &str = "trifuse";

pub struct Ctx {
    ros: RosArgs,
}

impl Ctx {
    /// Parses the arguments after `--ros-args` and applies their logging options.
    pub fn from_ros_args(args: &[String]) -> Result<Self, trifuse::ros::args::RosArgsError> {
        let ros = trifuse::ros::args::parse(args)?;
        trifuse::edge::logging::configure(ros.log());
        for n in ros.notes() {
            trifuse::edge::logging::console(trifuse::edge::logging::Level::Info, &n);
        }
        Ok(Ctx { ros })
    }

    /// Parameters came with `--ros-args` (`-p`, `--params-file`).
    pub fn params_given(&self) -> bool {
        !self.ros.params.is_empty() || !self.ros.params_files.is_empty()
    }

    /// The parameters: built-in defaults, then the files (ours, then `--ros-args
    /// --params-file`), then each `-p`, in rclcpp's order.
    pub fn load_params(&self, file: Option<&PathBuf>) -> Result<Params> {
        let ros = &self.ros;
        let node = ros.node_name.as_deref().unwrap_or(NODE_NAME);
        let ns = ros.namespace.as_deref().unwrap_or("/");
        let mut p = Params::default();
        for f in file.into_iter().chain(ros.params_files.iter()) {
            p.load_file(f, node, ns).context("loading parameters")?;
        }
        for (k, v) in &ros.params {
            p.set_yaml(k, v)
                .map_err(|reason| anyhow::anyhow!("--ros-args -p {k}: {reason}"))?;
        }
        Ok(p)
    }

    /// Other parameters than a bag's own were given (a file, `-p` or `--params-file`):
    /// then they are loaded, else `None` (replay and smooth use the bag's).
    pub fn given_params(&self, file: Option<&PathBuf>) -> Result<Option<Params>> {
        (file.is_some() || self.params_given())
            .then(|| self.load_params(file))
            .transpose()
    }

    /// The node's place on the graph: environment, then `--ros-args -r` overrides.
    pub fn ros_config(&self) -> Result<RosConfig> {
        let a = &self.ros;
        let mut c = RosConfig::from_env(a.node_name.as_deref().unwrap_or(NODE_NAME))?;
        if let Some(ns) = &a.namespace {
            c.namespace = ns.clone();
        }
        c.remaps = a.remaps.clone();
        c.enclave_arg = a.enclave.clone();
        Ok(c)
    }
}

/// The calibration file the parameters name, loaded and checked.
pub fn load_calibration(
    p: &Params,
) -> Result<Option<(PathBuf, trifuse::core::calib::Calibration)>> {
    let Some(path) = p.settings().calibration_file else {
        return Ok(None);
    };
    let cal = trifuse::edge::files::load_calibration(&path)
        .context("loading the calibration (parameter calibration_file)")?;
    Ok(Some((path, cal)))
}

/// A scenario of the virtual board by name; an unknown one lists them.
pub fn find_scenario(name: &str) -> Result<trifuse::sim::scenario::Scenario> {
    use trifuse::sim::scenario;
    scenario::by_name(name).ok_or_else(|| {
        let names: Vec<&str> = scenario::all().iter().map(|s| s.name).collect();
        anyhow::anyhow!("unknown scenario '{name}'; scenarios: {}", names.join(", "))
    })
}

/// The outputs `run`, `demo` and `replay` share besides `--record` (`app::setup::Outputs`).
#[derive(clap::Args)]
pub struct OutputArgs {
    /// Write every sample to this CSV file (stamp, orientation, rates, forces, field;
    /// SI units in the header), for plotting.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Serve a live view to Foxglove (WebSocket) on ADDR:PORT; alone, 127.0.0.1:8765
    /// (another interface only when given, as with DDS); overrides `foxglove_port`.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = trifuse::app::sinks::foxglove::DEFAULT_ADDR,
          value_parser = foxglove_addr)]
    pub foxglove: Option<std::net::SocketAddr>,
    /// The middleware: dds or zenoh (rmw_zenoh's mapping; README "Over Zenoh");
    /// overrides the `transport` parameter and RMW_IMPLEMENTATION.
    #[arg(long, value_parser = transport)]
    pub transport: Option<trifuse::app::middleware::Transport>,
}

/// `--transport dds|zenoh`.
pub fn transport(s: &str) -> Result<trifuse::app::middleware::Transport, String> {
    use trifuse::app::middleware::Transport;
    match s {
        "dds" => Ok(Transport::Dds),
        "zenoh" => Ok(Transport::Zenoh),
        _ => Err(format!("'{s}' is not a transport: dds or zenoh")),
    }
}

/// `--foxglove ADDR:PORT` (clap's value parser).
pub fn foxglove_addr(s: &str) -> Result<std::net::SocketAddr, String> {
    trifuse::app::sinks::foxglove::parse_addr(s).map_err(|e| e.to_string())
}
