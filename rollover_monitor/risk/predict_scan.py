"""The predictor's look-ahead, compiled (numba): the scan along the horizon and the braking test
at each of its steps (the model is described in ``predict.py``).

``predict_pnr`` is the predictor's whole look-ahead in one call (the trends followed, the scan, the
safe-speed bisection) and ``track_trends`` the trends alone, on the predictor's trend array.

Scalars in, scalars out, so the same function runs compiled (the monitor, replay, evaluate) and
as plain Python (``scan_horizon.py_func``, the reference of ``test/test_predict.py``). It is the
part of a risk step that costs most: 21 horizon steps times 3 braking points, and five scans
more when a point of no return is found (the safe-speed bisection). ``cache=True`` keeps the
machine code; ``warm_up()`` compiles or loads it when a predictor is built, before any sample.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from rollover_monitor.risk import figures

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


# the trends' state (``Predictor``): started flag, t (s), slope, its rate, yaw rate, its trend,
# speed, its trend
TREND_SIZE = 8
# the packed constants of ``predict_pnr`` / ``track_trends`` (``Predictor``): scan_horizon's last 13
# arguments, then the slope and trend time constants
N_PREDICT_CONSTS = 15
_SPEED_BISECTIONS = 4


@njit(cache=True)
def track_trends(trend, stamp_ns, roll, roll_rate, speed, yaw_rate, pitch, consts):
    """Follow the slow trends of one step (``Predictor.track``): the slope (roll low-passed over
    ``slope_tau_s``), the ground's change under the path (the roll rate the heading does not
    explain), the yaw-rate and speed trends. Returns the heading-driven roll rate."""
    heading_rate = figures.heading_tilt_rate(roll, pitch, 0.0, yaw_rate, 0.0)
    ground_rate = roll_rate - heading_rate
    t = stamp_ns * 1e-9
    if trend[0] != 0.0 and t == trend[1]:
        return heading_rate           # the same stamp again (a tick, a CAN value): nothing new to trend
    if trend[0] == 0.0 or not 0.0 < t - trend[1] < 1.0:
        trend[0], trend[1], trend[2], trend[3] = 1.0, t, roll, 0.0
        trend[4], trend[5], trend[6], trend[7] = yaw_rate, 0.0, speed, 0.0
        return heading_rate
    dt = t - trend[1]
    trend[1] = t
    a = dt / (consts[13] + dt)
    trend[2] += a * (roll - trend[2])
    trend[3] += a * (ground_rate - trend[3])
    b = dt / (consts[14] + dt)
    r = trend[4] + b * (yaw_rate - trend[4])
    trend[5] += b * ((r - trend[4]) / dt - trend[5])
    trend[4] = r
    v = trend[6] + b * (speed - trend[6])
    trend[7] += b * ((v - trend[6]) / dt - trend[7])
    trend[6] = v
    return heading_rate


@njit(cache=True)
def _scan(trend, roll, roll_rate, speed, yaw_rate, factor, pitch, heading_rate, c):
    return scan_horizon(roll, roll_rate, speed, yaw_rate, factor, pitch, heading_rate,
                        trend[6], trend[7], trend[5], trend[2], trend[3],
                        c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12])


@njit(cache=True)
def predict_pnr(trend, stamp_ns, roll, roll_rate, speed, yaw_rate, pitch, consts):
    """One look-ahead (``Predictor.update``): the trends followed, the horizon scanned, the safe
    speed bisected when a PNR is found. Returns (time to PNR, safe speed factor, max yaw rate,
    LTR now, peak LTR)."""
    c = consts
    heading_rate = track_trends(trend, stamp_ns, roll, roll_rate, speed, yaw_rate, pitch, c)
    ttp, peak = _scan(trend, roll, roll_rate, speed, yaw_rate, 1.0, pitch, heading_rate, c)
    ltr = abs(G * math.sin(roll) + speed * yaw_rate) / (G * math.cos(roll) * math.tan(c[1]))
    factor = 1.0
    if math.isfinite(ttp):
        lo, hi = 0.0, 1.0
        for _ in range(_SPEED_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if math.isinf(_scan(trend, roll, roll_rate, speed, yaw_rate, mid, pitch, heading_rate, c)[0]):
                lo = mid
            else:
                hi = mid
        factor = lo
    lim = c[0]
    room = G * math.cos(roll) * math.tan(lim) - abs(G * math.sin(roll))
    max_r = max(room, 0.0) / speed if speed > 0.3 else math.inf
    return ttp, factor, max_r, ltr, peak


def warm_up() -> None:
    """Compile (or load from the cache) before the first sample."""
    scan_horizon(0.1, 0.0, 1.0, 0.1, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.1, 0.0,
                 0.7, 0.8, 1000.0, 1000.0, 1.0, 2.45, 0.5, 1.5, 0.45, 0.15, 3.0, 1.5, 0.0)
    trend, consts = np.zeros(TREND_SIZE), np.full(N_PREDICT_CONSTS, 0.5)
    track_trends(trend, 0, 0.1, 0.0, 1.0, 0.1, 0.0, consts)
    predict_pnr(trend, 5_000_000, 0.1, 0.0, 1.0, 0.1, 0.0, consts)
