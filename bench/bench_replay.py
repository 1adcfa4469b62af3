"""Benchmark: replay throughput (messages/s) next to the raw rosbags read + deserialise rate of the
same bag (the ceiling of any offline replay), and where the replay's time goes.

The ratio is measured in ``--rounds`` rounds (default 5, always odd), each the ceiling then the
replay, one after the other: this VM's speed changes by up to a factor of two, sometimes within
minutes, so every round's ratio is printed and the median is the figure. The breakdown comes
from one more replay with every part wrapped in a timer (the wrappers add about a microsecond
per call, so that replay is a little slower than the plain rounds).

The bag (written once into a temporary directory) is a long synthetic drive on a side slope:
``--seconds`` x 200 Hz IMU (default 250 s = 50,000 IMU messages) + 10 Hz CAN slope + 20 Hz wheel
speed. The ceiling is ``AnyReader.messages()`` + ``deserialize()`` over every message. The replay
is ``rollover_monitor.recordings.replay.replay`` with its defaults (the state at output_rate_hz,
level and stop on change, diagnostics, report plots, summary), timed end to end.

Its parts are timed by wrapping the functions that do them. From ``WRITER_PROCESS_MIN_MESSAGES``
messages (the default bag has more) the replay writes the output bag and draws the report in a
helper process (two of the six figures, about half of the drawing, in a child it forks), and the
helper also reads the input bag (in a thread, sending the replay the decoded events without the
bytes), which wrappers here cannot see: the replay's process then shows what it spends queueing
records for the helper (pickling, the pipe) and waiting for it at the end, the rest of it is
receiving the events, the conversions and the loop, and the helper's own figures (its CPU
seconds, the wall seconds of its reading thread (paced by the replay), its writes, its close and
its report; ``ReplayResult.helper``) are listed apart, beside the replay's time, not inside it. The CPU ratio counts the CPU seconds
of the replay's process, the helper's and its figure child's.

Then the bound of everything but the monitor: the monitor's steps of one more replay are
captured (each ``Pipeline.imu`` / ``measurement`` / ``tick`` result, in order) and given
ready-made to three more replays, each after a ceiling of its own: the reading, the
conversions, the loop, the output bag and the report, with a monitor that costs nothing. No
replay's monitor can beat it, so the floor is out of reach of any monitor when this ratio is
near it.

Last, the cost of reading one IMU message both ways over every IMU message of the bag: straight
from its bytes (``bagmsg.imu_sample_of_cdr``, the replay's path) and with rosbags' deserialiser
and ``conversions.imu_sample``.
``--writer-process no`` replays with the in-process writer instead, for comparison.

The first two rounds' replays are checked to give a byte-identical summary.json and identical
output-bag messages. Acceptance: ratio >= 0.25 (goal 0.5).

    .venv/bin/python bench/bench_replay.py [--seconds 250] [--storage mcap|sqlite3] [--writer-process auto|yes|no]
"""
from __future__ import annotations

import argparse
import math
import platform
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import os  # noqa: E402

os.environ.setdefault('MPLBACKEND', 'Agg')

from rosbags.highlevel import AnyReader  # noqa: E402

from rollover_monitor.monitor import Monitor  # noqa: E402
from rollover_monitor.paths import default_tractor_file  # noqa: E402
from rollover_monitor.pipeline import Pipeline  # noqa: E402
from rollover_monitor.recordings import bagmsg, synthetic  # noqa: E402
from rollover_monitor.recordings import replay as replay_mod  # noqa: E402
from rollover_monitor.recordings.bag import BagWriter  # noqa: E402
from rollover_monitor.recordings.output_process import OutputProcess  # noqa: E402
from rollover_monitor.recordings.schedule import OutputSchedule  # noqa: E402
from rollover_monitor.tractor import load_tractor  # noqa: E402


def drive_profile(t):
    """Roll (rad) and rate: 8 deg side slope with slow 6 deg waves and a little texture."""
    roll = math.radians(8.0 + 6.0 * math.sin(2 * math.pi * t / 30.0) + 0.5 * math.sin(2 * math.pi * 1.3 * t))
    rate = math.radians(6.0 * 2 * math.pi / 30.0 * math.cos(2 * math.pi * t / 30.0)
                        + 0.5 * 2 * math.pi * 1.3 * math.cos(2 * math.pi * 1.3 * t))
    return roll, rate


def write_bench_bag(path, seconds, storage):
    msgs = synthetic.tip_messages(seconds, imu_rate=200.0, profile=drive_profile, speed=2.0)
    synthetic.write_bag(path, msgs, storage=storage)
    return len(msgs), sum(1 for m in msgs if m[0] == '/imu/data')


def ceiling(path):
    t0, c0 = time.perf_counter(), time.process_time()
    n = 0
    with AnyReader([Path(path)], default_typestore=bagmsg.typestore()) as r:
        for conn, _t, raw in r.messages():
            r.deserialize(raw, conn.msgtype)
            n += 1
    return n, time.perf_counter() - t0, time.process_time() - c0


class Timers:
    def __init__(self):
        self.t = defaultdict(float)
        self.n = defaultdict(int)
        self._undo = []

    def wrap(self, owner, name, key):
        fn = getattr(owner, name)
        t, n = self.t, self.n
        perf = time.perf_counter

        def timed(*a, **k):
            t0 = perf()
            try:
                return fn(*a, **k)
            finally:
                t[key] += perf() - t0
                n[key] += 1
        setattr(owner, name, timed)
        self._undo.append((owner, name, fn))

    def restore(self):
        for owner, name, fn in reversed(self._undo):
            setattr(owner, name, fn)


def imu_read_costs(path):
    """(us per IMU message read from its bytes, us with rosbags' deserialiser + the conversion)."""
    from rollover_monitor import conversions
    with AnyReader([Path(path)], default_typestore=bagmsg.typestore()) as r:
        raws = [bytes(raw) for c, _t, raw in r.messages() if c.msgtype == 'sensor_msgs/msg/Imu']
        perf = time.perf_counter
        t0 = perf()
        for raw in raws:
            bagmsg.imu_sample_of_cdr(raw)
        t1 = perf()
        for raw in raws:
            conversions.imu_sample(r.deserialize(raw, 'sensor_msgs/msg/Imu'))
        t2 = perf()
    return (t1 - t0) / len(raws) * 1e6, (t2 - t1) / len(raws) * 1e6, len(raws)


def ready_made_bound(bag, tmp, tractor, writer_process, rounds=3):
    """The replay with every monitor step given ready-made (captured from a replay first), each
    round after its own ceiling; prints the rounds and the median ratio."""
    names = ('imu', 'measurement', 'tick')
    real = {n: getattr(Pipeline, n) for n in names}
    steps = []
    given_steps = iter(())

    def capturing(fn):
        def step(self, *a, **k):
            s = fn(self, *a, **k)
            steps.append(s)
            return s
        return step

    def given(self, *a, **k):
        return next(given_steps)

    try:
        for n in names:
            setattr(Pipeline, n, capturing(real[n]))
        replay_mod.replay(bag, tmp / 'captured', tractor=tractor, writer_process=writer_process)
        for n in names:
            setattr(Pipeline, n, given)
        ratios = []
        for k in range(rounds):
            n_ceil, t_ceil, _cpu = ceiling(bag)
            given_steps = iter(steps)
            t0 = time.perf_counter()
            res = replay_mod.replay(bag, tmp / f'ready_made{k}', tractor=tractor, writer_process=writer_process)
            t = time.perf_counter() - t0
            ratios.append((res.messages / t) / (n_ceil / t_ceil))
            print(f'  ready-made round {k + 1}: ceiling {t_ceil:.2f} s, replay {t:.2f} s: ratio {ratios[-1]:.3f}')
    finally:
        for n in names:
            setattr(Pipeline, n, real[n])
    med = sorted(ratios)[len(ratios) // 2]
    print(f'the bound without the monitor (its {len(steps):,} steps given ready-made), median of {rounds} rounds: '
          f'ratio {med:.3f}')


def _bag_messages(path):
    with AnyReader([Path(path)], default_typestore=bagmsg.typestore()) as r:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=250.0, help='recording length (200 Hz IMU), default 250 s')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--rounds', type=int, default=5, help='alternated rounds of ceiling + replay (median), default 5')
    ap.add_argument('--writer-process', choices=('auto', 'yes', 'no'), default='auto',
                    help='output bag in a helper process: auto (the replay\'s default), yes, no')
    args = ap.parse_args(argv)
    writer_process = {'auto': None, 'yes': True, 'no': False}[args.writer_process]
    tractor = load_tractor(default_tractor_file())
    with tempfile.TemporaryDirectory(prefix='bench_replay_') as tmp:
        bag = Path(tmp) / 'bag'
        t0 = time.perf_counter()
        n_msgs, n_imu = write_bench_bag(bag, args.seconds, args.storage)
        t_write = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in bag.iterdir())
        print(f'rollover_monitor replay benchmark - Python {platform.python_version()} on {platform.machine()}, '
              f'{platform.node()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}')
        print(f'bag: {n_msgs:,} messages ({n_imu:,} IMU at 200 Hz, {args.seconds:g} s), {args.storage}, '
              f'{size / 1e6:.1f} MB (written in {t_write:.1f} s)')

        rounds = []
        n_rounds = max(args.rounds, 3) | 1          # odd, so that the median is one round's
        for k in range(n_rounds):
            n_ceil, t_ceil, cpu_ceil = ceiling(bag)
            t0, c0 = time.perf_counter(), time.process_time()
            res = replay_mod.replay(bag, Path(tmp) / f'round{k}', tractor=tractor, writer_process=writer_process)
            t_replay, cpu_replay = time.perf_counter() - t0, time.process_time() - c0
            helper_cpu = res.helper['cpu_s'] + res.helper['report_child_cpu_s'] if res.helper else 0.0
            cpu_all = cpu_replay + helper_cpu
            rounds.append(dict(rate_ceil=n_ceil / t_ceil, cpu_rate_ceil=n_ceil / cpu_ceil, t_replay=t_replay,
                               rate=res.messages / t_replay, cpu_rate=res.messages / cpu_all,
                               ratio=(res.messages / t_replay) / (n_ceil / t_ceil),
                               cpu_ratio=(res.messages / cpu_all) / (n_ceil / cpu_ceil), res=res,
                               cpu_replay=cpu_replay))
            r = rounds[-1]
            print(f'round {k + 1}: ceiling {r["rate_ceil"]:9,.0f} msg/s ({t_ceil:.2f} s), replay {r["rate"]:7,.0f} msg/s '
                  f'({t_replay:.2f} s): ratio {r["ratio"]:.3f} (CPU {r["cpu_ratio"]:.3f}), load {os.getloadavg()[0]:.1f}')
        med = sorted(rounds, key=lambda r: r['ratio'])[len(rounds) // 2]
        res, helper = med['res'], med['res'].helper
        print(f'ceiling: rosbags read + deserialise      {med["rate_ceil"]:10,.0f} msg/s  '
              f'({med["cpu_rate_ceil"]:,.0f} msg per CPU second)   [the median round]')
        print(f'replay: monitor + all outputs + report   {med["rate"]:10,.0f} msg/s  ({med["t_replay"]:.2f} s, '
              f'{sum(res.summary["outputs"].values()):,} output messages)')
        ratio = med['ratio']
        each = ', '.join(f'{r["ratio"]:.3f}' for r in rounds)
        print(f'ratio replay / ceiling, median of {len(rounds)} rounds: {ratio:.3f}   '
              f'({"meets" if ratio >= 0.25 else "MISSES"} the 0.25 floor; goal 0.5 {"met" if ratio >= 0.5 else "not met"}; '
              f'rounds {each})')
        both = (f'; replay {med["cpu_replay"]:.2f} s + helper {helper["cpu_s"]:.2f} s + its figure child '
                f'{helper["report_child_cpu_s"]:.2f} s' if helper else '')
        print(f'ratio in CPU time (each run\'s own process CPU seconds, not its share of a busy machine; '
              f'the replay\'s helper and its figure child included): {med["cpu_ratio"]:.3f}   (replay {med["cpu_rate"]:,.0f} msg per '
              f'CPU second{both})')
        out_size = sum(p.stat().st_size for p in (res.out_dir / 'output_bag').iterdir())
        print(f'output bag: {out_size / 1e6:.1f} MB, {sum(res.summary["outputs"].values()):,} output messages '
              f'({", ".join(f"{k} {v:,}" for k, v in sorted(res.summary["outputs"].items()))})')
        same_summary = (Path(tmp) / 'round0' / 'summary.json').read_bytes() == (Path(tmp) / 'round1' / 'summary.json').read_bytes()
        same_bag = _bag_messages(Path(tmp) / 'round0' / 'output_bag') == _bag_messages(Path(tmp) / 'round1' / 'output_bag')
        print(f'two replays: summary.json {"identical" if same_summary else "DIFFERENT"}, output-bag messages '
              f'{"identical" if same_bag else "DIFFERENT"}')

        tm = Timers()
        for name in ('update_imu', 'update_measurement', 'tick'):
            tm.wrap(Monitor, name, 'monitor: estimator + risk')
        for name in ('after_update', 'after_tick'):
            tm.wrap(OutputSchedule, name, 'outputs: state, level/stop, diagnostics')
        tm.wrap(bagmsg, 'serialize', 'output bag: serialise')
        helper_expected = writer_process or (writer_process is None
                                             and n_msgs >= replay_mod.WRITER_PROCESS_MIN_MESSAGES)
        if not helper_expected:
            # (not wrapped when a forked helper would inherit the wrapper: its writes are timed by the helper)
            tm.wrap(BagWriter, 'write', 'output bag: write (inputs + outputs)')
        tm.wrap(OutputProcess, 'write', 'output bag: queue for the helper (+ pickle, pipe)')
        tm.wrap(OutputProcess, 'write_fields', 'output bag: queue for the helper (+ pickle, pipe)')
        tm.wrap(OutputProcess, 'close', 'output bag: queue for the helper (+ pickle, pipe)')
        tm.wrap(OutputProcess, '_send', '  of which pickle + pipe (blocks when full)')
        if not helper_expected:
            import rollover_monitor.plots.recording as plots     # here only: the replay's helper draws otherwise
            tm.wrap(plots, 'plot_report', 'report plots')
        tm.wrap(replay_mod, 'build_summary', 'summary')
        tm.wrap(replay_mod, 'write_summary', 'summary')
        try:
            t0 = time.perf_counter()
            res = replay_mod.replay(bag, Path(tmp) / 'timed', tractor=tractor, writer_process=writer_process)
            t_replay = time.perf_counter() - t0
        finally:
            tm.restore()
        helper = res.helper
        print(f'the replay with its parts timed: {t_replay:.2f} s (load {os.getloadavg()[0]:.1f})')
        where = 'where the replay time goes' + (' (the replay\'s process):' if helper else ':')
        print(where)
        keys = ['monitor: estimator + risk', 'outputs: state, level/stop, diagnostics', 'output bag: serialise']
        if helper:
            keys += ['output bag: queue for the helper (+ pickle, pipe)', '  of which pickle + pipe (blocks when full)',
                     'waiting for the helper at the end (its report)']
            tm.t['waiting for the helper at the end (its report)'] = helper['wait_s']
        else:
            keys += ['output bag: write (inputs + outputs)', 'report plots']
        keys.append('summary')
        accounted = 0.0
        for key in keys:
            t = tm.t.get(key, 0.0)
            if not key.startswith(' '):
                accounted += t
            label = key
            per_imu = key.startswith(('monitor', 'outputs', 'output bag', '  of'))
            per = f'{t / n_imu * 1e6:7.1f} us per IMU message' if per_imu else ''
            print(f'  {label:<52} {t:7.2f} s  {100 * t / t_replay:5.1f} %  {per}')
        rest = t_replay - accounted
        label = ('events from the helper + conversions + loop' if helper and 'read_s' in helper
                 else 'read + deserialise + conversions + loop')
        print(f'  {label:<52} {rest:7.2f} s  {100 * rest / t_replay:5.1f} %  '
              f'{rest / n_imu * 1e6:7.1f} us per IMU message')
        if helper:
            print(f'helper process ({helper["start_method"]}; beside the replay, in parallel): '
                  f'{helper["cpu_s"]:.2f} CPU s, {helper["records"]:,} records')
            if 'read_s' in helper:
                print(f'  {"reading the bag (a thread, paced by the replay)":<52} {helper["read_s"]:7.2f} s  wall')
            for label, t in (('output bag: serialise outputs, write all', helper['write_s']),
                             ('output bag: close', helper['close_s']),
                             (f'report plots ({len(helper["report"])} figures, '
                              f'{len(helper["report_forked"])} of them in a forked child)', helper['report_s'])):
                per = f'{t / n_imu * 1e6:7.1f} us per IMU message' if label.startswith('output bag: serialise') else ''
                print(f'  {label:<52} {t:7.2f} s  {100 * t / t_replay:5.1f} %  {per}')
        mon = tm.t['monitor: estimator + risk']
        print(f'monitor alone would allow at most {res.messages / mon:,.0f} msg/s '
              f'({mon / tm.n["monitor: estimator + risk"] * 1e6:.0f} us per monitor step, '
              f'{tm.n["monitor: estimator + risk"]:,} steps incl. {res.summary["ticks"]:,} ticks)')
        print('monitor step / ceiling read per message (median round): {:.1f}x'.format(
            (mon / tm.n['monitor: estimator + risk']) / (1.0 / med['rate_ceil'])))
        ready_made_bound(bag, Path(tmp), tractor, writer_process)
        fast, slow, n = imu_read_costs(bag)
        print(f'an IMU message read from its bytes {fast:.1f} us, with rosbags\' deserialiser + the conversion '
              f'{slow:.1f} us ({n:,} messages, both ways)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
