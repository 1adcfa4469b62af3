"""Benchmark: wall-clock and CPU seconds of `diagnose` per recording of the concealed set, and
the confusion table of what it named against the truth files.

Runs the whole diagnosis (events, base fit, 12 single fits, the pairs among the candidates that
improved the base alone, selection, report, plots) in this process, as the CLI does, with the default worker pool (up to 2 processes),
and prints one line per recording plus the median. The target is under 30 s per recording on
the 2-core machine. The CPU figure counts this process and its worker processes; the load
average (1 min) before and after each recording shows how much of the machine it had.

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
    walls, cpus = [], []
    rows = []
    print(f'diagnose per recording ({os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start)')
    for case in cases:
        truth = json.loads((CONCEALED / f'{case}.truth.json').read_text())
        with tempfile.TemporaryDirectory() as out:
            cmd = ['diagnose', str(CONCEALED / f'{case}.csv'), '--slope', str(truth['slope_deg_nominal']),
                   '--tractor', str(ROOT / truth['tractor']), '--out', out]
            if args.workers:
                cmd += ['--workers', str(args.workers)]
            load0 = os.getloadavg()[0]
            c0, t0 = _cpu(), time.perf_counter()
            with open(os.devnull, 'w') as devnull:
                stdout, sys.stdout = sys.stdout, devnull
                try:
                    rc = main(cmd)
                finally:
                    sys.stdout = stdout
            wall, cpu = time.perf_counter() - t0, _cpu() - c0
            doc = json.loads((Path(out) / 'diagnosis.json').read_text()) if rc == 0 else None
        walls.append(wall)
        cpus.append(cpu)
        named = sorted(e['name'] for e in doc['effects']) if doc else ['(exit %d)' % rc]
        rows.append((case, sorted(truth['effects']), named, doc))
        print(f'  {case:18s} {truth["rate_hz"]:5d} Hz  {wall:6.1f} s wall  {cpu:6.1f} s cpu  '
              f'load {load0:.1f} -> {os.getloadavg()[0]:.1f}  exit {rc}', flush=True)
    print(f'wall: median {statistics.median(walls):.1f} s, max {max(walls):.1f} s; cpu: median '
          f'{statistics.median(cpus):.1f} s, max {max(cpus):.1f} s per recording (target < 30 s)')
    print()
    print('| case | hidden effects | named | ambiguous | residual before -> after | E_ROPS base -> fitted (truth) |')
    print('|---|---|---|---|---|---|')
    for case, want, got, doc in rows:
        t = json.loads((CONCEALED / f'{case}.truth.json').read_text())
        res = f'{doc["residual"]["before"]:.2f} -> {doc["residual"]["after"]:.2f}' if doc else ''
        e = (f'{doc["rops_energy_J"]["base"]:.0f} -> {doc["rops_energy_J"]["fitted"]:.0f} J ({t["e_rops_J"]:.0f} J)'
             if doc else '')
        amb = ', '.join(doc['ambiguous']) if doc and doc['ambiguous'] else '-'
        print(f'| {case} | {", ".join(want) or "none"} | {", ".join(got) or "none"} | {amb} | {res} | {e} |')
    names = sorted({n for _, w, g, _ in rows for n in w + g if not n.startswith('(')})
    print()
    print('| effect | present and named | present, not named | named, not present |')
    print('|---|---:|---:|---:|')
    for n in names:
        tp = sum(n in w and n in g for _, w, g, _ in rows)
        fn = sum(n in w and n not in g for _, w, g, _ in rows)
        fp = sum(n not in w and n in g for _, w, g, _ in rows)
        print(f'| {n} | {tp} | {fn} | {fp} |')
    nulls = [g for c, w, g, _ in rows if not w]
    print(f'| (no effect) | {sum(not g for g in nulls)} of {len(nulls)} null case(s) with nothing named | | |')
    exact = sum(w == g for _, w, g, _ in rows)
    print(f'\n{exact} of {len(rows)} recordings named exactly their hidden effects')
    return 0


if __name__ == '__main__':
    sys.exit(main_bench())
