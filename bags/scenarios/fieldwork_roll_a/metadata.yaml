rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    scenario.generator: validation/mujoco_scenarios/generate.py --only 
      fieldwork_roll_a
  duration:
    nanoseconds: 56660579587
  files:
  - duration:
      nanoseconds: 56660579587
    message_count: 13019
    path: fieldwork_roll_a.mcap
    starting_time:
      nanoseconds_since_epoch: 1760000000005527261
  message_count: 13019
  relative_file_paths:
  - fieldwork_roll_a.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1760000000005527261
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 11333
    topic_metadata:
      name: /imu/data
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 5
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: best_effort
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 562
    topic_metadata:
      name: /can/slope
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 5
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: best_effort
      serialization_format: cdr
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 1124
    topic_metadata:
      name: /can/wheel_speed
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 5
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: best_effort
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  version: 9
