"""Benchmark: CAN log reading and replay with a CAN log, speed and memory.

1. A candump ``.log`` of ``--frames`` frames (default 1,000,000: J1939 SSI2 at 1 kHz and ISO 11783
   WBSD at 1 kHz, 500 s) is written, then read with ``rollover_monitor.canbus.read_log`` and, for
   comparison, with python-can's ``can.LogReader``: frames/s and the peak memory of each (a fresh
   subprocess per reader, ``ru_maxrss``).
2. A file with one 500 MB line between good frames: the peak memory of reading it.
3. Replay: a bag of the same span (200 Hz IMU only) is replayed alone and with the log
   (``replay --can``); the extra time of the second run gives the CAN frames/s of the replay,
   next to the bag's own messages/s.

    .venv/bin/python bench/bench_canlog.py [--frames 1000000] [--long-line-mb 500]
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault('MPLBACKEND', 'Agg')

from rollover_monitor.can.encode import encode_ssi2, encode_wbsd  # noqa: E402
from rollover_monitor.recordings import synthetic  # noqa: E402

T0 = synthetic.T0_NS

_READ = '''
import resource, sys, time
sys.path.insert(0, {root!r})
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
if sys.argv[2] == 'project':
    from rollover_monitor.canbus import read_log
    n = sum(1 for _ in read_log(sys.argv[1]))
else:
    import can
    n = sum(1 for _ in can.LogReader(sys.argv[1]))
dt = time.perf_counter() - t
print(n, dt, base, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
'''


def write_log(path: Path, frames: int) -> float:
    """SSI2 and WBSD alternating, 1 kHz each; candump text written directly (fast)."""
    ssi2_id, _ = encode_ssi2(0.0, 0.0)
    wbsd_id, wbsd = encode_wbsd(1.0)
    t = time.perf_counter()
    with open(path, 'w') as fh:
        for i in range(frames):
            stamp = T0 + (i // 2) * 1_000_000 + (i % 2) * 1000
            sec, ns = divmod(stamp, 1_000_000_000)
            if i % 2 == 0:
                roll = math.radians(5.0 + 3.0 * math.sin(i * 1e-4))
                data = encode_ssi2(roll, 0.0)[1]
                ident = ssi2_id
            else:
                data, ident = wbsd, wbsd_id
            fh.write(f'({sec}.{ns // 1000:06d}) can0 {ident:08X}#{data.hex().upper()}\n')
    return time.perf_counter() - t


def read_in_subprocess(path: Path, which: str):
    out = subprocess.run([sys.executable, '-c', _READ.format(root=str(ROOT)), str(path), which],
                         capture_output=True, text=True, check=True)
    n, dt, base, peak = out.stdout.split()
    return int(n), float(dt), int(base), int(peak)


def long_line_file(path: Path, mb: int) -> None:
    ssi2_id, ssi2 = encode_ssi2(0.0, 0.0)
    good = f'({T0 // 10**9}.000000) can0 {ssi2_id:08X}#{ssi2.hex().upper()}\n'
    with open(path, 'w') as fh:
        fh.write(good)
        fh.write(f'({T0 // 10**9}.000100) can0 {ssi2_id:08X}#')
        block = 'A' * (1 << 20)
        for _ in range(mb):
            fh.write(block)
        fh.write('\n' + good)


def imu_bag(path: Path, seconds: float) -> int:
    from rollover_monitor import topics
    from rollover_monitor.recordings.bag import BagWriter
    from rollover_monitor.recordings import bagmsg
    n = int(seconds * 200)
    w = BagWriter(path)
    g = synthetic.G
    for i in range(n):
        s = T0 + i * 5_000_000
        roll = math.radians(5.0 + 3.0 * math.sin(i * 5e-4))
        f = synthetic.imu_fields(s, (0.0, 0.0, 0.0), (0.0, g * math.sin(roll), g * math.cos(roll)))
        w.write(topics.IMU, topics.INPUT_TOPICS[topics.IMU], s, bagmsg.serialize(topics.INPUT_TOPICS[topics.IMU], f))
    w.close()
    return n


def timed_replay(bag: Path, out: Path, can_log: Path | None):
    from rollover_monitor.canbus import read_log
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.recordings.replay import replay
    from rollover_monitor.tractor import load_tractor
    tractor = load_tractor(default_tractor_file())
    frames = read_log(can_log) if can_log else None
    t = time.perf_counter()
    res = replay(bag, out, tractor=tractor, can_frames=frames, can_name=str(can_log) if can_log else None)
    return time.perf_counter() - t, res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--frames', type=int, default=1_000_000)
    ap.add_argument('--long-line-mb', type=int, default=500)
    ap.add_argument('--no-replay', action='store_true')
    args = ap.parse_args()
    print(f'machine: {platform.processor() or platform.machine()}, python {platform.python_version()}')
    with tempfile.TemporaryDirectory(prefix='bench_canlog_') as tmp:
        tmp = Path(tmp)
        log = tmp / 'big.log'
        wdt = write_log(log, args.frames)
        print(f'log: {args.frames} frames, {log.stat().st_size / 1e6:.1f} MB, written in {wdt:.1f} s')
        for which in ('project', 'python-can'):
            n, dt, base, peak = read_in_subprocess(log, which)
            print(f'read ({which:10}): {n} frames in {dt:.2f} s = {n / dt:,.0f} frames/s; '
                  f'peak RSS {peak / 1024:.0f} MB (interpreter + imports {base / 1024:.0f} MB)')
        if args.long_line_mb:
            ll = tmp / 'long.log'
            long_line_file(ll, args.long_line_mb)
            n, dt, base, peak = read_in_subprocess(ll, 'project')
            print(f'one {args.long_line_mb} MB line between 2 frames: {n} frames read in {dt:.1f} s, '
                  f'peak RSS {peak / 1024:.0f} MB')
            ll.unlink()
        if not args.no_replay:
            seconds = args.frames / 2000.0
            bag = tmp / 'bag'
            n_bag = imu_bag(bag, seconds)
            dt_bag, _ = timed_replay(bag, tmp / 'out_bag', None)
            dt_both, res = timed_replay(bag, tmp / 'out_both', log)
            can_s = dt_both - dt_bag
            print(f'replay, bag alone: {n_bag} messages in {dt_bag:.1f} s = {n_bag / dt_bag:,.0f} msg/s')
            print(f'replay, bag + log: {dt_both:.1f} s; the log\'s {res.summary["can"]["frames"]} frames took '
                  f'{can_s:.1f} s more = {args.frames / can_s:,.0f} frames/s')


if __name__ == '__main__':
    main()
