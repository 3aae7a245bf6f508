# Time in seconds and nanoseconds since the clock's epoch.
int32 sec
uint32 nanosec
