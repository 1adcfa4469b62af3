"""Alarm rules scored on a Trace: the monitor and the baselines people use today.

Each method turns a trace and one threshold into a boolean alarm per sample. Except the tilt
alarm (which has its own delay and hysteresis, as commercial units do), an alarm, once raised,
is held ``HOLD_S`` (the level machine's minimum hold), so a method is not rewarded for chatter.
All read the monitor's fused state (roll, roll rate, speed, yaw rate), so they see the same
sensors and filter.

* ``tilt``: |roll| >= threshold (deg) for ``TILT_DELAY_S``, cleared below threshold - ``TILT_HYST_DEG``;
* ``roll_projection``: |roll + roll rate * ``PROJECTION_S``| >= threshold (deg);
* ``ssa``: |roll| >= threshold * the static stability angle (atan of half-width over cm height);
* ``ltr``: quasi-static lateral load transfer ratio |g sin(roll) + v r| / (g cos(roll) tan(SSA)) >= threshold;
* ``monitor_reactive``: the monitor's level rule without the prediction: static margin <= threshold
  (deg), or time to rollover <= the WARNING threshold, or energy margin <= 0;
* ``monitor``: static margin <= its threshold (deg), time to rollover <= 2 s, energy margin <= 0,
  or the predicted time to the point of no return <= its threshold (s): a (margin, time) pair.
"""
from __future__ import annotations

import math

import numpy as np

G = 9.80665
HOLD_S = 1.0
TILT_DELAY_S = 0.5
TILT_HYST_DEG = 2.0
PROJECTION_S = 1.0
WARNING_MARGIN_DEG = 10.0
WARNING_TTR_S = 2.0


def hold(t, cond, hold_s=HOLD_S):
    """Alarm raised whenever ``cond`` and kept at least ``hold_s`` after it was last true."""
    last = np.maximum.accumulate(np.where(cond, t, -np.inf))
    return (t - last) < hold_s


def delayed_hysteresis(t, value, on, off, delay_s):
    """On when ``value >= on`` has lasted ``delay_s``; off when ``value < off``."""
    above = value >= on
    start = np.maximum.accumulate(np.where(above & ~np.r_[False, above[:-1]], t, -np.inf))
    trig = above & (t - start >= delay_s)
    high = value >= off
    run = np.cumsum(~high)                      # id of the current run of `high`
    seen = np.maximum.accumulate(np.where(trig, run, -1))
    return high & (seen == run)


class Method:
    name = ''
    label = ''
    unit = ''
    thresholds = ()                              # from the most to the least sensitive
    sensitive_low = False                        # True: a lower threshold alarms more

    def __init__(self, ssa_rad: float):
        self.ssa = ssa_rad

    def alarm(self, tr, threshold):
        raise NotImplementedError

    def describe(self, threshold) -> str:
        return f'{threshold:g} {self.unit}'.strip()


class Tilt(Method):
    name, label, unit = 'tilt', 'fixed tilt threshold (0.5 s delay, 2 deg hysteresis)', 'deg'
    thresholds = tuple(range(16, 46, 1))

    def alarm(self, tr, thr):
        roll = np.degrees(np.abs(tr.roll))
        return delayed_hysteresis(tr.t_s, roll, thr, thr - TILT_HYST_DEG, TILT_DELAY_S)


class RollProjection(Method):
    name, label, unit = 'roll_projection', 'roll projected 1 s ahead with the roll rate', 'deg'
    thresholds = tuple(range(20, 61, 1))

    def alarm(self, tr, thr):
        proj = np.degrees(np.abs(tr.roll + tr.roll_rate * PROJECTION_S))
        return hold(tr.t_s, proj >= thr)


class StaticStabilityAngle(Method):
    name, label, unit = 'ssa', 'static-stability-angle alarm (share of the SSA)', ''
    thresholds = tuple(np.round(np.arange(0.40, 1.001, 0.02), 2))

    def alarm(self, tr, thr):
        return hold(tr.t_s, np.abs(tr.roll) >= thr * self.ssa)


class LoadTransfer(Method):
    name, label, unit = 'ltr', 'quasi-static load-transfer-ratio alarm', ''
    thresholds = tuple(np.round(np.arange(0.40, 1.201, 0.02), 2))

    def alarm(self, tr, thr):
        lat = G * np.sin(tr.roll) + tr.speed * tr.yaw_rate
        ltr = np.abs(lat) / (G * np.cos(tr.roll) * math.tan(self.ssa))
        return hold(tr.t_s, ltr >= thr)


class MonitorReactive(Method):
    name, label, unit = 'monitor_reactive', 'monitor, present state only (static margin, time to rollover)', 'deg'
    thresholds = tuple(range(30, 1, -1))
    sensitive_low = False

    def alarm(self, tr, thr):
        cond = (tr.margin_deg <= thr) | (tr.ttr_s <= WARNING_TTR_S) | (tr.energy_margin <= 0)
        return hold(tr.t_s, cond & tr.valid)


class MonitorPredictive(Method):
    """Two knobs, as the monitor's parameters have them: the WARNING static margin
    (``thresholds.warning_margin_deg``) and the time to the PNR that warns (``warning_ttr_s``)."""
    name, label, unit = 'monitor', 'monitor with the predicted point of no return', ''
    thresholds = tuple((m, t) for m in range(2, 31, 2) for t in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0))

    def alarm(self, tr, thr):
        margin, ttp = thr
        cond = ((tr.margin_deg <= margin) | (tr.ttr_s <= WARNING_TTR_S) | (tr.energy_margin <= 0)
                | (tr.ttp_s <= ttp))
        return hold(tr.t_s, cond & tr.valid)

    @staticmethod
    def describe(thr):
        return f'margin {thr[0]:g} deg, PNR {thr[1]:g} s'


class MonitorLevels(Method):
    """The level the monitor published (WARNING or worse): one operating point."""
    name, label, unit = 'monitor_levels', 'monitor as shipped: published level WARNING or worse', ''
    thresholds = (2,)

    def alarm(self, tr, thr):
        return (tr.level >= thr) & (tr.level <= 3)


METHODS = (MonitorPredictive, MonitorReactive, Tilt, RollProjection, StaticStabilityAngle, LoadTransfer)


def all_methods(ssa_rad: float) -> list:
    return [m(ssa_rad) for m in METHODS]
