"""3D tipping axes of a tractor with different front and rear tracks, wheels and a cab (thesis Annex 1).

Body frame: REP-103 (x forward, y left, z up), origin on the ground below the centre of the
rear axle, tractor upright on flat ground (the `axis3d:` section of the tractor file). A side
is 'right' (REP-103 roll > 0 tips it there) or 'left'.

The axes of a lateral rollover onto one side:

* axis 1, the static tipping axis: through the lower outer edges of the rear and front tyres
  (eq. 2.37-2.39, skewed by F1 in the ground plane when the half-widths differ);
* axis 2, after the wheel-face impact: the upper common tangent of the rear and front wheels
  at their outer faces (eq. 2.40-2.41, inclined by F2 when the radii differ);
* axis 3, after the ROPS impact of a cab: through the impact point and the upper edge of the
  front or the rear tyre (eq. 2.71-2.74).

A pivoting front axle (OECD Code 6: swing angle D0, pivot height H0) adds the axis through the
downhill rear contact and the pivot, about which the tractor tips until the axle reaches its stop.

Every axis is oriented so that a positive rotation about it tips the tractor towards its side.
`planar_section` turns the 3D data into the planar tractor of the cross-section through the cm
normal to axis 1, which the planar energy chain (physics/chain.py) runs unchanged; the axis
changes enter through eq. 2.52 (`AxisChange`). With equal tracks, equal wheels and a single
impact point that section is exactly the planar Table 6.1 model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rollover_monitor.errors import ModelError

SIDES = ('right', 'left')
_Z = np.array([0.0, 0.0, 1.0])


# ---------------------------------------------------------------- thesis formulas
def half_width(track, tyre_width):
    """Eq. 2.37 / 2.38: W = (V + RR) / 2, centre line to the outer tyre face (m)."""
    return 0.5 * (track + tyre_width)


def skew_angle(w_rear, w_front, wheelbase):
    """Eq. 2.39: F1 = atan((W_R - W_F) / L), angle of axis 1 to the tractor's x axis in the ground plane."""
    return math.atan((w_rear - w_front) / wheelbase)


def upper_tangent_angle(r_rear, r_front, wheelbase):
    """Eq. 2.40 (read as the upper common tangent of the two wheels, docs/physics.md):
    F2 = 2 atan((R_R - R_F) / L), the inclination of axis 2 (positive: descending towards the front).

    Two circles resting on the same ground line have their upper common tangent at twice the
    angle of the line of centres; eq. 2.40 as printed is the tan(2x) form with tan x = (R_R - R_F)/2L.
    """
    return 2.0 * math.atan((r_rear - r_front) / wheelbase)


def upper_axis_height(x, r_rear, r_front, wheelbase):
    """Eq. 2.41: height K of axis 2 above the ground at the station x (m forward of the rear axle).

    K = R_F (1 + cos F2) + (L_F + R_F sin F2) tan F2 with L_F = L - x (printed with R_R in the
    first term; the front tangent point is R_F (1 + cos F2) high).
    """
    f2 = upper_tangent_angle(r_rear, r_front, wheelbase)
    return r_front * (1 + math.cos(f2)) + (wheelbase - x + r_front * math.sin(f2)) * math.tan(f2)


def axis_half_width(x, w_rear, w_front, wheelbase):
    """Eq. 2.42: W = W_F + (W_R - W_F) L_F / L, half-width of axis 1 at the station x (L_F = L - x)."""
    return w_front + (w_rear - w_front) * (wheelbase - x) / wheelbase


def inertia_about_axis(inertia_cm, mass, cm, point, direction) -> float:
    """Moment of inertia about the line through `point` along `direction` (kg m^2).

    Eq. 2.44 (n^T I n, any tensor, principal or not) plus the translation term of eq. 2.35:
    -m n^T Omega~ Omega~ n = m (|r|^2 - (r.n)^2) = m d^2, r = cm - point; eq. 2.49-2.51 are
    this with the thesis' direction cosines (eq. 2.43) and distances.
    """
    n = _unit(direction)
    r = np.asarray(cm, float) - np.asarray(point, float)
    d2 = float(r @ r - (r @ n) ** 2)
    return float(n @ np.asarray(inertia_cm, float) @ n + mass * d2)


def omega_after_axis_change(omega, n_old, n_new):
    """Eq. 2.52: omega_new = omega_old cos(gamma), gamma the angle between the two axes."""
    return omega * cos_between(n_old, n_new)


def cos_between(n_old, n_new) -> float:
    """cos(gamma) of eq. 2.52, gamma in [0, 90 deg] (axes are lines, not arrows)."""
    return float(abs(_unit(n_old) @ _unit(n_new)))


def slope_seen_by_axis(alpha, f):
    """Eq. 2.53 / 2.54: slope alpha' seen by an axis turned by f in the ground plane (rad).

    tan(alpha') = tan(alpha) / sqrt(1 + (tan(f_h) / cos(alpha))^2) with f_h the angle in plan
    view, tan(f_h) = tan(f) cos(alpha) for an axis lying in the slope: tan(alpha') = tan(alpha) cos(f).
    Eq. 2.54 is the same with alpha' and F2.
    """
    f_h = np.arctan(np.tan(f) * np.cos(alpha))
    return np.arctan(np.tan(alpha) / np.sqrt(1.0 + (np.tan(f_h) / np.cos(alpha)) ** 2))


# ---------------------------------------------------------------- vectors
def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _perp(v, n) -> np.ndarray:
    return v - (v @ n) * n


def rotate_about(v, n, angle) -> np.ndarray:
    """Rodrigues: vector v rotated by `angle` (rad, right hand) about the unit axis n."""
    n = _unit(n)
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(n, v) * s + n * (n @ v) * (1 - c)


@dataclass(frozen=True)
class Axis:
    """A tipping axis: a body point and a unit direction (positive rotation tips towards the side)."""

    name: str
    point: np.ndarray
    direction: np.ndarray

    def arm(self, p) -> np.ndarray:
        """Perpendicular vector from the axis to body point p."""
        return _perp(np.asarray(p, float) - self.point, self.direction)

    def foot(self, p) -> np.ndarray:
        """The point of the axis closest to p."""
        return self.point + ((np.asarray(p, float) - self.point) @ self.direction) * self.direction


def tip_angle_about(axis: Axis, cm, azimuth) -> float:
    """Tilt (rad) at which the cm passes over `axis` when gravity leans towards `azimuth`.

    Gravity in the body g = (sin t cos az, sin t sin az, -cos t); the gravity moment about the
    axis, a sin t + b cos t, is restoring at t = 0 (b < 0) and vanishes at t = atan2(-b, a).
    Negative when the cm is already beyond the axis; pi/2 or more when leaning that way never tips it.
    """
    r = np.asarray(cm, float) - axis.point
    h = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    a = float(axis.direction @ np.cross(r, h))
    b = float(axis.direction @ np.cross(r, -_Z))
    return math.atan2(-b, a)


def tilt_about(axis: Axis, up) -> float:
    """Tilt (rad) of the body towards the side seen by `axis`: the angle from the body's z axis to
    the (effective) up vector `up` (body frame), both projected on the plane normal to the axis."""
    nx, ny, nz = axis.direction
    ux, uy, uz = up
    # n . (u x z) and (u - (u.n) n) . (z - (z.n) n), z = (0, 0, 1), in plain floats (called per update)
    return math.atan2(nx * uy - ny * ux, uz - (ux * nx + uy * ny + uz * nz) * nz)


# ---------------------------------------------------------------- the axes of one side
class SideAxes:
    """Axes, contacts and impact points of a rollover onto one side."""

    def __init__(self, tractor, side: str):
        if side not in SIDES:
            raise ValueError(f'side must be one of {SIDES}, got {side!r}')
        a = tractor.axis3d
        if a is None:
            raise ValueError('the tractor has no axis3d data')
        self.data, self.side, self.mass = a, side, tractor.mass
        s = 1.0 if side == 'left' else -1.0
        self.sign = s
        L = a.wheelbase
        self.w_rear = half_width(a.rear_track, a.rear_tyre_width)
        self.w_front = half_width(a.front_track, a.front_tyre_width)
        self.f1 = skew_angle(self.w_rear, self.w_front, L)
        self.f2 = upper_tangent_angle(a.rear_wheel_radius, a.front_wheel_radius, L)
        self.cm = np.asarray(a.cm, float)
        self.inertia_cm = np.asarray(a.inertia_cm, float)
        # Axis 1: lower outer tyre edges.
        self.rear_contact = np.array([0.0, s * self.w_rear, 0.0])
        self.front_contact = np.array([L, s * self.w_front, 0.0])
        self.lower = self._axis('lower wheel edges', self.rear_contact, self.front_contact)
        # Axis 2: upper common tangent of the wheels (side view), at the outer faces.
        beta = math.atan2(a.front_wheel_radius - a.rear_wheel_radius, L)
        nt = np.array([-math.sin(2 * beta), math.cos(2 * beta)])            # outward normal (x, z)
        tr = np.array([0.0, a.rear_wheel_radius]) + a.rear_wheel_radius * nt
        tf = np.array([L, a.front_wheel_radius]) + a.front_wheel_radius * nt
        self.rear_top = np.array([tr[0], s * self.w_rear, tr[1]])
        self.front_top = np.array([tf[0], s * self.w_front, tf[1]])
        self.upper = self._axis('upper wheel edges', self.rear_top, self.front_top)
        self.impact_points = {'front': self._mirror(a.rops_impact_front)}
        if a.rops_impact_rear is not None:
            self.impact_points['rear'] = self._mirror(a.rops_impact_rear)
        self.pivot_axis = None
        if a.has_pivot:
            pivot = np.array([L, 0.0, a.pivot_height])
            self.pivot_axis = self._axis('rear contact - front axle pivot', self.rear_contact, pivot)

    def _mirror(self, p):
        p = np.asarray(p, float)
        return np.array([p[0], self.sign * p[1], p[2]])

    def _axis(self, name, rear, front) -> Axis:
        """Axis through two points, oriented so that positive rotation tips towards the side."""
        n = _unit(np.asarray(front, float) - np.asarray(rear, float)) * -self.sign
        return Axis(name, np.asarray(rear, float), n)

    # -------------------------------------------------------- static tipping
    @property
    def lateral_azimuth(self) -> float:
        return self.sign * math.pi / 2

    def static_tip_angle(self, azimuth: float | None = None) -> float:
        """Tilt (rad) of the ground at which the tractor overturns, gravity leaning towards `azimuth`
        (default: straight to the side, the Code 6 lateral stability test).

        Rigid front axle: the cm passes over axis 1. Pivoting front axle: the uphill rear wheel
        lifts when the cm passes over the rear contact-pivot axis; the body then turns about it by
        D0 until the axle reaches its stop, and the whole tractor tips about axis 1 with the cm so
        displaced. It overturns at the larger of the two tilts.
        """
        az = self.lateral_azimuth if azimuth is None else azimuth
        rigid = tip_angle_about(self.lower, self.cm, az)
        if self.pivot_axis is None:
            return rigid
        lift = tip_angle_about(self.pivot_axis, self.cm, az)
        swung = self.pivot_axis.point + rotate_about(self.cm - self.pivot_axis.point, self.pivot_axis.direction,
                                                     self.data.pivot_swing_angle)
        on_stop = tip_angle_about(self.lower, swung, az)
        return max(lift, on_stop)

    def governing_axis(self, azimuth: float | None = None) -> Axis:
        """The axis of the first free rotation: the pivot axis if the tractor goes over as soon as
        the rear wheel lifts, else axis 1."""
        if self.pivot_axis is None:
            return self.lower
        az = self.lateral_azimuth if azimuth is None else azimuth
        return self.pivot_axis if self.static_tip_angle(az) == tip_angle_about(self.pivot_axis, self.cm, az) \
            else self.lower

    def inertia_about(self, axis: Axis) -> float:
        """Eq. 2.44 + 2.35 about one of the axes."""
        return inertia_about_axis(self.inertia_cm, self.mass, self.cm, axis.point, axis.direction)

    # -------------------------------------------------------- cab impact
    def impact_angles(self) -> dict:
        """Eq. 2.55-2.62 in vector form: for each impact point, the rotation (rad) about axis 2 from
        the wheel-face contact until it touches the ground (negative: it sticks out beyond the wheel
        faces), and its distance from axis 2."""
        ground = -_unit(self.upper.arm(self.lower.foot(self.cm)))   # along the ground, beyond axis 2
        out = {}
        for name, p in self.impact_points.items():
            arm = self.upper.arm(p)
            theta = math.atan2(float(self.upper.direction @ np.cross(arm, ground)), float(arm @ ground))
            out[name] = (theta, float(np.linalg.norm(arm)))
        return out

    def first_impact(self) -> tuple[str, np.ndarray, float]:
        """Eq. 2.63-2.70: the impact point with the smaller angle theta touches first: (name, point, theta)."""
        angles = self.impact_angles()
        name = min(angles, key=lambda k: angles[k][0])
        return name, self.impact_points[name], angles[name][0]

    def axis_after_impact(self, point) -> Axis:
        """Eq. 2.71-2.74: after the cab impact the tractor turns about the line through the impact
        point and the upper edge of the front tyre if the cm lies ahead of the point along axis 2
        (CM_B > B), else of the rear tyre."""
        forward = _unit(self.front_top - self.rear_top)
        front = float((self.cm - point) @ forward) > 0.0
        tyre = self.front_top if front else self.rear_top
        name = 'impact point - front tyre' if front else 'impact point - rear tyre'
        a, b = (point, tyre) if front else (tyre, point)
        return self._axis(name, a, b)


# ---------------------------------------------------------------- the planar section
@dataclass
class AxisChange:
    """An impact law followed by an axis change: omega scaled by cos(gamma) (eq. 2.52); the kinetic
    energy this removes is booked as 'axis_change' (it is not ROPS or tyre energy)."""

    inner: object
    cos_gamma: float

    @property
    def name(self) -> str:
        return f'{self.inner.name} + axis change'

    def apply(self, ctx):
        out = self.inner.apply(ctx)
        w = out.omega * self.cos_gamma
        lost = 0.5 * ctx.inertia_new * (out.omega ** 2 - w ** 2)
        losses = dict(out.losses)
        losses['axis_change'] = losses.get('axis_change', 0.0) + lost
        return replace(out, omega=w, losses=losses)


@dataclass(frozen=True)
class PlanarSection:
    """The planar tractor of the cross-section through the cm normal to axis 1, and the axis data."""

    tractor: object          # planar Tractor (Table 6.1 frame of the section), axis3d None
    side: str
    axes: SideAxes
    impact: str              # 'front' or 'rear': the cab point that touches first
    theta: float             # rad, rotation about axis 2 from the wheel face to the ROPS contact
    after_impact: Axis
    cos_gamma_wheel: float   # eq. 2.52 at the wheel impact (axis 1 -> axis 2)
    cos_gamma_rops: float    # eq. 2.52 at the ROPS impact (axis 2 -> axis 3); 1 for one impact point

    def model(self, case: str = 'mixed'):
        """The Table 6.2 model case on the section, with eq. 2.52 at both axis changes."""
        from rollover_monitor.physics.model import RolloverModel
        return self.wrap(RolloverModel.preset(self.tractor, case))

    def wrap(self, model):
        """A model's impact laws and effects on the section tractor, with eq. 2.52 at both axis changes."""
        return replace(model, tractor=self.tractor,
                       wheel_impact=AxisChange(model.wheel_impact, self.cos_gamma_wheel),
                       rops_impact=AxisChange(model.rops_impact, self.cos_gamma_rops))


def planar_section(tractor, side: str = 'right') -> PlanarSection:
    """Planar tractor of the cross-section through the cm normal to axis 1 (Table 6.1 frame:
    origin on axis 1, x inward, y up in the section).

    P2 is where axis 2 crosses the section; P3 is placed at the 3D distance of the first impact
    point from axis 2 and at its 3D contact angle theta from the wheel-face plane, so the planar
    chain meets the ROPS contact where the 3D body does. The moment of inertia about the cm is
    taken about the direction of axis 1 (eq. 2.44). A single impact point (a roll bar) turns
    about a line parallel to axis 2 after the impact, as in the planar model.
    """
    ax = SideAxes(tractor, side)
    n1 = ax.lower.direction
    up = _unit(_perp(_Z, n1))
    inward = _unit(np.cross(n1, up))
    origin = ax.lower.foot(ax.cm)
    if (ax.cm - origin) @ inward < 0:
        inward = -inward

    def coords(p):
        d = np.asarray(p, float) - origin
        return np.array([float(d @ inward), float(d @ up)])
    cm = coords(ax.cm)
    n2 = ax.upper.direction
    t = float((ax.cm - ax.upper.point) @ n1) / float(n2 @ n1)
    p2 = coords(ax.upper.point + t * n2)
    name, point, theta = ax.first_impact()
    if theta <= 0:
        raise ModelError(f'{tractor.source}: axis3d.rops_impact_{name} lies outside the plane of the wheel faces '
                         f'on the {side} side: the protective structure would touch before the wheels')
    rho = float(np.linalg.norm(ax.upper.arm(point)))
    g = p2 / np.linalg.norm(p2)                                   # wheel-face plane, P1 -> P2 direction
    toward_in = np.array([g[0] * math.cos(theta) + g[1] * math.sin(theta),
                          -g[0] * math.sin(theta) + g[1] * math.cos(theta)])
    p3 = p2 + rho * toward_in
    after = ax.axis_after_impact(point)
    cos_e = cos_between(n2, after.direction) if len(ax.impact_points) > 1 else 1.0
    planar = replace(tractor, roll_inertia_cm=float(n1 @ ax.inertia_cm @ n1),
                     lower_wheel_edge=np.zeros(2), upper_wheel_edge=p2, rops_impact=p3, cm=cm,
                     cm_height=float(cm[1]), wheel_radius=float(p2[1]) / 2, axis3d=None,
                     name=f'{tractor.name} (section normal to the {side} tipping axis)')
    return PlanarSection(planar, side, ax, name, theta, after, cos_between(n1, n2), cos_e)


def model_on_slope(tractor, case: str, slope):
    """(model, slope) for the planar energy chain of a tractor standing across a slope: the planar
    preset for a planar tractor file; with `axis3d:` data, see `section_on_slope`."""
    from rollover_monitor.physics.model import RolloverModel
    model = RolloverModel.preset(tractor, case)
    if tractor.axis3d is None:
        return model, slope
    return section_on_slope(model, slope)[:2]


def section_on_slope(model, slope):
    """(section model, slope seen by axis 1 (eq. 2.53), PlanarSection) of a model whose tractor has
    `axis3d:` data: the planar section of the side that tips first, with the model's laws and eq. 2.52."""
    tractor = model.tractor
    side = min(SIDES, key=lambda s: SideAxes(tractor, s).static_tip_angle())
    sec = planar_section(tractor, side)
    return sec.wrap(model), slope_seen_by_axis(slope, sec.axes.f1), sec
