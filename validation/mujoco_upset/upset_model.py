"""The MuJoCo model of a lateral upset: the planar tractor cross-section on a tilted plane.

Built from the tractor file (mass, roll inertia, Table 6.1 points) and one `Physics` record,
so every case of the set is the same model with a few contact parameters changed.

World frame (MuJoCo, z up): the tractor's longitudinal axis is world x. The body moves in the
world y-z plane on three joints: slide y, slide z and a hinge about x (the roll axis). The
slope plane is tilted about x so that it falls towards the side the tractor rolls onto
(world +y for a roll onto the left side, -y for the right side).

Body frame: REP-103 axes (x forward, y left, z up); origin at the lower outer wheel edge P1 of
the side the tractor rolls onto, i.e. the origin of the Table 6.1 frame. A Table 6.1 point
(px, py) (px inward) sits at body (0, -s*px, py), s = +1 for a roll onto the left side, -1 for
the right. The hinge is placed at P1, so the hinge angle is the REP-103 roll angle and a
rotation about P1 moves neither slide.

Only small spheres collide: at P1, P2 and P3 (every other part of a tractor is left out, as in
the planar rigid model), plus the tyre sidewall when the tyre is elastic (`Tyre`). The slope
plane is moved down by the sphere radius, so a sphere touches exactly when its point P_k
reaches the slope surface of the rigid model.
"""
from __future__ import annotations

import math

import numpy as np
from dataclasses import dataclass, field

G = 9.80665
TIMESTEP = 0.00025            # s; the IMU rates 100 / 200 / 500 / 1000 Hz are whole multiples
SPHERE_RADIUS = 0.001         # m, radius of the contact spheres (a sphere rolls: its centre moves r per radian)

# Base contact: stiff and critically damped (close to the rigid model's hard impacts), with a
# friction high enough that the contact point sticks (the rigid model's pivots do not slip).
STIFF_SOLREF = (0.002, 2.0)   # (time constant s, damping ratio): over-critical, see README
STIFF_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
STICK_FRICTION = 2.0


@dataclass(frozen=True)
class Contact:
    """MuJoCo parameters of one contact sphere (P1, P2 or P3)."""

    solref: tuple = STIFF_SOLREF
    solimp: tuple = STIFF_SOLIMP
    friction: float = STICK_FRICTION


@dataclass(frozen=True)
class Soil:
    """A patch of soft soil under the ROPS: a plate on a spring-damper along the slope normal.

    The ROPS sphere meets the plate with the stiff base contact (energy absorbed there is the
    ROPS's); the plate's spring and damper are the soil (energy dissipated there is the
    ground's). `mass` is the soil mass set in motion by the impact.
    """

    mass: float = 40.0          # kg
    stiffness: float = 4.0e5    # N/m
    damping: float = 2.0e4      # N s/m
    half_size: float = 0.6      # m, half side of the patch along the slope


@dataclass(frozen=True)
class Tyre:
    """An elastic tyre sidewall: the wheel face between the wheel edges P1 and P2 bulges out.

    One contact sphere stands `bulge` out of the wheel face, at the foot of the cm on the face
    (so its push goes through the cm and leaves the roll rate alone). It meets the slope just
    before the wheel edge P2 does, is compliant and lightly damped, and throws the tractor
    back up (the bounce); the stiff edge P2 then takes over as the pivot. MuJoCo direct
    contact parameters: `stiffness` (1/s^2) and `damping` (1/s) of the contact's reference
    acceleration, i.e. natural frequency sqrt(stiffness) and damping ratio
    damping / (2 sqrt(stiffness)).
    """

    stiffness: float = 5.0e4
    damping: float = 55.0
    bulge: float = 0.03        # m

    @property
    def contact(self) -> Contact:
        return Contact(solref=(-self.stiffness, -self.damping))


@dataclass(frozen=True)
class Physics:
    """Everything the engine is told about one upset (true values, not the tool's)."""

    slope_deg: float = 12.0
    cm: tuple = (0.688, 0.600)            # Table 6.1 frame, m
    side: str = 'left'                    # side the tractor rolls onto
    hold_past_tip_deg: float = 0.5        # held this far past the static tipping point
    release_roll_rate: float = 0.0        # rad/s towards the downhill side at the release
    p1: Contact = field(default_factory=Contact)
    p2: Contact = field(default_factory=Contact)
    p3: Contact = field(default_factory=Contact)
    soil: Soil | None = None
    tyre: Tyre | None = None              # elastic tyre sidewall (None: the hard wheel face)

    @property
    def s(self) -> int:
        return 1 if self.side == 'left' else -1


def sidewall_point(tractor, physics: Physics):
    """Table 6.1 point of the tyre sidewall contact: the cm's foot on the wheel face, pushed out."""
    a1, a2 = tractor.lower_wheel_edge, tractor.upper_wheel_edge
    u = (a2 - a1) / math.hypot(*(a2 - a1))
    foot = a1 + u * float((np.asarray(physics.cm, float) - a1) @ u)
    outward = np.array([-u[1], u[0]])
    return foot + physics.tyre.bulge * outward


def tip_angle(cm) -> float:
    """Roll angle (rad, from upright on flat ground) at which the cm is over P1."""
    return math.atan2(cm[0], cm[1])


def hold_angle(physics: Physics) -> float:
    """Planar roll angle phi (rad, towards the downhill side) at which the tractor is held."""
    return tip_angle(physics.cm) + math.radians(physics.hold_past_tip_deg)


def body_point(physics: Physics, p) -> tuple:
    """Body-frame (x, y, z) of a Table 6.1 point (px, py)."""
    return (0.0, -physics.s * p[0], p[1])


def rops_landing(tractor, physics: Physics) -> tuple:
    """World (y, z) of P3 when it reaches the slope (rigid chain P1 -> P2 -> P3)."""
    a = math.radians(physics.slope_deg)
    p1, p2, p3 = (tractor.lower_wheel_edge, tractor.upper_wheel_edge, tractor.rops_impact)
    # Along the slope, downhill, the wheel face P1-P2 and then the segment P2-P3 lie flat.
    d = math.hypot(*(p2 - p1)) + math.hypot(*(p3 - p2))
    x_pl, y_pl = -d * math.cos(a), -d * math.sin(a)
    return (-physics.s * x_pl, y_pl)


def _v(values) -> str:
    return ' '.join(f'{v:.10g}' for v in values)


def _sphere(name, pos, c: Contact, contype=1) -> str:
    return (f'<geom name="{name}" type="sphere" size="{SPHERE_RADIUS}" pos="{_v(pos)}" '
            f'contype="{contype}" conaffinity="{contype}" condim="3" priority="1" '
            f'friction="{c.friction:.10g} 0 0" solref="{_v(c.solref)}" solimp="{_v(c.solimp)}" '
            f'mass="0"/>')


def build_mjcf(tractor, physics: Physics, imu_site) -> str:
    """The MJCF text of one upset. `imu_site` is the body-frame (x, y, z) of the IMU, m."""
    s = physics.s
    a = -s * math.radians(physics.slope_deg)        # plane rotation about world x
    n = (0.0, -math.sin(a), math.cos(a))            # plane normal, out of the ground
    plane_pos = (0.0, -SPHERE_RADIUS * n[1], -SPHERE_RADIUS * n[2])
    cm_b = body_point(physics, physics.cm)
    p1, p2, p3 = (body_point(physics, p) for p in tractor.contact_points)
    i_roll = tractor.roll_inertia_cm
    q_hold = -s * hold_angle(physics)
    p3_type = 1
    sidewall = ''
    if physics.tyre is not None:
        sidewall = _sphere('SW', body_point(physics, sidewall_point(tractor, physics)),
                           physics.tyre.contact)
    soil_xml = ''
    if physics.soil is not None:
        soil = physics.soil
        p3_type = 2
        y, z = rops_landing(tractor, physics)
        # Plate centre half a thickness below the surface (sphere radius included).
        t = 0.05
        off = SPHERE_RADIUS + t
        soil_xml = (
            f'<body name="soil" pos="{_v((0.0, y - off * n[1], z - off * n[2]))}" '
            f'euler="{a:.10g} 0 0" gravcomp="1">'
            f'<joint name="soil" type="slide" axis="0 0 1" stiffness="{soil.stiffness:.10g}" '
            f'damping="{soil.damping:.10g}"/>'
            f'<geom name="soil" type="box" size="{soil.half_size} {soil.half_size} {t}" '
            f'contype="2" conaffinity="2" mass="{soil.mass:.10g}"/></body>')
    return f"""<mujoco model="lateral_upset">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP}" gravity="0 0 {-G}" integrator="Euler" cone="elliptic" jacobian="dense">
    <flag energy="enable" eulerdamp="disable"/>
  </option>
  <worldbody>
    <geom name="ground" type="plane" size="30 30 0.1" pos="{_v(plane_pos)}" euler="{a:.10g} 0 0"
          contype="1" conaffinity="1" friction="{STICK_FRICTION} 0 0"/>
    <body name="tractor" pos="0 0 0">
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <joint name="slide_z" type="slide" axis="0 0 1"/>
      <joint name="roll" type="hinge" axis="1 0 0" pos="0 0 0" ref="0"/>
      <inertial pos="{_v(cm_b)}" mass="{tractor.mass:.10g}" diaginertia="{i_roll:.10g} 1037.25 1037.25"/>
      {_sphere('P1', p1, physics.p1)}
      {_sphere('P2', p2, physics.p2)}
      {_sphere('P3', p3, physics.p3, p3_type)}
 {sidewall}
      <site name="imu" pos="{_v(imu_site)}"/>
    </body>
    {soil_xml}
  </worldbody>
  <equality>
    <joint name="hold" joint1="roll" polycoef="{q_hold:.10g} 0 0 0 0" solref="0.004 1"/>
  </equality>
  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="acc" site="imu"/>
  </sensor>
</mujoco>
"""
