rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    demo.generator: rollover-monitor make-demo --seed 7 --imu-rate 200
    demo.outcome: non-continuous rolling
    demo.scenario: '[[0.0, "standstill on flat ground, engine idling"], [4.0, "accelerates
      to 3 m/s"], [9.0, "drives onto the 12 deg side slope (right side downhill)"],
      [22.0, "speeds up to 4.5 m/s and turns left at 0.95 rad/s"], [33.0, "left wheel
      over a stone: roll wobble and heave"], [36.0, "slows to 1.5 m/s"], [40.0, "right
      wheel drops into a ditch: roll to 39.5 deg, held, recovers by 46.5 s"], [58.0,
      "stops"], [61.5, "downhill wheels sink: roll to the tipping point in 3 s"],
      [64.5, "lateral rollover (planar physics model): wheel impact, ROPS impact,
      rest on the side"]]'
  duration:
    nanoseconds: 68994266870
  files:
  - duration:
      nanoseconds: 68994266870
    message_count: 16557
    path: demo.mcap
    starting_time:
      nanoseconds_since_epoch: 1747216800001080872
  message_count: 16557
  relative_file_paths:
  - demo.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1747216800001080872
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 13800
    topic_metadata:
      name: /imu/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 689
    topic_metadata:
      name: /can/slope
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 1379
    topic_metadata:
      name: /can/wheel_speed
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  - message_count: 689
    topic_metadata:
      name: /can/ground_speed
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  version: 9
