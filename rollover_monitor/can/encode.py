"""J1939 / ISO 11783 encoding through the same DBC as the decoder: SI values in, frames out.

Used by simulations, tests and the demo-data generator; the decoder (``decode.py``) is the
inverse, and its rules (not-available and error raw values, figures of merit, the REP-103 / J670
axis convention) apply in reverse here.
"""
from __future__ import annotations

import math
import os
from typing import Mapping

from rollover_monitor.can.decode import (DEFAULT_SOURCE_ADDRESS, DIRECTION_FORWARD, DIRECTION_NOT_AVAILABLE,
                                         DIRECTION_REVERSE, FOM_NOT_AVAILABLE, _MAX_SOURCE_ADDRESS,
                                         _check_convention, _message, default_dbc_path, from_si,
                                         load_database, max_valid_raw)
from rollover_monitor.can.errors import CanEncodeError

def _to_raw(signal, physical: float) -> int:
    """Physical value in the DBC unit -> raw, refusing values outside the J1939 valid range."""
    if physical is None or not math.isfinite(physical):
        raise CanEncodeError(f'{signal.name}: value {physical!r} is not finite',
                             signal=signal.name)
    raw = int(round((physical - signal.offset) / signal.scale))
    top = max_valid_raw(signal.length)
    if not 0 <= raw <= top:
        lo = signal.conversion.raw_to_scaled(0)
        hi = signal.conversion.raw_to_scaled(top)
        raise CanEncodeError(f'{signal.name}: {physical} {signal.unit} outside the valid range '
                             f'{lo}..{hi} {signal.unit}', signal=signal.name)
    return raw


def not_available_raw(length: int) -> int:
    """The J1939 'not available' raw value of a ``length``-bit parameter (all ones)."""
    return (1 << length) - 1


class J1939Encoder:
    """Build J1939 / ISO 11783 frames from SI values with the same DBC as :class:`J1939Decoder`.

    Returns ``(arbitration_id, data)`` with a 29-bit id (DBC priority unless ``priority`` is given,
    source address ``sa``) and 8 data bytes. ``None`` for a value sends the J1939 not-available
    raw value (all ones) and, where the message has one, figure of merit 3. Signals not set are
    sent as not available. Angles are taken in the decoder's ``convention`` (REP-103 by default).
    """

    def __init__(self, dbc_path: str | os.PathLike | None = None, *,
                 convention: str = 'rep103') -> None:
        """Load the DBC (default :func:`default_dbc_path`)."""
        _check_convention(convention)
        self.convention = convention
        self.dbc_path = str(dbc_path) if dbc_path is not None else str(default_dbc_path())
        self.db = load_database(self.dbc_path)

    # -- generic ------------------------------------------------------------------------------
    def frame_id(self, message_name: str, *, sa: int = DEFAULT_SOURCE_ADDRESS,
                 priority: int | None = None) -> int:
        """29-bit id of ``message_name`` sent from ``sa`` (priority 0..7, default the DBC's)."""
        message = _message(self.db, message_name, self.dbc_path)
        if not 0 <= int(sa) <= _MAX_SOURCE_ADDRESS:
            raise CanEncodeError(f'source address {sa!r} outside 0..0xFD')
        frame_id = (message.frame_id & ~0xFF) | int(sa)
        if priority is not None:
            if not 0 <= int(priority) <= 7:
                raise CanEncodeError(f'priority {priority!r} outside 0..7')
            frame_id = (frame_id & ~(0x7 << 26)) | (int(priority) << 26)
        return frame_id

    def encode(self, message_name: str, values: Mapping[str, float | int | None], *,
               sa: int = DEFAULT_SOURCE_ADDRESS, priority: int | None = None,
               raw: bool = False) -> tuple[int, bytes]:
        """Encode signals given by DBC name, in DBC units (or raw ints with ``raw=True``).

        Unset or ``None`` signals get the not-available raw value (all ones).
        """
        message = _message(self.db, message_name, self.dbc_path)
        raws: dict[str, int] = {}
        names = {s.name for s in message.signals}
        unknown = set(values) - names
        if unknown:
            raise CanEncodeError(f'{message_name} has no signal(s) {sorted(unknown)}')
        for sig in message.signals:
            v = values.get(sig.name)
            if v is None:
                raws[sig.name] = not_available_raw(sig.length)
            elif raw:
                iv = int(v)
                if not 0 <= iv <= not_available_raw(sig.length):
                    raise CanEncodeError(f'{sig.name}: raw {v} does not fit {sig.length} bits',
                                         signal=sig.name)
                raws[sig.name] = iv
            else:
                raws[sig.name] = _to_raw(sig, float(v))
        data = message.encode(raws, scaling=False, strict=False, padding=True)
        return self.frame_id(message_name, sa=sa, priority=priority), bytes(data)

    def _pitch_j670(self, pitch: float | None) -> float | None:
        if pitch is None:
            return None
        return -pitch if self.convention == 'rep103' else pitch

    @staticmethod
    def _deg(value: float | None) -> float | None:
        return None if value is None else from_si(value, 'deg')

    @staticmethod
    def _fom(value: float | None, fom: int) -> int:
        return FOM_NOT_AVAILABLE if value is None else int(fom)

    @staticmethod
    def _latency_ms(latency_s: float | None) -> float | None:
        return None if latency_s is None else from_si(latency_s, 'ms')

    # -- SAE J1939-71 slope sensors ----------------------------------------------------------
    def encode_ssi(self, roll_rad: float | None, pitch_rad: float | None,
                   pitch_rate_rad_s: float | None = None, *, sa: int = DEFAULT_SOURCE_ADDRESS,
                   priority: int | None = None, roll_fom: int = 0, pitch_fom: int = 0,
                   pitch_rate_fom: int = 0, compensated: int = 1,
                   latency_s: float | None = 0.0) -> tuple[int, bytes]:
        """SSI, PGN 61459 (SAE J1939-71): +-64.51 deg (deg/s), 0.002 per bit."""
        return self.encode('SSI', {
            'PitchAngle': self._deg(self._pitch_j670(pitch_rad)),
            'RollAngle': self._deg(roll_rad),
            'PitchRate': self._deg(self._pitch_j670(pitch_rate_rad_s)),
            'PitchAngleFigureOfMerit': self._fom(pitch_rad, pitch_fom),
            'RollAngleFigureOfMerit': self._fom(roll_rad, roll_fom),
            'PitchRateFigureOfMerit': self._fom(pitch_rate_rad_s, pitch_rate_fom),
            'PitchAndRollCompensated': compensated,
            'RollAndPitchMeasurementLatency': self._latency_ms(latency_s),
        }, sa=sa, priority=priority)

    def encode_ssi2(self, roll_rad: float | None, pitch_rad: float | None, *,
                    sa: int = DEFAULT_SOURCE_ADDRESS, priority: int | None = None,
                    roll_fom: int = 0, pitch_fom: int = 0, compensation: int = 1,
                    latency_s: float | None = 0.0) -> tuple[int, bytes]:
        """SSI2, PGN 61481 (SAE J1939-71): -250..252 deg, 1/32768 deg per bit."""
        return self.encode('SSI2', {
            'PitchAngleExtRange': self._deg(self._pitch_j670(pitch_rad)),
            'RollAngleExtRange': self._deg(roll_rad),
            'PitchAngleExtRangeCompensation': compensation,
            'PitchAngleExtRangeFigureOfMerit': self._fom(pitch_rad, pitch_fom),
            'RollAngleExtRangeCompensation': compensation,
            'RollAngleExtRangeFigureOfMerit': self._fom(roll_rad, roll_fom),
            'RollPitchExtRangeLatency': self._latency_ms(latency_s),
        }, sa=sa, priority=priority)

    # -- speeds ------------------------------------------------------------------------------
    def encode_ccvs1(self, speed_mps: float | None, *, sa: int = DEFAULT_SOURCE_ADDRESS,
                     priority: int | None = None) -> tuple[int, bytes]:
        """CCVS1, PGN 65265, SPN 84 (SAE J1939-71): 1/256 km/h per bit, magnitude only."""
        kmh = None if speed_mps is None else from_si(abs(speed_mps), 'km/h')
        return self.encode('CCVS1', {'WheelBasedVehicleSpeed': kmh}, sa=sa, priority=priority)

    def _speed_distance(self, message: str, prefix: str, speed_mps: float | None,
                        distance_m: float | None, direction: int | None, sa: int,
                        priority: int | None, extra: Mapping[str, int]) -> tuple[int, bytes]:
        if direction is None:
            if speed_mps is None:
                direction = DIRECTION_NOT_AVAILABLE
            else:
                direction = DIRECTION_REVERSE if speed_mps < 0 else DIRECTION_FORWARD
        values: dict[str, float | int | None] = {
            f'{prefix}MachineSpeed':
                None if speed_mps is None else from_si(abs(speed_mps), 'mm/s'),
            f'{prefix}MachineDistance': None if distance_m is None else from_si(distance_m, 'mm'),
            f'{prefix}MachineDirection': int(direction),
        }
        values.update(extra)
        return self.encode(message, values, sa=sa, priority=priority)

    def encode_wbsd(self, speed_mps: float | None, distance_m: float | None = None, *,
                    direction: int | None = None, sa: int = DEFAULT_SOURCE_ADDRESS,
                    priority: int | None = None) -> tuple[int, bytes]:
        """WBSD, PGN 65096 (ISO 11783-7): speed 1 mm/s per bit, distance 1 mm per bit.

        ``direction`` defaults to the sign of ``speed_mps`` (0 reverse, 1 forward).
        """
        return self._speed_distance('WBSD', 'WheelBased', speed_mps, distance_m, direction, sa,
                                    priority, {'KeySwitchState': 1})

    def encode_gbsd(self, speed_mps: float | None, distance_m: float | None = None, *,
                    direction: int | None = None, sa: int = DEFAULT_SOURCE_ADDRESS,
                    priority: int | None = None) -> tuple[int, bytes]:
        """GBSD, PGN 65097 (ISO 11783-7): speed 1 mm/s per bit, distance 1 mm per bit."""
        return self._speed_distance('GBSD', 'GroundBased', speed_mps, distance_m, direction, sa,
                                    priority, {})


_DEFAULT_ENCODER: J1939Encoder | None = None


def default_encoder() -> J1939Encoder:
    """A shared :class:`J1939Encoder` on the default DBC (REP-103 convention)."""
    global _DEFAULT_ENCODER
    if _DEFAULT_ENCODER is None:
        _DEFAULT_ENCODER = J1939Encoder()
    return _DEFAULT_ENCODER


def encode_ssi(roll_rad, pitch_rad, pitch_rate_rad_s=None, **kwargs) -> tuple[int, bytes]:
    """SSI frame from REP-103 angles (see :meth:`J1939Encoder.encode_ssi`)."""
    return default_encoder().encode_ssi(roll_rad, pitch_rad, pitch_rate_rad_s, **kwargs)


def encode_ssi2(roll_rad, pitch_rad, **kwargs) -> tuple[int, bytes]:
    """SSI2 frame from REP-103 angles (see :meth:`J1939Encoder.encode_ssi2`)."""
    return default_encoder().encode_ssi2(roll_rad, pitch_rad, **kwargs)


def encode_ccvs1(speed_mps, **kwargs) -> tuple[int, bytes]:
    """CCVS1 frame (see :meth:`J1939Encoder.encode_ccvs1`)."""
    return default_encoder().encode_ccvs1(speed_mps, **kwargs)


def encode_wbsd(speed_mps, distance_m=None, **kwargs) -> tuple[int, bytes]:
    """WBSD frame (see :meth:`J1939Encoder.encode_wbsd`)."""
    return default_encoder().encode_wbsd(speed_mps, distance_m, **kwargs)


def encode_gbsd(speed_mps, distance_m=None, **kwargs) -> tuple[int, bytes]:
    """GBSD frame (see :meth:`J1939Encoder.encode_gbsd`)."""
    return default_encoder().encode_gbsd(speed_mps, distance_m, **kwargs)
