"""Graded warning levels with hysteresis and a minimum hold (timestamps only, no wall clock).

OK < CAUTION < WARNING < DANGER are risk levels; SENSOR_FAULT means a required input is
missing, stale or invalid, so no risk figure can be trusted. A level rises at once; it falls
only after the figures have cleared the lower level's thresholds by the hysteresis band AND
the current level has been held for `min_hold` seconds, so it does not flicker.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from rollover_monitor.risk import risk_step


class Level(IntEnum):
    OK = 0
    CAUTION = 1
    WARNING = 2
    DANGER = 3
    SENSOR_FAULT = 4


#: the levels by value (the compiled rules give ints)
LEVELS = tuple(Level)


@dataclass(frozen=True)
class Thresholds:
    """When each level starts. Margins in degrees, times in seconds (defaults: config/monitor.yaml)."""

    caution_margin_deg: float = 18.0
    warning_margin_deg: float = 10.0
    danger_margin_deg: float = 4.0
    caution_ttr_s: float = 3.0
    warning_ttr_s: float = 2.0
    danger_ttr_s: float = 1.0
    caution_rops_ratio: float = 1.0     # if it tipped now, the ROPS would be loaded beyond its rating
    margin_hysteresis_deg: float = 2.0
    ttr_hysteresis_s: float = 0.5
    min_hold_s: float = 1.0

    def validate(self) -> None:
        if not self.caution_margin_deg > self.warning_margin_deg > self.danger_margin_deg >= 0:
            raise ValueError('margins must satisfy caution > warning > danger >= 0')
        if not self.caution_ttr_s > self.warning_ttr_s > self.danger_ttr_s > 0:
            raise ValueError('times to rollover must satisfy caution > warning > danger > 0')
        for name in ('margin_hysteresis_deg', 'ttr_hysteresis_s', 'min_hold_s', 'caution_rops_ratio'):
            if not getattr(self, name) >= 0:
                raise ValueError(f'{name} must be non-negative')

    def array(self) -> np.ndarray:
        """The thresholds in ``risk_step``'s order (``TH_*``), for the compiled rules."""
        return np.array([self.danger_margin_deg, self.warning_margin_deg, self.caution_margin_deg, self.danger_ttr_s,
                         self.warning_ttr_s, self.caution_ttr_s, self.caution_rops_ratio, self.margin_hysteresis_deg,
                         self.ttr_hysteresis_s, self.min_hold_s], dtype=float)


def raw_level(th: Thresholds, margin_deg: float, ttr_s: float, energy_margin: float, rops_ratio: float,
              margin_bonus: float = 0.0, ttr_bonus: float = 0.0, pnr_s: float = math.inf) -> Level:
    """The level the figures call for; the bonuses shift the thresholds (hysteresis when falling).

    ``pnr_s``, the predicted time to the point of no return, meets the time-to-rollover
    thresholds of CAUTION and WARNING but never raises DANGER: it is a forecast under the
    current commands (the driver may still ease the turn), while DANGER (a robot's stop) is
    for what the present state shows (margin, time to rollover, energy over the barrier)."""
    return LEVELS[risk_step.raw_level(th.array(), float(margin_deg), float(ttr_s), float(energy_margin),
                                       float(rops_ratio), float(margin_bonus), float(ttr_bonus), float(pnr_s))]


class LevelMachine:
    """Holds the published level: rises at once, falls with hysteresis and after a minimum hold.

    SENSOR_FAULT is entered at once and left by the same rules as any other level: the risk
    level in force before the fault is kept (frozen: there were no figures to judge it), and
    when the fault ends the published level returns to it, or higher if the figures call for
    it; from there it falls only after its hold and with the hysteresis band. Nothing else
    lowers the level: there is no reset. A clock that goes backwards (a new time line) restarts
    the hold instead of freezing it.
    """

    def __init__(self, thresholds: Thresholds):
        thresholds.validate()
        self.th = thresholds
        self.th_array = thresholds.array()
        # (level, hold start set, hold start, risk level kept through a fault set, that level,
        # transitions): risk_step's layout, which the planar risk step updates in place
        self.lv = np.zeros(6, dtype=np.int64)

    @property
    def level(self) -> Level:
        return LEVELS[self.lv[risk_step.LV_LEVEL]]

    @property
    def since_ns(self) -> int | None:
        """Stamp the present level has been held since (None before the first step)."""
        return int(self.lv[risk_step.LV_SINCE]) if self.lv[risk_step.LV_SINCE_SET] else None

    @since_ns.setter
    def since_ns(self, value: int | None) -> None:
        self.lv[risk_step.LV_SINCE_SET] = value is not None
        self.lv[risk_step.LV_SINCE] = 0 if value is None else int(value)

    @property
    def transitions(self) -> int:
        return int(self.lv[risk_step.LV_TRANSITIONS])

    def peek(self, stamp_ns: int, margin_deg: float, ttr_s: float, energy_margin: float,
             rops_ratio: float, pnr_s: float = math.inf) -> Level:
        """The level ``update`` would publish for these figures, without changing any state."""
        return self.decide(stamp_ns, margin_deg, ttr_s, energy_margin, rops_ratio, pnr_s)[0]

    def update(self, stamp_ns: int, margin_deg: float, ttr_s: float, energy_margin: float,
               rops_ratio: float, fault: bool, pnr_s: float = math.inf) -> Level:
        return self.commit(self._decide(stamp_ns, margin_deg, ttr_s, energy_margin, rops_ratio, fault, pnr_s))

    def decide(self, stamp_ns: int, margin_deg: float, ttr_s: float, energy_margin: float,
               rops_ratio: float, pnr_s: float = math.inf) -> tuple:
        """What ``update`` (no fault) would do for these figures, changing nothing: hand it to
        ``commit`` to do it (a caller that peeked and then updates with the same figures decides
        once). Its first element is the level."""
        return self._decide(stamp_ns, margin_deg, ttr_s, energy_margin, rops_ratio, False, pnr_s)

    def commit(self, decision: tuple) -> Level:
        """Take a decision of ``decide`` (made on this machine's present state) and publish its level."""
        level, since_set, since, risk_set, risk = decision
        return LEVELS[risk_step.level_commit(self.lv, int(level), since_set, since, risk_set, risk)]

    def _decide(self, stamp_ns, margin_deg, ttr_s, energy_margin, rops_ratio, fault, pnr_s):
        """(level, hold start set, hold start, kept risk level set, kept risk level) after this
        step (``risk_step.level_decide``: rises at once; falls after the hold, by the hysteresis
        band; a fault keeps the level in force and is left to it, or higher); changes nothing."""
        level, *rest = risk_step.level_decide(self.lv, self.th_array, int(stamp_ns), float(margin_deg), float(ttr_s),
                                              float(energy_margin), float(rops_ratio), bool(fault), float(pnr_s))
        return (LEVELS[level], *rest)

