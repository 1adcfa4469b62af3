"""The monitor: one update function shared by the rclpy node, the replay and the tests.

Plain values in (an IMU sample, a decoded CAN value, a clock tick), plain values out (the
estimate, the risk figures, the level, diagnostics as data). No wall clock: the same inputs
give the same outputs, live or replayed.

Two times, one clock. Every input comes with its header stamp and its *arrival* time on the
monitor's clock (the node: its ROS clock on receipt; the replay: the bag's receive time). The
filter runs on header stamps (the physics of the samples); silence, timeouts, hold times and
the black box run on arrival time (a clock no sender can push). The offset stamp - arrival is
reported per input (like diagnostic_updater's TimeStampStatus); a stamp further than
``inputs.stamp_window_s`` from the clock is rejected and counted, and so is a stamp that does
not advance (a stuck driver, a re-sent sample): neither reaches the filter or the levels.

Inputs: 'imu' (required), 'speed' (CAN wheel or ground speed), 'slope' (CAN roll and pitch).
A required input is *absent* when it has no valid sample within its timeout, and stays so
until it has delivered valid, advancing data for ``inputs.recovery_hold_s``: then, and while
the estimator is not initialised, the level is SENSOR_FAULT. A measurement the filter gates is
an inconsistency between sensors (wheel slip, a bump), reported in its own diagnostic; the
sensor is alive and no fault follows.

The point-of-no-return prediction (``risk/predict.py``, a 3 s look-ahead with a safe-speed
bisection) runs once per output period (``output_rate_hz``) on the stamps, on the first step
after a fault and on any step whose level would change, and is held in between
(``risk/prediction_schedule.py``). A level rise that only the prediction calls for comes at most
one output period (20 ms at 50 Hz) later than with a look-ahead after every sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from rollover_monitor.estimation.filter import Estimate, RollFilter
from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
from rollover_monitor.risk.assess import RiskAssessor, RiskFigures
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import MonitorSettings

# diagnostic_msgs/DiagnosticStatus levels
DIAG_OK, DIAG_WARN, DIAG_ERROR, DIAG_STALE = 0, 1, 2, 3
INPUTS = ('imu', 'speed', 'slope')
#: an arrival this far behind the monitor clock is a new time line (a looping player, a
#: restarted sim clock): every arrival-based time is shifted with it; smaller steps back are
#: taken as the clock (jitter between sources)
CLOCK_JUMP_NS = 1_000_000_000
_RATE_WINDOW_NS = 1_000_000_000
_QUANTITY_INPUT = {'roll': 'slope', 'pitch': 'slope', 'speed': 'speed', 'wheel_speed': 'speed',
                   'ground_speed': 'speed'}
# filter gate names of each input's measurements (the consistency diagnostic)
_GATES = ('gyro', 'accel', 'can_roll', 'can_pitch', 'can_speed')
# Reasons a sample is rejected before the filter sees it
STAMP_REASONS = ('stamp_not_advancing', 'stamp_ahead', 'stamp_behind', 'wrong_frame')
#: a MonitorOutput from all its fields at once (one per step), without the named tuple's Python-level constructor
_new = tuple.__new__


@dataclass
class Diagnostic:
    """One diagnostic_msgs/DiagnosticStatus as data."""

    name: str
    level: int
    message: str
    hardware_id: str
    values: dict = field(default_factory=dict)


class MonitorOutput(NamedTuple):
    """One monitor step's result (immutable; a named tuple: built at every step, so built cheaply)."""

    stamp_ns: int               # header stamp of the input (tick: the clock)
    level: Level
    risk: RiskFigures
    estimate: Estimate
    source: str                 # 'imu', 'speed', 'slope' or 'tick'
    accepted: bool
    reason: str
    events: list
    clock_ns: int               # the monitor clock (arrival time) of this step


@dataclass
class _InputState:
    received: int = 0
    accepted: int = 0
    rejected: int = 0
    reasons: dict = field(default_factory=dict)
    lost: int = 0                       # reported by the transport (DDS message_lost)
    missed: int = 0                     # stamp gaps longer than 1.5 expected periods
    last_valid_ns: int | None = None    # arrival of the last valid sample
    valid_since_ns: int | None = None   # arrival where the current unbroken valid run began
    last_stamp_ns: int | None = None    # header stamp of the last sample that passed the stamp checks
    offset_ns: int | None = None        # stamp - arrival of the last sample
    offset_min_ns: int | None = None    # extremes since the last report
    offset_max_ns: int | None = None
    reported_rejected: int = 0
    reported_loss: int = 0
    reported_received: int = 0
    window_start_ns: int | None = None  # rate window
    window_received: int = 0
    rate_hz: float | None = None


def _stamp_int(stamp) -> int | None:
    """A non-negative integer stamp, or None."""
    if type(stamp) is int:                  # the usual case
        return stamp if stamp >= 0 else None
    if isinstance(stamp, bool):
        return None
    try:
        s = int(stamp)
    except (TypeError, ValueError, OverflowError):
        return None
    if s != stamp or s < 0:
        return None
    return s


class Monitor:
    def __init__(self, tractor, settings: MonitorSettings):
        self.tractor = tractor
        self.settings = settings
        self.filter = RollFilter(settings.filter)
        self.risk = RiskAssessor.from_settings(tractor, settings)
        self.inputs = {name: _InputState() for name in INPUTS}
        pol = settings.inputs
        self.timeouts = {'imu': pol.imu_timeout_s, 'speed': pol.speed_timeout_s, 'slope': pol.slope_timeout_s}
        self.required = {'imu': True, 'speed': pol.require_speed, 'slope': pol.require_slope}
        self._required_inputs = tuple(n for n in INPUTS if self.required[n])
        self.expected_hz = {'imu': pol.imu_rate_hz, 'speed': pol.can_rate_hz, 'slope': pol.can_rate_hz}
        self._timeout_ns = {k: int(round(v * 1e9)) for k, v in self.timeouts.items()}
        self._hold_ns = int(round(pol.recovery_hold_s * 1e9))
        # (state, timeout) of each required input: the usual step finds them all valid at once
        self._required_states = tuple((self.inputs[n], self._timeout_ns[n]) for n in self._required_inputs)
        self._window_ns = int(round(pol.stamp_window_s * 1e9))
        # what the usual IMU step reads (``_usual_imu``)
        self._imu, self._imu_frame = self.inputs['imu'], settings.imu_frame
        self._imu_timeout_ns, self._imu_hz = self._timeout_ns['imu'], self.expected_hz['imu']
        self.last: MonitorOutput | None = None
        self.clock_ns: int | None = None
        self.time_resets = 0
        self.clock_jumps = 0
        self.level_changes = []      # (clock_ns, old, new)
        self._last_ground_speed_ns: int | None = None
        self._gate_seen = dict.fromkeys(_GATES, 0)
        self._gate_streak = dict.fromkeys(_GATES, 0)
        self._gate_reported: dict = {}
        self._imu_offset_ns = 0               # stamp - arrival of the last IMU sample the filter took

    # ---------------------------------------------------------------- inputs
    def update_imu(self, sample: ImuSample, arrival_ns: int | None = None, frame_id: str | None = None) -> MonitorOutput:
        """One IMU sample that arrived at `arrival_ns` on the monitor clock (None: at its stamp)."""
        out = self._usual_imu(sample, arrival_ns, frame_id)
        if out is not None:
            return out
        raw_stamp = sample.stamp_ns
        now = self._arrive(raw_stamp, arrival_ns)
        st = self.inputs['imu']
        want = self.settings.imu_frame
        if want and frame_id is not None and frame_id != want:
            return self._reject('imu', st, now, 'wrong_frame', raw_stamp)
        stamp = _stamp_int(raw_stamp)
        why = self._stamp_check(st, stamp, now)
        if why:
            return self._reject('imu', st, now, why, raw_stamp)
        res = self.filter.update_imu(sample)
        reason = res.reason
        events = []
        if reason == 'time_reset':
            # Only a new time line gets here (a stamp not newer is refused above): the filter
            # starts again from this sample; the level keeps its own rules (no reset).
            self.time_resets += 1
            events.append(f'filter reset: {res.detail}')
        self._gates(res)
        alive = res.accepted or reason == 'time_reset' or reason == 'gated'
        if stamp is not None and alive:
            self._imu_offset_ns = stamp - now
        self._count('imu', st, alive, reason, stamp, now)
        return self._assess(now if stamp is None else stamp, now, 'imu', res.accepted, reason, events)

    def _usual_imu(self, sample, arrival_ns, frame_id) -> MonitorOutput | None:
        """The usual IMU step in one function: the steps ``update_imu`` takes below (the clock,
        the frame and stamp checks, the filter, the gates, the counts), then the assessment, for
        a sample with an int stamp in the window and after the last one, on a clock that did not
        jump back, that the filter fuses whole (``RollFilter.usual_imu``). None, with nothing
        changed, for any other sample: ``update_imu`` takes it (``test_monitor_lane.py``: the same
        outputs either way)."""
        stamp = sample.stamp_ns
        t = stamp if arrival_ns is None else arrival_ns
        clock = self.clock_ns
        if type(t) is not int or type(stamp) is not int or clock is None or t < clock - CLOCK_JUMP_NS or stamp < 0:
            return None
        now = t if t > clock else clock
        want = self._imu_frame
        if want and frame_id is not None and frame_id != want:
            return None
        st = self._imu
        off = stamp - now
        last_stamp = st.last_stamp_ns
        if off > self._window_ns or -off > self._window_ns or (last_stamp is not None and stamp <= last_stamp):
            return None
        if not self.filter.usual_imu(sample):
            return None
        # _arrive, _stamp_check
        self.clock_ns = now
        st.offset_ns = off
        lo = st.offset_min_ns
        if lo is None:
            st.offset_min_ns = st.offset_max_ns = off
        elif off < lo:
            st.offset_min_ns = off
        elif off > st.offset_max_ns:
            st.offset_max_ns = off
        # _gates (gyro and accel fused: their streaks end), the offset, _count
        streak = self._gate_streak
        if streak['gyro'] or streak['accel']:
            streak['gyro'] = streak['accel'] = 0
        self._imu_offset_ns = off
        st.received += 1
        st.accepted += 1
        last_valid = st.last_valid_ns
        if last_valid is None or now - last_valid > self._imu_timeout_ns:
            st.valid_since_ns = now
        st.last_valid_ns = now
        hz = self._imu_hz
        if last_stamp is not None and hz > 0:
            periods = (stamp - last_stamp) * 1e-9 * hz
            if periods > 1.5:
                st.missed += int(round(periods)) - 1
        st.last_stamp_ns = stamp
        return self._assess(stamp, now, 'imu', True, 'ok', [])

    def update_measurement(self, meas: ScalarMeasurement, arrival_ns: int | None = None) -> MonitorOutput:
        """A decoded CAN value. Speed may come as 'wheel_speed' or 'ground_speed': ground speed
        (no wheel slip) is preferred; a wheel speed arriving while a ground speed is fresh is
        processed but not fused (counted as 'superseded')."""
        quantity, raw_stamp = meas.quantity, meas.stamp_ns
        name = _QUANTITY_INPUT.get(quantity, 'slope')
        now = self._arrive(raw_stamp, arrival_ns)
        st = self.inputs[name]
        stamp_int = _stamp_int(raw_stamp)
        if stamp_int is not None:
            off = stamp_int - now
            st.offset_ns = off
            st.offset_min_ns = off if st.offset_min_ns is None else min(st.offset_min_ns, off)
            st.offset_max_ns = off if st.offset_max_ns is None else max(st.offset_max_ns, off)
            if abs(off) > self._window_ns:
                return self._reject(name, st, now, 'stamp_ahead' if off > 0 else 'stamp_behind', raw_stamp)
        stamp = now if stamp_int is None else stamp_int
        if quantity == 'wheel_speed' and self._ground_speed_fresh(now):
            self._count(name, st, True, 'superseded', stamp, now)
            return self._assess(stamp, now, name, True, 'superseded', [])
        ground = quantity == 'ground_speed'
        # wheel speed carries the slip, ground speed not: the filter takes both under their names.
        # CAN values are stamped on the node clock; the filter runs on the IMU's stamps: place
        # the value on the IMU's time line by the IMU's current stamp offset.
        imu_off = self._imu_offset_ns
        if imu_off and stamp_int is not None and stamp_int + imu_off >= 0:
            meas = _new(ScalarMeasurement, (stamp_int + imu_off, quantity, meas.value, getattr(meas, 'variance', None)))
        res = self.filter.update_scalar(meas)
        if res.accepted and ground:
            self._last_ground_speed_ns = now
        self._gates(res)
        # gated: an inconsistency between sensors, not a silent sensor (the consistency status)
        self._count(name, st, res.accepted or res.reason == 'gated', res.reason, stamp, now)
        return self._assess(stamp, now, name, res.accepted, res.reason, [])

    def message_lost(self, name: str, count: int) -> None:
        """Messages of input `name` the transport reports lost (rclpy's message_lost event)."""
        if name in self.inputs and count > 0:
            self.inputs[name].lost += int(count)

    def _ground_speed_fresh(self, now) -> bool:
        last = self._last_ground_speed_ns
        return last is not None and 0 <= now - last <= self._timeout_ns['speed']

    def tick(self, now_ns: int) -> MonitorOutput:
        """Re-evaluate staleness at `now_ns` on the monitor clock (a tick without new data).

        A tick brings no new estimate. While every required input is valid and the level is not
        SENSOR_FAULT it keeps the figures and the level of the last step (the next input step
        judges the next estimate); otherwise (an input went silent, or a fault may end) it
        assesses again, so a silence raises SENSOR_FAULT on the tick that sees it."""
        now = self._arrive(now_ns, now_ns)
        last = self.last
        if last is not None and last.level != Level.SENSOR_FAULT and not self.fault_reason(now):
            out = _new(MonitorOutput, (now, last.level, last.risk, last.estimate, 'tick', True, 'ok', [], now))
            self.last = out
            return out
        return self._assess(now, now, 'tick', True, 'ok', [])

    # ---------------------------------------------------------------- clock
    def _arrive(self, stamp_ns, arrival_ns) -> int:
        """The monitor clock at an input: its arrival time (or its stamp when no arrival is given,
        or the clock when neither is usable). The clock never runs backwards by small steps; a
        large step back is a new time line and shifts every arrival-based time with it."""
        t = arrival_ns if arrival_ns is not None else stamp_ns
        if type(t) is not int or t < 0:           # (the usual stamp is a non-negative int)
            t = _stamp_int(t)
        if t is None:
            return self.clock_ns if self.clock_ns is not None else 0
        if self.clock_ns is None:
            self.clock_ns = t
        elif t < self.clock_ns - CLOCK_JUMP_NS:
            self._shift(t - self.clock_ns)
            self.clock_ns = t
        elif t > self.clock_ns:
            self.clock_ns = t
        return self.clock_ns

    def _shift(self, delta: int) -> None:
        self.clock_jumps += 1
        for st in self.inputs.values():
            for f in ('last_valid_ns', 'valid_since_ns', 'window_start_ns'):
                v = getattr(st, f)
                if v is not None:
                    setattr(st, f, v + delta)
            st.last_stamp_ns = None          # stamps of the old time line
        if self._last_ground_speed_ns is not None:
            self._last_ground_speed_ns += delta
        lm = self.risk.levels
        if lm.since_ns is not None:
            lm.since_ns += delta

    def _stamp_check(self, st, s, now) -> str:
        """'' or why the stamp `s` (``_stamp_int`` of the sample's) is refused before the filter:
        outside the window around the clock, or not after the previous one (a stuck driver or a
        re-sent sample)."""
        if s is None:
            return ''                         # the filter rejects it as invalid
        off = s - now
        st.offset_ns = off
        st.offset_min_ns = off if st.offset_min_ns is None else min(st.offset_min_ns, off)
        st.offset_max_ns = off if st.offset_max_ns is None else max(st.offset_max_ns, off)
        if off > self._window_ns:
            return 'stamp_ahead'
        if -off > self._window_ns:
            return 'stamp_behind'
        if st.last_stamp_ns is not None and s <= st.last_stamp_ns:
            return 'stamp_not_advancing'
        return ''

    # ---------------------------------------------------------------- state
    def _reject(self, name, st, now, reason, stamp_ns) -> MonitorOutput:
        self._count(name, st, False, reason, None, now)
        stamp = _stamp_int(stamp_ns)
        return self._assess(now if stamp is None else stamp, now, name, False, reason, [])

    def _gates(self, res) -> None:
        gated, streak = res.gated, self._gate_streak
        for g in gated:
            if g in self._gate_seen:
                self._gate_seen[g] += 1
                streak[g] += 1
        for g in res.nis_parts:
            if streak.get(g) and g not in gated:      # a streak of this gate ends
                streak[g] = 0

    def _count(self, name, st, alive, reason, stamp, now):
        """Count one sample; `alive`: the sensor delivered a valid reading (fused, gated, or
        re-initialising the filter)."""
        st.received += 1
        if reason in ('ok', 'initialised', 'superseded', 'time_reset'):
            st.accepted += 1
            if reason in ('superseded', 'time_reset'):
                key = 'reset_and_used' if reason == 'time_reset' else reason
                st.reasons[key] = st.reasons.get(key, 0) + 1
        else:
            st.rejected += 1
            st.reasons[reason] = st.reasons.get(reason, 0) + 1
        if not alive:
            return
        if st.last_valid_ns is None or now - st.last_valid_ns > self._timeout_ns[name]:
            st.valid_since_ns = now          # a new run of valid data
        st.last_valid_ns = now
        if stamp is not None:
            hz = self.expected_hz[name]
            if name == 'imu' and st.last_stamp_ns is not None and hz > 0:
                periods = (stamp - st.last_stamp_ns) * 1e-9 * hz
                if periods > 1.5:
                    st.missed += int(round(periods)) - 1
            st.last_stamp_ns = stamp

    def _valid(self, st, timeout_ns, now) -> bool:
        """The rule of a valid input: a valid sample within its timeout, in an unbroken run of
        valid data at least ``recovery_hold_s`` long."""
        last = st.last_valid_ns
        return last is not None and now - last <= timeout_ns and now - st.valid_since_ns >= self._hold_ns

    def _absent(self, name, now) -> str:
        """'' when input `name` is valid at `now`, else why not."""
        st = self.inputs[name]
        if self._valid(st, self._timeout_ns[name], now):
            return ''
        if st.last_valid_ns is None:
            if st.reasons and st.received:
                top = max(st.reasons, key=st.reasons.get)
                return f'{name} has no valid data ({st.received} received, {top})'
            return f'{name} never received'
        age = now - st.last_valid_ns
        if age > self._timeout_ns[name]:
            return f'{name} silent {age * 1e-9:.2f} s'
        valid_for = now - st.valid_since_ns
        return f'{name} recovering: valid for {valid_for * 1e-9:.2f} s of {self._hold_ns * 1e-9:g} s'

    def stale_inputs(self, now_ns: int) -> list:
        """(name, why) of the inputs not valid at `now_ns` (silent, never received, recovering)."""
        return [(n, w) for n in INPUTS if (w := self._absent(n, now_ns))]

    def fault_reason(self, now_ns: int) -> str:
        """'' when every required input is valid at `now_ns` and the estimator initialised, else
        why not (the reasons ``_absent`` gives, joined)."""
        hold = self._hold_ns
        for st, timeout in self._required_states:      # the usual step: all valid (``_valid``), no text built
            last = st.last_valid_ns
            if last is None or now_ns - last > timeout or now_ns - st.valid_since_ns < hold:
                break
        else:
            if self.filter.initialised:
                return ''
        missing = [w for n in self._required_inputs if (w := self._absent(n, now_ns))]
        if not self.filter.initialised:
            missing.append('estimator not initialised')
        return '; '.join(missing)

    def _assess(self, stamp, now, source, accepted, reason, events) -> MonitorOutput:
        fault = self.fault_reason(now)
        est = self.filter.state()
        last = self.last
        old = last.level if last is not None else None      # the level machine's level before this step
        assessor = self.risk
        if fault:
            risk = assessor.assess(now, 0.0, 0.0, 0.0, 0.0, fault=True, fault_reason=fault)
        elif assessor.geo3d is None:        # the planar tipping line: its step straight away
            risk = assessor.planar(now, *_planar_args(est))
        else:
            risk = assessor.assess(now, *_risk_args(est))
        if old is not None and risk.level != old:
            self.level_changes.append((now, old, risk.level))
            events.append(f'level {old.name} -> {risk.level.name}')
        out = _new(MonitorOutput, (stamp, risk.level, risk, est, source, accepted, reason, events, now))
        self.last = out
        return out

    # ---------------------------------------------------------------- diagnostics
    def counts(self) -> dict:
        """Per input: received = processed + rejected; lost (transport) and missed (stamp gaps)
        never arrived."""
        return {n: {'received': s.received, 'processed': s.accepted, 'rejected': s.rejected,
                    'lost': s.lost, 'missed': s.missed, 'reasons': dict(s.reasons)}
                for n, s in self.inputs.items()}

    def diagnostics(self, now_ns: int, node: str = 'rollover_monitor') -> list:
        """The statuses of the monitor at `now_ns` (monitor clock). Each report restarts the
        'since the last report' figures (new rejections, losses, stamp offset extremes)."""
        hw = self.settings.hardware_id
        pol = self.settings.inputs
        out = []
        labels = {'imu': 'imu', 'speed': 'can speed', 'slope': 'can slope'}
        for name, st in self.inputs.items():
            self._rate(st, now_ns)
            values = {'received': st.received, 'processed': st.accepted, 'rejected': st.rejected,
                      'lost': st.lost, 'missed_by_stamp_gaps': st.missed,
                      'required': self.required[name], 'timeout_s': self.timeouts[name],
                      'expected_rate_hz': f'{self.expected_hz[name]:g}',
                      'rate_hz': 'unknown' if st.rate_hz is None else f'{st.rate_hz:.1f}'}
            values.update({f'rejected_{k}': v for k, v in st.reasons.items() if v})
            if name == 'imu':
                fc = self.filter.counters      # REP-145: covariance[0] = -1, reading not provided
                values.update({'disregarded_gyro': fc.get('gyro_disregarded', 0),
                               'disregarded_accel': fc.get('accel_disregarded', 0)})
            if st.offset_ns is not None:
                values['stamp_offset_s'] = f'{st.offset_ns * 1e-9:.4f}'
            if st.offset_min_ns is not None:
                values.update({'stamp_offset_min_s': f'{st.offset_min_ns * 1e-9:.4f}',
                               'stamp_offset_max_s': f'{st.offset_max_ns * 1e-9:.4f}'})
            worst_off = max((abs(v) for v in (st.offset_min_ns, st.offset_max_ns) if v is not None), default=0)
            new_rejects = st.rejected - st.reported_rejected
            loss = st.lost + st.missed
            new_loss = loss - st.reported_loss
            new_received = st.received - st.reported_received
            st.reported_rejected, st.reported_loss, st.reported_received = st.rejected, loss, st.received
            st.offset_min_ns = st.offset_max_ns = None
            values['age_s'] = 'inf' if st.last_valid_ns is None else f'{(now_ns - st.last_valid_ns) * 1e-9:.3f}'
            absent = self._absent(name, now_ns)
            rate_low = (st.rate_hz is not None and self.expected_hz[name] > 0
                        and st.rate_hz < pol.min_rate_fraction * self.expected_hz[name])
            warn = []
            if worst_off > pol.stamp_offset_warn_s * 1e9:
                warn.append(f'stamps up to {worst_off * 1e-9:.3f} s off the clock (bound {pol.stamp_offset_warn_s:g} s)')
            if new_loss and new_loss > pol.max_loss_fraction * (new_loss + new_received):
                warn.append(f'{new_loss} messages lost since the last report')
            if rate_low:
                warn.append(f'rate {st.rate_hz:.1f} Hz below {pol.min_rate_fraction:g} x the expected '
                            f'{self.expected_hz[name]:g} Hz')
            if new_rejects:
                warn.append(f'{new_rejects} samples rejected since the last report')
            if absent:
                # A silent input is an ERROR (WARN when optional); STALE is the aggregator's word.
                level, msg = (DIAG_ERROR if self.required[name] else DIAG_WARN), '; '.join([absent, *warn])
            elif warn:
                level, msg = DIAG_WARN, '; '.join(warn)
            else:
                level, msg = DIAG_OK, 'ok'
            out.append(Diagnostic(f'{node}: {labels[name]}', level, msg, hw, diagnostic_strings(values)))
        out.append(self._consistency_diagnostic(node))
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
        consistency = self.filter.consistency()
        ev.update(consistency)
        if not est.initialised:
            e_level, e_msg = DIAG_ERROR, 'not initialised: waiting for valid IMU data'
        elif self.time_resets:
            e_level, e_msg = DIAG_WARN, f'{self.time_resets} resets on a new time line or gaps'
        elif consistency['inconsistent']:
            e_level, e_msg = DIAG_WARN, f'inputs disagree: {consistency["inconsistent"]}'
        else:
            e_level, e_msg = DIAG_OK, 'ok'
        out.append(Diagnostic(f'{node}: estimator', e_level, e_msg, hw, diagnostic_strings(ev)))
        out.append(self.risk_diagnostic(now_ns, node))
        return out

    def _rate(self, st, now_ns) -> None:
        """Arrival rate over windows of at least 1 s (like diagnostic_updater's FrequencyStatus)."""
        if st.window_start_ns is None or now_ns < st.window_start_ns:
            st.window_start_ns, st.window_received = now_ns, st.received
            return
        span = now_ns - st.window_start_ns
        if span >= _RATE_WINDOW_NS:
            st.rate_hz = (st.received - st.window_received) / (span * 1e-9)
            st.window_start_ns, st.window_received = now_ns, st.received

    def _consistency_diagnostic(self, node) -> Diagnostic:
        """Measurements the filter's gate rejected: the sensors disagree (wheel slip in a turn, a
        bump, vibration). Not a fault: the sensors are alive."""
        seen = self._gate_seen
        new = {g: seen[g] - self._gate_reported.get(g, 0) for g in _GATES}
        self._gate_reported = dict(seen)
        values = {f'gated_{g}': seen[g] for g in _GATES}
        values.update({f'gated_streak_{g}': self._gate_streak[g] for g in _GATES})
        recov = self.filter.counters
        values.update({f'gate_recovered_{g}': recov.get(f'{g}_gate_recovered', 0) for g in _GATES})
        fresh = {g: n for g, n in new.items() if n}
        if fresh:
            level = DIAG_WARN
            msg = ('sensors disagree: gated ' + ', '.join(f'{g} {n}' for g, n in fresh.items())
                   + ' since the last report (slip, bump or vibration)')
        else:
            level, msg = DIAG_OK, 'ok'
        return Diagnostic(f'{node}: consistency', level, msg, self.settings.hardware_id,
                          diagnostic_strings(values))

    def risk_diagnostic(self, now_ns: int, node: str = 'rollover_monitor') -> Diagnostic:
        hw = self.settings.hardware_id
        r = self.last.risk if self.last else None
        if r is None:
            return Diagnostic(f'{node}: rollover risk', DIAG_ERROR, 'SENSOR_FAULT: no input yet', hw,
                              {'level': 'SENSOR_FAULT'})
        level = {Level.OK: DIAG_OK, Level.CAUTION: DIAG_WARN, Level.WARNING: DIAG_WARN,
                 Level.DANGER: DIAG_ERROR, Level.SENSOR_FAULT: DIAG_ERROR}[r.level]
        fault = self.fault_reason(now_ns)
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


_RISK_ARGS = ('roll', 'roll_rate', 'speed', 'yaw_rate', 'fault', 'fault_reason', 'pitch', 'pitch_rate',
              'long_accel', 'roll_std', 'speed_std')     # RiskAssessor.assess's order, after the stamp


def _planar_args(est: Estimate) -> tuple:
    """The arguments of ``RiskAssessor.planar`` (after the stamp) from an initialised estimate:
    the Euler roll rate where finite, unknown pitch terms as 0."""
    rr, p, a = est.roll_angle_rate, est.pitch, est.long_accel
    return (est.roll, rr if math.isfinite(rr) else est.roll_rate, est.speed, est.yaw_rate,
            p if math.isfinite(p) else 0.0, a if math.isfinite(a) else 0.0, est.roll_std)


def _risk_args(est: Estimate) -> tuple:
    """The positional arguments of ``RiskAssessor.assess`` (after the stamp) from an initialised
    estimate: those of ``_planar_args``, the pitch rate (0 when unknown) and no fault."""
    roll, rr, v, r, p, a, roll_std = _planar_args(est)
    q = est.pitch_rate
    return roll, rr, v, r, False, '', p, q if math.isfinite(q) else 0.0, a, roll_std, est.speed_std


def risk_inputs(est: Estimate) -> dict:
    """The figures ``RiskAssessor.assess`` takes from an initialised estimate, by name."""
    d = dict(zip(_RISK_ARGS, _risk_args(est)))
    del d['fault'], d['fault_reason']
    return d


def diagnostic_strings(values: dict) -> dict:
    """KeyValue strings of a diagnostic: booleans as true/false, everything else str()."""
    return {k: (str(v).lower() if isinstance(v, bool) else str(v)) for k, v in values.items()}
