# Parameters of the rollover_monitor node (ROS 2 --params-file format).
# Run:    rollover_monitor_node --ros-args --params-file config/monitor.yaml
# Replay: rollover-monitor replay BAG --params config/monitor.yaml --out DIR
# Every parameter is declared by the node with this description and range;
# [read-only] ones change only with a restart.
rollover_monitor:
  ros__parameters:
    # tractor description YAML (empty: the bundled thesis tractor) [read-only]
    tractor_file: ""
    # J1939 DBC for CAN decoding (empty: the bundled config/j1939_rollover.dbc) [read-only]
    dbc_file: ""
    # hardware_id of the diagnostics (machine name or serial) [read-only]
    hardware_id: "tractor"
    # frame_id of the outputs (the machine body frame, REP-105 base_link) [read-only]
    base_frame: "base_link"
    # expected frame_id of the IMU messages (empty: not checked); others are rejected [read-only]
    imu_frame: ""
    can:
      # read J1939 slope and speed from a CAN bus or log [read-only]
      enabled: true
      # python-can interface: socketcan, virtual, ... [read-only]
      interface: "socketcan"
      # python-can channel, e.g. can0 or a virtual bus name [read-only]
      channel: "can0"
      # replay a candump .log / .asc file with its timing instead of a live bus [read-only]
      log_file: ""
    inputs:
      # IMU silent longer than this: SENSOR FAULT (s) [0.005 .. 5] [read-only]
      imu_timeout_s: 0.1
      # CAN speed silent longer than this: stale (s) [0.05 .. 10] [read-only]
      speed_timeout_s: 0.5
      # CAN slope silent longer than this: stale (s) [0.05 .. 10] [read-only]
      slope_timeout_s: 0.5
      # a stale speed is a SENSOR FAULT (else a warning diagnostic) [read-only]
      require_speed: true
      # a stale CAN slope is a SENSOR FAULT (else a warning diagnostic) [read-only]
      require_slope: false
      # a faulted input counts as valid again only after this long of valid, advancing data (s) [0 .. 10] [read-only]
      recovery_hold_s: 0.5
      # a header stamp further than this from the node clock (ahead or behind) is rejected (s) [0.01 .. 60] [read-only]
      stamp_window_s: 1.0
      # stamp - arrival offset beyond this turns the input diagnostic WARN (s) [0 .. 60] [read-only]
      stamp_offset_warn_s: 0.1
      # expected IMU rate: rate check and stamp-gap loss count (Hz) [1 .. 2000] [read-only]
      imu_rate_hz: 100.0
      # expected rate of each CAN input (Hz) [0.1 .. 1000] [read-only]
      can_rate_hz: 10.0
      # an input arriving below this share of its expected rate is WARN [0 .. 1] [read-only]
      min_rate_fraction: 0.5
      # share of lost messages (DDS message_lost + stamp gaps) above which the input is WARN [0 .. 1] [read-only]
      max_loss_fraction: 0.05
    thresholds:
      # static margin at or below which CAUTION (deg) [0 .. 90] [read-only]
      caution_margin_deg: 18.0
      # static margin at or below which WARNING (deg) [0 .. 90] [read-only]
      warning_margin_deg: 10.0
      # static margin at or below which DANGER (deg) [0 .. 90] [read-only]
      danger_margin_deg: 4.0
      # time to rollover at or below which CAUTION (s) [0 .. 60] [read-only]
      caution_ttr_s: 3.0
      # time to rollover at or below which WARNING (s) [0 .. 60] [read-only]
      warning_ttr_s: 2.0
      # time to rollover at or below which DANGER (s) [0 .. 60] [read-only]
      danger_ttr_s: 1.0
      # expected ROPS energy / rating above which CAUTION [0 .. 100] [read-only]
      caution_rops_ratio: 1.0
      # a level falls only when the margin clears its threshold by this (deg) [0 .. 30] [read-only]
      margin_hysteresis_deg: 2.0
      # a level falls only when the time to rollover clears its threshold by this (s) [0 .. 30] [read-only]
      ttr_hysteresis_s: 0.5
      # a level is held at least this long before it falls (s) [0 .. 60] [read-only]
      min_hold_s: 1.0
    advice:
      # speed ceiling advised to an autonomous machine (m/s) [0 .. 30]
      max_speed: 3.0
      # share of the ceiling advised at CAUTION [0 .. 1]
      caution_factor: 0.6
      # crawl speed advised at WARNING (m/s) [0 .. 30]
      warning_speed: 0.5
      # tilt reserve kept when limiting speed in a turn (deg) [0 .. 45]
      turn_reserve_deg: 12.0
      # request a stop on SENSOR FAULT [read-only]
      stop_on_fault: true
    prediction:
      # predict the time to the point of no return (risk/predict.py) [read-only]
      enabled: true
      # look-ahead of the prediction (s) [0.2 .. 10] [read-only]
      horizon_s: 3.0
      # braking the point of no return assumes (m/s^2) [0.1 .. 10] [read-only]
      brake_decel: 2.4516625
      # tilt kept from the model tipping angle for model error (deg) [0 .. 30] [read-only]
      axis_margin_deg: 5.0
      # how long the trends of yaw rate and speed are extrapolated ahead (s) [0 .. 10] [read-only]
      trend_hold_s: 1.0
      # tightest turn the machine steers, as the largest yaw rate per speed (1/m) [0.01 .. 5] [read-only]
      max_curvature: 0.45
      # largest change of the side slope per metre along the path the prediction extrapolates (deg/m) [0 .. 90] [read-only]
      max_slope_change_deg_m: 1.5
    warning:
      # roll and pitch rates of the energy, time-to-rollover and PNR rules: angle change over this window (s) [0 .. 2] [read-only]
      trend_window_s: 0.2
      # a predicted point of no return raises a level once predicted over this whole window (s) [0 .. 2] [read-only]
      pnr_confirm_s: 0.3
      # roll standard deviation above which the state is uncertain (deg) [0 .. 90] [read-only]
      max_roll_std_deg: 3.0
      # an uncertain roll is judged nearer upright by this times its std beyond the bound [0 .. 10] [read-only]
      uncertain_shrink: 2.0
    filter:
      # IMU mount roll, pitch, yaw in the base frame (rad, URDF order) [read-only]
      mount_rpy: [0.0, 0.0, 0.0]
      # chi-square quantile of the innovation gate (1 disables) [0.5 .. 1] [read-only]
      gate_probability: 0.999
      # gyro noise when the IMU gives no covariance (rad/s) [1e-06 .. 1] [read-only]
      gyro_noise_std: 0.005
      # accelerometer noise when no covariance (m/s^2) [0 .. 10] [read-only]
      accel_noise_std: 0.05
      # accelerometer model noise: vibration, lever arm (m/s^2) [1e-06 .. 20] [read-only]
      accel_model_noise_std: 0.5
      # CAN slope sensor roll noise (rad) [1e-06 .. 1] [read-only]
      can_angle_std: 0.020943951023931952
      # CAN slope sensor pitch noise (rad) [1e-06 .. 1] [read-only]
      can_pitch_std: 0.013962634015954637
      # CAN speed noise (m/s) [1e-06 .. 10] [read-only]
      can_speed_std: 0.02
      # gyro reading at or beyond this is saturated (rad/s) [0.1 .. 100] [read-only]
      gyro_saturation: 35.0
      # accelerometer reading at or beyond this is saturated (m/s^2) [1 .. 2000] [read-only]
      accel_saturation: 156.9064
      # an IMU gap longer than this resets the filter (s) [0.001 .. 10] [read-only]
      max_gap_s: 0.5
      # model the centripetal acceleration (speed x yaw rate) [read-only]
      model_centripetal: true
      # the CAN slope sensor reports roll/pitch itself (false: it reads the tilt of the specific force, turns included) [read-only]
      can_slope_compensated: false
      # the CAN slope sensor's low-pass time constant plus latency: it reads the tilt this long ago (s; 0: instantaneous) [0 .. 5] [read-only]
      can_slope_lag_s: 0.24
      # wheel slip (wheel minus ground speed) 1-sigma (m/s) [0.001 .. 10] [read-only]
      wheel_slip_std: 0.2
      # time constant of the wheel slip (s) [0.01 .. 60] [read-only]
      wheel_slip_tau_s: 1.0
      # time constant of the vibration added to the accelerometer noise (s; 0 disables) [0 .. 60] [read-only]
      accel_adaptive_tau_s: 2.0
      # gyro rejections in a row before it is re-admitted (0: never) [read-only]
      gyro_gate_recovery: 1
      # accelerometer rejections in a row before it is re-admitted (0: never) [read-only]
      accel_gate_recovery: 200
      # CAN roll rejections in a row before it is re-admitted (0: never) [read-only]
      can_roll_gate_recovery: 40
      # CAN pitch rejections in a row before it is re-admitted (0: never) [read-only]
      can_pitch_gate_recovery: 20
      # CAN speed rejections in a row before it is re-admitted (0: never) [read-only]
      can_speed_gate_recovery: 10
    # rate of /rollover/state (Hz); also sent at once on a level change [1 .. 1000] [read-only]
    output_rate_hz: 50.0
    # deadline QoS of /rollover/state: a consumer sees a longer silence as a missed deadline (s, at least one output period) [0.001 .. 10] [read-only]
    output_deadline_s: 0.1
    diagnostics:
      # period of /diagnostics (s); also sent at once on a level change [0.05 .. 10]
      period_s: 1.0
    blackbox:
      # write a bag around every WARNING or worse
      enabled: true
      # seconds kept before the event [0 .. 120] [read-only]
      pre_s: 10.0
      # seconds written after the event [0 .. 120] [read-only]
      post_s: 5.0
      # where black-box bags go [read-only]
      directory: "blackbox"
