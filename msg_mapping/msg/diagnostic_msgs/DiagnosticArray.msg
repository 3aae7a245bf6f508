# Diagnostics of one or more components.
std_msgs/Header header
diagnostic_msgs/DiagnosticStatus[] status
