# Parameters with which `make warning-quality` scores the monitor on bags/scenarios.
# Everything not listed keeps its default (config/monitor.yaml). With the default accelerometer
# model noise (0.5 m/s^2) the filter diverges in U-turns across the fall line of the 25 deg hill
# (pitch error above 100 deg in three of the six field-work hours, as measured when this set was
# made); 2.0 m/s^2 keeps it on track.
# The engine's tractor (its front axle pivots) tips at about 42 deg of side slope, the planar
# section of the thesis tractor file at 48.9 deg: a 9 deg axis margin (chosen on the tune half)
# stands in for the 3D tipping axis.
rollover_monitor:
  ros__parameters:
    prediction:
      axis_margin_deg: 9.0
    filter:
      accel_model_noise_std: 2.0
