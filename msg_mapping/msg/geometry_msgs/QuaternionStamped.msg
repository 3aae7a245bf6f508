# A stamped orientation.
std_msgs/Header header
geometry_msgs/Quaternion quaternion
