"""A recording driven through the monitor, kept as arrays: what every method is scored on.

Two stages, so that the warning logic can be scored again without replaying the filter:

* ``record_estimates`` feeds a time-ordered stream of inputs to ``Monitor`` (a clock tick every
  ``tick_ns`` of recording time, as ``rollover-monitor replay`` does) and keeps, at every step,
  the monitor clock, whether the step was a SENSOR_FAULT and the arguments the monitor gave
  ``RiskAssessor.assess`` (``monitor.risk_inputs``): an ``EstimateLog``. It depends on the
  estimator only.
* ``assess_log`` runs a fresh ``RiskAssessor`` over that log, call for call as the monitor
  does, and keeps the IMU steps: the fused state and the monitor's figures and level (a
  ``Trace``). Baselines read the same fused state, so every method sees the same sensors,
  filter and timing; only the alarm rule differs.

The two stages together give what the monitor itself publishes, except after a clock jump
(a looping player), which shifts the level machine's hold in the monitor and not here.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from rollover_monitor.monitor import Monitor, risk_inputs
from rollover_monitor.risk.assess import RiskAssessor
from rollover_monitor.risk.levels import Level

_INPUTS = ('roll', 'roll_rate', 'speed', 'yaw_rate', 'pitch', 'pitch_rate', 'long_accel', 'roll_std', 'speed_std')


@dataclass
class EstimateLog:
    clock_ns: np.ndarray     # int64, the monitor clock of every step (the stamp the risk sees)
    stamp_ns: np.ndarray     # int64, header stamp of the step's input
    imu: np.ndarray          # bool: the step was an IMU sample
    fault: np.ndarray        # bool: SENSOR_FAULT at this step (no figures)
    roll: np.ndarray
    roll_rate: np.ndarray
    speed: np.ndarray
    yaw_rate: np.ndarray
    pitch: np.ndarray
    pitch_rate: np.ndarray
    long_accel: np.ndarray
    roll_std: np.ndarray
    speed_std: np.ndarray

    def save(self, path) -> None:
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path) -> 'EstimateLog':
        with np.load(path) as z:
            return cls(**{f.name: z[f.name] for f in fields(cls)})


@dataclass
class Trace:
    t_s: np.ndarray          # s from the label's t0
    roll: np.ndarray
    pitch: np.ndarray
    roll_rate: np.ndarray
    yaw_rate: np.ndarray
    speed: np.ndarray
    level: np.ndarray        # published level (int)
    margin_deg: np.ndarray   # static margin
    ttr_s: np.ndarray        # time to rollover (pendulum)
    energy_margin: np.ndarray
    ttp_s: np.ndarray        # predicted time to the point of no return
    valid: np.ndarray        # not SENSOR_FAULT
    roll_std: np.ndarray = None      # estimator standard deviations (rad, m/s)
    speed_std: np.ndarray = None

    def save(self, path) -> None:
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path) -> 'Trace':
        with np.load(path) as z:
            return cls(**{f.name: z[f.name] for f in fields(cls)})


def record_estimates(monitor: Monitor, events, tick_ns: int) -> EstimateLog:
    """``events``: iterable of (stamp_ns, 'imu' | 'meas', ImuSample | ScalarMeasurement), time-ordered.
    The estimate is kept at faults too (NaN before the filter starts): the baselines read it."""
    rows = []
    next_tick = None

    def keep(out, imu):
        fault = out.level == Level.SENSOR_FAULT
        args = risk_inputs(out.estimate) if out.estimate.initialised else dict.fromkeys(_INPUTS, np.nan)
        rows.append((out.clock_ns, out.stamp_ns, imu, fault, *(args[k] for k in _INPUTS)))

    for stamp, kind, item in events:
        if next_tick is None:
            next_tick = -(-stamp // tick_ns) * tick_ns
        while next_tick <= stamp:
            keep(monitor.tick(next_tick), False)
            next_tick += tick_ns
        if kind != 'imu':
            keep(monitor.update_measurement(item), False)
        else:
            keep(monitor.update_imu(item), True)
    cols = list(zip(*rows)) if rows else [()] * (4 + len(_INPUTS))
    names = [f.name for f in fields(EstimateLog)]
    arrays = {}
    for name, col in zip(names, cols):
        dtype = np.int64 if name.endswith('_ns') else (bool if name in ('imu', 'fault') else np.float64)
        arrays[name] = np.asarray(col, dtype=dtype)
    return EstimateLog(**arrays)


def assess_log(log: EstimateLog, assessor: RiskAssessor, t0_ns: int) -> Trace:
    """The monitor's figures at every step of ``log`` (a fresh ``assessor``), kept at the IMU steps."""
    cols = {f.name: [] for f in fields(Trace)}
    inputs = [getattr(log, k).tolist() for k in _INPUTS]
    clock, stamp, imu, fault = log.clock_ns.tolist(), log.stamp_ns.tolist(), log.imu.tolist(), log.fault.tolist()
    for i in range(len(clock)):
        if fault[i]:
            r = assessor.assess(clock[i], 0.0, 0.0, 0.0, 0.0, fault=True)
        else:
            r = assessor.assess(clock[i], **{k: inputs[j][i] for j, k in enumerate(_INPUTS)})
        if not imu[i]:
            continue
        for key, v in (('t_s', (stamp[i] - t0_ns) * 1e-9), ('level', int(r.level)),
                       ('margin_deg', r.static_margin_deg), ('ttr_s', r.time_to_rollover_s),
                       ('energy_margin', r.energy_margin_j), ('ttp_s', r.time_to_pnr_s),
                       ('valid', r.level != Level.SENSOR_FAULT)):
            cols[key].append(v)
    keep = log.imu
    for k in ('roll', 'pitch', 'roll_rate', 'yaw_rate', 'speed', 'roll_std', 'speed_std'):
        cols[k] = getattr(log, k)[keep]
    arrays = {k: np.asarray(v, dtype=np.float64 if k == 't_s' else (bool if k == 'valid' else np.float32))
              for k, v in cols.items()}
    arrays['level'] = arrays['level'].astype(np.int8)
    return Trace(**arrays)
