"""Argument helpers shared by subcommands."""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from rollover_monitor.paths import default_tractor_file
from rollover_monitor.tractor import load_tractor


def add_tractor_option(p) -> None:
    p.add_argument('--tractor', type=Path, default=None, metavar='YAML',
                   help=f'tractor description (default: {default_tractor_file()})')


def tractor_from(args):
    return load_tractor(args.tractor or default_tractor_file())


def finite_float(lo=None, hi=None):
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
        if not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f'{text} is outside [{lo}, {hi}]')
        return v
    return parse


def out_dir(path) -> Path:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path
