"""J1939 / ISO 11783 decoding: CAN frame bytes in, SI values out (no bus access here).

The layouts live in ``config/j1939_rollover.dbc``; :mod:`rollover_monitor.can.decode` holds the
decoder (:class:`J1939Decoder`) and the J1939 missing-value rules;
:mod:`rollover_monitor.can.encode` the encoder for simulations (:class:`J1939Encoder`); :mod:`rollover_monitor.can.errors` the error types. Names are loaded
lazily so that importing the errors does not load cantools.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    'CanError': 'errors', 'CanDecodeError': 'errors', 'CanEncodeError': 'errors',
    'CanSourceError': 'errors',
    'CanValue': 'decode', 'J1939Decoder': 'decode', 'J1939Encoder': 'encode',
    'QUANTITIES': 'decode', 'COUNTER_NAMES': 'decode', 'PGN_FRAME_ID_MASK': 'decode',
    'default_dbc_path': 'decode', 'load_database': 'decode',
    'encode_ssi': 'encode', 'encode_ssi2': 'encode', 'encode_ccvs1': 'encode',
    'encode_wbsd': 'encode', 'encode_gbsd': 'encode',
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """Import the submodule that defines ``name`` on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'{__name__}.{module}'), name)
