# An ILLUSTRATIVE standard four-wheel-drive tractor with a cab: plausible values for a machine of
# about 75 kW, NOT a measured tractor. It shows the optional `axis3d:` section (thesis Annex 1):
# different front and rear tracks, tyre widths and wheel radii, a pivoting front axle and a cab
# with a front and a rear impact point. With `axis3d:` present the monitor and `rollover-monitor oecd`
# use the 3D tipping axis; the planar fields below stay required and describe the cross-section
# through the rear axle (what the planar model would assume).
#
# Axes: REP-103 (x forward, y left, z up). The 3D section's origin is on the ground below the
# centre of the rear axle, tractor upright on flat ground. SI units (kg, m, kg*m^2).
name: illustrative 4WD tractor with cab (not measured)
mass: 4200.0                 # kg
roll_inertia_cm: 1250.0      # kg*m^2, about the longitudinal axis through the cm (= axis3d.inertia_cm[0][0])
wheel_radius: 0.780          # m, rear wheel (540/65 R34 class)
track: 1.800                 # m, rear track
wheelbase: 2.450             # m
cm_height: 0.950             # m
cm_to_rear_axle: 0.950       # m (front axle carries about 39 % of the mass)

planar:                      # cross-section through the rear axle (Table 6.1 frame)
  lower_wheel_edge: [0.000, 0.000]
  upper_wheel_edge: [0.000, 1.560]   # 2 x rear wheel radius
  rops_impact: [0.500, 2.720]        # cab roof edge, 0.500 m inside the rear wheel face
  cm: [1.170, 0.950]                 # rear half-width (1.800 + 0.540) / 2 = 1.170 m

rops:
  reference_mass: 4200.0
  overall_width: 2.340       # m, B: outer faces of the rear tyres
  impact_width: 1.340        # m, B6: cab roof width between the impact points
  reversible_driver_position: false
  maximum_permissible_mass: 7000.0
  certified_side_energy: null

impact:
  tyre_elasticity: 0.9
  rops_friction: 0.5
  ground_absorption: 0.0

axis3d:
  front_track: 1.700         # m, V_F, wheel centre to wheel centre
  rear_track: 1.800          # m, V_R
  front_tyre_width: 0.440    # m, RR_F (440/65 R24 class)
  rear_tyre_width: 0.540     # m, RR_R (540/65 R34 class)
  front_wheel_radius: 0.600  # m, R_F
  rear_wheel_radius: 0.780   # m, R_R
  cm: [0.950, 0.000, 0.950]  # m: 0.950 ahead of the rear axle, on the centre line, 0.950 high
  inertia_cm:                # kg*m^2 about the cm, body axes (roll, pitch, yaw; small roll-yaw product)
    - [1250.0, 0.0, 150.0]
    - [0.0, 4300.0, 0.0]
    - [150.0, 0.0, 4000.0]
  rops_impact_front: [0.700, 0.670, 2.720]   # front upper corner of the cab roof, left side
  rops_impact_rear: [-0.500, 0.670, 2.700]   # rear upper corner of the cab roof, left side
  front_axle_pivot:          # OECD Code 6 lateral stability: the front axle swings about a longitudinal pivot
    swing_angle_deg: 11.0    # D0, from level to the stop
    pivot_height: 0.700      # m, H0, pivot above the ground
