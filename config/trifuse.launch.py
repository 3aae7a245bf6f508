"""ROS 2 launch file for trifuse (for users with ROS 2 installed).

trifuse is a standalone binary, not an ament package, so it is started with
ExecuteProcess and given its ROS arguments the way `ros2 run` would pass them.

    ros2 launch config/trifuse.launch.py port:=/dev/trifuse namespace:=/robot1

Arguments: port (serial device, default /dev/trifuse from config/99-trifuse.rules; to try
it without a board, start `trifuse sim --pty` and pass the path it prints),
params_file (a ROS 2 parameter file, default config/trifuse.yaml beside this file),
namespace (default /), node_name (default trifuse), binary (default `trifuse` on PATH).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, ExecuteProcess
from launch.substitutions import LaunchConfiguration

HERE = os.path.dirname(os.path.abspath(__file__))


def _start(context):
    get = lambda name: LaunchConfiguration(name).perform(context)
    cmd = [get("binary"), "run", "--port", get("port")]
    cmd += [
        "--ros-args",
        "--params-file", get("params_file"),
        "-r", "__ns:=" + get("namespace"),
        "-r", "__node:=" + get("node_name"),
    ]
    return [ExecuteProcess(cmd=cmd, output="screen", sigterm_timeout="5")]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("port", default_value="/dev/trifuse"),
        DeclareLaunchArgument("params_file", default_value=os.path.join(HERE, "trifuse.yaml")),
        DeclareLaunchArgument("namespace", default_value="/"),
        DeclareLaunchArgument("node_name", default_value="trifuse"),
        DeclareLaunchArgument("binary", default_value="trifuse"),
        OpaqueFunction(function=_start),
    ])
