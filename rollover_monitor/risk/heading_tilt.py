"""Time to rollover from heading-driven tilt: a turn on a slope (pure functions, SI units).

A tractor that yaws on a slope tilts without any free roll motion: its heading swings across the
fall line and the slope's gradient moves from pitch into roll. Gravity in the body frame is
``g (-sin(pitch), sin(roll) cos(pitch), cos(roll) cos(pitch))`` (``estimation/frames.py``); a yaw
at rate r about the body z axis (the ground normal) turns its horizontal part the other way::

    g_x' = r g_y,   g_y' = -r g_x,   g_z' = 0

so while r holds, ``g_x + i g_y`` turns by ``-r t`` and the roll ``atan2(g_y, g_z)`` follows. Its
rate now, ``r g sin(pitch) / ...``, is the heading term of the Euler kinematics
``tan(pitch) r cos(roll)``. The turn's push ``v r`` (plus ``v' r t`` while the speed changes)
tilts the effective gravity on top (``stability.effective_tilt``). The free pendulum of
``TipGeometry.time_to_tip`` does not see this: with no roll rate it says "never" while the heading
carries the tractor over.

``time_to_tip`` sweeps that motion forward (fixed 20 ms grid, deterministic) and returns the first
time the effective tilt reaches the static tipping angle on either side.
"""
from __future__ import annotations

import math

import numpy as np

from rollover_monitor.risk.stability import G

_STEP_S = 0.02


def _gravity_xy_z(roll: float, pitch: float) -> tuple[float, float, float]:
    return -G * math.sin(pitch), G * math.sin(roll) * math.cos(pitch), G * math.cos(roll) * math.cos(pitch)


def tilt_rate(roll: float, pitch: float, speed: float, yaw_rate: float, long_accel: float = 0.0) -> float:
    """Rate (rad/s, signed like roll) of the effective tilt driven by the heading and the push."""
    gx, gy, gz = _gravity_xy_z(roll, pitch)
    py = gy + speed * yaw_rate
    d = py * py + gz * gz
    if d <= 0.0:
        return 0.0
    py_dot = -yaw_rate * gx + long_accel * yaw_rate        # heading sweep + speed change in the turn
    return gz * py_dot / d                                 # d/dt atan2(py, gz), gz constant


def time_to_tip(roll: float, pitch: float, speed: float, yaw_rate: float, tip_angle: float,
                long_accel: float = 0.0, horizon: float = 10.0) -> float:
    """Seconds until the heading-driven effective tilt reaches ``tip_angle`` (inf beyond ``horizon``)."""
    if not all(math.isfinite(v) for v in (roll, pitch, speed, yaw_rate, long_accel, tip_angle)):
        return math.inf
    gx, gy, gz = _gravity_xy_z(roll, pitch)
    h = math.hypot(gx, gy)
    push0 = speed * yaw_rate
    push_max = abs(push0) + abs(long_accel * yaw_rate) * horizon
    if math.atan2(h + push_max, gz) < tip_angle:            # not even the whole gradient in roll tips it
        return math.inf
    t = np.arange(0.0, horizon + 1e-9, _STEP_S)
    a0 = math.atan2(gy, gx)
    gy_t = h * np.sin(a0 - yaw_rate * t)
    eff = np.arctan2(gy_t + push0 + long_accel * yaw_rate * t, gz)
    hit = np.flatnonzero(np.abs(eff) >= tip_angle)
    if hit.size == 0:
        return math.inf
    k = int(hit[0])
    if k == 0:
        return 0.0
    a, b = abs(eff[k - 1]), abs(eff[k])
    frac = (tip_angle - a) / (b - a) if b > a else 1.0
    return float(t[k - 1] + frac * _STEP_S)
