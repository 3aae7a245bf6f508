//! `trifuse_node`: `trifuse run` driven by parameters alone, the executable `ros2 run
//! trifuse trifuse_node --ros-args --params-file f.yaml` and launch_ros's
//! `Node(package='trifuse', executable='trifuse_node', parameters=[...])` start. The same
//! program as `trifuse` (its `main` sees its own name and runs `run`); `port`, `baud`,
//! `record` and `no_publish` come from the parameters.
// The same program: main.rs holds no inner attributes or doc comments for this reason.
include!("../main.rs");
