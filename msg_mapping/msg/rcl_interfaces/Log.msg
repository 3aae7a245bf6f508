# /rosout (published by the node through ros2-client): one log line. Levels as rcl:
# 10 DEBUG, 20 INFO, 30 WARN, 40 ERROR, 50 FATAL (constants not hashed, so omitted).
builtin_interfaces/Time stamp
uint8 level
string name
string msg
string file
string function
uint32 line
