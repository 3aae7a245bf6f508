"""ROS 2 launch file for trifuse (installed to share/trifuse/launch by colcon).

    ros2 launch trifuse trifuse.launch.py port:=/dev/trifuse namespace:=/robot1

Starts the `trifuse_node` executable (lib/trifuse/trifuse_node: `trifuse run` driven by
parameters) with launch_ros's Node action, so every setting is a ROS parameter:
the parameter file (default: share/trifuse/config/trifuse.yaml, every parameter with its
default) and then `port` from the launch argument. Arguments: port (serial device,
default /dev/trifuse from config/99-trifuse.rules), params_file, namespace (default /),
node_name (default trifuse).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("trifuse")
    return LaunchDescription([
        DeclareLaunchArgument("port", default_value="/dev/trifuse"),
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "trifuse.yaml")),
        DeclareLaunchArgument("namespace", default_value="/"),
        DeclareLaunchArgument("node_name", default_value="trifuse"),
        Node(
            package="trifuse",
            executable="trifuse_node",
            name=LaunchConfiguration("node_name"),
            namespace=LaunchConfiguration("namespace"),
            parameters=[LaunchConfiguration("params_file"),
                        {"port": LaunchConfiguration("port")}],
            output="screen",
            sigterm_timeout="5",
        ),
    ])
