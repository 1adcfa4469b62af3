"""The risk figures of one estimate, compiled (numba): written once, called by the planar
assessment in one call and by the 3D tipping axis and the tests one function at a time.

Pure functions of plain floats (SI units, REP-103 signs; see ``stability.py`` and
``heading_tilt.py`` for the physics):

* ``effective_tilt``: the tilt of gravity plus a steady turn's push, and its size;
* ``barrier`` / ``kinetic``: the potential barrier left to the tip and the rotational energy
  towards it, about the tipping axis;
* ``pendulum_time_to_tip``: the free pendulum about the tipping axis, energy conserved, its time
  integral by a fixed 24-node Gauss-Legendre rule (deterministic);
* ``heading_time_to_tip`` / ``heading_tilt_rate``: a turn on a slope sweeping the gradient into
  roll (fixed 20 ms grid);
* ``table_lookup``: the expected ROPS energy, bilinear in the precomputed table;
* ``planar_figures``: all of them for the planar tipping line, in one call.

A risk step costs a few tens of small float operations; as Python calls they cost far more in
call overhead than in arithmetic, which is why they are compiled.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

G = 9.80665
HEADING_STEP_S = 0.02
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)
_HALF_DEG = math.radians(0.5)


@njit(cache=True)
def effective_tilt(roll, speed, yaw_rate):
    """(phi_eff, g_eff): tilt of the effective gravity in the body (rad, signed) and its size (m/s^2)."""
    gy = G * math.sin(roll) + speed * yaw_rate
    gz = G * math.cos(roll)
    return math.atan2(gy, gz), math.hypot(gy, gz)


@njit(cache=True)
def barrier(tip_angle, arm, mass, tilt, g_eff):
    """Potential-energy barrier (J) left between `tilt` (rad, >= 0 towards the tipping side) and the tip."""
    margin = tip_angle - tilt
    if margin <= 0:
        return 0.0
    return mass * g_eff * arm * (1.0 - math.cos(margin))


@njit(cache=True)
def kinetic(inertia, rate_towards_tip):
    """Rotational kinetic energy (J) of a rate towards the tipping side (0 if away)."""
    w = max(rate_towards_tip, 0.0)
    return 0.5 * inertia * w * w


@njit(cache=True)
def pendulum_time_to_tip(tip_angle, arm, inertia, mass, tilt, rate, g_eff, horizon):
    """Seconds until the cm passes over the tipping axis, following the pendulum about it with the
    effective gravity held (eq. 5.4 with energy conservation). inf if it falls back first or takes
    longer than `horizon`; 0 if already past the tip."""
    margin = tip_angle - tilt
    if margin <= 0:
        return 0.0
    if rate <= 0:
        return math.inf
    k = 2.0 * mass * g_eff * arm / inertia
    # omega(theta)^2 = rate^2 - k (cos(tip - theta) - cos(tip - tilt)) for theta in [tilt, tip]
    cos_margin = math.cos(margin)
    if rate * rate - k * (1.0 - cos_margin) <= 1e-12:
        return math.inf
    acc = 0.0
    for i in range(_GL_X.shape[0]):
        theta = tilt + (_GL_X[i] + 1.0) * 0.5 * margin
        w2 = rate * rate - k * (math.cos(tip_angle - theta) - cos_margin)
        acc += _GL_W[i] / math.sqrt(max(w2, 1e-12))
    t = 0.5 * margin * acc
    return t if t <= horizon else math.inf


@njit(cache=True)
def _gravity_xy_z(roll, pitch):
    return -G * math.sin(pitch), G * math.sin(roll) * math.cos(pitch), G * math.cos(roll) * math.cos(pitch)


@njit(cache=True)
def heading_tilt_rate(roll, pitch, speed, yaw_rate, long_accel):
    """Rate (rad/s, signed like roll) of the effective tilt driven by the heading and the push."""
    gx, gy, gz = _gravity_xy_z(roll, pitch)
    py = gy + speed * yaw_rate
    d = py * py + gz * gz
    if d <= 0.0:
        return 0.0
    py_dot = -yaw_rate * gx + long_accel * yaw_rate        # heading sweep + speed change in the turn
    return gz * py_dot / d                                 # d/dt atan2(py, gz), gz constant


@njit(cache=True)
def heading_time_to_tip(roll, pitch, speed, yaw_rate, tip_angle, long_accel, horizon):
    """Seconds until the heading-driven effective tilt reaches ``tip_angle`` (inf beyond ``horizon``)."""
    if not (math.isfinite(roll) and math.isfinite(pitch) and math.isfinite(speed) and math.isfinite(yaw_rate)
            and math.isfinite(long_accel) and math.isfinite(tip_angle)):
        return math.inf
    gx, gy, gz = _gravity_xy_z(roll, pitch)
    h = math.hypot(gx, gy)
    push0 = speed * yaw_rate
    push_max = abs(push0) + abs(long_accel * yaw_rate) * horizon
    if math.atan2(h + push_max, gz) < tip_angle:            # not even the whole gradient in roll tips it
        return math.inf
    a0 = math.atan2(gy, gx)
    n = int(math.floor((horizon + 1e-9) / HEADING_STEP_S)) + 1
    prev = 0.0
    for k in range(n):
        t = k * HEADING_STEP_S
        eff = abs(math.atan2(h * math.sin(a0 - yaw_rate * t) + push0 + long_accel * yaw_rate * t, gz))
        if eff >= tip_angle:
            if k == 0:
                return 0.0
            frac = (tip_angle - prev) / (eff - prev) if eff > prev else 1.0
            return (k - 1) * HEADING_STEP_S + frac * HEADING_STEP_S
        prev = eff
    return math.inf


@njit(cache=True)
def table_lookup(e_tab, c_tab, slope_step, ke_step, slope, ke_at_tip):
    """(E_ROPS in J, continuous rolling?) of a rollover down `slope` (rad) with `ke_at_tip` J:
    bilinear in the tables over slope x kinetic energy at the tip (steps `slope_step`, `ke_step`)."""
    ns, nk = e_tab.shape
    s = min(abs(slope), (ns - 1) * slope_step)
    k = min(max(ke_at_tip, 0.0), (nk - 1) * ke_step)
    fs = s / slope_step
    fk = k / ke_step
    i, j = min(int(fs), ns - 2), min(int(fk), nk - 2)
    a, b = fs - i, fk - j
    e = ((1 - a) * (1 - b) * e_tab[i, j] + a * (1 - b) * e_tab[i + 1, j]
         + (1 - a) * b * e_tab[i, j + 1] + a * b * e_tab[i + 1, j + 1])
    c = ((1 - a) * (1 - b) * c_tab[i, j] + a * (1 - b) * c_tab[i + 1, j]
         + (1 - a) * b * c_tab[i, j + 1] + a * b * c_tab[i + 1, j + 1])
    return e, c >= 0.5


@njit(cache=True)
def planar_figures(roll, roll_rate, speed, yaw_rate, pitch, long_accel, tip_angle, arm, inertia, mass,
                   e_tab, c_tab, slope_step, ke_step):
    """The figures of the planar tipping line (the side the effective tilt leans to). Returns
    ``(sign, tilt, margin, energy_margin, time_to_rollover, tilt_rate, e_rops, continuous)``;
    sign +1: the right side, -1: the left."""
    phi_eff, g_eff = effective_tilt(roll, speed, yaw_rate)
    sign = 1.0 if phi_eff >= 0 else -1.0
    tilt = abs(phi_eff)
    rate = sign * roll_rate                      # positive: tipping further
    margin = tip_angle - tilt
    bar = barrier(tip_angle, arm, mass, tilt, g_eff)
    kin = kinetic(inertia, rate)
    ttr = min(pendulum_time_to_tip(tip_angle, arm, inertia, mass, tilt, rate, g_eff, 10.0),
              heading_time_to_tip(roll, pitch, speed, yaw_rate, tip_angle, long_accel, 10.0))
    tilt_rate = sign * heading_tilt_rate(roll, pitch, speed, yaw_rate, long_accel)
    slope = min(abs(roll), tip_angle - _HALF_DEG)
    e_rops, continuous = table_lookup(e_tab, c_tab, slope_step, ke_step, slope, max(kin - bar, 0.0))
    return sign, tilt, margin, bar - kin, ttr, tilt_rate, e_rops, continuous


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) the figures for float arguments."""
    global _warm
    if _warm:
        return
    tab = np.zeros((3, 3))
    planar_figures(0.1, 0.1, 1.0, 0.1, 0.05, 0.0, 0.6, 1.0, 1000.0, 1000.0, tab, tab, 0.01, 10.0)
    effective_tilt(0.1, 1.0, 0.1)
    barrier(0.6, 1.0, 1000.0, 0.1, G)
    kinetic(1000.0, 0.1)
    pendulum_time_to_tip(0.6, 1.0, 1000.0, 1000.0, 0.1, 0.1, G, 10.0)
    heading_tilt_rate(0.1, 0.05, 1.0, 0.1, 0.0)
    heading_time_to_tip(0.1, 0.05, 1.0, 0.1, 0.6, 0.0, 10.0)
    table_lookup(tab, tab, 0.01, 10.0, 0.1, 5.0)
    _warm = True
