"""When the look-ahead runs: on a grid of stamps, its result held in between.

The predictor's look-ahead (a braking scan over the horizon, and a bisection of the safe speed
when it finds a point of no return) costs far more than the rest of a risk step, and an IMU at
1 kHz gives a step every millisecond. So the look-ahead runs once per ``period_ns`` of stamps,
on the half points of the output grid (``k * period + period / 2``: the step that publishes the
state at ``k * period`` does not also pay for it), and between runs its result is held with the
time to the point of no return counted down by the stamps. The slow trends the look-ahead uses
(slope, yaw rate, speed) follow every step (``Predictor.track``), so they do not depend on how
often it runs. A caller asks for a fresh run where a held one would not do (``fresh=True``): the
risk assessor does so on a step whose level would change, and after a fault.

Stamps only, no wall clock: the same inputs give the same runs, live or replayed.
"""
from __future__ import annotations

import math

from rollover_monitor.risk.predict import Prediction, Predictor


class PredictionSchedule:
    """The predictor of one monitor, run on a grid of stamps and held between runs."""

    def __init__(self, predictor: Predictor, period_ns: int):
        self.predictor = predictor
        self.period_ns = max(int(period_ns), 1)
        self.runs = 0                        # look-aheads run (the other steps held one)
        self.held = False                    # whether the last ``get`` returned a held prediction
        self._pred: Prediction | None = None
        self._pred_ns = 0
        self._next_ns: int | None = None

    def reset(self) -> None:
        """Forget the held prediction (after a fault: the next step looks ahead afresh)."""
        self._pred = self._next_ns = None

    def get(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
            pitch: float = 0.0, fresh: bool = False) -> Prediction:
        """The prediction for this step: a fresh look-ahead when due (or asked for), else the
        held one counted down to ``stamp_ns``."""
        nxt, pred = self._next_ns, self._pred
        due = (fresh or pred is None or nxt is None or stamp_ns >= nxt
               or stamp_ns < nxt - 2 * self.period_ns)          # a new time line
        if not due:
            self.held = True
            self.predictor.track(stamp_ns, roll, roll_rate, speed, yaw_rate, pitch)
            ttp = pred.time_to_pnr_s
            if not 0.0 < ttp < math.inf:
                return pred                      # no PNR ahead, or past it: nothing to count down
            ttp = max(ttp - (stamp_ns - self._pred_ns) * 1e-9, 0.0)
            return Prediction(ttp, pred.safe_speed_factor, pred.max_yaw_rate, pred.ltr, pred.peak_ltr)
        self.held = False
        pred = self.predictor.update(stamp_ns, roll, roll_rate, speed, yaw_rate, pitch)
        self.runs += 1
        self._pred, self._pred_ns = pred, stamp_ns
        half = self.period_ns // 2
        self._next_ns = ((stamp_ns - half) // self.period_ns + 1) * self.period_ns + half
        return pred
