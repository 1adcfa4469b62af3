"""Where the bundled data lives: the source tree, or share/rollover_monitor when installed."""
from __future__ import annotations

import sys
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def data_dir(kind: str) -> Path:
    """The `config` or `bags` folder of the package (source tree first, then the install prefix)."""
    candidates = [_SOURCE_ROOT / kind, Path(sys.prefix) / 'share' / 'rollover_monitor' / kind]
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


def default_tractor_file() -> Path:
    return data_dir('config') / 'thesis_tractor.yaml'
