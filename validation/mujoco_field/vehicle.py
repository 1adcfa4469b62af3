"""The MuJoCo world of the field recordings: a hill (heightfield) and a four-wheel tractor.

Terrain: a Gaussian hill, height ``A exp(-rho^2 / 2 R^2)`` with A = 31 m, R = 40 m, on a
240 m x 240 m heightfield of 1 m cells plus a few centimetres of seeded roughness. Its side
slope is steepest on the contour rho = R: atan(0.607 A / R) = 25.2 deg; 18 deg at rho = 20 m
and 90 m, 8 deg at rho = 100 m.

Tractor (REP-103 body frame, origin = rear-axle centre at wheel-centre height): chassis 1240 kg
(box, centre of mass 0.17 m above the axle, i.e. 0.60 m above the ground), four sphere wheels of
radius 0.43 m, 50 kg each, track 1.11 m, wheelbase 1.39 m (the thesis test tractor's figures);
an oscillating front axle (hinge about x, +-8 deg), steered front wheels (hinges about z),
rear-wheel drive by velocity servos with a torque limit. Tyre-ground friction 0.9 (changed at
run time for the mud patches). IMU site in the cab, 0.30 m ahead of and 0.90 m above the axle.
"""
from __future__ import annotations

import numpy as np

HILL_HEIGHT = 31.0
HILL_RADIUS = 40.0
HALF_SIZE = 120.0
CELLS = 241
WHEEL_RADIUS = 0.43
TRACK = 1.11
WHEELBASE = 1.39
IMU_POS = (0.30, 0.0, 0.90)
FRICTION = 0.9
TIMESTEP = 0.001


def hill_height(x, y):
    """Smooth hill height (m) at world (x, y) (without the roughness)."""
    rho2 = np.asarray(x) ** 2 + np.asarray(y) ** 2
    return HILL_HEIGHT * np.exp(-rho2 / (2.0 * HILL_RADIUS ** 2))


def terrain_grid(seed: int) -> np.ndarray:
    """Heights (CELLS x CELLS, row = y index, column = x index) with seeded roughness."""
    rng = np.random.default_rng(seed)
    c = np.linspace(-HALF_SIZE, HALF_SIZE, CELLS)
    x, y = np.meshgrid(c, c)               # x varies along columns, y along rows
    z = hill_height(x, y)
    rough = rng.normal(0.0, 0.025, (CELLS, CELLS))
    # smooth the roughness over ~3 cells (a ploughed field, not a gravel bed)
    k = np.array([0.25, 0.5, 0.25])
    for axis in (0, 1):
        rough = np.apply_along_axis(lambda r: np.convolve(r, k, mode='same'), axis, rough)
    return z + rough


def mjcf() -> str:
    """MJCF text of the world (heightfield data is set after compiling, see ``build``)."""
    zmax = HILL_HEIGHT + 1.0
    r = WHEEL_RADIUS
    ht = TRACK / 2.0
    wheel = (f'<geom type="sphere" size="{r}" mass="50" friction="{FRICTION} 0.01 0.001" '
             'condim="6"/>')
    return f"""
<mujoco model="field_tractor">
  <option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic" impratio="1"/>
  <asset>
    <hfield name="terrain" nrow="{CELLS}" ncol="{CELLS}" size="{HALF_SIZE} {HALF_SIZE} {zmax} 1"/>
  </asset>
  <default>
    <joint damping="0.5" armature="0.5"/>
  </default>
  <worldbody>
    <geom name="ground" type="hfield" hfield="terrain" friction="{FRICTION} 0.01 0.001" condim="6"/>
    <body name="chassis" pos="0 0 1">
      <freejoint/>
      <geom type="box" pos="0.35 0 0.17" size="1.0 0.35 0.25" mass="1240" contype="0" conaffinity="0"/>
      <site name="imu" pos="{IMU_POS[0]} {IMU_POS[1]} {IMU_POS[2]}"/>
      <body name="rear_left" pos="0 {ht} 0">
        <joint name="rear_left" type="hinge" axis="0 1 0" damping="0.1"/>
        {wheel}
      </body>
      <body name="rear_right" pos="0 {-ht} 0">
        <joint name="rear_right" type="hinge" axis="0 1 0" damping="0.1"/>
        {wheel}
      </body>
      <body name="front_axle" pos="{WHEELBASE} 0 0">
        <joint name="front_axle" type="hinge" axis="1 0 0" range="-8 8" damping="2000" limited="true"/>
        <geom type="capsule" fromto="0 {-ht} 0 0 {ht} 0" size="0.05" mass="60" contype="0" conaffinity="0"/>
        <body name="steer_left" pos="0 {ht} 0">
          <joint name="steer_left" type="hinge" axis="0 0 1" range="-40 40" limited="true" damping="200"/>
          <geom type="cylinder" size="0.04 0.05" mass="5" contype="0" conaffinity="0"/>
          <body name="front_left">
            <joint name="front_left" type="hinge" axis="0 1 0" damping="0.1"/>
            {wheel}
          </body>
        </body>
        <body name="steer_right" pos="0 {-ht} 0">
          <joint name="steer_right" type="hinge" axis="0 0 1" range="-40 40" limited="true" damping="200"/>
          <geom type="cylinder" size="0.04 0.05" mass="5" contype="0" conaffinity="0"/>
          <body name="front_right">
            <joint name="front_right" type="hinge" axis="0 1 0" damping="0.1"/>
            {wheel}
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="drive_left" joint="rear_left" kv="4000" forcerange="-4500 4500"/>
    <velocity name="drive_right" joint="rear_right" kv="4000" forcerange="-4500 4500"/>
    <position name="steer_left" joint="steer_left" kp="60000" kv="2000"/>
    <position name="steer_right" joint="steer_right" kp="60000" kv="2000"/>
  </actuator>
  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accel" site="imu"/>
  </sensor>
</mujoco>
"""


def build(seed: int):
    """(model, data) of the world with the seeded terrain, the tractor not yet placed."""
    import mujoco
    model = mujoco.MjModel.from_xml_string(mjcf())
    z = terrain_grid(seed)
    zmax = float(model.hfield_size[0, 2])
    model.hfield_data[:] = np.clip(z / zmax, 0.0, 1.0).reshape(-1)
    return model, mujoco.MjData(model)


def ground_height(x: float, y: float, seed_grid: np.ndarray) -> float:
    """Bilinear height of the terrain grid at (x, y)."""
    c = (np.asarray([x, y]) + HALF_SIZE) / (2 * HALF_SIZE) * (CELLS - 1)
    i0 = np.clip(np.floor(c).astype(int), 0, CELLS - 2)
    f = c - i0
    ix, iy = i0
    g = seed_grid
    return float((1 - f[1]) * ((1 - f[0]) * g[iy, ix] + f[0] * g[iy, ix + 1])
                 + f[1] * ((1 - f[0]) * g[iy + 1, ix] + f[0] * g[iy + 1, ix + 1]))
