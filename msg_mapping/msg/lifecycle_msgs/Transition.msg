# A lifecycle transition (ids as lifecycle_msgs: 1 configure, 2 cleanup, 3 activate,
# 4 deactivate, 5-7 shutdown from unconfigured/inactive/active, 97-99 callback results).
uint8 id
string label
