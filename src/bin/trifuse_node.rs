//! `trifuse_node`: `trifuse run` driven by parameters alone, the executable `ros2 run
//! trifuse trifuse_node --ros-args --params-file f.yaml` and launch_ros's
//! `Node(package='trifuse', executable='trifuse_node', parameters=[...])` start. The same
//! command line as `trifuse` (`cli::main` sees its own name and runs `run`); `port`,
//! `baud`, `record` and `no_publish` come from the parameters.

#[path = "../cli/mod.rs"]
mod cli;

fn main() {
    cli::main()
}
