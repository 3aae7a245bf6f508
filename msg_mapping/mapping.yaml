# Board fields -> ROS message fields. Read by src/board/axes.rs (compiled in) and applied in
# one place: trifuse::board::BoardModel. See msg_mapping/README.md for the units.
#
# Each matrix maps a sensor's own axes to the board (body) frame of REP-103:
# x forward, y left, z up. Rows are body x, y, z; entries are -1, 0 or 1 (a signed
# permutation, so the mapping is a proper rotation and exact in integer counts).
#
# ADIS16350: its package axes are taken as the board axes (the seed's board mounts it
# flat, x toward the connector). HMC1043: mounted beside it with parallel axes.
# Both are assumptions about the seed's board [U]; a different board changes only this file.
imu_to_body:
  - [1, 0, 0]
  - [0, 1, 0]
  - [0, 0, 1]
mag_to_body:
  - [1, 0, 0]
  - [0, 1, 0]
  - [0, 0, 1]
