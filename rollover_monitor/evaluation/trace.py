"""A recording driven through the monitor core, kept as arrays: what every method is scored on.

``record_trace`` feeds a time-ordered stream of inputs to ``Monitor`` (a clock tick every
``tick_ns`` of recording time, as ``rollover-monitor replay`` does) and keeps, after every IMU
sample, the fused state and the monitor's figures. Baselines read the same fused state, so every
method sees the same sensors, filter and timing; only the alarm rule differs.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from rollover_monitor.monitor import Monitor
from rollover_monitor.risk.levels import Level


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

    def save(self, path) -> None:
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path) -> 'Trace':
        with np.load(path) as z:
            return cls(**{f.name: z[f.name] for f in fields(cls)})


def record_trace(monitor: Monitor, events, tick_ns: int, t0_ns: int) -> Trace:
    """``events``: iterable of (stamp_ns, 'imu' | 'meas', ImuSample | ScalarMeasurement), time-ordered."""
    cols = {f.name: [] for f in fields(Trace)}
    next_tick = None
    for stamp, kind, item in events:
        if next_tick is None:
            next_tick = -(-stamp // tick_ns) * tick_ns
        while next_tick <= stamp:
            monitor.tick(next_tick)
            next_tick += tick_ns
        if kind != 'imu':
            monitor.update_measurement(item)
            continue
        out = monitor.update_imu(item)
        e, r = out.estimate, out.risk
        rate = e.roll_angle_rate if np.isfinite(e.roll_angle_rate) else e.roll_rate
        for key, v in (('t_s', (out.stamp_ns - t0_ns) * 1e-9), ('roll', e.roll), ('pitch', e.pitch),
                       ('roll_rate', rate), ('yaw_rate', e.yaw_rate), ('speed', e.speed), ('level', int(out.level)),
                       ('margin_deg', r.static_margin_deg), ('ttr_s', r.time_to_rollover_s),
                       ('energy_margin', r.energy_margin_j), ('ttp_s', r.time_to_pnr_s),
                       ('valid', out.level != Level.SENSOR_FAULT)):
            cols[key].append(v)
    arrays = {k: np.asarray(v, dtype=np.float64 if k == 't_s' else (bool if k == 'valid' else np.float32))
              for k, v in cols.items()}
    arrays['level'] = arrays['level'].astype(np.int8)
    return Trace(**arrays)
