# Magnetic field in tesla; covariance row-major 3x3, all zero = unknown.
std_msgs/Header header
geometry_msgs/Vector3 magnetic_field
float64[9] magnetic_field_covariance
