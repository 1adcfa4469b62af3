"""Benchmark: scenarios per second of the vectorised sweep vs the plain per-scenario loop.

Both run in this one process on the thesis tractor (mixed model, slope 0..35 deg x tyre
elasticity 0..1). The vectorised sweep (`physics.sweep.sweep`) runs the full grid; the loop
(`physics.sweep.sweep_loop`) runs a sub-grid of it (same ranges, fewer points) and is reported
per scenario. Each measurement is repeated and the median taken (time.perf_counter). The
sub-grid results of both are checked to agree before timing is reported.

    .venv/bin/python bench/bench_sweep.py [--repeats 7] [--slopes 71] [--kes 101]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rollover_monitor.paths import default_tractor_file  # noqa: E402
from rollover_monitor.physics.model import RolloverModel  # noqa: E402
from rollover_monitor.physics.sweep import sweep, sweep_loop  # noqa: E402
from rollover_monitor.tractor import load_tractor  # noqa: E402


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), max(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--slopes', type=int, default=71, help='slopes in the vectorised grid (default 71)')
    ap.add_argument('--kes', type=int, default=101, help='tyre elasticities in the vectorised grid (default 101)')
    ap.add_argument('--loop-slopes', type=int, default=15)
    ap.add_argument('--loop-kes', type=int, default=11)
    args = ap.parse_args(argv)

    model = RolloverModel.preset(load_tractor(default_tractor_file()), 'mixed')
    test_energy = 2004.0
    slopes, kes = np.linspace(0.0, 35.0, args.slopes), np.linspace(0.0, 1.0, args.kes)
    sub_s, sub_k = np.linspace(0.0, 35.0, args.loop_slopes), np.linspace(0.0, 1.0, args.loop_kes)

    # Correctness first, and a warm-up of both paths.
    a, b = sweep(model, sub_s, sub_k, test_energy), sweep_loop(model, sub_s, sub_k, test_energy)
    np.testing.assert_allclose(a.e_rops, b.e_rops, rtol=1e-12)
    sweep(model, slopes, kes, test_energy)

    n_vec, n_loop = slopes.size * kes.size, sub_s.size * sub_k.size
    t_vec = _median_time(lambda: sweep(model, slopes, kes, test_energy), args.repeats)
    t_loop = _median_time(lambda: sweep_loop(model, sub_s, sub_k, test_energy), args.repeats)
    rate_vec, rate_loop = n_vec / t_vec[0], n_loop / t_loop[0]

    print(f'# sweep benchmark: thesis tractor, mixed model; median of {args.repeats} runs '
          f'(Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()})')
    print()
    print('| method | grid (slopes x ke) | scenarios | median time | min .. max | scenarios/s |')
    print('|---|---|---:|---:|---:|---:|')
    print(f'| vectorised `sweep` | {slopes.size} x {kes.size} | {n_vec} | {t_vec[0] * 1e3:.2f} ms | '
          f'{t_vec[1] * 1e3:.2f} .. {t_vec[2] * 1e3:.2f} ms | {rate_vec:,.0f} |')
    print(f'| loop `sweep_loop` | {sub_s.size} x {sub_k.size} | {n_loop} | {t_loop[0] * 1e3:.2f} ms | '
          f'{t_loop[1] * 1e3:.2f} .. {t_loop[2] * 1e3:.2f} ms | {rate_loop:,.0f} |')
    print()
    print(f'speed-up (per scenario): {rate_vec / rate_loop:,.0f} x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
