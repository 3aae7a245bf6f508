<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trifuse</name>
  <version>0.1.0</version>
  <description>ROS 2 driver and fusion node for a three-sensor rotation-measurement board (ADIS16350 + HMC1043), in Rust: sensor_msgs/Imu and MagneticField, MCAP bags, an offline smoother.</description>
  <maintainer email="trifuse@users.noreply.github.com">trifuse developers</maintainer>
  <license>Apache-2.0</license>

  <!-- The message packages whose types the node publishes, subscribes, serves or
       records (msg_mapping/msg; trifuse_msgs/SerialChunk is carried as its own schema
       in bags only). rosdep installs them; the Rust build does not need them. -->
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <!-- launch/trifuse.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
