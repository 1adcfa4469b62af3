"""The predictor's look-ahead, compiled (numba): the scan along the horizon and the braking test
at each of its steps (the model is described in ``predict.py``).

Scalars in, scalars out, so the same function runs compiled (the monitor, replay, evaluate) and
as plain Python (``scan_horizon.py_func``, the reference of ``test/test_predict.py``). It is the
part of a risk step that costs most: 21 horizon steps times 3 braking points, and five scans
more when a point of no return is found (the safe-speed bisection). ``cache=True`` keeps the
machine code; ``warm_up()`` compiles or loads it when a predictor is built, before any sample.
"""
from __future__ import annotations

import math

from numba import njit

G = 9.80665
_BRAKE_SAMPLES = (0.0, 0.5, 1.0)      # points along a braking at which the tilt is checked


@njit(cache=True)
def braking_margin(roll, slope_per_m, v, r, roll_rate_dyn, lim, brake_decel, straighten_s,
                   inertia, mass, arm):
    """Worst tilt margin (rad, < 0: lost) along a braking at ``brake_decel`` from this state."""
    a = brake_decel
    kappa = r / v if v > 0.3 else 0.0
    t_stop = v / a
    worst = math.inf
    for u in _BRAKE_SAMPLES:
        tau = u * t_stop
        vu = v - a * tau
        phi = roll + slope_per_m * (v * tau - 0.5 * a * tau * tau)
        ku = kappa * max(0.0, 1.0 - tau / straighten_s)
        tilt = abs(math.atan2(G * math.sin(phi) + vu * vu * ku, G * math.cos(phi)))
        worst = min(worst, lim - tilt)
    if roll_rate_dyn != 0.0:
        # roll energy towards the tip against the barrier left (pendulum about the axis)
        lat = G * math.sin(roll) + v * r
        tilt = abs(math.atan2(lat, G * math.cos(roll)))
        w = roll_rate_dyn if lat >= 0 else -roll_rate_dyn
        if w > 0:
            gap = max(lim - tilt, 0.0)
            if 0.5 * inertia * w * w >= mass * G * arm * (1.0 - math.cos(gap)):
                worst = min(worst, -1e-3)
    return worst


@njit(cache=True)
def scan_horizon(roll, roll_rate, speed, yaw_rate, factor, pitch, heading_rate,
                 v_trend, v_dot_trend, r_dot_trend, slope0, slope_rate,
                 lim, tip_angle, inertia, mass, arm,
                 brake_decel, straighten_s, max_slope_change_deg_m, kmax,
                 step, horizon_s, hold, roll_hold):
    """(time to PNR, peak LTR) along the horizon with the speed scaled by ``factor``.

    The trends (``v_trend``, ``v_dot_trend``, ``r_dot_trend``, ``slope0``, ``slope_rate``) are the
    predictor's low-passed speed, speed and yaw-rate trends, slope and its rate."""
    v0 = max(speed, 0.0) * factor
    v_dot = v_dot_trend * factor
    r0 = yaw_rate * factor
    r_dot = r_dot_trend * factor
    slope_per_m = slope_rate / v_trend if v_trend > 0.3 else 0.0
    # a wheel over a stone or into a rut is not a hillside steepening: bound the gradient change
    cap = math.radians(max_slope_change_deg_m)
    slope_per_m = max(-cap, min(cap, slope_per_m))
    dyn = roll_rate - heading_rate - slope_rate
    # the heading sweeping the present slope's gradient into roll (heading_tilt.py): gravity's
    # horizontal part in the body turns by -psi while the machine yaws psi on the slope
    gx, gy, gz = -G * math.sin(pitch), G * math.sin(roll) * math.cos(pitch), G * math.cos(roll) * math.cos(pitch)
    h, a0 = math.hypot(gx, gy), math.atan2(gy, gx)
    roll_h0 = math.atan2(gy, gz)
    psi = 0.0
    lim_tan = math.tan(tip_angle)
    n = int(round(horizon_s / step))
    have_prev = False
    prev_margin, prev_t = 0.0, 0.0
    peak = 0.0
    body = roll - slope0          # roll beyond the slope (load transfer, a dropped wheel)
    dist = 0.0
    for k in range(n + 1):
        tau = k * step
        th = tau if tau < hold else hold
        v = v0 + v_dot * th
        if v < 0.0:
            v = 0.0
        r = r0 + r_dot * th
        if v > 0.3:
            r = max(-kmax * v, min(kmax * v, r))
        phi = slope0 + slope_per_m * dist + body + dyn * (tau if tau < roll_hold else roll_hold)
        if psi != 0.0:
            # counted where it tilts the machine further (on a plane; a hill's contour circle
            # keeps its roll while the heading turns, so a fall is not taken for granted)
            d = math.atan2(h * math.sin(a0 - psi), gz) - roll_h0
            if abs(phi + d) > abs(phi):
                phi += d
        ltr = abs(G * math.sin(phi) + v * r) / (G * math.cos(phi) * lim_tan)
        if ltr > peak:
            peak = ltr
        margin = braking_margin(phi, slope_per_m, v, r, dyn if k == 0 else 0.0, lim, brake_decel,
                                straighten_s, inertia, mass, arm)
        if margin < 0:
            if not have_prev:
                return 0.0, peak
            return prev_t + step * prev_margin / (prev_margin - margin), peak
        have_prev = True
        prev_margin, prev_t = margin, tau
        dist += v * step
        psi += r * step
    return math.inf, peak


def warm_up() -> None:
    """Compile (or load from the cache) before the first sample."""
    scan_horizon(0.1, 0.0, 1.0, 0.1, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.1, 0.0,
                 0.7, 0.8, 1000.0, 1000.0, 1.0, 2.45, 0.5, 1.5, 0.45, 0.15, 3.0, 1.5, 0.0)
