"""Replay a field recording through the monitor core and compare its estimate with the truth.

    .venv/bin/python validation/mujoco_field/accuracy.py [field|short ...] [--plot docs/img/field_estimate.png]
    .venv/bin/python validation/mujoco_field/accuracy.py fieldwork_roll_a --bags bags/scenarios

The bag's /imu/data and the candump log's J1939 frames (decoded by the project's decoder) are
merged by stamp and given to ``rollover_monitor.monitor.Monitor`` with the default parameters of
``config/monitor.yaml``, with a clock tick every 20 ms of recording time, as ``rollover-monitor
replay BAG --can LOG`` does. After every IMU sample the estimate (roll, pitch, speed), the level
and the filter's streak counters are kept; the truth (``<name>_truth.npz``, never given to the
monitor) is interpolated at those stamps. Printed: RMS and maximum error of roll and pitch (deg)
after the first 5 s, levels reached, SENSOR_FAULT samples after start-up, filter counters, the
time-averaged NIS of each input.
"""
from __future__ import annotations

import argparse
import heapq
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from rollover_monitor import conversions, topics  # noqa: E402
from rollover_monitor.can.decode import J1939Decoder  # noqa: E402
from rollover_monitor.canbus.logs import read_log  # noqa: E402
from rollover_monitor.monitor import Monitor  # noqa: E402
from rollover_monitor.recordings.bag import BagReader  # noqa: E402
from rollover_monitor.recordings.schedule import tick_period_s  # noqa: E402
from rollover_monitor.risk.levels import Level  # noqa: E402
from rollover_monitor.settings import build_settings, load_params_file  # noqa: E402
from rollover_monitor.tractor import load_tractor  # noqa: E402

BAGS = REPO / 'bags' / 'field'
SETTLE_S = 5.0


@dataclass
class Run:
    name: str
    t_s: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    speed: np.ndarray
    level: np.ndarray
    truth: dict
    counters: dict
    nis: dict = field(default_factory=dict)
    monitor: Monitor | None = None
    until_s: float = math.inf      # errors up to here (a labelled recording's point of no return)

    def truth_at(self, key):
        return np.interp(self.t_s, self.truth['t_s'], self.truth[key])

    def errors_deg(self, key):
        est = getattr(self, key)
        keep = (self.t_s >= SETTLE_S) & (self.t_s <= self.until_s)
        return np.degrees(est[keep] - self.truth_at(key)[keep])

    def figures(self) -> dict:
        out = {}
        for key in ('roll', 'pitch'):
            e = self.errors_deg(key)
            out[f'{key}_rms_deg'] = float(np.sqrt(np.mean(e ** 2)))
            out[f'{key}_max_deg'] = float(np.max(np.abs(e)))
        keep = (self.t_s >= SETTLE_S) & (self.t_s <= self.until_s)
        out['speed_rms_m_s'] = float(np.sqrt(np.mean((self.speed[keep] - self.truth_at('speed')[keep]) ** 2)))
        lv = self.level[keep]
        out['max_level'] = Level(int(lv.max())).name
        out['sensor_fault_samples'] = int(np.sum(lv == int(Level.SENSOR_FAULT)))
        out['warning_samples'] = int(np.sum((lv == int(Level.WARNING)) | (lv == int(Level.DANGER))))
        return out


def _settings():
    values = load_params_file(REPO / 'config' / 'monitor.yaml')
    return values, build_settings(values)


def replay(name: str, bags: Path = BAGS, probe=None) -> Run:
    """Feed recording ``name`` to a Monitor (see module docstring); ``probe(t_s, output, monitor)``
    is called after every IMU sample when given."""
    values, settings = _settings()
    tractor = load_tractor(REPO / 'config' / 'thesis_tractor.yaml')
    mon = Monitor(tractor, settings)
    tick_ns = int(round(tick_period_s(settings.inputs) * 1e9))
    reader = BagReader(bags / name)
    decoder = J1939Decoder()

    def bag_stream():
        for k, m in enumerate(reader.messages()):
            if m.topic == topics.IMU:
                msg = reader.deserialize(m.raw, m.msgtype)
                yield (conversions.stamp_ns_of(msg), 0, k, 'imu', msg)

    def can_stream():
        k = 0
        for frame in read_log(bags / f'{name}_can.log'):
            for topic, msgtype, st, flds in conversions.can_value_messages(
                    decoder.decode(frame[0], frame[1], frame[2], frame[3])):
                k += 1
                yield (st, 1, k, topic, flds)

    kinds = conversions.TOPIC_KINDS          # the node's: slope, wheel_speed, ground_speed
    from rollover_monitor.recordings import bagmsg
    t, roll, pitch, speed, level = [], [], [], [], []
    next_tick = None
    t0 = None
    try:
        for key, _src, _k, kind, item in heapq.merge(bag_stream(), can_stream()):
            if next_tick is None:
                next_tick = -(-key // tick_ns) * tick_ns
                t0 = key
            while next_tick <= key:
                mon.tick(next_tick)
                next_tick += tick_ns
            if kind == 'imu':
                out = mon.update_imu(conversions.imu_sample(item))
                e = out.estimate
                t.append((out.stamp_ns - t0) * 1e-9)
                roll.append(e.roll)
                pitch.append(e.pitch)
                speed.append(e.speed)
                level.append(int(out.level))
                if probe is not None:
                    probe(t[-1], out, mon)
            else:
                msg = bagmsg.build(topics.INPUT_TOPICS[kind], item)
                for meas in conversions.input_measurements(kinds[kind], msg):
                    mon.update_measurement(meas)
    finally:
        reader.close()
    with np.load(bags / f'{name}_truth.npz') as z:
        truth = {k: np.asarray(z[k], dtype=float) for k in z.files if k != 't0_ns'}
        truth_t0 = int(z['t0_ns'])
    truth['t_s'] = truth['t_s'] - (t0 - truth_t0) * 1e-9
    f = mon.filter
    nis = dict(getattr(f, 'nis_means', lambda: {})())
    until = math.inf
    label = bags / f'{name}.label.json'
    if label.is_file():                      # a scenario recording: errors up to its PNR
        pnr = json.loads(label.read_text()).get('pnr_time_s')
        until = math.inf if pnr is None else float(pnr)
    return Run(name, np.asarray(t), np.asarray(roll), np.asarray(pitch), np.asarray(speed),
               np.asarray(level), truth, dict(f.counters), nis, mon, until)


def plot(runs, path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2 * len(runs), 1, figsize=(11, 3.2 * 2 * len(runs)), sharex=False)
    axes = np.atleast_1d(axes)
    for j, run in enumerate(runs):
        for i, key in enumerate(('roll', 'pitch')):
            ax = axes[2 * j + i]
            step = max(1, len(run.t_s) // 20000)
            ax.plot(run.t_s[::step], np.degrees(run.truth_at(key))[::step], color='k', lw=1.4, label='truth (MuJoCo)')
            ax.plot(run.t_s[::step], np.degrees(getattr(run, key))[::step], color='tab:red', lw=0.8,
                    label='estimate (EKF)')
            e = run.errors_deg(key)
            ax.set_title(f'{run.name}: {key}, RMS error {np.sqrt(np.mean(e ** 2)):.2f} deg, '
                         f'max {np.max(np.abs(e)):.2f} deg', fontsize=10)
            ax.set_ylabel(f'{key} (deg)')
            ax.grid(alpha=0.3)
            ax.legend(loc='upper right', fontsize=8)
        axes[2 * j + 1].set_xlabel('time (s)')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('names', nargs='*', default=['field', 'short'])
    p.add_argument('--plot', type=Path, help='write estimate-vs-truth plot here')
    p.add_argument('--bags', type=Path, default=BAGS, help='directory of the recordings (default bags/field; '
                   'bags/scenarios for the warning-quality set: errors up to a labelled point of no return)')
    a = p.parse_args(argv)
    runs = []
    for name in a.names:
        run = replay(name, a.bags)
        runs.append(run)
        fig = run.figures()
        print(f'{name}: ' + ', '.join(f'{k} {v:.2f}' if isinstance(v, float) else f'{k} {v}' for k, v in fig.items()))
        interesting = {k: v for k, v in run.counters.items() if v and ('rejected' in k or 'recovered' in k
                                                                      or 'streak' in k or 'slip' in k)}
        print(f'  filter: {interesting}')
        if run.nis:
            print('  mean NIS: ' + ', '.join(f'{k} {v:.2f}' for k, v in run.nis.items()))
    if a.plot:
        print(f'plot: {plot(runs, a.plot)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
