"""Predictive risk: the time left before the point of no return (PNR) under the current commands,
and how much slowing or steering still avoids it. Pure: plain floats in, a dataclass out.

The model looks ``horizon_s`` ahead from the fused state and what the machine is doing:

* speed v, with its trend (the commanded acceleration, held);
* yaw rate r and its trend (a turn that tightens), the trend held for at most ``trend_hold_s``,
  |r| bounded by the tightest turn the machine can steer (``max_curvature`` times v);
* the slope under the machine and its trend along the path: the slow part of the roll angle
  (roll low-passed over ``slope_tau_s``) and its rate, which is the side slope's change per metre
  times the speed;
* the roll rate beyond that trend (a wheel climbing, lifting or dropping): it goes on for
  ``roll_hold_s`` and, now, counts as rotational energy about the tipping axis.

At every step of the horizon (``step_s``) it asks: if the driver braked now at ``brake_decel``
with the wheels going straight, would the machine stay on its wheels? Braking stops the travel
onto steeper ground after v^2 / (2 a) metres and takes away the turn's push; the machine is
lost when, anywhere along that braking, the tilt of the effective gravity (gravity plus the
centrifugal push, quasi-static lateral load transfer) reaches the tipping angle less the axis
margin, or when its roll energy towards the tip already exceeds the potential barrier left.
The first such step is the PNR; ``time_to_pnr_s`` is the time to it (0: already past, inf:
not within the horizon). ``safe_speed_factor`` is the largest share of today's speed (found
by bisection) with which the horizon stays clear; ``max_yaw_rate`` the largest yaw rate the
present tilt allows at today's speed.

The tipping axis enters through a small interface, ``TipAxis``: the horizontal distance from the
cm to the axis and the cm height above it (and the roll inertia about it). Built today from the
planar section of the tractor file (wheel edge P1, Table 6.1); a 3D axis (a pivoting front axle,
unequal tracks) plugs in by building the same three numbers from its section through the cm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollover_monitor.risk import predict_scan

G = 9.80665


@dataclass(frozen=True)
class PredictionSettings:
    enabled: bool = True
    horizon_s: float = 3.0
    step_s: float = 0.15
    brake_decel: float = 0.25 * G        # m/s^2, the braking the PNR assumes
    straighten_s: float = 0.5            # time for the wheels to go straight when braking
    axis_margin_deg: float = 5.0         # tilt kept from the model's tipping angle (model error)
    slope_tau_s: float = 1.0             # low-pass of the roll angle that is taken as the slope
    trend_tau_s: float = 0.5             # low-pass of the yaw-rate and speed trends
    trend_hold_s: float = 1.0            # trends are extrapolated at most this long
    max_curvature: float = 0.45          # 1/m, tightest turn the machine steers
    roll_hold_s: float = 0.0             # the roll rate beyond the slope trend goes on this long
    max_slope_change_deg_m: float = 1.5  # deg per metre: the ground's change along the path is taken at most this


@dataclass(frozen=True)
class TipAxis:
    """The tipping axis as the prediction sees it: a section through the cm normal to the axis."""

    half_width: float        # m, horizontal distance cm -> axis, upright on flat ground
    cm_height: float         # m, cm height above the axis
    mass: float              # kg
    inertia: float           # kg m^2, roll inertia about the axis

    @property
    def tip_angle(self) -> float:
        return math.atan2(self.half_width, self.cm_height)

    @property
    def arm(self) -> float:
        return math.hypot(self.half_width, self.cm_height)

    @classmethod
    def from_tractor(cls, tractor) -> 'TipAxis':
        """The planar section of the tractor file: axis through the lower wheel edge P1."""
        d = tractor.cm - tractor.lower_wheel_edge
        return cls(float(d[0]), float(d[1]), float(tractor.mass),
                   float(tractor.inertia_about(tractor.lower_wheel_edge)))


@dataclass
class Prediction:
    time_to_pnr_s: float         # inf when no PNR within the horizon; 0 when already past it
    safe_speed_factor: float     # share of the present speed that keeps the horizon clear (1: no need)
    max_yaw_rate: float          # rad/s, largest yaw rate the present tilt allows at this speed
    ltr: float                   # quasi-static lateral load transfer ratio now (1: wheels lift)
    peak_ltr: float              # largest quasi-static LTR along the horizon under current commands


_NO_PREDICTION = Prediction(math.inf, 1.0, math.inf, 0.0, 0.0)


class Predictor:
    """Keeps the slow trends (slope, yaw rate, speed) and predicts the PNR at every update.

    The trends live in one small array and both ``track`` and ``update`` are one compiled call
    each (``predict_scan.track_trends``, ``predict_scan.predict_pnr``)."""

    def __init__(self, axis: TipAxis, settings: PredictionSettings | None = None):
        self.axis = axis
        self.s = settings or PredictionSettings()
        s, ax = self.s, axis
        self.constants = np.array([float(c) for c in (
            self._limit(), ax.tip_angle, ax.inertia, ax.mass, ax.arm, s.brake_decel, s.straighten_s,
            s.max_slope_change_deg_m, s.max_curvature, s.step_s, s.horizon_s, s.trend_hold_s, s.roll_hold_s,
            s.slope_tau_s, s.trend_tau_s)])
        assert self.constants.size == predict_scan.N_PREDICT_CONSTS
        predict_scan.warm_up()
        self.trend = np.zeros(predict_scan.TREND_SIZE)
        self.reset()

    def reset(self) -> None:
        self.trend[:] = 0.0              # not started: the next step starts the trends afresh

    def _limit(self) -> float:
        return self.axis.tip_angle - math.radians(self.s.axis_margin_deg)

    def update(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
               pitch: float = 0.0) -> Prediction:
        """One fused state: roll, its Euler rate, speed, yaw rate and pitch (rad, rad/s, m/s) at a stamp."""
        if not self.s.enabled:
            return _NO_PREDICTION
        f = float
        return Prediction(*predict_scan.predict_pnr(self.trend, int(stamp_ns), f(roll), f(roll_rate), f(speed),
                                                    f(yaw_rate), f(pitch), self.constants))

    def track(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
              pitch: float = 0.0) -> None:
        """Follow the slow trends of one step without looking ahead (what ``update`` does before
        its look-ahead): a caller that looks ahead less often than every step still feeds every
        step here, so the trends do not depend on how often ``update`` runs."""
        if self.s.enabled:
            f = float
            predict_scan.track_trends(self.trend, int(stamp_ns), f(roll), f(roll_rate), f(speed), f(yaw_rate),
                                      f(pitch), self.constants)
