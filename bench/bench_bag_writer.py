"""Benchmark: messages/s (CPU time) of ``recordings.bag.BagWriter`` writing std_msgs/Float64 to mcap.

    .venv/bin/python bench/bench_bag_writer.py [--messages 200000]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rollover_monitor.recordings import bagmsg  # noqa: E402
from rollover_monitor.recordings.bag import BagWriter  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=200_000)
    n = ap.parse_args().messages
    raw = bagmsg.serialize('std_msgs/msg/Float64', {'data': 1.0})
    for run in range(3):
        with tempfile.TemporaryDirectory(prefix='bench_writer_') as tmp:
            w = BagWriter(Path(tmp) / 'bag')
            t = time.process_time()
            for i in range(n):
                w.write('/x', 'std_msgs/msg/Float64', 10**18 + i * 1000, raw)
            w.close()
            dt = time.process_time() - t
        print(f'run {run + 1}: {n} Float64 messages in {dt:.2f} s CPU = {n / dt:,.0f} msg/s')


if __name__ == '__main__':
    main()
