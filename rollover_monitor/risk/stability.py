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

import numpy as np

G = 9.80665

# Gauss-Legendre nodes for the time-to-tip integral (fixed: deterministic and cheap).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def effective_tilt(roll: float, speed: float, yaw_rate: float) -> tuple[float, float]:
    """(phi_eff, g_eff): tilt of the effective gravity in the body (rad, signed) and its size (m/s^2)."""
    gy = G * math.sin(roll) + speed * yaw_rate
    gz = G * math.cos(roll)
    return math.atan2(gy, gz), math.hypot(gy, gz)


class TipGeometry:
    """The quantities of the tipping pendulum about P1, precomputed from the tractor."""

    def __init__(self, tractor):
        d = tractor.cm - tractor.lower_wheel_edge
        self.arm = float(math.hypot(d[0], d[1]))          # |P1 -> cm|
        self.tip_angle = float(math.atan2(d[0], d[1]))    # rad from upright
        self.inertia = tractor.inertia_about(tractor.lower_wheel_edge)
        self.mass = tractor.mass

    def barrier(self, tilt: float, g_eff: float = G) -> float:
        """Potential-energy barrier (J) left between tilt (rad, >= 0 towards the tipping side) and the tip."""
        margin = self.tip_angle - tilt
        if margin <= 0:
            return 0.0
        return self.mass * g_eff * self.arm * (1.0 - math.cos(margin))

    def kinetic(self, rate_towards_tip: float) -> float:
        """Rotational kinetic energy (J) about P1 of a roll rate towards the tipping side (0 if away)."""
        w = max(rate_towards_tip, 0.0)
        return 0.5 * self.inertia * w * w

    def time_to_tip(self, tilt: float, rate: float, g_eff: float = G, horizon: float = 10.0) -> float:
        """Seconds until the cm passes over P1, following the pendulum about P1 with the current
        effective gravity held (eq. 5.4 with energy conservation). inf if it falls back first or
        takes longer than `horizon`; 0 if already past the tip."""
        margin = self.tip_angle - tilt
        if margin <= 0:
            return 0.0
        if rate <= 0:
            return math.inf
        k = 2.0 * self.mass * g_eff * self.arm / self.inertia
        # omega(theta)^2 = rate^2 - k (cos(tip - theta) - cos(tip - tilt)) for theta in [tilt, tip]
        if rate * rate - k * (1.0 - math.cos(margin)) <= 1e-12:
            return math.inf
        theta = tilt + (_GL_X + 1.0) * 0.5 * margin
        w2 = rate * rate - k * (np.cos(self.tip_angle - theta) - math.cos(margin))
        t = float(0.5 * margin * np.sum(_GL_W / np.sqrt(np.maximum(w2, 1e-12))))
        return t if t <= horizon else math.inf
