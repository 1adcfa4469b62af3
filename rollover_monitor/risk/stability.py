"""Stability figures of a tractor in its current state (pure functions, SI units).

Conventions (REP-103): roll > 0 lowers the right side; the roll rate is about +x; a turn to
the left has yaw rate > 0. In a steady turn the tractor feels gravity plus the centrifugal
acceleration v*r pointing out of the turn (to the right in a left turn), so the effective
gravity is tilted in the body frame by

    phi_eff = atan2(g sin(roll) + v r, g cos(roll))        (positive: towards the right side)

The tractor tips about the lower wheel edge P1 of the side phi_eff leans to (the planar model
of the thesis, Table 6.1 frame; the tractor is taken as symmetric), when phi_eff reaches the
static tipping angle atan(x_cm / y_cm) of P1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollover_monitor.risk import figures
from rollover_monitor.physics.axis3d import SIDES, SideAxes, inertia_about_axis, rotate_about, tilt_about

G = figures.G



def effective_tilt(roll: float, speed: float, yaw_rate: float) -> tuple[float, float]:
    """(phi_eff, g_eff): tilt of the effective gravity in the body (rad, signed) and its size (m/s^2)."""
    return figures.effective_tilt(float(roll), float(speed), float(yaw_rate))


class TipGeometry:
    """The quantities of the tipping pendulum about P1, precomputed from the tractor."""

    def __init__(self, tractor):
        d = tractor.cm - tractor.lower_wheel_edge
        self.arm = float(math.hypot(d[0], d[1]))          # |P1 -> cm|
        self.tip_angle = float(math.atan2(d[0], d[1]))    # rad from upright
        self.inertia = float(tractor.inertia_about(tractor.lower_wheel_edge))
        self.mass = float(tractor.mass)

    @classmethod
    def about(cls, arm: float, tip_angle: float, inertia: float, mass: float) -> 'TipGeometry':
        """The pendulum about any axis: cm distance, tipping tilt, moment of inertia about the axis, mass."""
        geo = cls.__new__(cls)
        geo.arm, geo.tip_angle, geo.inertia, geo.mass = float(arm), float(tip_angle), float(inertia), float(mass)
        return geo

    def barrier(self, tilt: float, g_eff: float = G) -> float:
        """Potential-energy barrier (J) left between tilt (rad, >= 0 towards the tipping side) and the tip."""
        return figures.barrier(self.tip_angle, self.arm, self.mass, float(tilt), float(g_eff))

    def kinetic(self, rate_towards_tip: float) -> float:
        """Rotational kinetic energy (J) about P1 of a roll rate towards the tipping side (0 if away)."""
        return figures.kinetic(self.inertia, float(rate_towards_tip))

    def time_to_tip(self, tilt: float, rate: float, g_eff: float = G, horizon: float = 10.0) -> float:
        """Seconds until the cm passes over P1, following the pendulum about P1 with the current
        effective gravity held (eq. 5.4 with energy conservation). inf if it falls back first or
        takes longer than `horizon`; 0 if already past the tip."""
        return figures.pendulum_time_to_tip(self.tip_angle, self.arm, self.inertia, self.mass, float(tilt),
                                            float(rate), float(g_eff), float(horizon))


# ---------------------------------------------------------------- 3D tipping axis
def effective_gravity(roll: float, pitch: float, speed: float, yaw_rate: float) -> np.ndarray:
    """Effective gravity (m/s^2) in the body frame, REP-103: gravity of the attitude (roll, pitch)
    plus the centrifugal pull v r of a steady turn (towards -y, the right, in a left turn)."""
    cp = math.cos(pitch)
    return np.array([G * math.sin(pitch), -(G * math.sin(roll) * cp + speed * yaw_rate), -G * math.cos(roll) * cp])


@dataclass(frozen=True)
class AxisState:
    """Where the tractor stands relative to the tipping axis of the side it leans to."""

    side: str                 # 'right' or 'left'
    axis: object              # the governing physics.axis3d.Axis
    tilt: float               # rad, tilt towards the side seen by that axis (body up vs effective up)
    geo: 'TipGeometry'        # the pendulum about that axis (tip_angle: the tilt at which the cm is over it)
    g: float                  # m/s^2, effective gravity across the axis
    rate: float               # rad/s, body rate about the axis (positive: tipping further)
    section_tilt: float       # rad, ground tilt seen by axis 1 (gravity only): the section's slope


class TipGeometry3D:
    """Static margin and tipping pendulum about the 3D axes (tractor file with `axis3d:`).

    For the side the effective gravity leans to, the margin is the rotation about the tipping
    axis still needed to bring the cm over it: the cm's angle about the axis minus the effective
    up vector's angle, both seen in the plane normal to the axis, so roll and pitch both count
    once the axis is skewed. A pivoting front axle has two candidates, the rear contact-pivot
    axis (rear wheel lift) and axis 1 with the cm moved by the swing D0 (axle on its stop); the
    tractor overturns when both are passed, so the larger margin governs. The body attitude is
    taken as the ground's (four wheels down until the tip starts).
    """

    def __init__(self, tractor):
        self.mass = tractor.mass
        self.sides = {}
        for side in SIDES:
            ax = SideAxes(tractor, side)
            cands = [(ax.lower, ax.cm)]
            if ax.pivot_axis is not None:
                p = ax.pivot_axis
                swung = p.point + rotate_about(ax.cm - p.point, p.direction, ax.data.pivot_swing_angle)
                cands = [(p, ax.cm), (ax.lower, swung)]
            pend = []
            for axis, cm in cands:
                pend.append((axis, TipGeometry.about(
                    np.linalg.norm(axis.arm(cm)), tilt_about(axis, cm - axis.point),
                    inertia_about_axis(ax.inertia_cm, tractor.mass, cm, axis.point, axis.direction), tractor.mass)))
            self.sides[side] = (ax, pend)
        self.tip_angle = min(ax.static_tip_angle() for ax, _ in self.sides.values())   # lateral, both sides

    def state(self, roll, pitch, speed, yaw_rate, roll_rate, pitch_rate=0.0) -> AxisState:
        e = effective_gravity(roll, pitch, speed, yaw_rate)
        g = float(np.linalg.norm(e))
        up = -e / g
        side = 'right' if e[1] <= 0 else 'left'
        ax, pend = self.sides[side]
        best = None
        for axis, geo in pend:
            tilt = tilt_about(axis, up)
            if best is None or geo.tip_angle - tilt > best[2].tip_angle - best[1]:
                best = (axis, tilt, geo)
        axis, tilt, geo = best
        n = axis.direction
        g_across = float(np.linalg.norm(e - (e @ n) * n))
        rate = float(roll_rate * n[0] + pitch_rate * n[1])
        ground_up = -effective_gravity(roll, pitch, 0.0, 0.0) / G     # the slope: gravity only, no turn
        return AxisState(side, axis, tilt, geo, g_across, rate, tilt_about(ax.lower, ground_up))

