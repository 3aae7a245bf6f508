# A lifecycle state (ids as lifecycle_msgs: 1 unconfigured, 2 inactive, 3 active,
# 4 finalized, 10-15 the transition states). Constants omitted: they are not hashed.
uint8 id
string label
