# The thesis test tractor: narrow-track tractor of the instrumented lateral upset test.
# Sources: thesis Table 4.1 (mass, inertia, wheel, track, wheelbase, cm height) and
# Table 6.1 (planar contact points). All SI units: kg, m, kg*m^2, dimensionless factors.
#
# Axes. The tractor itself uses REP-103 (x forward, y left, z up). The planar lateral model
# uses the Table 6.1 frame of the cross-section: origin at the lower outer edge of the
# wheel on the side the tractor rolls onto, x pointing inward (across the tractor),
# y pointing up. The tractor is taken as symmetric, so the same points serve a roll to
# either side.
name: thesis test tractor (Table 4.1 / 6.1)
mass: 1478.0                 # kg, tractor mass in the upset test
roll_inertia_cm: 223.75      # kg*m^2, about the longitudinal axis through the cm (Table 4.1 "along Z")
wheel_radius: 0.430          # m
track: 1.110                 # m, wheel centre to wheel centre
wheelbase: 1.390             # m
cm_height: 0.600             # m above the ground, tractor upright on flat ground
cm_to_rear_axle: 0.538       # m, horizontal (Table 4.1 lists 0.852 and 0.538; 0.538 + 0.852 = 1.390 = wheelbase)

planar:                      # Table 6.1, metres
  lower_wheel_edge: [0.000, 0.000]   # P1, first centre of rotation
  upper_wheel_edge: [0.000, 0.860]   # P2, second centre of rotation (2 x wheel radius)
  rops_impact: [0.140, 2.140]        # P3, ROPS impact point (0.140 m inside the wheel face, 2.140 m high)
  cm: [0.688, 0.600]                 # centre of mass

rops:                        # OECD Code 6 data
  reference_mass: 1478.0     # kg, M in eq. 1.1-1.7
  overall_width: 1.376       # m, B: minimum overall width = 2 x 0.688 (cm to wheel face, symmetric tractor)
  impact_width: 0.756        # m, B6: not given in the thesis; set so eq. 1.4 gives the thesis' 2004 J (B6/B = 0.55)
  reversible_driver_position: false
  maximum_permissible_mass: null  # kg; OECD Code 6 wants it / reference_mass not to exceed 1.75 (not given in the thesis)
  certified_side_energy: null  # J, a certified value overrides the eq. 1.4 energy as the ROPS rating when set

impact:                      # coefficients of the impact laws (see docs/physics.md)
  tyre_elasticity: 0.9       # ke in [0, 1]: 0 hard (inelastic, eq. 2.10), 1 the cm's ground-normal velocity reversed (eq. 5.19)
  rops_friction: 0.5         # Coulomb friction coefficient ROPS-ground in the sliding ROPS impact, >= 0
  ground_absorption: 0.0     # kg in [0, 1]: share of the ROPS-impact loss taken by the ground (eq. 5.38)
