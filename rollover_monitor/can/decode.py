"""J1939 / ISO 11783 decoding and encoding through the DBC file: bytes in, SI values out.

No bus access here (python-can lives in ``rollover_monitor.canbus``); cantools reads the layouts
from ``config/j1939_rollover.dbc``, so the DBC is the one place where bit positions and scalings
live. This module adds what a DBC cannot say:

* which signal is which rollover quantity (:data:`BINDINGS`),
* the J1939 "not a measurement" rules: a raw value in the top range of its size (SAE J1939-71:
  top byte 0xFB..0xFD reserved, 0xFE error indicator, 0xFF not available; for ISO 11783-7 speeds
  "raw > 64255 is not valid") or a figure of merit of 2 (error) / 3 (not available) makes the
  value *missing*: it is not returned, it is counted,
* units to SI, once (:func:`to_si` / :func:`from_si`),
* the axis convention: SAE J1939-71 reports slope angles in the SAE J670 vehicle frame (x forward,
  y right, z down; nose up = positive pitch, right side down = positive roll). ROS REP-103 uses
  x forward, y left, z up: the roll sign is the same (right side down is positive about +x) and
  the pitch sign is opposite (positive pitch about +y-left is nose *down*). With
  ``convention='rep103'`` (the default) pitch and pitch rate are negated; ``'j1939'`` leaves the
  J670 signs as sent.

Sources of the layouts: SAE J1939-71 (SSI PGN 61459, SSI2 PGN 61481, CCVS1 PGN 65265) and
ISO 11783-7 (WBSD PGN 65096, GBSD PGN 65097); the DBC comments give byte positions and SPNs.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from rollover_monitor.can.errors import CanDecodeError

DBC_FILE_NAME = 'j1939_rollover.dbc'
#: cantools ``frame_id_mask``: keep data page + PDU format + PDU specific (the PGN of a PDU2
#: message), drop priority (bits 26-28) and source address (bits 0-7).
PGN_FRAME_ID_MASK = 0x03FFFF00
#: Source address used by the encoders when none is given (also the one in the DBC frame ids).
DEFAULT_SOURCE_ADDRESS = 0x80
#: J1939 "null" source address 0xFE is not a valid sender; 0xFF is the global address.
_MAX_SOURCE_ADDRESS = 0xFD

QUANTITIES = ('roll', 'pitch', 'pitch_rate', 'wheel_speed', 'ground_speed')
CONVENTIONS = ('rep103', 'j1939')

#: Counter names of :attr:`J1939Decoder.counters`, in a stable order.
COUNTER_NAMES = (
    'frames',             # every frame given to decode()
    'decoded',            # frames of a known PGN that were decoded (even if all values missing)
    'values',             # CanValue objects returned
    'non_extended',       # 11-bit identifiers: ignored
    'unknown_id',         # 29-bit identifier whose PGN is not in the DBC: ignored
    'malformed',          # known PGN but DLC shorter than needed, or unusable id/data: ignored
    'not_available',      # values missing: raw in the 0xFF.. range or figure of merit 3
    'error_flag',         # values missing: raw in the 0xFE.. range or figure of merit 2
    'out_of_range',       # values missing: raw in the reserved 0xFB..0xFD range
    'direction_unknown',  # speeds returned as unsigned magnitude: direction was 2 or 3
)

# ---------------------------------------------------------------------------------------------
# Units: the one place where DBC units become SI units.
# ---------------------------------------------------------------------------------------------
_DEG = math.pi / 180.0
_SI_FACTOR = {
    'deg': _DEG,          # -> rad
    'deg/s': _DEG,        # -> rad/s
    'rad': 1.0,
    'rad/s': 1.0,
    'km/h': 1.0 / 3.6,    # -> m/s
    'mm/s': 1e-3,         # -> m/s
    'm/s': 1.0,
    'mm': 1e-3,           # -> m
    'm': 1.0,
    'ms': 1e-3,           # -> s
    's': 1.0,
}


def to_si(value: float, unit: str) -> float:
    """Convert ``value`` from a DBC unit (deg, deg/s, km/h, mm/s, mm, ms) to SI."""
    try:
        return value * _SI_FACTOR[unit]
    except KeyError:
        raise CanDecodeError(f'no SI conversion for unit {unit!r}') from None


def from_si(value: float, unit: str) -> float:
    """Convert an SI ``value`` to the DBC unit ``unit`` (inverse of :func:`to_si`)."""
    try:
        return value / _SI_FACTOR[unit]
    except KeyError:
        raise CanDecodeError(f'no SI conversion for unit {unit!r}') from None


# ---------------------------------------------------------------------------------------------
# J1939 raw-value rules (SAE J1939-71 "parameter ranges").
# ---------------------------------------------------------------------------------------------
RAW_OK = 'ok'
RAW_RESERVED = 'out_of_range'
RAW_ERROR = 'error_flag'
RAW_NOT_AVAILABLE = 'not_available'

FOM_ERROR = 2
FOM_NOT_AVAILABLE = 3
DIRECTION_REVERSE = 0
DIRECTION_FORWARD = 1
DIRECTION_ERROR = 2
DIRECTION_NOT_AVAILABLE = 3


def raw_status(raw: int, length: int) -> str:
    """Classify an unsigned J1939 raw value of ``length`` bits.

    For parameters of 8 bits or more the top byte tells: <= 0xFA valid, 0xFB..0xFD reserved
    (parameter-specific indicators), 0xFE error indicator, 0xFF not available (SAE J1939-71).
    Thus 16 bit >= 0xFB00 (above 64255), 24 bit >= 0xFB0000, 32 bit >= 0xFB000000 are missing.
    For 2-bit status parameters: 2 = error, 3 = not available.
    """
    if length == 2:
        return {FOM_ERROR: RAW_ERROR, FOM_NOT_AVAILABLE: RAW_NOT_AVAILABLE}.get(raw, RAW_OK)
    if length < 8:
        return RAW_OK
    top = raw >> (length - 8)
    if top <= 0xFA:
        return RAW_OK
    if top == 0xFE:
        return RAW_ERROR
    if top == 0xFF:
        return RAW_NOT_AVAILABLE
    return RAW_RESERVED


def max_valid_raw(length: int) -> int:
    """Largest raw value that is a measurement for a ``length``-bit J1939 parameter."""
    if length < 8:
        return (1 << length) - 1
    return ((0xFA + 1) << (length - 8)) - 1


# ---------------------------------------------------------------------------------------------
# Which DBC signal is which quantity.
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Binding:
    """Ties one DBC signal to a rollover quantity.

    ``fom``: 2-bit figure-of-merit signal gating the value; ``direction``: 2-bit ISO 11783
    direction signal giving the sign of a speed; ``j670_sign``: the sign change from the SAE J670
    frame to REP-103 (-1 for pitch and pitch rate).
    """

    message: str
    signal: str
    quantity: str
    fom: str | None = None
    direction: str | None = None
    j670_sign: float = 1.0


BINDINGS: tuple[Binding, ...] = (
    # SAE J1939-71 SSI, PGN 61459
    Binding('SSI', 'PitchAngle', 'pitch', fom='PitchAngleFigureOfMerit', j670_sign=-1.0),
    Binding('SSI', 'RollAngle', 'roll', fom='RollAngleFigureOfMerit'),
    Binding('SSI', 'PitchRate', 'pitch_rate', fom='PitchRateFigureOfMerit', j670_sign=-1.0),
    # SAE J1939-71 SSI2, PGN 61481
    Binding('SSI2', 'PitchAngleExtRange', 'pitch', fom='PitchAngleExtRangeFigureOfMerit',
            j670_sign=-1.0),
    Binding('SSI2', 'RollAngleExtRange', 'roll', fom='RollAngleExtRangeFigureOfMerit'),
    # SAE J1939-71 CCVS1, PGN 65265, SPN 84 (no direction: magnitude)
    Binding('CCVS1', 'WheelBasedVehicleSpeed', 'wheel_speed'),
    # ISO 11783-7 WBSD PGN 65096 and GBSD PGN 65097
    Binding('WBSD', 'WheelBasedMachineSpeed', 'wheel_speed',
            direction='WheelBasedMachineDirection'),
    Binding('GBSD', 'GroundBasedMachineSpeed', 'ground_speed',
            direction='GroundBasedMachineDirection'),
)

#: Latency signals (0.5 ms/bit) used when ``subtract_latency=True``.
LATENCY_SIGNALS = {'SSI': 'RollAndPitchMeasurementLatency', 'SSI2': 'RollPitchExtRangeLatency'}


@dataclass(frozen=True)
class CanValue:
    """One decoded measurement in SI units.

    ``quantity`` is one of :data:`QUANTITIES`; ``value`` is in rad, rad/s or m/s (speeds negative
    when the ISO 11783 direction says reverse); ``source`` is the DBC message name (``'SSI2'``);
    ``source_address`` the J1939 source address of the sender.
    """

    stamp_ns: int
    quantity: str
    value: float
    source: str
    source_address: int


def default_dbc_path() -> Path:
    """Locate ``j1939_rollover.dbc``.

    Order: ``$ROLLOVER_MONITOR_DBC`` (must exist when set); ``config/`` of the source tree (editable install); the
    ``share/rollover_monitor/config`` of the Python prefix (pip) or of the ament index (colcon).
    """
    env = os.environ.get('ROLLOVER_MONITOR_DBC')
    if env:
        if not Path(env).is_file():
            raise CanDecodeError(f'ROLLOVER_MONITOR_DBC={env} is not a file', path=env)
        return Path(env)
    candidates: list[Path] = []
    candidates.append(Path(__file__).resolve().parents[2] / 'config' / DBC_FILE_NAME)
    candidates.append(Path(sys.prefix) / 'share' / 'rollover_monitor' / 'config' / DBC_FILE_NAME)
    for path in candidates:
        if path.is_file():
            return path
    try:  # colcon install space
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory('rollover_monitor')) / 'config' / DBC_FILE_NAME
        candidates.append(path)
        if path.is_file():
            return path
    except Exception:  # noqa: BLE001 - ament index missing or package not registered
        pass
    raise CanDecodeError(
        f'{DBC_FILE_NAME} not found (looked in: {", ".join(str(p) for p in candidates)}); '
        'set ROLLOVER_MONITOR_DBC', path=str(candidates[0]))


def load_database(dbc_path: str | os.PathLike | None = None):
    """Load the DBC with the J1939 PGN mask, so that any priority and source address match.

    cantools is imported here, not with the module: its package imports python-can (for its
    tester), so building a decoder is where the CAN layer needs python-can installed; importing
    this module (or anything of the core) does not.
    """
    try:
        import cantools
    except ImportError as exc:
        raise CanDecodeError(f'cannot load a DBC: cantools (and the python-can it imports) is not installed: '
                             f'{exc}') from None
    path = Path(dbc_path) if dbc_path is not None else default_dbc_path()
    try:
        db = cantools.database.load_file(str(path), frame_id_mask=PGN_FRAME_ID_MASK)
    except FileNotFoundError:
        raise CanDecodeError(f'DBC file not found: {path}', path=str(path)) from None
    except Exception as exc:  # cantools raises several parse error types
        raise CanDecodeError(f'cannot load DBC {path}: {exc}', path=str(path)) from exc
    if not isinstance(db, cantools.database.can.Database):
        raise CanDecodeError(f'{path} is not a CAN database', path=str(path))
    return db


def _signal(message, name: str, path: str):
    try:
        return message.get_signal_by_name(name)
    except KeyError:
        raise CanDecodeError(f'DBC {path}: message {message.name} has no signal {name}',
                             path=path) from None


def _message(db, name: str, path: str):
    try:
        return db.get_message_by_name(name)
    except KeyError:
        raise CanDecodeError(f'DBC {path}: no message {name}', path=path) from None


def _end_byte(signal) -> int:
    """Bytes needed to hold a little-endian signal."""
    return (signal.start + signal.length + 7) // 8


def _check_convention(convention: str) -> None:
    if convention not in CONVENTIONS:
        raise ValueError(f'convention must be one of {CONVENTIONS}, got {convention!r}')


@dataclass(frozen=True)
class _BoundSignal:
    binding: Binding
    signal: object
    fom: object | None
    direction: object | None
    factor: float  # DBC unit -> SI, times the axis sign


@dataclass(frozen=True)
class _MessagePlan:
    name: str
    message: object
    length: int      # DBC length (8)
    needed: int      # bytes needed for the bound signals
    signals: tuple[_BoundSignal, ...]
    latency: object | None


class J1939Decoder:
    """Decode J1939 / ISO 11783 frames into :class:`CanValue` objects (SAE J1939-71, ISO 11783-7).

    ``decode()`` never raises on a bad frame: 11-bit ids, unknown PGNs and short frames are
    ignored and counted; missing values (J1939 not-available / error ranges, figure of merit
    2 or 3) are left out and counted. See :data:`COUNTER_NAMES`. Not meant for concurrent
    calls from several threads (the counters are plain ints).
    """

    def __init__(self, dbc_path: str | os.PathLike | None = None, *,
                 convention: str = 'rep103', subtract_latency: bool = False) -> None:
        """Load the DBC (default :func:`default_dbc_path`).

        ``convention``: ``'rep103'`` (pitch and pitch rate negated from SAE J670) or ``'j1939'``.
        ``subtract_latency``: when True, SSI/SSI2 values are stamped ``stamp_ns - latency`` using
        the message's measurement-latency byte (0.5 ms/bit) when it is valid.
        """
        _check_convention(convention)
        self.convention = convention
        self.subtract_latency = subtract_latency
        path = str(dbc_path) if dbc_path is not None else str(default_dbc_path())
        self.dbc_path = path
        self.db = load_database(path)
        self._plans: dict[str, _MessagePlan] = {}
        by_message: dict[str, list[Binding]] = {}
        for binding in BINDINGS:
            by_message.setdefault(binding.message, []).append(binding)
        for name, bindings in by_message.items():
            message = _message(self.db, name, path)
            bound = []
            needed = 0
            for b in bindings:
                sig = _signal(message, b.signal, path)
                fom = _signal(message, b.fom, path) if b.fom else None
                direction = _signal(message, b.direction, path) if b.direction else None
                sign = b.j670_sign if convention == 'rep103' else 1.0
                factor = to_si(1.0, sig.unit) * sign
                bound.append(_BoundSignal(b, sig, fom, direction, factor))
                for s in (sig, fom, direction):
                    if s is not None:
                        needed = max(needed, _end_byte(s))
            latency = None
            if name in LATENCY_SIGNALS:
                latency = _signal(message, LATENCY_SIGNALS[name], path)
            self._plans[name] = _MessagePlan(name, message, message.length, needed,
                                             tuple(bound), latency)
        self.counters: dict[str, int] = dict.fromkeys(COUNTER_NAMES, 0)

    @property
    def message_names(self) -> tuple[str, ...]:
        """Names of the DBC messages this decoder turns into values."""
        return tuple(self._plans)

    def reset_counters(self) -> None:
        """Set every counter back to 0."""
        for key in self.counters:
            self.counters[key] = 0

    def decode(self, stamp_ns: int, arbitration_id: int, data: bytes,
               is_extended: bool = True) -> list[CanValue]:
        """Decode one frame; returns the valid values it carries (possibly none)."""
        c = self.counters
        c['frames'] += 1
        if not is_extended:
            c['non_extended'] += 1
            return []
        try:
            arbitration_id = int(arbitration_id)
            payload = bytes(data)
        except (TypeError, ValueError):
            c['malformed'] += 1
            return []
        if not 0 <= arbitration_id <= 0x1FFFFFFF:
            c['malformed'] += 1
            return []
        try:
            message = self.db.get_message_by_frame_id(arbitration_id)
        except KeyError:
            c['unknown_id'] += 1
            return []
        plan = self._plans.get(message.name)
        if plan is None:  # in the DBC but not bound to a quantity
            c['unknown_id'] += 1
            return []
        if len(payload) < plan.needed:
            c['malformed'] += 1
            return []
        try:
            raw = message.decode(payload[:plan.length], decode_choices=False, scaling=False,
                                 allow_truncated=True)
        except Exception:  # noqa: BLE001 - cantools DecodeError or bitstruct errors
            c['malformed'] += 1
            return []
        c['decoded'] += 1
        stamp = int(stamp_ns)
        if self.subtract_latency and plan.latency is not None:
            lat_raw = raw.get(plan.latency.name)
            if lat_raw is not None and raw_status(lat_raw, plan.latency.length) == RAW_OK:
                ms = plan.latency.conversion.raw_to_scaled(lat_raw)
                stamp -= int(round(to_si(ms, plan.latency.unit) * 1e9))
        source_address = arbitration_id & 0xFF
        out: list[CanValue] = []
        for bs in plan.signals:
            value = self._value(bs, raw)
            if value is None:
                continue
            out.append(CanValue(stamp, bs.binding.quantity, value, plan.name, source_address))
        c['values'] += len(out)
        return out

    def decode_many(self, frames: Iterable[tuple[int, int, bytes, bool]]) -> list[CanValue]:
        """Decode ``(stamp_ns, arbitration_id, data, is_extended)`` tuples; values in order."""
        out: list[CanValue] = []
        for frame in frames:
            out.extend(self.decode(*frame))
        return out

    def _value(self, bs: _BoundSignal, raw: Mapping[str, int]) -> float | None:
        c = self.counters
        r = raw[bs.signal.name]
        status = raw_status(r, bs.signal.length)
        if status != RAW_OK:
            c[status] += 1
            return None
        if bs.fom is not None:
            fom_status = raw_status(raw[bs.fom.name], 2)
            if fom_status != RAW_OK:
                c[fom_status] += 1
                return None
        value = bs.signal.conversion.raw_to_scaled(r) * bs.factor
        if bs.direction is not None:
            direction = raw[bs.direction.name]
            if direction == DIRECTION_REVERSE:
                value = -value
            elif direction != DIRECTION_FORWARD:
                c['direction_unknown'] += 1
        return float(value)
