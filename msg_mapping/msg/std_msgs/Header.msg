# Stamp and coordinate frame of the data.
builtin_interfaces/Time stamp
string frame_id
