"""The routes driven on the hill: a polyline with a target speed at every point.

A route is built like a turtle walk from a start pose: ``contour`` follows the hill around its
centre (counter-clockwise ``+1`` or clockwise ``-1``) while the distance to the centre moves
smoothly to a new value (crossing the contours, so pitch comes and goes); ``arc`` turns by an
angle on a given radius (a U-turn on the slope swings the heading across the fall line);
``straight`` drives a straight line (up or down the fall line when pointed at the centre).
"""
from __future__ import annotations

import math

import numpy as np


class Route:
    def __init__(self, x: float, y: float, heading: float, spacing: float = 0.5):
        self.pts = [(x, y)]
        self.speed = []
        self.heading = heading
        self.ds = spacing

    @property
    def pos(self):
        return self.pts[-1]

    def _add(self, x, y, v):
        px, py = self.pts[-1]
        self.heading = math.atan2(y - py, x - px)
        self.pts.append((x, y))
        self.speed.append(v)

    def contour(self, direction: int, sweep_deg: float, rho_end: float, speed: float,
                wobble: float = 0.0, waves: float = 0.0):
        """Go round the centre by ``sweep_deg`` (direction +1 CCW, -1 CW), radius to ``rho_end``
        along a cosine blend, plus ``wobble`` m of radius in ``waves`` waves."""
        x0, y0 = self.pos
        rho0, psi0 = math.hypot(x0, y0), math.atan2(y0, x0)
        length = abs(math.radians(sweep_deg)) * 0.5 * (rho0 + rho_end)
        n = max(2, int(length / self.ds))
        for k in range(1, n + 1):
            s = k / n
            blend = 0.5 - 0.5 * math.cos(math.pi * s)
            rho = rho0 + (rho_end - rho0) * blend + wobble * math.sin(2 * math.pi * waves * s)
            psi = psi0 + direction * math.radians(sweep_deg) * s
            self._add(rho * math.cos(psi), rho * math.sin(psi), speed)
        return self

    def arc(self, radius: float, turn_deg: float, speed: float):
        """Turn by ``turn_deg`` (positive = left) on ``radius``."""
        n = max(2, int(abs(math.radians(turn_deg)) * radius / self.ds))
        h = self.heading
        dh = math.radians(turn_deg) / n
        x, y = self.pos
        for _ in range(n):
            h += dh
            x += self.ds * math.cos(h) * abs(math.radians(turn_deg)) * radius / n / self.ds
            y += self.ds * math.sin(h) * abs(math.radians(turn_deg)) * radius / n / self.ds
            self._add(x, y, speed)
        return self

    def straight(self, length: float, speed: float):
        n = max(2, int(length / self.ds))
        x, y = self.pos
        h = self.heading
        for k in range(1, n + 1):
            self._add(x + k * length / n * math.cos(h), y + k * length / n * math.sin(h), speed)
        return self

    def arrays(self):
        """(points (n, 2), speed (n,), arc length (n,)); the speed is smoothed over ~10 m."""
        p = np.asarray(self.pts)
        v = np.asarray([self.speed[0]] + self.speed, dtype=float)
        k = np.ones(21) / 21.0
        v = np.convolve(np.pad(v, 10, mode='edge'), k, mode='valid')
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        return p, v, s


def field_route() -> Route:
    """Contour work round the hill, in both directions, with U-turns and fall-line runs."""
    r = Route(0.0, -95.0, 0.0)
    r.straight(8, 2.0)
    for _ in range(3):
        r.contour(+1, 400, 40.0, 3.5, wobble=3.0, waves=2)           # spiral in to the 25 deg contour
        r.contour(+1, 300, 42.0, 3.0, wobble=6.0, waves=3)           # contour work, crossing contours
        r.arc(7.0, -180, 2.0)                                        # U-turn downhill: heading swings
        r.contour(-1, 250, 30.0, 3.0, wobble=4.0, waves=2)           # clockwise, left side down
        r.arc(8.0, 90, 2.0)                                          # turn down the fall line
        r.straight(25, 2.5)                                          # straight downhill
        r.arc(9.0, 90, 2.0)                                          # back onto a contour (CCW)
        r.contour(+1, 200, 70.0, 4.0, wobble=2.0, waves=1)           # faster on the gentler slope
        r.arc(8.0, 90, 2.0)                                          # turn up the fall line
        r.straight(15, 2.0)                                          # straight uphill
        r.arc(8.0, -90, 2.0)                                         # back onto a contour
        r.contour(+1, 180, 90.0, 3.5)                                # out to the foot of the hill
    return r


def short_route() -> Route:
    """Two minutes: onto the 25 deg contour, a U-turn, back down."""
    r = Route(0.0, -80.0, 0.0)
    r.straight(5, 2.0)
    r.contour(+1, 150, 40.0, 3.5, wobble=2.0, waves=1)
    r.contour(+1, 90, 44.0, 3.0, wobble=5.0, waves=1.5)
    r.arc(7.0, -180, 2.0)
    r.contour(-1, 120, 30.0, 3.0, wobble=3.0, waves=1)
    r.arc(8.0, 90, 2.0)
    r.straight(25, 2.5)
    r.contour(-1, 300, 80.0, 3.5)
    return r
