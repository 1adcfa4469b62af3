"""The label beside a recording (``<name>.label.json``): what happened, never read by the monitor.

Fields: ``kind`` benign|dangerous; ``t0_ns`` the time 0 of the label's times (ns, the stamps'
clock); ``duration_s``; ``half`` tune|test (which half of the set it belongs to); for a
dangerous recording ``pnr_time_s`` (the point of no return: the latest time at which braking
at about 0.25 g with the wheels straight still avoids the rollover), ``roll_time_s`` (the
machine rolls past 60 deg) and ``sensible_before_pnr`` (false when the hazard reaches the
machine too late for any inertial sensor to see it before the PNR).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from rollover_monitor.errors import RolloverMonitorError


class LabelError(RolloverMonitorError):
    pass


@dataclass(frozen=True)
class Label:
    name: str
    kind: str
    t0_ns: int
    duration_s: float
    half: str = 'test'
    family: str = ''
    pnr_time_s: float = math.nan
    roll_time_s: float = math.nan
    sensible_before_pnr: bool = True

    @property
    def dangerous(self) -> bool:
        return self.kind == 'dangerous'


def _number(data, key, path, required=True):
    v = data.get(key)
    if v is None and not required:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise LabelError(f'{path}: field "{key}" must be a finite number, got {v!r}')
    return v


def load_label(path: Path) -> Label:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise LabelError(f'{path}: cannot read: {str(exc).splitlines()[0]}') from None
    if not isinstance(data, dict):
        raise LabelError(f'{path}: not a JSON object')
    kind = data.get('kind')
    if kind not in ('benign', 'dangerous'):
        raise LabelError(f'{path}: field "kind" must be "benign" or "dangerous", got {kind!r}')
    half = data.get('half', 'test')
    if half not in ('tune', 'test'):
        raise LabelError(f'{path}: field "half" must be "tune" or "test", got {half!r}')
    name = path.name[:-len('.label.json')]
    t0 = _number(data, 't0_ns', path)
    dur = _number(data, 'duration_s', path)
    if kind == 'dangerous':
        pnr = _number(data, 'pnr_time_s', path)
        roll = _number(data, 'roll_time_s', path)
        if not 0 <= pnr <= roll:
            raise LabelError(f'{path}: field "pnr_time_s" must lie in [0, roll_time_s]')
        sensible = data.get('sensible_before_pnr', True)
        if not isinstance(sensible, bool):
            raise LabelError(f'{path}: field "sensible_before_pnr" must be true or false')
        return Label(name, kind, int(t0), float(dur), half, str(data.get('family', '')), float(pnr), float(roll),
                     sensible)
    return Label(name, kind, int(t0), float(dur), half, str(data.get('family', '')))


def find_labels(directory: Path) -> list:
    """Every label in ``directory`` (sorted by name)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise LabelError(f'{directory}: not a directory')
    labels = [load_label(p) for p in sorted(directory.glob('*.label.json'))]
    if not labels:
        raise LabelError(f'{directory}: no <name>.label.json files')
    return labels
