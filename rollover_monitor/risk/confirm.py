"""What a figure must show before it may raise WARNING: the warning's confidence rules.

Pure, on the stamps the monitor gives (no wall clock). Three rules, each a window of stamps:

* **tilt trend** (``trend_window_s``): the roll and pitch rates that feed the energy and
  time-to-rollover rules (and the prediction) are the change of the fused angle over the
  window divided by its span, not the instantaneous rate. A wheel over a stone or out of a rut
  throws a roll-rate spike of a few tens of ms whose angle change is small; a machine that tips
  keeps rolling, and the window's mean rate follows it half a window late.
* **persistent point of no return** (``pnr_confirm_s``): the predicted time to the PNR counts
  for the levels as the *longest* one predicted over the window, so a PNR must be predicted at
  every stamp of the window before it raises a level (one glitching estimate does not).
* **uncertain state** (``max_roll_std_deg``, ``uncertain_shrink``): when the estimator's roll
  standard deviation exceeds the bound, the figures are computed at the roll moved towards
  upright by ``uncertain_shrink`` times the excess (continuous: no step when the bound is
  crossed): a state the filter is unsure of does not raise WARNING on its own; a tilt beyond
  the doubt still does.

Hysteresis and the minimum hold on the way down stay in ``levels.LevelMachine``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollover_monitor.risk import risk_step


@dataclass(frozen=True)
class WarningSettings:
    trend_window_s: float = 0.2         # s, tilt rate = angle change over this window
    pnr_confirm_s: float = 0.3          # s, a PNR counts once predicted over this whole window
    max_roll_std_deg: float = 3.0       # deg, above it the state is uncertain
    uncertain_shrink: float = 2.0       # roll moved towards upright by this times the std beyond the bound


class _Window:
    """A window of stamps in arrays: stamps ``t`` (int64), values ``values``, ``ix`` (the first
    entry, the entries, then what the rule keeps), the layout of ``risk_step``'s window rules."""

    def __init__(self, window_s: float, n_ix: int):
        self.window_ns = int(round(window_s * 1e9))
        self.t = np.zeros(64, dtype=np.int64)
        self.values = np.zeros(64)
        self.ix = np.zeros(n_ix, dtype=np.int64)

    def room(self) -> None:
        """Arrays that can take one more entry (``risk_step.window_grown``)."""
        if self.ix[1] + 2 > len(self.t):
            self.t, self.values = risk_step.window_grown(self.t, self.values, self.ix)


class WindowRate(_Window):
    """Rate of an angle over the last ``window_s`` of stamps (the instantaneous rate until the
    window has half filled, and again after the clock runs backwards). The values are the angles
    (``risk_step.rate_update``, which the planar risk step also calls)."""

    def __init__(self, window_s: float):
        super().__init__(window_s, 2)              # first entry, entries

    def update(self, stamp_ns: int, angle: float, rate: float) -> float:
        self.room()
        return risk_step.rate_update(self.t, self.values, self.ix, self.window_ns, int(stamp_ns), float(angle),
                                     float(rate))


class WindowMax(_Window):
    """Largest value over the last ``window_s`` of stamps (a monotonic queue in the arrays:
    ``risk_step.max_update`` / ``max_peek``, which the planar risk step also calls)."""

    def __init__(self, window_s: float):
        super().__init__(window_s, 4)              # first entry, entries, started, start stamp

    def update(self, stamp_ns: int, value: float) -> float:
        self.room()
        return risk_step.max_update(self.t, self.values, self.ix, self.window_ns, int(stamp_ns), float(value))

    def peek(self, stamp_ns: int, value: float) -> float:
        """What ``update`` would return for this value, without changing the window."""
        return risk_step.max_peek(self.t, self.values, self.ix, self.window_ns, int(stamp_ns), float(value))


class Confirm:
    """The confidence rules of one monitor (state: the windows)."""

    def __init__(self, settings: WarningSettings | None = None):
        self.s = settings or WarningSettings()
        self.roll_rate = WindowRate(self.s.trend_window_s)
        self.pitch_rate = WindowRate(self.s.trend_window_s)
        self.pnr = WindowMax(self.s.pnr_confirm_s)

    def rates(self, stamp_ns: int, roll: float, roll_rate: float, pitch: float, pitch_rate: float):
        """(roll rate, pitch rate) as the tilt trend over the window."""
        return self.roll_trend(stamp_ns, roll, roll_rate), self.pitch_rate.update(stamp_ns, pitch, pitch_rate)

    def roll_trend(self, stamp_ns: int, roll: float, roll_rate: float) -> float:
        """The roll rate as the trend over the window (all a planar tipping line needs)."""
        return self.roll_rate.update(stamp_ns, roll, roll_rate)

    def judged_roll(self, roll: float, roll_std: float) -> float:
        """The roll the figures are computed at: moved towards upright when the state is uncertain."""
        return risk_step.judged_roll(float(roll), float(roll_std), math.radians(self.s.max_roll_std_deg),
                                     float(self.s.uncertain_shrink))
