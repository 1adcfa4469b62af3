# Parameters with which `make warning-quality` scores the monitor on bags/scenarios.
# Everything not listed keeps its default (config/monitor.yaml). With the default accelerometer
# model noise (0.5 m/s^2) the filter diverges in U-turns across the fall line of the 25 deg hill
# (pitch error above 100 deg in three of the six field-work hours); 2.0 m/s^2 keeps it on track.
# README "Warning quality" gives the table with both.
rollover_monitor:
  ros__parameters:
    filter:
      accel_model_noise_std: 2.0
