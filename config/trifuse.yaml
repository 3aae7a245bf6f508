# trifuse parameters (ROS 2 parameter file). Every parameter the node declares is listed
# here with its default; `trifuse run --params-file F` takes a file of this form.
# Sections: `/**` applies to every node, `trifuse` (or /<ns>/trifuse) to this node and
# overrides `/**`. An unknown name, wrong type or out-of-range value is refused.
# Units are SI unless the name says otherwise (_dps, _c); frames are REP-103 (body x
# forward, y left, z up; world ENU).
/**:
  ros__parameters:
    # frame_id of every message (string). REP-145 default.
    frame_id: imu_link
    # World frame of imu/data (string): enu = REP-103 (world east-north-up, body x forward,
    # y left, z up); ned = north-east-down with the body forward-right-down (aerospace),
    # so every published vector becomes (x, -y, -z) and the specific force at rest is
    # (0, 0, -9.81).
    world_frame: enu
    # Board-to-body mounting rotation, deg (double[3]): roll, pitch, yaw about the fixed
    # x, y, z axes, as a URDF joint's rpy (v_body = R v_board). Published vectors and the
    # orientation are then the robot body's, not the board's.
    mounting_rpy_deg: [0.0, 0.0, 0.0]
    # Request/reply mapping of the std_srvs/Trigger services ~/calibrate_gyro and ~/reset
    # (string): enhanced = what rmw_fastrtps clients speak (ROS 2's default RMW);
    # cyclone = what rmw_cyclonedds clients speak. Set it to the RMW of your clients.
    service_mapping: enhanced
    # Middleware: auto (RMW_IMPLEMENTATION=rmw_zenoh_cpp selects zenoh), dds, zenoh.
    transport: auto
    # Broadcast the orientation on /tf (bool): fixed_frame -> frame_id, rotation only
    # (zero translation), every 8th sample (102.4 Hz; tf2 interpolates). Not recorded.
    publish_tf: false
    # Parent frame of that transform (string), as imu_filter_madgwick's fixed_frame.
    fixed_frame: odom
    # Orientation filter (string): kalman = multiplicative EKF with gyro bias and
    # (optional, off by default) gyro scale states (BROAD 9D 1.96 deg, 6D 2.42 deg, VQF
    # 2.36/2.43; six more IMUs in docs/fusion.md; seed scenario 0.33 deg), its
    # parameters the kalman_* below; complementary = the seed's filter (Skula, Fig. 9) on
    # quaternions, with the gyro offset measured at every standstill (BROAD 2.27/2.38
    # deg; seed scenario 0.42 deg).
    filter: kalman
    # Stamp source (string): device = board sample clock mapped to host time (jitter
    # filtered); receive = host time at the read.
    timestamp_source: device
    # Take time from /clock (rosgraph_msgs/Clock, bool), as rclcpp's use_sim_time. Stamps
    # then follow /clock; nothing is published or recorded before the first /clock.
    # A /clock that jumps forward is followed; one that jumps back is held, so that stamps
    # stay monotonic (counted as host_clock_jumps in /diagnostics).
    use_sim_time: false
    # Calibration file written by `trifuse calibrate gyro|temp` (string; empty: none).
    # Its values (gyro offset, temperature coefficients, iron) replace the parameters.
    calibration_file: ""
    # Chunk compression of recorded bags (string): zstd at level 1 (smallest, the
    # default), lz4 (faster, 14 % larger), or none (fastest; docs/profile.md).
    bag_compression: zstd
    # Split a recorded bag directory as ros2 bag record does (integers; 0: no limit):
    # NAME_0.mcap, NAME_1.mcap, ... in one rosbag2 directory, listed in its metadata.yaml.
    # max_bag_size in bytes, max_bag_duration in seconds of receive time. A .mcap file
    # path cannot be split (refused at start).
    max_bag_size: 0
    max_bag_duration: 0
    # Serial device of the board (string): /dev/trifuse is the link config/99-trifuse.rules
    # makes. `trifuse run --port` overrides it; `trifuse_node` (ros2 run) reads it here.
    port: /dev/trifuse
    # UART baud rate (9600..921600, the standard rates); the firmware sends at 460800.
    baud: 460800
    # Live view for Foxglove: a WebSocket server on 127.0.0.1 at this port (integer,
    # 0..65535; Foxglove's default is 8765); 0: off. `--foxglove ADDR:PORT` overrides it.
    foxglove_port: 0
    # Record a bag while running (string): a .mcap file, else a rosbag2 directory; empty:
    # no recording. `run --record` overrides it.
    record: ""
    # Record only (bool): open no DDS participant. `run --no-publish` overrides it.
    no_publish: false
    # Managed node (bool): start unconfigured and follow lifecycle_msgs ~/change_state:
    # configure opens the port, activate publishes and records, deactivate stops, cleanup
    # closes the port, shutdown exits (README "Managed node").
    lifecycle: false
    # Keep retrying (bool) when the serial port is missing at start or lost (unplugged):
    # backoff from 0.1 s doubling to reconnect_max_backoff_s (0.05..60 s).
    reconnect: true
    reconnect_max_backoff_s: 2.0
    # ADIS16350 gyro range, deg/s (int: 75, 150, 300). A v2 board is set to it (SENS_AVG)
    # at connect; with a v1 board it is the host's scale and must match the firmware.
    gyro_range_dps: 300
    # Talk to a protocol v2 board (bool): set the four values below and gyro_range_dps at
    # connect and after each reconnect; serve ~/self_test and ~/gyro_autonull.
    device_commands: true
    # Board sample rate, frames/s (0.8..819.2): the nearest ADIS16350 SMPL_PRD rate,
    # 1638.4/(N+1) or 52.85/(N+1) (100 gives 102.4).
    output_rate_hz: 819.2
    # ADIS16350 FIR taps (int: 1, 2, 4, 8, 16, 32, 64); 4 is the part's default.
    sensor_filter_taps: 4
    # Magnetometer rate, Hz (2..30): the nearest of 2.7, 3.3, 13.7, 27.3.
    mag_rate_hz: 27.3
    # Start-up gyro offset: standstill averaging time, s (double, 0.1..3600). The seed
    # chose 300 s from the Allan deviation; a short window is enough at start-up.
    gyro_offset_window_s: 2.0
    # Largest gyro rms about the mean that still counts as standstill, deg/s (0.01..100).
    gyro_offset_max_rms_dps: 3.0
    # Stored gyro offset, rad/s, body x y z (double[0 or 3]). Left out (the default, an
    # empty list): measured at start-up. Not written as an empty list here: rcl's YAML parser, which
    # every rclcpp/rclpy node uses, cannot type an empty list (it would be NOT_SET), so a
    # file ROS tools load gives the key only with an offset, e.g.
    # gyro_offset_rad_s: [0.001, -0.002, 0.0005]
    # Gyro temperature drift from 25 degC, rad/s per degC, body x y z (seed eq. 1).
    gyro_temp_coeff_rad_s_per_c: [0.0017453292519943296, -0.0013962634015954637, 0.0010471975511965976]
    # Accelerometer temperature drift from 25 degC, m/s^2 per degC, body x y z (seed eq. 3).
    accel_temp_coeff_m_s2_per_c: [0.004903325, -0.0039226600000000006, 0.0029419949999999998]
    # Magnetometer hard-iron offset, T, body x y z (subtracted first).
    mag_hard_iron_t: [0.0, 0.0, 0.0]
    # Magnetometer soft-iron correction, row-major 3x3 (applied after the offset).
    mag_soft_iron: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    # Magnetometer analogue chain (firmware/PROTOCOL.md, docs: board model):
    # AD7706 reference, V (1.0..3.5).
    mag_adc_vref_v: 2.5
    # AD7706 PGA gain (int: 1, 2, 4, ..., 128).
    mag_adc_pga_gain: 1
    # In-amp gain in front of the ADC (1..10000).
    mag_inamp_gain: 200.0
    # HMC1043 bridge supply, V (1..12).
    mag_bridge_supply_v: 5.0
    # HMC1043 sensitivity, mV per V per gauss (0.1..10); 1.0 is an assumption, see board.md.
    mag_sensitivity_mv_per_v_per_gauss: 1.0
    # Complementary filter: tilt correction time constant, s (0.01..1000). The seed's gain
    # per sample is k = dt / (tau + dt), so the filter behaves the same at any rate.
    complementary_tilt_tau_s: 2.0
    # Complementary filter: heading correction time constant, s (0.01..1000).
    complementary_heading_tau_s: 4.0
    # complementary filter: largest deviation of |specific force| from g still used for tilt, m/s^2 (0.01..100.0).
    complementary_acc_reject_m_s2: 2.0
    # Magnetic declination, east positive, rad (-pi..pi). 0: yaw relative to magnetic north.
    magnetic_declination_rad: 0.0
    # Kalman filter (filter: kalman) parameters; all rate-independent (densities and time
    # constants), documented in src/core/fusion/kalman.rs; defaults chosen on BROAD
    # (docs/fusion.md). The declination above applies to it too.
    # Kalman filter: gyro noise density, rad/s/sqrt(Hz) (1e-6..1.0).
    kalman_gyr_noise_rad_s_sqrt_hz: 0.004
    # Kalman filter: gyro bias random walk, rad/s/sqrt(s) (how fast the bias may wander) (0.0..0.1).
    kalman_bias_walk_rad_s_sqrt_s: 5e-5
    # Kalman filter: initial gyro bias uncertainty, rad/s (1e-6..1.0).
    kalman_bias_init_rad_s: 0.01
    # Kalman filter: gravity-direction noise density of the low-passed accelerometer, rad*sqrt(s) (tilt time constant = this / gyro noise) (1e-6..10.0).
    kalman_acc_noise_rad_sqrt_s: 0.012
    # Kalman filter: largest deviation of |specific force| from g still used, m/s^2 (0.01..100.0).
    kalman_acc_reject_m_s2: 2.0
    # Kalman filter: the accelerometer corrects the gyro bias only while the rms deviation of the specific force from its low-pass (the vector, world frame) over 1 s, beyond its rms at rest, stays below this, m/s^2 (0 = always) (0.0..100.0).
    kalman_bias_acc_max_m_s2: 0.5
    # Kalman filter: time constant of the specific force's low-pass in the world frame, s (0 = off) (0.0..10.0).
    kalman_acc_lowpass_tau_s: 3.0
    # Kalman filter: heading noise density of the magnetometer, rad*sqrt(s) (1e-6..100.0).
    kalman_mag_noise_rad_sqrt_s: 0.15
    # Kalman filter: magnetic disturbance gate, largest relative change of the field norm (0 = off) (0.0..10.0).
    kalman_mag_norm_tolerance: 0.1
    # Kalman filter: magnetic disturbance gate, largest change of the dip angle, deg (0 = off) (0.0..90.0).
    kalman_mag_dip_tolerance_deg: 10.0
    # Kalman filter: longest time a disturbed field is left out, s (a budget that starts spent and is earned by undisturbed time); after it the field is used with its noise doubled, unless no place on Earth has its norm (0.001..1e6).
    kalman_mag_reject_timeout_s: 60.0
    # Kalman filter: rotation time a new field must keep its norm and dip before it becomes the reference, s (0.001..1e6).
    kalman_mag_new_time_s: 20.0
    # Kalman filter: time constant with which the field's reference norm and dip follow the accepted field, s (0 = the first field stays the reference) (0.0..1e6).
    kalman_mag_ref_tau_s: 10.0
    # Kalman filter: rest detection, largest rms deviation of the rate from its 0.5 s mean, deg/s (variation, not size: any bias is found at rest) (0.0..100.0).
    kalman_rest_gyr_dps: 2.0
    # Kalman filter: rest detection, largest rms deviation of the specific force from its 0.5 s mean, m/s^2 (0.0..10.0).
    kalman_rest_acc_m_s2: 1.0
    # Kalman filter: rest detection, time the board must stay still, s (0.01..600.0).
    kalman_rest_time_s: 1.0
    # Kalman filter: largest gyro scale-factor error estimated per axis, fraction (also its prior standard deviation; 0 = no scale estimation) (0.0..0.1).
    kalman_gyr_scale_max: 0.0
    # The accelerometer corrects no heading, the magnetometer nothing but the heading (bool).
    kalman_decouple_heading: true
    # Age of a magnetometer sample when its frame arrives, s (0..0.5). The six AD7706
    # conversions of one sample are spread over the ~40 ms cycle, so the field is that of
    # mid-cycle: 16 frames. The heading is corrected against the attitude of that time.
    mag_latency_s: 0.01953125
    # Magnetic disturbance gate of the complementary filter (an addition to the seed's
    # filter; fusion/mag_gate.rs, after VQF, as the Kalman filter's): a field sample whose
    # norm changes by more than this fraction (0..10, 0 = off) or whose dip angle changes
    # by more than mag_dip_tolerance_deg (0..90, 0 = off) from a reference that follows
    # the accepted field is not used for heading.
    mag_norm_tolerance: 0.1
    mag_dip_tolerance_deg: 10.0
    # complementary filter: longest time a disturbed field is left out, s (a budget that starts spent and is earned by undisturbed time); after it the field is used at half the gain, unless no place on Earth has its norm (0.001..3600.0).
    mag_reject_timeout_s: 60.0
    # Covariances (REP-145): diagonal variance = stddev^2.
    # Gyro noise, rad/s (0.6 deg/s rms, ADIS16350).
    angular_velocity_stddev: 0.0105
    # Accelerometer noise, m/s^2 (35 mg rms, ADIS16350).
    linear_acceleration_stddev: 0.343
    # Magnetometer noise, T.
    magnetic_field_stddev: 2.0e-08
    # Orientation uncertainty of the complementary filter, rad (it has no covariance).
    orientation_stddev: 0.01
