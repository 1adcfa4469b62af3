"""Argument helpers shared by subcommands."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from rollover_monitor.paths import default_tractor_file
from rollover_monitor.tractor import load_tractor


class OneLineParser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump) and exit code 2."""

    def error(self, message):
        sys.stderr.write(f'{self.prog}: error: {message} (see --help)\n')
        raise SystemExit(2)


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


def seed_int(text):
    """A random seed: an integer >= 0 (numpy's generators refuse negative seeds)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if v < 0:
        raise argparse.ArgumentTypeError(f'{text} is negative; a seed is an integer >= 0')
    return v


def positive_float(text):
    """A finite number > 0 (a rate or a frequency)."""
    v = finite_float(0.0)(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f'{text} must be > 0')
    return v


def out_dir(path) -> Path:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_json(path, doc, indent=2) -> Path:
    """Write a report as JSON (numpy scalars and arrays as plain numbers and lists), ending in a newline."""
    import json

    import numpy as np

    def plain(x):
        if isinstance(x, (np.floating, np.integer)):
            return x.item()
        if isinstance(x, np.ndarray):
            return x.tolist()
        raise TypeError(type(x).__name__)
    path = Path(path)
    path.write_text(json.dumps(doc, indent=indent, default=plain) + '\n')
    return path
