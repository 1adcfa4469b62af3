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

import numpy as np

from rollover_monitor.risk import risk_step
from rollover_monitor.risk.predict import Prediction, Predictor


class PredictionSchedule:
    """The predictor of one monitor, run on a grid of stamps and held between runs. Its state
    lives in two small arrays (``risk_step.schedule_get``, which the planar risk step also calls)."""

    def __init__(self, predictor: Predictor, period_ns: int):
        self.predictor = predictor
        # (a prediction held, its stamp, next run set, next run, runs, last get held, period)
        self.sc = np.zeros(7, dtype=np.int64)
        self.sc[risk_step.SC_PERIOD] = max(int(period_ns), 1)
        self.pf = np.zeros(5)                # the held prediction (Prediction's fields)

    @property
    def period_ns(self) -> int:
        return int(self.sc[risk_step.SC_PERIOD])

    @property
    def runs(self) -> int:
        """Look-aheads run (the other steps held one)."""
        return int(self.sc[risk_step.SC_RUNS])

    @property
    def held(self) -> bool:
        """Whether the last ``get`` returned a held prediction."""
        return bool(self.sc[risk_step.SC_HELD])

    def reset(self) -> None:
        """Forget the held prediction (after a fault: the next step looks ahead afresh)."""
        self.sc[risk_step.SC_HAS_PRED] = self.sc[risk_step.SC_HAS_NEXT] = 0

    def get(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
            pitch: float = 0.0, fresh: bool = False) -> Prediction:
        """The prediction for this step: a fresh look-ahead when due (or asked for), else the
        held one counted down to ``stamp_ns``."""
        p = self.predictor
        f = float
        return Prediction(*risk_step.schedule_get(self.sc, self.pf, p.trend, p.constants, p.s.enabled, int(stamp_ns),
                                                  f(roll), f(roll_rate), f(speed), f(yaw_rate), f(pitch), bool(fresh)))
