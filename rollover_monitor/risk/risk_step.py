"""The risk step's rules, compiled (numba), on state kept in small arrays: written once, called
one rule at a time by the classes that own the state (``confirm.WindowRate`` / ``WindowMax``,
``levels.LevelMachine``, ``prediction_schedule.PredictionSchedule``) and all together, for the
planar tipping line, by ``planar_step`` (``RiskAssessor.assess``'s usual step: one call instead
of two dozen small Python calls, which cost more than their arithmetic).

The state layouts (the owning classes build them; nothing else reads them):

* a rate window (``WindowRate``): stamps ``t`` (int64) and angles ``values`` of the window from
  index ``ix[0]``, ``ix[1]`` of them (moved to the front when they reach the end); the owner
  grows the arrays before they fill (``window_grown``);
* a max window (``WindowMax``): stamps ``t``, ``values`` (a decreasing run), ``ix`` = (first,
  count, started, start stamp);
* the level machine: ``lv`` = (level, hold start set, hold start, risk level kept through a
  fault set, that level, transitions); ``th`` = the thresholds (``TH_*``);
* the prediction schedule: ``sc`` = (a prediction held, its stamp, next run set, next run's
  stamp, runs, last get held, period); ``pf`` = the held prediction (time to the PNR, safe
  speed factor, max yaw rate, LTR, peak LTR).

Every rule is the one the classes document; ``test/test_risk_step.py`` checks the windows and
the level machine against plain Python statements of their rules (deques, None) on random
sequences, and the planar step composes them as ``assess``'s 3D path does (the monitor's and the
replay's tests run through it).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from rollover_monitor.risk import figures, predict_scan

G = 9.80665
# Level values (levels.Level)
_OK, _CAUTION, _WARNING, _DANGER, _FAULT = 0, 1, 2, 3, 4
# thresholds (levels.Thresholds) in ``th``
TH_DANGER_M, TH_WARNING_M, TH_CAUTION_M, TH_DANGER_T, TH_WARNING_T, TH_CAUTION_T, TH_ROPS, TH_M_HYST, \
    TH_T_HYST, TH_HOLD = range(10)
N_TH = 10
# level machine state ``lv``
LV_LEVEL, LV_SINCE_SET, LV_SINCE, LV_RISK_SET, LV_RISK, LV_TRANSITIONS = range(6)
# prediction schedule state ``sc`` and the held prediction ``pf``
SC_HAS_PRED, SC_PRED_NS, SC_HAS_NEXT, SC_NEXT_NS, SC_RUNS, SC_HELD, SC_PERIOD = range(7)
# constants of ``planar_step`` (``RiskAssessor``): the planar geometry and ROPS table, the
# rating, the confirm rules, the speed advice, the prediction switch
K_TIP, K_ARM, K_INERTIA, K_MASS, K_SLOPE_STEP, K_KE_STEP, K_RATING, K_MAX_STD, K_SHRINK, K_MAX_SPEED, \
    K_CAUTION_FACTOR, K_WARNING_SPEED, K_ALLOWED, K_TAN_ALLOWED, K_PREDICT, K_ROLL_WINDOW, K_PNR_WINDOW = range(17)
N_K = 17
# the reasons a step gives (``reason_flags``; worded by ``RiskAssessor._reasons``)
R_MARGIN, R_TTR, R_ENERGY, R_ROPS, R_PNR = 1, 2, 4, 8, 16


# ---------------------------------------------------------------- windows (confirm.py)
@njit(cache=True)
def _to_front(t, vals, head, cnt):
    """Room at the end for one more entry: the window's entries moved to the front (the owner
    keeps fewer entries than the arrays hold). Returns the new first index."""
    if head + cnt < len(t):
        return head
    for j in range(cnt):
        t[j] = t[head + j]
        vals[j] = vals[head + j]
    return 0


@njit(cache=True)
def rate_update(t, a, ix, window_ns, stamp, angle, rate):
    """``WindowRate.update``: the angle's change over the window / its span (the given rate
    until the window has half filled; the window restarts when the stamps run backwards)."""
    head, cnt = ix[0], ix[1]
    if cnt > 0 and stamp < t[head + cnt - 1]:
        head, cnt = 0, 0
    if not math.isfinite(angle):
        ix[0], ix[1] = head, cnt
        return rate
    head = _to_front(t, a, head, cnt)
    t[head + cnt] = stamp
    a[head + cnt] = angle
    cnt += 1
    if window_ns <= 0:
        ix[0], ix[1] = head + cnt - 1, 1          # only the last stamp matters
        return rate
    cut = stamp - window_ns
    while cnt > 1 and t[head + 1] <= cut:
        head += 1
        cnt -= 1
    ix[0], ix[1] = head, cnt
    span = stamp - t[head]
    if 2 * span < window_ns:
        return rate
    return (angle - a[head]) / (span * 1e-9)


@njit(cache=True)
def max_update(t, v, ix, window_ns, stamp, value):
    """``WindowMax.update``: the largest value over the window (inf until it has seen a whole
    window of stamps; it restarts when the stamps run backwards)."""
    head, cnt, started, start = ix[0], ix[1], ix[2], ix[3]
    if started == 0 or (cnt > 0 and stamp < t[head + cnt - 1]):
        head, cnt, started, start = 0, 0, 1, stamp
    if window_ns <= 0:
        ix[0], ix[1], ix[2], ix[3] = head, cnt, started, start
        return value
    while cnt > 0 and v[head + cnt - 1] <= value:
        cnt -= 1
    head = _to_front(t, v, head, cnt)
    t[head + cnt] = stamp
    v[head + cnt] = value
    cnt += 1
    cut = stamp - window_ns
    while t[head] < cut:
        head += 1
        cnt -= 1
    ix[0], ix[1], ix[2], ix[3] = head, cnt, started, start
    if stamp - start < window_ns:
        return math.inf
    return v[head]


@njit(cache=True)
def max_peek(t, v, ix, window_ns, stamp, value):
    """What ``max_update`` would return for this value, changing nothing."""
    if value == math.inf:
        return value
    head, cnt, started, start = ix[0], ix[1], ix[2], ix[3]
    fresh = started == 0 or (cnt > 0 and stamp < t[head + cnt - 1])
    if fresh:
        start = stamp
    if window_ns <= 0:
        return value
    if stamp - start < window_ns:
        return math.inf
    best = value
    first = True
    if not fresh:
        cut = stamp - window_ns
        for k in range(head, head + cnt):         # max(held + [value]), in that order
            if t[k] >= cut:
                if first:
                    best, first = v[k], False
                elif v[k] > best:
                    best = v[k]
    if first:
        return value
    if value > best:
        best = value
    return best


# ---------------------------------------------------------------- levels (levels.py)
@njit(cache=True)
def raw_level(th, margin_deg, ttr_s, energy_margin, rops_ratio, margin_bonus, ttr_bonus, pnr_s):
    """``levels.raw_level``: the level the figures call for (the bonuses: hysteresis)."""
    m = margin_deg - margin_bonus
    t = ttr_s - ttr_bonus
    p = pnr_s - ttr_bonus
    if m <= th[TH_DANGER_M] or t <= th[TH_DANGER_T] or energy_margin <= 0:
        return _DANGER
    if m <= th[TH_WARNING_M] or t <= th[TH_WARNING_T] or p <= th[TH_WARNING_T]:
        return _WARNING
    if m <= th[TH_CAUTION_M] or t <= th[TH_CAUTION_T] or p <= th[TH_CAUTION_T] or rops_ratio > th[TH_ROPS]:
        return _CAUTION
    return _OK


@njit(cache=True)
def level_decide(lv, th, stamp, margin_deg, ttr_s, energy_margin, rops_ratio, fault, pnr_s):
    """``LevelMachine._decide``: (level, hold start set, hold start, kept risk set, kept risk)
    after this step; changes nothing."""
    level, since_set, since = lv[LV_LEVEL], lv[LV_SINCE_SET], lv[LV_SINCE]
    risk_set, risk = lv[LV_RISK_SET], lv[LV_RISK]
    if since_set != 0 and stamp < since:
        since = stamp                      # a new time line: the hold restarts
    if fault:
        if level != _FAULT and since_set != 0:
            risk_set, risk = 1, level
        return _FAULT, 1, stamp, risk_set, risk
    target = raw_level(th, margin_deg, ttr_s, energy_margin, rops_ratio, 0.0, 0.0, pnr_s)
    if since_set == 0:
        return target, 1, stamp, risk_set, risk
    if level == _FAULT:
        # leave the fault to the level in force before it (held anew), or higher
        return (target if risk_set == 0 else max(target, risk)), 1, stamp, 0, 0
    if target >= level:
        if target != level:
            return target, 1, stamp, risk_set, risk
        return level, 1, since, risk_set, risk
    if (stamp - since) * 1e-9 >= th[TH_HOLD]:
        relaxed = raw_level(th, margin_deg, ttr_s, energy_margin, rops_ratio, th[TH_M_HYST], th[TH_T_HYST], pnr_s)
        if relaxed < level:
            return relaxed, 1, stamp, risk_set, risk
    return level, 1, since, risk_set, risk


@njit(cache=True)
def level_commit(lv, level, since_set, since, risk_set, risk):
    """``LevelMachine.commit``: take a decision of ``level_decide``."""
    if level != lv[LV_LEVEL]:
        lv[LV_TRANSITIONS] += 1
    lv[LV_LEVEL], lv[LV_SINCE_SET], lv[LV_SINCE], lv[LV_RISK_SET], lv[LV_RISK] = level, since_set, since, risk_set, risk
    return level


# ---------------------------------------------------------------- look-ahead schedule (prediction_schedule.py)
@njit(cache=True)
def schedule_get(sc, pf, trend, pconsts, enabled, stamp, roll, roll_rate, speed, yaw_rate, pitch, fresh):
    """``PredictionSchedule.get``: a fresh look-ahead when due (or asked for), else the held
    one counted down to the stamp. Returns (time to the PNR, safe speed factor, max yaw rate,
    LTR, peak LTR)."""
    period = sc[SC_PERIOD]
    nxt = sc[SC_NEXT_NS]
    due = (fresh or sc[SC_HAS_PRED] == 0 or sc[SC_HAS_NEXT] == 0 or stamp >= nxt
           or stamp < nxt - 2 * period)                # a new time line
    if not due:
        sc[SC_HELD] = 1
        if enabled:
            predict_scan.track_trends(trend, stamp, roll, roll_rate, speed, yaw_rate, pitch, pconsts)
        ttp = pf[0]
        if not 0.0 < ttp < math.inf:
            return pf[0], pf[1], pf[2], pf[3], pf[4]     # no PNR ahead, or past it: nothing to count down
        ttp = max(ttp - (stamp - sc[SC_PRED_NS]) * 1e-9, 0.0)
        return ttp, pf[1], pf[2], pf[3], pf[4]
    sc[SC_HELD] = 0
    if enabled:
        ttp, factor, max_r, ltr, peak = predict_scan.predict_pnr(trend, stamp, roll, roll_rate, speed, yaw_rate,
                                                                 pitch, pconsts)
    else:
        ttp, factor, max_r, ltr, peak = math.inf, 1.0, math.inf, 0.0, 0.0
    sc[SC_RUNS] += 1
    pf[0], pf[1], pf[2], pf[3], pf[4] = ttp, factor, max_r, ltr, peak
    sc[SC_HAS_PRED], sc[SC_PRED_NS] = 1, stamp
    half = period // 2
    sc[SC_NEXT_NS] = ((stamp - half) // period + 1) * period + half
    sc[SC_HAS_NEXT] = 1
    return ttp, factor, max_r, ltr, peak


# ---------------------------------------------------------------- speed advice (assess.py)
@njit(cache=True)
def speed_advice(k, level, roll, sign, yaw_rate):
    """The speed advice of ``RiskAssessor.assess``: (max speed, stop request) for the level and
    the turn."""
    if level >= _DANGER:
        return 0.0, True
    vmax = k[K_MAX_SPEED]
    if level == _WARNING:
        vmax = min(vmax, k[K_WARNING_SPEED])
    elif level == _CAUTION:
        vmax = k[K_MAX_SPEED] * k[K_CAUTION_FACTOR]
    # keep the turn's centrifugal tilt within the reserve: g sin(roll) + v r <= g cos(roll) tan(allowed)
    if abs(yaw_rate) > 1e-3 and k[K_ALLOWED] > 0:
        side = 1.0 if yaw_rate > 0 else -1.0
        push = side * yaw_rate
        room = G * math.cos(roll) * k[K_TAN_ALLOWED] - side * G * math.sin(roll)
        vmax = min(vmax, max(room, 0.0) / push)
    return max(vmax, 0.0), False


@njit(cache=True)
def judged_roll(roll, roll_std, max_std, shrink):
    """``Confirm.judged_roll``: the roll moved towards upright when its std exceeds the bound."""
    excess = roll_std - max_std if math.isfinite(roll_std) else 0.0
    if excess <= 0.0:
        return roll
    return math.copysign(max(abs(roll) - shrink * excess, 0.0), roll)


# ---------------------------------------------------------------- the step
@njit(cache=True)
def reason_flags(th, margin_deg, ttr, energy_margin, ratio, ttp):
    """Which reasons the figures give (``R_*`` bits): each figure at or past its CAUTION bound
    (the static margin, the time to rollover, the energy over the barrier, the expected ROPS
    energy, the predicted time to the point of no return)."""
    flags = 0
    if margin_deg <= th[TH_CAUTION_M]:
        flags |= R_MARGIN
    if ttr <= th[TH_CAUTION_T]:
        flags |= R_TTR
    if energy_margin <= 0:
        flags |= R_ENERGY
    if ratio > th[TH_ROPS]:
        flags |= R_ROPS
    if ttp <= th[TH_CAUTION_T]:
        flags |= R_PNR
    return flags


@njit(cache=True)
def level_step(k, pm_t, pm_v, pm_ix, lv, th, sc, pf, trend, pconsts, stamp, roll, roll_rate, speed, yaw_rate,
               pitch, sign, margin_deg, ttr, energy_margin, ratio):
    """What follows a step's figures (``RiskAssessor.assess``): the look-ahead (held or fresh:
    fresh when a held one would change the level), the confirmed time to the PNR, the level, the
    speed advice and the reasons. Returns (level, max speed, stop, time to the PNR (confirmed),
    safe speed factor, LTR, ``reason_flags``)."""
    enabled = k[K_PREDICT] != 0.0
    pnr_window = np.int64(k[K_PNR_WINDOW])
    ttp, safe, max_r, ltr, peak = schedule_get(sc, pf, trend, pconsts, enabled, stamp, roll, roll_rate, speed,
                                               yaw_rate, pitch, False)
    decided = False
    held = math.inf
    d0, d1, d2, d3, d4 = 0, 0, 0, 0, 0
    if sc[SC_HELD] != 0:
        held = max_peek(pm_t, pm_v, pm_ix, pnr_window, stamp, ttp)
        d0, d1, d2, d3, d4 = level_decide(lv, th, stamp, margin_deg, ttr, energy_margin, ratio, False, held)
        decided = True
        if d0 != lv[LV_LEVEL]:
            ttp, safe, max_r, ltr, peak = schedule_get(sc, pf, trend, pconsts, enabled, stamp, roll, roll_rate,
                                                       speed, yaw_rate, pitch, True)
            decided = False
    # The predicted time to the point of no return meets the time-to-rollover thresholds of
    # CAUTION and WARNING (never DANGER: raw_level). A held prediction whose level stays was
    # decided above on this same time to the PNR.
    confirmed = max_update(pm_t, pm_v, pm_ix, pnr_window, stamp, ttp)
    if not decided or held != confirmed:
        d0, d1, d2, d3, d4 = level_decide(lv, th, stamp, margin_deg, ttr, energy_margin, ratio, False, confirmed)
    level = level_commit(lv, d0, d1, d2, d3, d4)
    vmax, stop = speed_advice(k, level, roll, sign, yaw_rate)
    if confirmed <= th[TH_CAUTION_T] and not stop:
        vmax = min(vmax, safe * max(speed, 0.0))
    return level, vmax, stop, confirmed, safe, ltr, reason_flags(th, margin_deg, ttr, energy_margin, ratio, confirmed)


@njit(cache=True)
def planar_step(k, e_tab, c_tab, rw_t, rw_a, rw_ix, pm_t, pm_v, pm_ix, lv, th, sc, pf, trend, pconsts,
                stamp, roll, roll_rate, speed, yaw_rate, pitch, long_accel, roll_std):
    """``RiskAssessor.assess`` for the planar tipping line, no fault: the roll trend, the judged
    roll, the figures (``figures.planar_figures``), then ``level_step``. Returns (sign, tilt (deg),
    margin (deg), energy margin, time to rollover, tilt rate (deg/s), E_ROPS, continuous, ROPS
    ratio, level, max speed, stop, time to the PNR (confirmed), safe speed factor, LTR,
    ``reason_flags``, the windows must grow). The caller keeps room for one more entry in each window: at
    the start (``window_grown``), then whenever the step says so."""
    roll_rate = rate_update(rw_t, rw_a, rw_ix, np.int64(k[K_ROLL_WINDOW]), stamp, roll, roll_rate)
    roll = judged_roll(roll, roll_std, k[K_MAX_STD], k[K_SHRINK])
    sign, tilt, margin, energy_margin, ttr, tilt_rate, e_rops, continuous = figures.planar_figures(
        roll, roll_rate, speed, yaw_rate, pitch, long_accel, k[K_TIP], k[K_ARM], k[K_INERTIA], k[K_MASS],
        e_tab, c_tab, k[K_SLOPE_STEP], k[K_KE_STEP])
    ratio = e_rops / k[K_RATING]
    margin_deg = math.degrees(margin)
    level, vmax, stop, confirmed, safe, ltr, reasons = level_step(
        k, pm_t, pm_v, pm_ix, lv, th, sc, pf, trend, pconsts, stamp, roll, roll_rate, speed, yaw_rate, pitch, sign,
        margin_deg, ttr, energy_margin, ratio)
    # the windows' arrays must grow before the next step (``window_grown``)
    grow = rw_ix[1] + 2 > len(rw_t) or pm_ix[1] + 2 > len(pm_t)
    return (sign, math.degrees(tilt), margin_deg, energy_margin, ttr, math.degrees(tilt_rate), e_rops, continuous,
            ratio, level, vmax, stop, confirmed, safe, ltr, reasons, grow)


def window_grown(t, values, ix):
    """A window's arrays with room for two more entries than it holds (``ix[1]``): the same
    arrays, or twice as long ones with the entries at the front. Returns (t, values)."""
    head, cnt = int(ix[0]), int(ix[1])
    if cnt + 2 <= len(t):
        return t, values
    t2, v2 = np.empty(2 * len(t), dtype=t.dtype), np.empty(2 * len(values), dtype=values.dtype)
    t2[:cnt] = t[head:head + cnt]
    v2[:cnt] = values[head:head + cnt]
    ix[0] = 0
    return t2, v2


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) every rule for the types its callers give
    (the planar step; the rules one at a time, as the 3D path, the fault path and the owning
    classes call them), so that no step pays for compilation."""
    global _warm
    if _warm:
        return
    figures.warm_up()
    predict_scan.warm_up()
    k = np.zeros(N_K)
    k[K_TIP], k[K_ARM], k[K_INERTIA], k[K_MASS], k[K_SLOPE_STEP], k[K_KE_STEP], k[K_RATING] = \
        0.8, 1.5, 1000.0, 1000.0, 0.1, 100.0, 1.0
    k[K_ROLL_WINDOW], k[K_PNR_WINDOW], k[K_PREDICT] = 2e8, 3e8, 1.0
    tab = np.zeros((4, 4))
    th = np.array([4.0, 10.0, 18.0, 1.0, 2.0, 3.0, 1.0, 2.0, 0.5, 1.0])
    sc = np.zeros(7, dtype=np.int64)
    sc[SC_PERIOD] = 20_000_000
    trend = np.zeros(predict_scan.TREND_SIZE)
    pconsts = np.array([0.6, 0.8, 1000.0, 1000.0, 1.0, 2.45, 0.5, 1.5, 0.45, 0.15, 3.0, 1.0, 0.0, 1.0, 0.5])
    ti, tf = np.zeros(8, dtype=np.int64), np.zeros(8)
    ix2, ix4, lv = np.zeros(2, dtype=np.int64), np.zeros(4, dtype=np.int64), np.zeros(6, dtype=np.int64)
    pf = np.zeros(5)
    planar_step(k, tab, tab, ti, tf, ix2, ti.copy(), tf.copy(), ix4, lv, th, sc, pf, trend, pconsts,
                1, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.01)
    level_step(k, ti, tf, ix4, lv, th, sc, pf, trend, pconsts, 2, 0.1, 0.0, 1.0, 0.0, 0.0, 1.0, 30.0, math.inf,
               100.0, 0.1)
    rate_update(ti, tf, ix2, 200_000_000, 3, 0.1, 0.0)
    max_update(ti, tf, ix4, 300_000_000, 3, 1.0)
    max_peek(ti, tf, ix4, 300_000_000, 4, 1.0)
    level_commit(lv, *level_decide(lv, th, 5, 30.0, math.inf, 100.0, 0.1, True, math.inf))
    raw_level(th, 30.0, math.inf, 100.0, 0.1, 0.0, 0.0, math.inf)
    reason_flags(th, 30.0, math.inf, 100.0, 0.1, math.inf)
    schedule_get(sc, pf, trend, pconsts, True, 6, 0.1, 0.0, 1.0, 0.0, 0.0, False)
    speed_advice(k, 1, 0.1, 1.0, 0.1)
    judged_roll(0.1, 0.01, 0.05, 2.0)
    _warm = True
