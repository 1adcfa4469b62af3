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

from rollover_monitor.risk.heading_tilt import tilt_rate
from rollover_monitor.risk.predict_scan import scan_horizon, warm_up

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
_SPEED_BISECTIONS = 4


class Predictor:
    """Keeps the slow trends (slope, yaw rate, speed) and predicts the PNR at every update."""

    def __init__(self, axis: TipAxis, settings: PredictionSettings | None = None):
        self.axis = axis
        self.s = settings or PredictionSettings()
        s, ax = self.s, axis
        self._constants = tuple(float(c) for c in (
            self._limit(), ax.tip_angle, ax.inertia, ax.mass, ax.arm, s.brake_decel, s.straighten_s,
            s.max_slope_change_deg_m, s.max_curvature, s.step_s, s.horizon_s, s.trend_hold_s, s.roll_hold_s))
        warm_up()
        self.reset()

    def reset(self) -> None:
        self._t = None
        self._slope = self._slope_rate = 0.0
        self._r = self._r_dot = 0.0
        self._v = self._v_dot = 0.0

    # ---------------------------------------------------------------- trends
    def _track(self, stamp_ns: int, roll: float, yaw_rate: float, speed: float, ground_rate: float) -> None:
        t = stamp_ns * 1e-9
        if self._t is not None and t == self._t:
            return              # the same stamp again (a tick, a CAN value): nothing new to trend
        if self._t is None or not 0.0 < t - self._t < 1.0:
            self._t, self._slope, self._slope_rate = t, roll, 0.0
            self._r, self._r_dot, self._v, self._v_dot = yaw_rate, 0.0, speed, 0.0
            return
        dt = t - self._t
        self._t = t
        a = dt / (self.s.slope_tau_s + dt)
        self._slope += a * (roll - self._slope)
        # the ground's change under the path: the roll rate the heading does not explain
        self._slope_rate += a * (ground_rate - self._slope_rate)
        b = dt / (self.s.trend_tau_s + dt)
        r = self._r + b * (yaw_rate - self._r)
        self._r_dot += b * ((r - self._r) / dt - self._r_dot)
        self._r = r
        v = self._v + b * (speed - self._v)
        self._v_dot += b * ((v - self._v) / dt - self._v_dot)
        self._v = v

    # ---------------------------------------------------------------- model
    def _limit(self) -> float:
        return self.axis.tip_angle - math.radians(self.s.axis_margin_deg)

    def _scan(self, roll, roll_rate, speed, yaw_rate, factor=1.0, pitch=0.0, heading_rate=0.0):
        """(time to PNR, peak LTR) along the horizon with the speed scaled by ``factor``."""
        f = float
        return scan_horizon(f(roll), f(roll_rate), f(speed), f(yaw_rate), f(factor), f(pitch), f(heading_rate),
                            f(self._v), f(self._v_dot), f(self._r_dot), f(self._slope), f(self._slope_rate),
                            *self._constants)

    def update(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
               pitch: float = 0.0) -> Prediction:
        """One fused state: roll, its Euler rate, speed, yaw rate and pitch (rad, rad/s, m/s) at a stamp."""
        if not self.s.enabled:
            return _NO_PREDICTION
        heading_rate = tilt_rate(roll, pitch, 0.0, yaw_rate)
        self._track(stamp_ns, roll, yaw_rate, speed, roll_rate - heading_rate)
        ttp, peak = self._scan(roll, roll_rate, speed, yaw_rate, 1.0, pitch, heading_rate)
        ltr = abs(G * math.sin(roll) + speed * yaw_rate) / (G * math.cos(roll) * math.tan(self.axis.tip_angle))
        factor = 1.0
        if math.isfinite(ttp):
            lo, hi = 0.0, 1.0
            for _ in range(_SPEED_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if math.isinf(self._scan(roll, roll_rate, speed, yaw_rate, mid, pitch, heading_rate)[0]):
                    lo = mid
                else:
                    hi = mid
            factor = lo
        lim = self._limit()
        room = G * math.cos(roll) * math.tan(lim) - abs(G * math.sin(roll))
        max_r = max(room, 0.0) / speed if speed > 0.3 else math.inf
        return Prediction(ttp, factor, max_r, ltr, peak)

    def track(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
              pitch: float = 0.0) -> None:
        """Follow the slow trends of one step without looking ahead (what ``update`` does before
        its look-ahead): a caller that looks ahead less often than every step still feeds every
        step here, so the trends do not depend on how often ``update`` runs."""
        if self.s.enabled:
            self._track(stamp_ns, roll, yaw_rate, speed, roll_rate - tilt_rate(roll, pitch, 0.0, yaw_rate))
