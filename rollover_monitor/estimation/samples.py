"""Plain input records of the estimator (no ROS, no CAN library).

All values are SI: rad, rad/s, m/s, m/s^2, nanosecond stamps.  Frames follow REP-103
(x forward, y left, z up); the accelerometer reads specific force as in REP-145 (+9.81 m/s^2
on the axis pointing up when at rest).

The records are deliberately dumb: constructing one never validates or raises.  The filter
validates every field before use and counts what it rejects (see ``RollFilter``), so a
shell can hand over whatever arrived on the wire.
"""
from __future__ import annotations

import array
import math
from typing import Any, NamedTuple, Optional, Sequence

import numpy as np

#: quantities a ``ScalarMeasurement`` may carry, and their units
QUANTITIES = {
    'roll': 'rad, Euler roll (about base x) from a slope sensor, REP-103: right side down > 0',
    'pitch': 'rad, Euler pitch (about base y) from a slope sensor, REP-103 sign: nose down > 0',
    'speed': 'm/s, signed forward (base x) speed, reversing < 0',
}


class ImuSample(NamedTuple):
    """One IMU reading, in the IMU's own frame (the filter applies the mount rotation).

    ``gyro``: angular velocity (3,) in rad/s.  ``accel``: specific force (3,) in m/s^2
    (REP-145: +g on the up axis at rest; gravity is *not* removed).  ``gyro_cov`` /
    ``accel_cov``: 3x3 covariances in the IMU frame, or ``None`` for "not provided"
    (then the configured default noise is used).  ``stamp_ns``: the sensor stamp.  Immutable (a
    named tuple: one is built per sample, so built cheaply).
    """

    stamp_ns: int
    gyro: Any
    accel: Any
    gyro_cov: Optional[Any] = None
    accel_cov: Optional[Any] = None


class ScalarMeasurement(NamedTuple):
    """One decoded CAN value: ``quantity`` is a key of ``QUANTITIES`` (immutable, a named tuple).

    ``variance`` in the quantity's unit squared, or ``None`` for the configured default.
    """

    stamp_ns: int
    quantity: str
    value: float
    variance: Optional[float] = None


#: an ``ImuSample`` covariance meaning "this field is not provided: disregard it" (sensor_msgs:
#: element 0 = -1; REP-145 also allows NaN there)
NOT_PROVIDED = 'not provided'


def covariance_or_none(values: Sequence[float] | np.ndarray | None):
    """Map a ROS row-major 9-element covariance to what ``ImuSample`` carries.

    sensor_msgs/Imu: element 0 == -1 (or NaN, REP-145) means "this field is not provided":
    ``NOT_PROVIDED`` (the filter disregards that block and counts it). All zeros means
    "covariance unknown": ``None`` (the configured default noise). ``None`` or a wrong length
    also gives ``None``. Other values give the 3x3 array; non-finite elements are kept, so that
    the filter rejects the sample as invalid.
    """
    if values is None:
        return None
    if ((type(values) is np.ndarray and values.dtype == np.float64 and values.size == 9)
            or (type(values) is array.array and values.typecode == 'd' and len(values) == 9)):
        # a message's float64[9] field (rosbags: ndarray, rclpy: array('d'))
        return covariance_of_bytes(values.tobytes())
    return _covariance(values)


def covariance_of_bytes(key: bytes):
    """``covariance_or_none`` of the 72 bytes of a float64[9] field in this machine's byte order.
    Sensors send the same covariance with every sample, so equal bytes give the same read-only
    result."""
    hit = _MEMO.get(key, _MISS)
    if hit is _MISS:
        hit = _covariance(np.frombuffer(key, dtype=np.float64))
        if isinstance(hit, np.ndarray):
            hit.setflags(write=False)
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.clear()
        _MEMO[key] = hit
    return hit


_MEMO: dict = {}
_MEMO_SIZE = 64
_MISS = object()


def _covariance(values):
    try:
        if len(values) == 9:           # the usual cases without building an array
            first = float(values[0])
            if first == -1.0 or math.isnan(first):
                return NOT_PROVIDED
            if isinstance(values, np.ndarray) and values.dtype == np.float64:
                if not values.any():
                    return None
            elif not any(float(v) != 0.0 for v in values):
                return None
    except (TypeError, ValueError):
        return None
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    if arr.size != 9:
        return None
    first = float(arr[0])
    if first == -1.0 or math.isnan(first):
        return NOT_PROVIDED
    if not np.any(arr):
        return None
    return arr.reshape(3, 3).copy()
