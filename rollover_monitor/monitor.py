"""The monitor: one update function shared by the rclpy node, the replay and the tests.

Plain values in (an IMU sample, a decoded CAN value, a clock tick), plain values out (the
estimate, the risk figures, the level, diagnostics as data). Time is the inputs' stamps only:
the same inputs give the same outputs, live or replayed.

Inputs: 'imu' (required), 'speed' (CAN wheel or ground speed), 'slope' (CAN roll and pitch).
A required input silent past its timeout, or an estimator not yet initialised, is a
SENSOR_FAULT: the monitor never reports OK on data it does not have.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from rollover_monitor.estimation.filter import Estimate, RollFilter
from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
from rollover_monitor.risk.assess import RiskAssessor, RiskFigures
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import MonitorSettings

# diagnostic_msgs/DiagnosticStatus levels
DIAG_OK, DIAG_WARN, DIAG_ERROR, DIAG_STALE = 0, 1, 2, 3
INPUTS = ('imu', 'speed', 'slope')
_FUTURE_TOLERANCE_S = 1.0   # data stamped further ahead of the clock than this counts as missing
_QUANTITY_INPUT = {'roll': 'slope', 'pitch': 'slope', 'speed': 'speed', 'wheel_speed': 'speed',
                   'ground_speed': 'speed'}
# A frozen copy of a measurement with another quantity (the filter knows 'speed' only).
_as_speed = dataclasses.replace


@dataclass
class Diagnostic:
    """One diagnostic_msgs/DiagnosticStatus as data."""

    name: str
    level: int
    message: str
    hardware_id: str
    values: dict = field(default_factory=dict)


@dataclass
class MonitorOutput:
    stamp_ns: int
    level: Level
    risk: RiskFigures
    estimate: Estimate
    source: str                 # 'imu', 'speed', 'slope' or 'tick'
    accepted: bool = True
    reason: str = 'ok'
    events: list = field(default_factory=list)


@dataclass
class _InputState:
    received: int = 0
    accepted: int = 0
    rejected: int = 0
    reasons: dict = field(default_factory=dict)
    last_valid_ns: int | None = None
    reported_rejected: int = 0


class Monitor:
    def __init__(self, tractor, settings: MonitorSettings):
        self.tractor = tractor
        self.settings = settings
        self.filter = RollFilter(settings.filter)
        self.risk = RiskAssessor(tractor, settings.thresholds, settings.advice, prediction=settings.prediction)
        self.inputs = {name: _InputState() for name in INPUTS}
        self.timeouts = {'imu': settings.inputs.imu_timeout_s, 'speed': settings.inputs.speed_timeout_s,
                         'slope': settings.inputs.slope_timeout_s}
        self.required = {'imu': True, 'speed': settings.inputs.require_speed,
                         'slope': settings.inputs.require_slope}
        self.last: MonitorOutput | None = None
        self.clock_ns: int | None = None
        self.time_resets = 0
        self.level_changes = []      # (stamp_ns, old, new)
        self._last_ground_speed_ns: int | None = None

    # ---------------------------------------------------------------- inputs
    def update_imu(self, sample: ImuSample) -> MonitorOutput:
        res = self.filter.update_imu(sample)
        events = []
        stamp = self._stamp_of(sample.stamp_ns)
        if res.reason == 'time_reset':
            self.time_resets += 1
            self.risk.reset()
            events.append(f'filter reset: {res.detail}')
            self.clock_ns = stamp          # re-base the monitor clock on the new time line
        self._count('imu', res, stamp)
        return self._assess(stamp, 'imu', res.accepted, res.reason, events)

    def update_measurement(self, meas: ScalarMeasurement) -> MonitorOutput:
        """A decoded CAN value. Speed may come as 'wheel_speed' or 'ground_speed': ground speed
        (no wheel slip) is preferred; a wheel speed arriving while a ground speed is fresh is
        processed but not fused (counted as 'superseded')."""
        name = _QUANTITY_INPUT.get(meas.quantity, 'slope')
        stamp = self._stamp_of(meas.stamp_ns)
        ground = meas.quantity == 'ground_speed'
        if meas.quantity == 'wheel_speed' and self._ground_speed_fresh(stamp):
            st = self.inputs[name]
            st.received += 1
            st.accepted += 1
            st.reasons['superseded'] = st.reasons.get('superseded', 0) + 1
            return self._assess(stamp, name, True, 'superseded', [])
        if meas.quantity in ('wheel_speed', 'ground_speed'):
            meas = _as_speed(meas, quantity='speed')
        res = self.filter.update_scalar(meas)
        if res.accepted and ground:
            self._last_ground_speed_ns = stamp
        self._count(name, res, stamp)
        return self._assess(stamp, name, res.accepted, res.reason, [])

    def _ground_speed_fresh(self, stamp) -> bool:
        last = self._last_ground_speed_ns
        return last is not None and 0 <= (stamp - last) * 1e-9 <= self.timeouts['speed']

    def tick(self, now_ns: int) -> MonitorOutput:
        """Re-evaluate staleness at `now_ns` (a clock tick without new data). A clock that went
        backwards (a looping player, a stamp from the future earlier) re-bases the monitor clock."""
        self.clock_ns = int(now_ns)
        return self._assess(self.clock_ns, 'tick', True, 'ok', [])

    # ---------------------------------------------------------------- state
    def _stamp_of(self, stamp_ns) -> int:
        """The stamp of an input, or the monitor's clock when the stamp itself is unusable (not an
        integer, negative): such an input is rejected by the filter and must not move the clock."""
        try:
            s = int(stamp_ns)
        except (TypeError, ValueError, OverflowError):
            s = -1
        if s < 0:
            return self.clock_ns if self.clock_ns is not None else 0
        if self.clock_ns is None or s > self.clock_ns:
            self.clock_ns = s
        return s

    def _count(self, name, res, stamp):
        st = self.inputs[name]
        st.received += 1
        # A time-reset sample re-initialises the filter: it was used, not lost.
        if res.accepted or res.reason == 'time_reset':
            st.accepted += 1
            st.last_valid_ns = stamp
            if res.reason == 'time_reset':
                st.reasons['reset_and_used'] = st.reasons.get('reset_and_used', 0) + 1
        else:
            st.rejected += 1
            st.reasons[res.reason] = st.reasons.get(res.reason, 0) + 1
            if res.reason == 'gated' and name == 'imu':
                st.last_valid_ns = stamp       # the sensor is alive; one sample disagreed

    def stale_inputs(self, now_ns: int) -> list:
        """Inputs silent (no valid sample) for longer than their timeout, with the silence in s."""
        out = []
        for name, st in self.inputs.items():
            limit = self.timeouts[name]
            if st.last_valid_ns is None:
                out.append((name, math.inf))
            elif (st.last_valid_ns - now_ns) * 1e-9 > _FUTURE_TOLERANCE_S:
                out.append((name, math.inf))     # its last data is stamped in the future: not trusted
            elif (now_ns - st.last_valid_ns) * 1e-9 > limit:
                out.append((name, (now_ns - st.last_valid_ns) * 1e-9))
        return out

    def fault_reason(self, now_ns: int) -> str:
        def why(name, age):
            if not math.isinf(age):
                return f'{name} silent {age:.2f} s'
            if self.inputs[name].last_valid_ns is None:
                return f'{name} never received'
            return f'{name} stamped ahead of the clock'
        missing = [why(n, a) for n, a in self.stale_inputs(now_ns) if self.required[n]]
        if not self.filter.initialised:
            missing.append('estimator not initialised')
        return '; '.join(missing)

    def _assess(self, stamp, source, accepted, reason, events) -> MonitorOutput:
        fault = self.fault_reason(stamp)
        est = self.filter.state()
        old = self.risk.levels.level if self.last is not None else None
        if fault:
            risk = self.risk.assess(stamp, 0.0, 0.0, 0.0, 0.0, fault=True, fault_reason=fault)
        else:
            rate = est.roll_angle_rate if math.isfinite(est.roll_angle_rate) else est.roll_rate
            risk = self.risk.assess(stamp, est.roll, rate, est.speed, est.yaw_rate)
        if old is not None and risk.level != old:
            self.level_changes.append((stamp, old, risk.level))
            events.append(f'level {old.name} -> {risk.level.name}')
        out = MonitorOutput(stamp, risk.level, risk, est, source, accepted, reason, events)
        self.last = out
        return out

    # ---------------------------------------------------------------- diagnostics
    def counts(self) -> dict:
        return {n: {'received': s.received, 'processed': s.accepted, 'rejected': s.rejected,
                    'reasons': dict(s.reasons)} for n, s in self.inputs.items()}

    def diagnostics(self, now_ns: int, node: str = 'rollover_monitor') -> list:
        hw = self.settings.hardware_id
        out = []
        labels = {'imu': 'imu', 'speed': 'can speed', 'slope': 'can slope'}
        for name, st in self.inputs.items():
            values = {'received': st.received, 'processed': st.accepted, 'rejected': st.rejected,
                      'required': self.required[name], 'timeout_s': self.timeouts[name]}
            values.update({f'rejected_{k}': v for k, v in st.reasons.items() if v})
            new_rejects = st.rejected - st.reported_rejected
            st.reported_rejected = st.rejected
            if st.last_valid_ns is None:
                level = DIAG_STALE if self.required[name] else DIAG_WARN
                msg = 'no valid data received'
                values['age_s'] = 'inf'
            else:
                age = (now_ns - st.last_valid_ns) * 1e-9
                values['age_s'] = f'{age:.3f}'
                if age > self.timeouts[name]:
                    level = DIAG_STALE if self.required[name] else DIAG_WARN
                    msg = f'stale: no valid data for {age:.2f} s (timeout {self.timeouts[name]:g} s)'
                elif new_rejects:
                    level, msg = DIAG_WARN, f'{new_rejects} samples rejected since the last report'
                else:
                    level, msg = DIAG_OK, 'ok'
            out.append(Diagnostic(f'{node}: {labels[name]}', level, msg, hw, diagnostic_strings(values)))
        est = self.filter.state()
        fc = self.filter.counters
        ev = {'initialised': est.initialised, 'time_resets': fc.get('time_reset', 0),
              'time_resets_backwards': fc.get('time_reset_backwards', 0), 'time_resets_gap': fc.get('time_reset_gap', 0),
              'numerical_resets': fc.get('numerical_reset', 0)}
        if est.initialised:
            ev.update({'roll_deg': f'{math.degrees(est.roll):.3f}', 'pitch_deg': f'{math.degrees(est.pitch):.3f}',
                       'roll_rate_rad_s': f'{est.roll_rate:.4f}', 'yaw_rate_rad_s': f'{est.yaw_rate:.4f}',
                       'speed_m_s': f'{est.speed:.3f}', 'roll_std_deg': f'{math.degrees(est.roll_std):.3f}',
                       'gyro_bias_x_rad_s': f'{est.gyro_bias[0]:.5f}'})
        ev.update({f'filter_{k}': v for k, v in fc.items() if v})
        if not est.initialised:
            e_level, e_msg = DIAG_ERROR, 'not initialised: waiting for valid IMU data'
        elif self.time_resets:
            e_level, e_msg = DIAG_WARN, f'{self.time_resets} resets on stamps going backwards or gaps'
        else:
            e_level, e_msg = DIAG_OK, 'ok'
        out.append(Diagnostic(f'{node}: estimator', e_level, e_msg, hw, diagnostic_strings(ev)))
        out.append(self.risk_diagnostic(now_ns, node))
        return out

    def risk_diagnostic(self, now_ns: int, node: str = 'rollover_monitor') -> Diagnostic:
        hw = self.settings.hardware_id
        r = self.last.risk if self.last else None
        if r is None:
            return Diagnostic(f'{node}: rollover risk', DIAG_STALE, 'SENSOR_FAULT: no input yet', hw,
                              {'level': 'SENSOR_FAULT'})
        level = {Level.OK: DIAG_OK, Level.CAUTION: DIAG_WARN, Level.WARNING: DIAG_WARN,
                 Level.DANGER: DIAG_ERROR, Level.SENSOR_FAULT: DIAG_ERROR}[r.level]
        fault = self.fault_reason(now_ns)
        if r.level == Level.SENSOR_FAULT and any(self.required[n] for n, _ in self.stale_inputs(now_ns)):
            level = DIAG_STALE
        msg = r.level.name + (': ' + '; '.join(r.reasons) if r.reasons else '')
        values = {'level': r.level.name, 'side': r.side, 'tilt_deg': f'{r.tilt_deg:.3f}',
                  'static_margin_deg': f'{r.static_margin_deg:.3f}', 'energy_margin_J': f'{r.energy_margin_j:.1f}',
                  'time_to_rollover_s': f'{r.time_to_rollover_s:.3f}',
                  'expected_rops_energy_J': f'{r.expected_rops_energy_j:.1f}',
                  'rops_rating_J': f'{self.risk.rating:.1f}', 'rops_energy_ratio': f'{r.rops_energy_ratio:.3f}',
                  'continuous_rolling': r.continuous_rolling, 'recommended_max_speed_m_s': f'{r.recommended_max_speed:.3f}',
                  'stop_request': r.stop_request, 'level_changes': self.risk.levels.transitions}
        if fault:
            values['fault'] = fault
        return Diagnostic(f'{node}: rollover risk', level, msg, hw, diagnostic_strings(values))


def diagnostic_strings(values: dict) -> dict:
    """KeyValue strings of a diagnostic: booleans as true/false, everything else str()."""
    return {k: (str(v).lower() if isinstance(v, bool) else str(v)) for k, v in values.items()}
