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
time the effective tilt reaches the static tipping angle on either side. Both are computed by
``figures.py`` (compiled).
"""
from __future__ import annotations

from rollover_monitor.risk import figures


def tilt_rate(roll: float, pitch: float, speed: float, yaw_rate: float, long_accel: float = 0.0) -> float:
    """Rate (rad/s, signed like roll) of the effective tilt driven by the heading and the push."""
    return figures.heading_tilt_rate(float(roll), float(pitch), float(speed), float(yaw_rate), float(long_accel))


def time_to_tip(roll: float, pitch: float, speed: float, yaw_rate: float, tip_angle: float,
                long_accel: float = 0.0, horizon: float = 10.0) -> float:
    """Seconds until the heading-driven effective tilt reaches ``tip_angle`` (inf beyond ``horizon``)."""
    return figures.heading_time_to_tip(float(roll), float(pitch), float(speed), float(yaw_rate), float(tip_angle),
                                       float(long_accel), float(horizon))
