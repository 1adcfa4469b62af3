"""The in-memory IMU recording of an upset, its CSV loader and its validation.

Contract (docs/diagnosis.md): time in s, strictly increasing; gyro in rad/s and specific force
in m/s^2 on the REP-103 body axes (x forward, y left, z up; REP-145: +9.81 on z at rest). Any
constant rate from 100 Hz to 1 kHz. Saturated samples (flat-topped runs at the extreme of a
channel) are flagged and left out of every comparison, never used as data.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollover_monitor.diagnosis.errors import RecordingError

COLUMNS = ('t', 'gyro_x', 'gyro_y', 'gyro_z', 'acc_x', 'acc_y', 'acc_z')
MIN_RATE_HZ = 90.0
MAX_RATE_HZ = 1100.0
MIN_DURATION_S = 1.5
MAX_NAN_RUN_S = 0.02       # a gap of non-finite values longer than this cannot be bridged
SATURATION_RUN = 3         # consecutive samples equal to the channel extreme = saturated


@dataclass
class Recording:
    """IMU samples of one upset. gyro and acc are (N, 3) arrays in the body frame."""

    t: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray
    source: str = '<memory>'
    saturated: np.ndarray = field(default=None)    # (N,) bool: a sample with any saturated channel
    saturation_notes: list = field(default_factory=list)
    repaired_nan: int = 0

    @property
    def rate(self) -> float:
        return float(1.0 / np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def load_csv(path) -> Recording:
    """Read a CSV recording (header `t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z`) and validate it."""
    path = Path(path)
    try:
        with open(path, newline='') as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise RecordingError(f'{path}: empty file')
            header = [h.strip() for h in header]
            if tuple(header) != COLUMNS:
                missing = [c for c in COLUMNS if c not in header]
                extra = [c for c in header if c not in COLUMNS]
                detail = (f'missing {", ".join(missing)}' if missing else '') + \
                         (('; ' if missing else '') + f'unexpected {", ".join(extra)}' if extra else '')
                raise RecordingError(f'{path}: header must be exactly {",".join(COLUMNS)} '
                                     f'({detail or "wrong order"})')
            rows = []
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(COLUMNS):
                    raise RecordingError(f'{path}: line {lineno}: {len(row)} values, expected {len(COLUMNS)}')
                try:
                    rows.append([float(c) if c.strip() else np.nan for c in row])
                except ValueError:
                    raise RecordingError(f'{path}: line {lineno}: not a number: {row}') from None
    except UnicodeDecodeError:
        raise RecordingError(f'{path}: not a text CSV file') from None
    data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    return validate(Recording(t=data[:, 0], gyro=data[:, 1:4], acc=data[:, 4:7], source=str(path)))


def _runs(mask):
    """(start, stop) index pairs of the True runs of a boolean array."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _saturation(values, name):
    """Flag flat-topped runs at the channel's extreme (|value| equal to the maximum |value|)."""
    a = np.abs(values)
    top = np.nanmax(a) if np.any(np.isfinite(a)) else 0.0
    if top <= 0:
        return np.zeros(values.shape, bool), []
    at_top = np.abs(a - top) <= 1e-9 * max(top, 1.0)
    flags = np.zeros(values.shape, bool)
    notes = []
    for s, e in _runs(at_top):
        if e - s >= SATURATION_RUN:
            flags[s:e] = True
    if flags.any():
        notes.append(f'{name}: {int(flags.sum())} samples at +/-{top:g}')
    return flags, notes


def validate(rec: Recording) -> Recording:
    """Check rate, length and finiteness; bridge short NaN gaps; flag saturation."""
    src = rec.source
    n = len(rec.t)
    if n < 10:
        raise RecordingError(f'{src}: too short: {n} samples')
    if not np.all(np.isfinite(rec.t)):
        raise RecordingError(f'{src}: column "t" has non-finite values')
    dt = np.diff(rec.t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise RecordingError(f'{src}: column "t" is not strictly increasing at row {i + 2} ({rec.t[i + 1]:.6f} s)')
    rate = 1.0 / float(np.median(dt))
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise RecordingError(f'{src}: sample rate {rate:.1f} Hz is outside 100 Hz .. 1 kHz')
    if np.max(dt) > 5.0 / rate:
        i = int(np.argmax(dt))
        raise RecordingError(f'{src}: gap of {dt[i] * 1e3:.1f} ms in the time stamps at {rec.t[i]:.3f} s')
    if rec.t[-1] - rec.t[0] < MIN_DURATION_S:
        raise RecordingError(f'{src}: too short: {rec.t[-1] - rec.t[0]:.2f} s (an upset needs at least '
                             f'{MIN_DURATION_S} s: still part, fall and impacts)')
    gyro, acc = rec.gyro.copy(), rec.acc.copy()
    repaired = 0
    for arr, base in ((gyro, 'gyro'), (acc, 'acc')):
        for j, axis in enumerate('xyz'):
            bad = ~np.isfinite(arr[:, j])
            if not bad.any():
                continue
            if bad.all():
                raise RecordingError(f'{src}: column "{base}_{axis}" has no finite value')
            for s, e in _runs(bad):
                span = rec.t[min(e, n - 1)] - rec.t[max(s - 1, 0)]
                if span > MAX_NAN_RUN_S + 1.5 / rate or s == 0 or e == n:
                    raise RecordingError(f'{src}: column "{base}_{axis}": run of {e - s} non-finite values '
                                         f'at {rec.t[s]:.3f} s')
            good = ~bad
            arr[bad, j] = np.interp(rec.t[bad], rec.t[good], arr[good, j])
            repaired += int(bad.sum())
    sat = np.zeros(n, bool)
    notes = []
    for arr, base in ((gyro, 'gyro'), (acc, 'acc')):
        for j, axis in enumerate('xyz'):
            flags, note = _saturation(arr[:, j], f'{base}_{axis}')
            sat |= flags
            notes += note
    return Recording(t=rec.t.astype(float), gyro=gyro, acc=acc, source=src, saturated=sat,
                     saturation_notes=notes, repaired_nan=repaired)
