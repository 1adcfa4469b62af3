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
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class WarningSettings:
    trend_window_s: float = 0.2         # s, tilt rate = angle change over this window
    pnr_confirm_s: float = 0.3          # s, a PNR counts once predicted over this whole window
    max_roll_std_deg: float = 3.0       # deg, above it the state is uncertain
    uncertain_shrink: float = 2.0       # roll moved towards upright by this times the std beyond the bound


class WindowRate:
    """Rate of an angle over the last ``window_s`` of stamps (the instantaneous rate until the
    window has half filled, and again after the clock runs backwards)."""

    def __init__(self, window_s: float):
        self.window_ns = int(round(window_s * 1e9))
        self._hist: deque = deque()

    def update(self, stamp_ns: int, angle: float, rate: float) -> float:
        h = self._hist
        if h and stamp_ns < h[-1][0]:
            h.clear()
        if not math.isfinite(angle):
            return rate
        h.append((stamp_ns, angle))
        if self.window_ns <= 0:
            return rate
        cut = stamp_ns - self.window_ns
        while len(h) > 1 and h[1][0] <= cut:
            h.popleft()
        t0, a0 = h[0]
        span = stamp_ns - t0
        if 2 * span < self.window_ns:
            return rate
        return (angle - a0) / (span * 1e-9)


class WindowMax:
    """Largest value over the last ``window_s`` of stamps (monotonic deque)."""

    def __init__(self, window_s: float):
        self.window_ns = int(round(window_s * 1e9))
        self._q: deque = deque()
        self._start: int | None = None

    def update(self, stamp_ns: int, value: float) -> float:
        q = self._q
        if self._start is None or (q and stamp_ns < q[-1][0]):
            q.clear()
            self._start = stamp_ns
        if self.window_ns <= 0:
            return value
        while q and q[-1][1] <= value:
            q.pop()
        q.append((stamp_ns, value))
        cut = stamp_ns - self.window_ns
        while q[0][0] < cut:
            q.popleft()
        if stamp_ns - self._start < self.window_ns:
            return math.inf            # the window has not seen enough stamps to confirm anything
        return q[0][1]


    def peek(self, stamp_ns: int, value: float) -> float:
        """What ``update`` would return for this value, without changing the window."""
        if value == math.inf:
            return value                   # the largest whatever the window holds (no PNR now)
        q = self._q
        if self._start is None or (q and stamp_ns < q[-1][0]):
            start, held = stamp_ns, []
        else:
            cut = stamp_ns - self.window_ns
            start, held = self._start, [v for t, v in q if t >= cut]
        if self.window_ns <= 0:
            return value
        if stamp_ns - start < self.window_ns:
            return math.inf
        return max(held + [value])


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
        excess = roll_std - math.radians(self.s.max_roll_std_deg) if math.isfinite(roll_std) else 0.0
        if excess <= 0.0:
            return roll
        shrink = self.s.uncertain_shrink * excess
        return math.copysign(max(abs(roll) - shrink, 0.0), roll)

    def time_to_pnr(self, stamp_ns: int, ttp: float) -> float:
        """The predicted time to the PNR that the levels see: the longest over the window."""
        return self.pnr.update(stamp_ns, ttp)

    def peek_time_to_pnr(self, stamp_ns: int, ttp: float) -> float:
        """What ``time_to_pnr`` would return, without recording the value."""
        return self.pnr.peek(stamp_ns, ttp)
