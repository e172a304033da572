rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 96000040
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  message_count: 675
  topics_with_message_count:
  - topic_metadata:
      name: /corner/l1/pressure
      type: vehicle_dcc_msgs/msg/ChamberPressures
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_26a779b5eb8a4523f8705de4adc2081aa1f2ad3da82827f3ab3cbb54acf495af
    message_count: 25
  - topic_metadata:
      name: /corner/l1/stroke
      type: vehicle_dcc_msgs/msg/StrokeState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7571f3836f6b1fff47123059f49feda2884e91dc664f096499c6eb2128529100
    message_count: 25
  - topic_metadata:
      name: /corner/l1/valve_current
      type: vehicle_dcc_msgs/msg/ValveCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c5fa14f1a80b1c2423e687376349b373935ef3426ec5f59dc738849f5c0d668
    message_count: 25
  - topic_metadata:
      name: /corner/l1/telemetry
      type: vehicle_dcc_msgs/msg/CornerTelemetry
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d869ae5b2974c45ad1f5333ca1c4876658fa908fa33db0bbf92d73b23496f20a
    message_count: 25
  - topic_metadata:
      name: /corner/r1/pressure
      type: vehicle_dcc_msgs/msg/ChamberPressures
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_26a779b5eb8a4523f8705de4adc2081aa1f2ad3da82827f3ab3cbb54acf495af
    message_count: 25
  - topic_metadata:
      name: /corner/r1/stroke
      type: vehicle_dcc_msgs/msg/StrokeState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7571f3836f6b1fff47123059f49feda2884e91dc664f096499c6eb2128529100
    message_count: 25
  - topic_metadata:
      name: /corner/r1/valve_current
      type: vehicle_dcc_msgs/msg/ValveCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c5fa14f1a80b1c2423e687376349b373935ef3426ec5f59dc738849f5c0d668
    message_count: 25
  - topic_metadata:
      name: /corner/r1/telemetry
      type: vehicle_dcc_msgs/msg/CornerTelemetry
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d869ae5b2974c45ad1f5333ca1c4876658fa908fa33db0bbf92d73b23496f20a
    message_count: 25
  - topic_metadata:
      name: /corner/l2/pressure
      type: vehicle_dcc_msgs/msg/ChamberPressures
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_26a779b5eb8a4523f8705de4adc2081aa1f2ad3da82827f3ab3cbb54acf495af
    message_count: 25
  - topic_metadata:
      name: /corner/l2/stroke
      type: vehicle_dcc_msgs/msg/StrokeState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7571f3836f6b1fff47123059f49feda2884e91dc664f096499c6eb2128529100
    message_count: 25
  - topic_metadata:
      name: /corner/l2/valve_current
      type: vehicle_dcc_msgs/msg/ValveCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c5fa14f1a80b1c2423e687376349b373935ef3426ec5f59dc738849f5c0d668
    message_count: 25
  - topic_metadata:
      name: /corner/l2/telemetry
      type: vehicle_dcc_msgs/msg/CornerTelemetry
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d869ae5b2974c45ad1f5333ca1c4876658fa908fa33db0bbf92d73b23496f20a
    message_count: 25
  - topic_metadata:
      name: /corner/r2/pressure
      type: vehicle_dcc_msgs/msg/ChamberPressures
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_26a779b5eb8a4523f8705de4adc2081aa1f2ad3da82827f3ab3cbb54acf495af
    message_count: 25
  - topic_metadata:
      name: /corner/r2/stroke
      type: vehicle_dcc_msgs/msg/StrokeState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7571f3836f6b1fff47123059f49feda2884e91dc664f096499c6eb2128529100
    message_count: 25
  - topic_metadata:
      name: /corner/r2/valve_current
      type: vehicle_dcc_msgs/msg/ValveCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c5fa14f1a80b1c2423e687376349b373935ef3426ec5f59dc738849f5c0d668
    message_count: 25
  - topic_metadata:
      name: /corner/r2/telemetry
      type: vehicle_dcc_msgs/msg/CornerTelemetry
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d869ae5b2974c45ad1f5333ca1c4876658fa908fa33db0bbf92d73b23496f20a
    message_count: 25
  - topic_metadata:
      name: /corner/l3/pressure
      type: vehicle_dcc_msgs/msg/ChamberPressures
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_26a779b5eb8a4523f8705de4adc2081aa1f2ad3da82827f3ab3cbb54acf495af
    message_count: 25
  - topic_metadata:
      name: /corner/l3/stroke
      type: vehicle_dcc_msgs/msg/StrokeState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7571f3836f6b1fff47123059f49feda2884e91dc664f096499c6eb2128529100
    message_count: 25
  - topic_metadata:
      name: /corner/l3/valve_current
      type: vehicle_dcc_msgs/msg/ValveCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c5fa14f1a80b1c2423e687376349b373935ef3426ec5f59dc738849f5c0d668
    message_count: 25
  - topic_metadata:
      name: /corner/l3/telemetry
      type: vehicle_dcc_msgs/msg/CornerTelemetry
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d869ae5b2974c45ad1f5333ca1c4876658fa908fa33db0bbf92d73b23496f20a
    message_count: 25
  - topic_metadata:
      name: /corner/r3/pressure
      type: vehicle_dcc_msgs/msg/ChamberPressures
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_26a779b5eb8a4523f8705de4adc2081aa1f2ad3da82827f3ab3cbb54acf495af
    message_count: 25
  - topic_metadata:
      name: /corner/r3/stroke
      type: vehicle_dcc_msgs/msg/StrokeState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7571f3836f6b1fff47123059f49feda2884e91dc664f096499c6eb2128529100
    message_count: 25
  - topic_metadata:
      name: /corner/r3/valve_current
      type: vehicle_dcc_msgs/msg/ValveCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c5fa14f1a80b1c2423e687376349b373935ef3426ec5f59dc738849f5c0d668
    message_count: 25
  - topic_metadata:
      name: /corner/r3/telemetry
      type: vehicle_dcc_msgs/msg/CornerTelemetry
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d869ae5b2974c45ad1f5333ca1c4876658fa908fa33db0bbf92d73b23496f20a
    message_count: 25
  - topic_metadata:
      name: /imu
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 25
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 25
  - topic_metadata:
      name: /plant/state
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 25
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - legacy_float64multiarray_state_0.mcap
  files:
  - path: legacy_float64multiarray_state_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000000000
    duration:
      nanoseconds: 96000040
    message_count: 675
  custom_data:
    scenario: bump10
    controller: dcc
    project_version: 0.1.0
    created_unix_ns: '1797438901325077727'
  ros_distro: jazzy
