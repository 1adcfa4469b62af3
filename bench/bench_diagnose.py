"""Benchmark: wall-clock and CPU seconds of `diagnose` per recording of the concealed set.

Runs the whole diagnosis (events, base fit, 12 single and 66 pair fits, selection, report,
plots) in this process, as the CLI does, with the default worker pool (up to 2 processes),
and prints one line per recording plus the median. The target is under 30 s per recording on
the 2-core machine. The CPU figure counts this process and its worker processes.

    .venv/bin/python bench/bench_diagnose.py [--cases null thesis ...] [--workers N]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from rollover_monitor.cli import main  # noqa: E402

CONCEALED = ROOT / 'bags' / 'concealed'


def _cpu():
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main_bench(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cases', nargs='*', default=None)
    ap.add_argument('--workers', type=int, default=None)
    args = ap.parse_args(argv)
    cases = args.cases or sorted(p.name[:-len('.truth.json')] for p in CONCEALED.glob('*.truth.json'))
    walls = []
    print(f'diagnose per recording ({os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start)')
    for case in cases:
        truth = json.loads((CONCEALED / f'{case}.truth.json').read_text())
        with tempfile.TemporaryDirectory() as out:
            cmd = ['diagnose', str(CONCEALED / f'{case}.csv'), '--slope', str(truth['slope_deg_nominal']),
                   '--tractor', str(ROOT / truth['tractor']), '--out', out]
            if args.workers:
                cmd += ['--workers', str(args.workers)]
            c0, t0 = _cpu(), time.perf_counter()
            with open(os.devnull, 'w') as devnull:
                stdout, sys.stdout = sys.stdout, devnull
                try:
                    rc = main(cmd)
                finally:
                    sys.stdout = stdout
            wall, cpu = time.perf_counter() - t0, _cpu() - c0
        walls.append(wall)
        print(f'  {case:18s} {truth["rate_hz"]:5d} Hz  {wall:6.1f} s wall  {cpu:6.1f} s cpu  exit {rc}')
    print(f'median {statistics.median(walls):.1f} s, max {max(walls):.1f} s per recording (target < 30 s)')
    return 0


if __name__ == '__main__':
    sys.exit(main_bench())
