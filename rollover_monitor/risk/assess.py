"""Risk assessment at every update: margins, time to rollover, expected ROPS energy, level,
and the speed advice for autonomous machines. Pure: plain floats in, a dataclass out."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.risk import heading_tilt, risk_step
from rollover_monitor.risk.confirm import Confirm, WarningSettings
from rollover_monitor.risk.levels import LEVELS, Level, LevelMachine, Thresholds
from rollover_monitor.risk.predict import PredictionSettings, Predictor, TipAxis
from rollover_monitor.risk.prediction_schedule import PredictionSchedule
from rollover_monitor.risk.rops_table import RopsEnergyTable
from rollover_monitor.physics.axis3d import SIDES, planar_section
from rollover_monitor.risk.stability import G, TipGeometry, TipGeometry3D
from rollover_monitor.standards.oecd_code6 import rops_rating

_new_figures = tuple.__new__            # a RiskFigures from all its fields at once (the usual step)


@dataclass(frozen=True)
class SpeedAdvice:
    """Speed limits for an autonomous machine (m/s)."""

    max_speed: float = 3.0              # absolute ceiling when all is well
    caution_factor: float = 0.6         # share of the ceiling at CAUTION
    warning_speed: float = 0.5          # crawl speed at WARNING
    turn_reserve_deg: float = 12.0      # tilt reserve kept when limiting speed in a turn
    stop_on_fault: bool = True          # a machine that cannot see its tilt stops


class RiskFigures(NamedTuple):
    """The risk figures of one step (immutable; a named tuple: built at every step, so built cheaply)."""

    stamp_ns: int
    side: str                    # 'right' or 'left': the side the tractor leans to
    tilt_deg: float              # effective tilt towards that side (gravity + turn)
    static_margin_deg: float     # degrees left before the cm passes over the tipping line
    energy_margin_j: float       # potential barrier - rotational kinetic energy towards the tip
    time_to_rollover_s: float    # inf when the current motion does not reach the tip
    expected_rops_energy_j: float
    rops_energy_ratio: float     # expected / ROPS rating
    continuous_rolling: bool
    level: Level
    recommended_max_speed: float
    stop_request: bool
    reasons: list
    tilt_rate_deg_s: float = math.nan    # heading- and turn-driven rate of the effective tilt, towards `side`
    time_to_pnr_s: float = math.inf     # predicted time to the point of no return, confirmed (risk/confirm.py)
    safe_speed_factor: float = 1.0      # share of the present speed that avoids it
    ltr: float = math.nan               # quasi-static lateral load transfer ratio


class RiskAssessor:
    """Turns an estimate (roll, roll rate, speed, yaw rate) into risk figures and a level."""

    def __init__(self, tractor, thresholds: Thresholds | None = None, advice: SpeedAdvice | None = None,
                 model: RolloverModel | None = None, prediction: PredictionSettings | None = None,
                 warning: WarningSettings | None = None, prediction_rate_hz: float = 50.0):
        risk_step.warm_up()         # the compiled step loaded (or compiled once) before the first step
        self.tractor = tractor
        self.geo = TipGeometry(tractor)
        self.model = model or RolloverModel.preset(tractor, 'mixed')
        self.table = RopsEnergyTable(self.model)
        self.geo3d = self.tables3d = None
        if tractor.axis3d is not None:
            # 3D tipping axis: margins about the axis, E_ROPS from the planar section normal to it
            self.geo3d = TipGeometry3D(tractor)
            self.tables3d = {}
            for side in SIDES:
                sec = planar_section(tractor, side)
                self.tables3d[side] = (RopsEnergyTable(sec.wrap(self.model)), sec.tractor.static_tip_angle)
        self.tip_angle = self.geo3d.tip_angle if self.geo3d is not None else self.geo.tip_angle
        self.rating = rops_rating(tractor)
        self.levels = LevelMachine(thresholds or Thresholds())
        self.advice = advice or SpeedAdvice()
        self.predictor = Predictor(TipAxis.from_tractor(tractor), prediction)
        self.schedule = PredictionSchedule(self.predictor, int(round(1e9 / prediction_rate_hz)))
        self.confirm = Confirm(warning)
        self._pack_constants()

    @property
    def advice(self) -> SpeedAdvice:
        """The speed advice's settings (the node may replace them at run time)."""
        return self._advice

    @advice.setter
    def advice(self, advice: SpeedAdvice) -> None:
        self._advice = advice
        # the tilt the advice keeps in reserve in a turn (_speed)
        self._allowed = self.tip_angle - math.radians(advice.turn_reserve_deg)
        self._tan_allowed = math.tan(self._allowed)
        if hasattr(self, '_k'):
            self._pack_constants()

    def _pack_constants(self) -> None:
        """The constants of ``risk_step.planar_step`` / ``speed_advice`` (``risk_step.K_*``)."""
        rs, k = risk_step, np.zeros(risk_step.N_K)
        g, t, a, w = self.geo, self.table, self._advice, self.confirm
        k[rs.K_TIP], k[rs.K_ARM], k[rs.K_INERTIA], k[rs.K_MASS] = g.tip_angle, g.arm, g.inertia, g.mass
        k[rs.K_SLOPE_STEP], k[rs.K_KE_STEP], k[rs.K_RATING] = t.slope_step, t.ke_step, self.rating
        k[rs.K_MAX_STD], k[rs.K_SHRINK] = math.radians(w.s.max_roll_std_deg), w.s.uncertain_shrink
        k[rs.K_MAX_SPEED], k[rs.K_CAUTION_FACTOR], k[rs.K_WARNING_SPEED] = a.max_speed, a.caution_factor, a.warning_speed
        k[rs.K_ALLOWED], k[rs.K_TAN_ALLOWED] = self._allowed, self._tan_allowed
        k[rs.K_PREDICT] = 1.0 if self.predictor.s.enabled else 0.0
        k[rs.K_ROLL_WINDOW], k[rs.K_PNR_WINDOW] = w.roll_rate.window_ns, w.pnr.window_ns
        self._k = k
        self._grow_windows()

    @classmethod
    def from_settings(cls, tractor, settings) -> 'RiskAssessor':
        """The assessor of a monitor with these settings (``MonitorSettings``)."""
        return cls(tractor, settings.thresholds, settings.advice, prediction=settings.prediction,
                   warning=settings.warning, prediction_rate_hz=settings.output_rate_hz)

    def assess(self, stamp_ns: int, roll: float, roll_rate: float, speed: float, yaw_rate: float,
               fault: bool = False, fault_reason: str = '', pitch: float = 0.0, pitch_rate: float = 0.0,
               long_accel: float = 0.0, roll_std: float = 0.0, speed_std: float = 0.0) -> RiskFigures:
        """Risk figures of one estimate. Pitch and pitch rate move the tilt about a 3D tipping axis;
        pitch, speed, yaw rate and longitudinal acceleration give the heading-driven tilt rate.
        The rates that feed the energy, time-to-rollover and prediction rules are the tilt trend
        over a window, an uncertain roll (``roll_std``) is judged nearer upright, and a predicted
        PNR counts once it persists (``risk/confirm.py``). The look-ahead runs on a grid of stamps
        and on every step whose level would change (``risk/prediction_schedule.py``)."""
        if fault:
            level = self.levels.update(stamp_ns, math.nan, math.nan, math.nan, math.nan, True)
            self.schedule.reset()                 # the first step with figures looks ahead afresh
            stop = self.advice.stop_on_fault
            return RiskFigures(stamp_ns, '', math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, False,
                               level, 0.0 if stop else self.advice.warning_speed, stop, [fault_reason or 'sensor fault'])
        if self.geo3d is None:
            f = float
            return self.planar(stamp_ns, f(roll), f(roll_rate), f(speed), f(yaw_rate), f(pitch), f(long_accel), f(roll_std))
        roll_rate, pitch_rate = self.confirm.rates(stamp_ns, roll, roll_rate, pitch, pitch_rate)
        roll = self.confirm.judged_roll(roll, roll_std)
        # 3D tipping axis: margins about the axis, E_ROPS from the planar section normal to it
        st = self.geo3d.state(roll, pitch, speed, yaw_rate, roll_rate, pitch_rate)
        geo, tilt, g_eff, rate = st.geo, st.tilt, st.g, st.rate
        sign = 1.0 if st.side == 'right' else -1.0
        table, section_tip = self.tables3d[st.side]
        slope = RopsEnergyTable.slope_of(st.section_tilt, section_tip)
        margin = geo.tip_angle - tilt
        barrier = geo.barrier(tilt, g_eff)
        kinetic = geo.kinetic(rate)
        energy_margin = barrier - kinetic
        # time to rollover: the free pendulum about the tipping axis, or the heading sweeping
        # the slope into roll (a turn on a slope), whichever comes first
        ttr = min(geo.time_to_tip(tilt, rate, g_eff),
                  heading_tilt.time_to_tip(roll, pitch, speed, yaw_rate, geo.tip_angle, long_accel))
        tilt_rate = sign * heading_tilt.tilt_rate(roll, pitch, speed, yaw_rate, long_accel)
        e_rops, continuous = table.lookup(slope, max(kinetic - barrier, 0.0))
        ratio = e_rops / self.rating
        margin_deg = math.degrees(margin)
        c, lm, sch, p = self.confirm, self.levels, self.schedule, self.predictor
        c.pnr.room()
        level, vmax, stop, ttp, safe, ltr, flags = risk_step.level_step(
            self._k, c.pnr.t, c.pnr.values, c.pnr.ix, lm.lv, lm.th_array, sch.sc, sch.pf, p.trend, p.constants, int(stamp_ns),
            float(roll), float(roll_rate), float(speed), float(yaw_rate), float(pitch), sign, margin_deg, float(ttr),
            float(energy_margin), float(ratio))
        return RiskFigures(stamp_ns, 'right' if sign > 0 else 'left', math.degrees(tilt), margin_deg, energy_margin,
                           ttr, e_rops, ratio, bool(continuous), LEVELS[level], vmax, stop,
                           self._reasons(flags, margin_deg, ttr, ratio, ttp, safe), math.degrees(tilt_rate), ttp,
                           safe, ltr)

    def planar(self, stamp_ns, roll, roll_rate, speed, yaw_rate, pitch, long_accel, roll_std) -> RiskFigures:
        """``assess`` of a tractor without a 3D tipping axis (``geo3d`` None), no fault, the
        figures as Python floats: the planar tipping line's step in one compiled call
        (``risk_step.planar_step``: the same roll trend and figures as the 3D path above, the
        same ``level_step``, on the same state arrays)."""
        (sign, tilt_deg, margin_deg, energy_margin, ttr, tilt_rate_deg, e_rops, continuous, ratio, level, vmax, stop,
         ttp, safe, ltr, flags, grow) = risk_step.planar_step(
            *self._planar_arrays, stamp_ns, roll, roll_rate, speed, yaw_rate, pitch, long_accel, roll_std)
        if grow:
            self._grow_windows()
        reasons = self._reasons(flags, margin_deg, ttr, ratio, ttp, safe) if flags else []
        return _new_figures(RiskFigures, (stamp_ns, 'right' if sign > 0 else 'left', tilt_deg, margin_deg,
                                          energy_margin, ttr, e_rops, ratio, continuous, LEVELS[level], vmax, stop,
                                          reasons, tilt_rate_deg, ttp, safe, ltr))

    def _grow_windows(self) -> None:
        """Room for the next entry in the planar step's windows, and its arrays named again."""
        c, lm, sch, t, p = self.confirm, self.levels, self.schedule, self.table, self.predictor
        rw, pm = c.roll_rate, c.pnr
        rw.room()
        pm.room()
        self._planar_arrays = (self._k, t.e_rops, t.continuous, rw.t, rw.values, rw.ix, pm.t, pm.values, pm.ix, lm.lv,
                               lm.th_array, sch.sc, sch.pf, p.trend, p.constants)

    @staticmethod
    def _reasons(flags, margin_deg, ttr, ratio, ttp, safe) -> list:
        """The reasons ``risk_step.reason_flags`` found, in words."""
        rs, out = risk_step, []
        if flags & rs.R_MARGIN:
            out.append(f'static margin {margin_deg:.1f} deg')
        if flags & rs.R_TTR:
            out.append(f'time to rollover {ttr:.2f} s')
        if flags & rs.R_ENERGY:
            out.append('kinetic energy exceeds the tipping barrier')
        if flags & rs.R_ROPS:
            out.append(f'expected ROPS energy {ratio:.2f} x rating')
        if flags & rs.R_PNR:
            out.append(f'point of no return in {ttp:.2f} s (slow to {safe:.0%} of the speed to avoid it)')
        return out
