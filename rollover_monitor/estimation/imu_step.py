"""The filter model's usual IMU step, compiled (numba): predict to the sample, adapt the noises,
gate the gyro and the accelerometer and fuse both, in one call; and the usual CAN value
(``scalar_step``: predict, measurement model, gate, update).

The model itself is written here once: the transition and its Jacobian (``transition``), the
process noise (``process_noise``), the accelerometer's and the CAN values' measurement models
(``accel_model``, ``scalar_model``). ``RollFilter`` (``filter.py``) calls them from Python around
its gates, recoveries and counts, and its reference formulation hands them to filterpy. The
steps below chain them, in the order ``RollFilter`` does, for the case every sample of a healthy
run takes (a Python orchestration costs about forty small calls per sample, more than the
arithmetic): both gyro and accelerometer given, the filter initialised, the stamp not behind
the last IMU sample, the noise statistics started, and both innovations inside their gates. It computes on copies and returns ``OK`` with the new state;
anything else (a gated input, a NIS that is not finite, a state that is not finite) returns
``FALLBACK`` and changes nothing, and the filter takes its Python path, which counts, recovers,
resets and explains. So the rare cases keep one implementation, and the common case is one call.

``RollFilter`` calls the IMU step as ``imu_step_into``: the constants packed in one array and the
state written in place, so the call costs a few arguments, not two dozen, and no new arrays are
handed back. The usual sample of an initialised filter, with its readings as the shells give them
(floats), takes ``imu_values_step``: the readings' checks (finite, below saturation) and the step
in the one call, with no array built in Python for them. ``estimate_values`` gives the
estimate's derived figures (``RollFilter.state``).

A CAN value that passes its gate takes ``scalar_step`` the same way (predict to its stamp, its
measurement model with the inclinometer's lag or the wheel's slip, gate, update); ``RollFilter``
calls it as ``scalar_step_into``, which writes the state in place as ``imu_step_into`` does.

The node and the replay both run them (both through ``RollFilter``). ``RollFilter.compiled_step =
False`` runs the Python orchestration instead; ``test/test_filter_update.py`` shows the two equal within
1e-12 and both equal to filterpy's reference formulation within 1e-9, on the demo and the test
recordings.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from rollover_monitor.estimation import kernel

OK, FALLBACK = 0, 1

# state indices, as in filter.py
_ROLL, _PITCH, _P, _Q, _R, _V, _A, _BX, _BY, _BZ, _S = range(11)
_N = 11


@njit(cache=True)
def process_noise(dt, psd, extra):
    """Discrete Q of one step of ``dt``: white-noise-acceleration blocks for roll, pitch and the
    along-track acceleration, random walks for the yaw rate, gyro biases and slip (``psd``: roll,
    pitch, jerk, yaw, bias, slip), plus the motion's share of the rate noise (``extra``: p, q, r)."""
    roll_psd, pitch_psd, jerk_psd, yaw_psd, bias_psd, slip_q = psd[0], psd[1], psd[2], psd[3], psd[4], psd[5]
    d2, d3 = dt * dt / 2.0, dt ** 3 / 3.0
    Q = np.zeros((_N, _N))
    for i_ang, i_rate, q_psd in ((_ROLL, _P, roll_psd), (_PITCH, _Q, pitch_psd), (_V, _A, jerk_psd)):
        Q[i_ang, i_ang] = q_psd * d3
        Q[i_ang, i_rate] = q_psd * d2
        Q[i_rate, i_ang] = q_psd * d2
        Q[i_rate, i_rate] = q_psd * dt
    Q[_R, _R] = yaw_psd * dt
    Q[_BX, _BX] = bias_psd * dt
    Q[_BY, _BY] = bias_psd * dt
    Q[_BZ, _BZ] = bias_psd * dt
    Q[_S, _S] = slip_q * dt
    if extra[0] != 0.0 or extra[1] != 0.0 or extra[2] != 0.0:
        Q[_P, _P] += extra[0] * dt
        Q[_ROLL, _ROLL] += extra[0] * d3
        Q[_ROLL, _P] += extra[0] * d2
        Q[_P, _ROLL] += extra[0] * d2
        Q[_Q, _Q] += extra[1] * dt
        Q[_PITCH, _PITCH] += extra[1] * d3
        Q[_PITCH, _Q] += extra[1] * d2
        Q[_Q, _PITCH] += extra[1] * d2
        Q[_R, _R] += extra[2] * dt
    return Q


@njit(cache=True)
def transition(x, dt, long_tau, slip_tau, min_cos):
    """The state ``dt`` later (ZYX kinematics of roll and pitch, the Gauss-Markov along-track
    acceleration and slip, rates and biases held) and its Jacobian F."""
    beta = math.exp(-dt / long_tau)
    va = long_tau * (1.0 - beta)
    beta_s = math.exp(-dt / slip_tau)
    phi, theta, p, q, r = x[_ROLL, 0], x[_PITCH, 0], x[_P, 0], x[_Q, 0], x[_R, 0]
    sphi, cphi = math.sin(phi), math.cos(phi)
    cth = math.cos(theta)
    cth = math.copysign(max(abs(cth), min_cos), cth)
    tth = math.sin(theta) / cth
    u = q * sphi + r * cphi
    xn = x.copy()
    xn[_ROLL, 0] = phi + dt * (p + tth * u)
    xn[_PITCH, 0] = theta + dt * (q * cphi - r * sphi)
    xn[_V, 0] = x[_V, 0] + va * x[_A, 0]
    xn[_A, 0] = beta * x[_A, 0]
    xn[_S, 0] = beta_s * x[_S, 0]
    F = np.eye(_N)
    F[_ROLL, _ROLL] = 1.0 + dt * tth * (q * cphi - r * sphi)
    F[_ROLL, _PITCH] = dt * u / (cth * cth)
    F[_ROLL, _P] = dt
    F[_ROLL, _Q] = dt * tth * sphi
    F[_ROLL, _R] = dt * tth * cphi
    F[_PITCH, _ROLL] = -dt * u
    F[_PITCH, _Q] = dt * cphi
    F[_PITCH, _R] = -dt * sphi
    F[_V, _A] = va
    F[_A, _A] = beta
    F[_S, _S] = beta_s
    return xn, F


@njit(cache=True)
def _predict(x, P, dt_total, max_step, long_tau, slip_tau, min_cos, psd, extra, var_cap):
    """``RollFilter._predict``: sub-steps of at most ``max_step``, each the transition, F and Q
    and the covariance prediction."""
    steps = max(1, math.ceil(dt_total / max_step - 1e-9))
    dt = dt_total / steps
    Q = process_noise(dt, psd, extra)
    for _ in range(steps):
        x, F = transition(x, dt, long_tau, slip_tau, min_cos)
        P = kernel.predict_covariance(P, F, Q, var_cap)
    return x, P


@njit(cache=True)
def accel_model(x, g, centripetal):
    """The accelerometer's model: the specific force h(x) (gravity's tilt, the along-track
    acceleration and the turn's push) and its Jacobian H."""
    phi, theta = x[_ROLL, 0], x[_PITCH, 0]
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    q, r, v, a = x[_Q, 0], x[_R, 0], x[_V, 0], x[_A, 0]
    hx = np.array([a - g * sth, g * sphi * cth, g * cphi * cth])
    H = np.zeros((3, _N))
    H[0, _PITCH] = -g * cth
    H[0, _A] = 1.0
    H[1, _ROLL] = g * cphi * cth
    H[1, _PITCH] = -g * sphi * sth
    H[2, _ROLL] = -g * sphi * cth
    H[2, _PITCH] = -g * cphi * sth
    if centripetal:
        hx[1] += v * r
        hx[2] -= v * q
        H[1, _V] = r
        H[1, _R] = v
        H[2, _V] = -q
        H[2, _Q] = -v
    return hx, H


@njit(cache=True)
def _running_variance(y, clip, alpha, m1, m2):
    """The clipped innovation's exponential mean and mean square, updated; and its variance."""
    n1, n2, var = np.empty(3), np.empty(3), np.empty(3)
    for k in range(3):
        yk = min(max(y[k, 0], -clip), clip)
        n1[k] = m1[k] + alpha * (yk - m1[k])
        n2[k] = m2[k] + alpha * (yk * yk - m2[k])
        var[k] = n2[k] - n1[k] ** 2
    return n1, n2, var


@njit(cache=True)
def imu_step(x, P, gyro, accel, r_gyro, r_accel, dt_total, max_step, long_tau, slip_tau, min_cos,
             psd, extra, var_cap, g, centripetal, rate_tau, rate_clip, rate_m1, rate_m2,
             accel_tau, accel_clip, accel_m1, accel_m2, gate_nis):
    """One IMU sample through the model (see the module docstring). Returns ``(status, nis_gyro,
    nis_accel, x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2)``: the new arrays on ``OK``,
    the given ones on ``FALLBACK``."""
    if dt_total > 0.0:
        xp, Pp = _predict(x, P, dt_total, max_step, long_tau, slip_tau, min_cos, psd, extra, var_cap)
    else:                  # a CAN value already brought the filter to (or past) this stamp
        xp, Pp = x, P
    # gyro: h = rate + bias
    H_g = np.zeros((3, _N))
    y_g = np.empty((3, 1))
    for k in range(3):
        H_g[k, _P + k] = 1.0
        H_g[k, _BX + k] = 1.0
        y_g[k, 0] = gyro[k] - (xp[_P + k, 0] + xp[_BX + k, 0])
    new_extra = extra
    rm1, rm2 = rate_m1, rate_m2
    if rate_tau > 0.0 and dt_total > 0.0:
        rm1, rm2, var = _running_variance(y_g, rate_clip, min(1.0, dt_total / rate_tau), rate_m1, rate_m2)
        pv = kernel.projected_variance(Pp, H_g)
        new_extra = np.empty(3)
        for k in range(3):
            explained = pv[k] + r_gyro[k, k] - extra[k] * dt_total
            new_extra[k] = max(var[k] - explained, 0.0) / dt_total
    _pht, _s, _si, nis_g = kernel.innovation(Pp, H_g, r_gyro, y_g)
    if not (math.isfinite(nis_g) and nis_g <= gate_nis):
        return FALLBACK, nis_g, 0.0, x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2
    hx, H_a = accel_model(xp, g, centripetal)
    y_a = np.empty((3, 1))
    for k in range(3):
        y_a[k, 0] = accel[k] - hx[k]
    R_a = r_accel.copy()
    am1, am2 = accel_m1, accel_m2
    if accel_tau > 0.0:
        am1, am2, var = _running_variance(y_a, accel_clip, min(1.0, max(dt_total, 0.0) / accel_tau),
                                          accel_m1, accel_m2)
        pv = kernel.projected_variance(Pp, H_a)
        for k in range(3):
            R_a[k, k] += max(var[k] - (pv[k] + r_accel[k, k]), 0.0)
    _pht, _s, _si, nis_a = kernel.innovation(Pp, H_a, R_a, y_a)
    if not (math.isfinite(nis_a) and nis_a <= gate_nis):
        return FALLBACK, nis_g, nis_a, x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2
    xn, Pn = kernel.stacked_update(xp, Pp, H_g, r_gyro, y_g, H_a, R_a, y_a)
    if not kernel.all_finite(xn, Pn):
        return FALLBACK, nis_g, nis_a, x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2
    return OK, nis_g, nis_a, xn, Pn, new_extra, rm1, rm2, am1, am2


# the packed constants of ``imu_step_into`` (``pack_imu_consts``): scalars, then psd, then var_cap
_C_MAX_STEP, _C_LONG_TAU, _C_SLIP_TAU, _C_MIN_COS, _C_G, _C_CENTRIPETAL, _C_RATE_TAU, _C_RATE_CLIP, \
    _C_ACCEL_TAU, _C_ACCEL_CLIP, _C_GATE = range(11)
_C_PSD = 11
_C_CAP = _C_PSD + 6
N_IMU_CONSTS = _C_CAP + _N


def pack_imu_consts(max_step, long_tau, slip_tau, min_cos, psd, var_cap, g, centripetal, rate_tau, rate_clip,
                    accel_tau, accel_clip, gate_nis) -> np.ndarray:
    """``imu_step``'s constants in one float array, for ``imu_step_into`` (a call with a dozen
    arguments instead of two dozen: the call itself costs less than the arithmetic again)."""
    c = np.empty(N_IMU_CONSTS)
    c[:_C_PSD] = (max_step, long_tau, slip_tau, min_cos, g, 1.0 if centripetal else 0.0, rate_tau, rate_clip,
                  accel_tau, accel_clip, gate_nis)
    c[_C_PSD:_C_CAP] = psd
    c[_C_CAP:] = var_cap
    c.flags.writeable = False
    return c


@njit(cache=True)
def imu_step_into(x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2, gyro, accel, r_gyro, r_accel, dt_total,
                  consts):
    """``imu_step`` with its constants packed (``pack_imu_consts``) and its state updated in
    place: on ``OK`` the new x, P, motion PSD and noise statistics are written into the given
    arrays; on ``FALLBACK`` nothing is written. Returns ``(status, nis_gyro, nis_accel)``. The
    same arithmetic as ``imu_step`` (it calls it): only the call is cheaper."""
    c = consts
    status, nis_g, nis_a, xn, Pn, en, rm1, rm2, am1, am2 = imu_step(
        x, P, gyro, accel, r_gyro, r_accel, dt_total, c[_C_MAX_STEP], c[_C_LONG_TAU], c[_C_SLIP_TAU],
        c[_C_MIN_COS], c[_C_PSD:_C_CAP], extra, c[_C_CAP:], c[_C_G], c[_C_CENTRIPETAL] != 0.0, c[_C_RATE_TAU],
        c[_C_RATE_CLIP], rate_m1, rate_m2, c[_C_ACCEL_TAU], c[_C_ACCEL_CLIP], accel_m1, accel_m2, c[_C_GATE])
    if status != OK:
        return status, nis_g, nis_a
    x[:, :] = xn
    P[:, :] = Pn
    extra[:] = en
    # the statistics imu_step updated (where it did not, the given arrays may be one shared
    # array of zeros that must stay as it is)
    if c[_C_RATE_TAU] > 0.0 and dt_total > 0.0:
        rate_m1[:] = rm1
        rate_m2[:] = rm2
    if c[_C_ACCEL_TAU] > 0.0:
        accel_m1[:] = am1
        accel_m2[:] = am2
    return status, nis_g, nis_a


@njit(cache=True)
def imu_values_step(x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2, gx, gy, gz, ax, ay, az, r_gyro, r_accel,
                    dt_total, consts, gyro_saturation, accel_saturation):
    """``imu_step_into`` with the six readings as floats, checked first as ``RollFilter``
    validates them (finite, below the saturation limits): a reading that fails returns
    ``FALLBACK`` with nothing written, and the filter's Python path rejects and counts it. The
    shells' samples carry the readings as floats, so the usual sample needs no array built in
    Python."""
    if not (math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz) and math.isfinite(ax)
            and math.isfinite(ay) and math.isfinite(az)):
        return FALLBACK, 0.0, 0.0
    if max(abs(gx), abs(gy), abs(gz)) >= gyro_saturation or max(abs(ax), abs(ay), abs(az)) >= accel_saturation:
        return FALLBACK, 0.0, 0.0
    gyro = np.empty(3)
    gyro[0], gyro[1], gyro[2] = gx, gy, gz
    accel = np.empty(3)
    accel[0], accel[1], accel[2] = ax, ay, az
    return imu_step_into(x, P, extra, rate_m1, rate_m2, accel_m1, accel_m2, gyro, accel, r_gyro, r_accel,
                         dt_total, consts)


@njit(cache=True)
def estimate_values(x, P, min_cos):
    """The estimate's derived figures in one call, as ``RollFilter.state`` reports them: (roll,
    pitch, p, q, r, Euler roll rate, v, a, v r, roll std, roll-rate std, pitch std, speed std,
    slip, (gyro biases x, y, z))."""
    roll, pitch = x[_ROLL, 0], x[_PITCH, 0]
    p, q, r, v = x[_P, 0], x[_Q, 0], x[_R, 0], x[_V, 0]
    cp = math.cos(pitch)
    cp = math.copysign(max(abs(cp), min_cos), cp)
    roll_dot = p + (math.sin(pitch) / cp) * (q * math.sin(roll) + r * math.cos(roll))
    return (roll, pitch, p, q, r, roll_dot, v, x[_A, 0], v * r, math.sqrt(max(P[_ROLL, _ROLL], 0.0)),
            math.sqrt(max(P[_P, _P], 0.0)), math.sqrt(max(P[_PITCH, _PITCH], 0.0)),
            math.sqrt(max(P[_V, _V], 0.0)), x[_S, 0], (x[_BX, 0], x[_BY, 0], x[_BZ, 0]))


# what a CAN value measures (RollFilter._scalar_model)
ROLL, PITCH, SPEED, WHEEL_SPEED = 0, 1, 2, 3


@njit(cache=True)
def scalar_model(x, kind, var, g, centripetal, compensated, lag, min_cos, slip_turn_gain, slip_slope_gain):
    """(h(x), H as a 1 x N row, R) of one CAN value of ``kind`` with variance ``var``."""
    h = np.zeros((1, _N))
    r = np.full((1, 1), var)
    if kind == ROLL or kind == PITCH:
        if compensated:
            idx = _ROLL if kind == ROLL else _PITCH
            h[0, idx] = 1.0
            value = x[idx, 0]
        else:                       # the inclinometer reads the specific force's tilt
            f, Hf = accel_model(x, g, centripetal)
            fx, fy, fz = f[0], f[1], f[2]
            grad = np.zeros(3)
            if kind == ROLL:
                d2 = fy * fy + fz * fz
                value = math.atan2(fy, fz)
                grad[1] = fz / d2
                grad[2] = -fy / d2
            else:
                n = math.hypot(fy, fz)
                d2 = fx * fx + n * n
                value = math.atan2(-fx, n)
                grad[0] = -n / d2
                grad[1] = fx * fy / (n * d2)
                grad[2] = fx * fz / (n * d2)
            for j in range(_N):
                h[0, j] = grad[0] * Hf[0, j] + grad[1] * Hf[1, j] + grad[2] * Hf[2, j]
        if lag > 0.0:               # the sensor's low-pass: it reads about lag s late
            phi, theta = x[_ROLL, 0], x[_PITCH, 0]
            q, rr = x[_Q, 0], x[_R, 0]
            sphi, cphi = math.sin(phi), math.cos(phi)
            if kind == ROLL:
                cth = math.cos(theta)
                tth = math.sin(theta) / math.copysign(max(abs(cth), min_cos), cth)
                rate = x[_P, 0] + tth * (q * sphi + rr * cphi)
                h[0, _P] -= lag
                h[0, _Q] -= lag * tth * sphi
                h[0, _R] -= lag * tth * cphi
            else:
                rate = q * cphi - rr * sphi
                h[0, _Q] -= lag * cphi
                h[0, _R] += lag * sphi
            value = value - lag * rate
        return value, h, r
    h[0, _V] = 1.0
    if kind == WHEEL_SPEED:         # wheel speed = ground speed + slip
        h[0, _S] = 1.0
        v, slip = x[_V, 0], x[_S, 0]
        turn = abs(v * x[_R, 0])
        tilt = math.sin(min(abs(x[_PITCH, 0]) + abs(x[_ROLL, 0]), math.pi / 2.0))
        std = slip_turn_gain * turn + slip_slope_gain * abs(v) * tilt
        r[0, 0] = r[0, 0] + std * std
        return v + slip, h, r
    return x[_V, 0], h, r


@njit(cache=True)
def scalar_step(x, P, kind, z, var, lead_s, max_step, long_tau, slip_tau, min_cos, psd, extra, var_cap,
                g, centripetal, compensated, lag, slip_turn_gain, slip_slope_gain, gate_nis):
    """One CAN value through the model: predict ``lead_s`` ahead when it is ahead of the filter,
    its measurement model, the gate and the update. Returns ``(status, nis, x, P)``: the new
    arrays on ``OK``; on ``FALLBACK`` (gated, not finite) the given ones, and the filter takes its
    Python path."""
    if lead_s > 0.0:
        xp, Pp = _predict(x, P, lead_s, max_step, long_tau, slip_tau, min_cos, psd, extra, var_cap)
    else:
        xp, Pp = x, P
    hx, h, r = scalar_model(xp, kind, var, g, centripetal, compensated, lag, min_cos,
                             slip_turn_gain, slip_slope_gain)
    y = np.full((1, 1), z - hx)
    pht, _s, s_inv, nis = kernel.innovation(Pp, h, r, y)
    if not (math.isfinite(nis) and nis <= gate_nis):
        return FALLBACK, nis, x, P
    xn, Pn = kernel.joseph_update(xp, Pp, pht, s_inv, h, r, y)
    if not kernel.all_finite(xn, Pn):
        return FALLBACK, nis, x, P
    return OK, nis, xn, Pn


@njit(cache=True)
def scalar_step_into(x, P, kind, z, var, lead_s, max_step, long_tau, slip_tau, min_cos, psd, extra, var_cap,
                     g, centripetal, compensated, lag, slip_turn_gain, slip_slope_gain, gate_nis):
    """``scalar_step`` with the new state written into `x` and `P` on ``OK`` (nothing written on
    ``FALLBACK``). Returns ``(status, nis)``: a compiled call that hands arrays back boxes each of
    them through a Python-level call, which the CAN step no longer pays (0.6-1.5 us of a 3.8-4.8 us
    call, timed in a loop from Python)."""
    status, nis, xn, Pn = scalar_step(x, P, kind, z, var, lead_s, max_step, long_tau, slip_tau, min_cos, psd,
                                      extra, var_cap, g, centripetal, compensated, lag, slip_turn_gain,
                                      slip_slope_gain, gate_nis)
    if status == OK:
        x[:, :] = xn
        P[:, :] = Pn
    return status, nis


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) the step for the filter's array types."""
    global _warm
    if _warm:
        return
    kernel.warm_up()
    z3, e3 = np.zeros(3), np.eye(3)
    imu_step(np.zeros((_N, 1)), np.eye(_N), z3, np.array([0.0, 0.0, 9.8]), e3, e3, 0.005, 0.01, 1.0, 1.0,
             1e-3, np.full(6, 0.01), z3.copy(), np.full(_N, 1e6), 9.80665, True, 0.2, 1.0, z3.copy(),
             np.ones(3), 0.2, 1.0, z3.copy(), np.ones(3), 7.8)
    consts = pack_imu_consts(0.01, 1.0, 1.0, 1e-3, np.full(6, 0.01), np.full(_N, 1e6), 9.80665, True, 0.2, 1.0,
                             0.2, 1.0, 7.8)
    imu_step_into(np.zeros((_N, 1)), np.eye(_N), z3.copy(), z3.copy(), np.ones(3), z3.copy(), np.ones(3), z3,
                  np.array([0.0, 0.0, 9.8]), e3, e3, 0.005, consts)
    imu_values_step(np.zeros((_N, 1)), np.eye(_N), z3.copy(), z3.copy(), np.ones(3), z3.copy(), np.ones(3), 0.0, 0.0,
                    0.0, 0.0, 0.0, 9.8, e3, e3, 0.005, consts, 35.0, 160.0)
    estimate_values(np.zeros((_N, 1)), np.eye(_N), 1e-3)
    x = np.zeros((_N, 1))               # the model's parts, as RollFilter calls them from Python
    transition(x, 0.005, 1.0, 1.0, 1e-3)
    process_noise(0.005, np.full(6, 0.01), z3.copy())
    accel_model(x, 9.80665, True)
    scalar_model(x, ROLL, 1e-4, 9.80665, True, False, 0.2, 1e-3, 0.1, 0.1)
    for kind in (ROLL, PITCH, SPEED, WHEEL_SPEED):
        scalar_step(np.zeros((_N, 1)), np.eye(_N), kind, 0.0, 1e-4, 0.005, 0.01, 1.0, 1.0, 1e-3, np.full(6, 0.01),
                    z3.copy(), np.full(_N, 1e6), 9.80665, True, False, 0.2, 0.1, 0.1, 3.8)
        scalar_step_into(np.zeros((_N, 1)), np.eye(_N), kind, 0.0, 1e-4, 0.005, 0.01, 1.0, 1.0, 1e-3,
                         np.full(6, 0.01), z3.copy(), np.full(_N, 1e6), 9.80665, True, False, 0.2, 0.1, 0.1, 3.8)
    _warm = True
