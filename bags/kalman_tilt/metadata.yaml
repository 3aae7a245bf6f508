rosbag2_bagfile_information:
  version: 8
  storage_identifier: mcap
  duration:
    nanoseconds: 9048583031
  starting_time:
    nanoseconds_since_epoch: 1797578994676490307
  message_count: 22655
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
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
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
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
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
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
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
      type_description_hash: RIHS01_e80f32f56a20486c9923008fc1a1db07bbb273cbbf6a5b3bfa00835ee00e4dff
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
      type_description_hash: RIHS01_72514a14126ab9f8a9abec974c78e5610a367b59db5da355ff1fb982d5bad4b8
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
      type_description_hash: RIHS01_381add86c6c3160644d228ca342182c7fd6c7fab11c7a85ad817a9cc22dbac6e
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
      type_description_hash: RIHS01_5afeb24a51021bf599d1d8ad0653f59f3554afed335bb884ac904a044cb192f1
    message_count: 1844
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - kalman_tilt_0.mcap
  files:
  - path: kalman_tilt_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797578994676490307
    duration:
      nanoseconds: 9048583031
    message_count: 22655
  custom_data: {}
  ros_distro: jazzy
