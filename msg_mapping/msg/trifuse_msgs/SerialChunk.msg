# Bytes exactly as one read from the board's serial port returned them (wire protocol
# v1, firmware/PROTOCOL.md). header.stamp = host time of the read; frame_id = port path.
# Replay feeds these through the same decoder, so corrupted bytes are kept too.
std_msgs/Header header
uint8[] data
