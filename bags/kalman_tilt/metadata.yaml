rosbag2_bagfile_information:
  version: 5
  storage_identifier: mcap
  duration:
    nanoseconds: 9049340486
  starting_time:
    nanoseconds_since_epoch: 1797368197828944445
  message_count: 22653
  topics_with_message_count:
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 17
  - topic_metadata:
      name: /imu/data
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 5736
  - topic_metadata:
      name: /imu/data_raw
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 7373
  - topic_metadata:
      name: /imu/mag
      type: sensor_msgs/msg/MagneticField
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 223
  - topic_metadata:
      name: /imu/temperature
      type: sensor_msgs/msg/Temperature
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 89
  - topic_metadata:
      name: /trifuse/ground_truth
      type: geometry_msgs/msg/QuaternionStamped
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 7373
  - topic_metadata:
      name: /trifuse/serial
      type: trifuse_msgs/msg/SerialChunk
      serialization_format: cdr
      offered_qos_profiles: |
        - history: 1
          depth: 10
          reliability: 1
          durability: 2
          deadline:
            sec: 2147483647
            nsec: 4294967295
          lifespan:
            sec: 2147483647
            nsec: 4294967295
          liveliness: 1
          liveliness_lease_duration:
            sec: 2147483647
            nsec: 4294967295
          avoid_ros_namespace_conventions: false
    message_count: 1842
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - kalman_tilt_0.mcap
  files:
  - path: kalman_tilt_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797368197828944445
    duration:
      nanoseconds: 9049340486
    message_count: 22653
