"""Plain dicts <-> rosbags messages and CDR bytes (the bag side of ``rollover_monitor.conversions``).

``conversions`` describes every message the monitor publishes as ``(topic, msgtype, stamp_ns,
fields)`` with nested plain dicts. Here those dicts become rosbags message objects (built from
the typestore's field definitions, so any ROS 2 Jazzy type works) and CDR bytes. A missing field
gets the ROS default (0, 0.0, '', False, empty sequence, zero array).

The types published at the IMU rate or decoded from a CAN log at its rate (std_msgs Float64 /
UInt8 / Bool, geometry_msgs Vector3Stamped / TwistStamped, diagnostic_msgs DiagnosticStatus /
DiagnosticArray) are packed directly with ``struct``; the tests check those bytes against
rosbags' own serialiser. The monitor's usual input, sensor_msgs/Imu, is read straight from its
bytes (``imu_sample_of_cdr``) when they have the plain layout; the tests check that reading
against rosbags' deserialiser and ``conversions.imu_sample``.
"""
from __future__ import annotations

import struct
import sys
from functools import lru_cache

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from rollover_monitor import state_definition
from rollover_monitor.estimation.samples import ImuSample, covariance_of_bytes

_NUMPY = {
    'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'int8': np.int8, 'uint8': np.uint8,
    'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32, 'uint32': np.uint32,
    'int64': np.int64, 'uint64': np.uint64, 'float32': np.float32, 'float64': np.float64,
}
_DEFAULT = {'bool': False, 'string': '', 'wstring': '', 'float32': 0.0, 'float64': 0.0}

_BASE, _NAME, _ARRAY, _SEQUENCE = Nodetype.BASE, Nodetype.NAME, Nodetype.ARRAY, Nodetype.SEQUENCE
_CDR_LE = b'\x00\x01\x00\x00'


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy typestore shared by the readers and writers of this package, with the
    project's own ``rollover_monitor_msgs/msg/RolloverState``."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg(state_definition.DEFINITION, state_definition.STATE_TYPE))
    return ts


def _base_value(kind: str, value):
    if value is None:
        return _DEFAULT.get(kind, 0)
    if kind in ('string', 'wstring'):
        return str(value)
    if kind == 'bool':
        return bool(value)
    if kind in ('float32', 'float64'):
        return float(value)
    return int(value)


def _compile_field(ts, node, desc):
    nodetype = Nodetype(node)
    if nodetype == _BASE:
        kind = desc[0]
        return lambda v: _base_value(kind, v)
    if nodetype == _NAME:
        sub = _builder(ts, desc)
        return sub
    sub_node, length = desc
    sub_type = Nodetype(sub_node[0])
    if sub_type == _BASE and sub_node[1][0] in _NUMPY:
        dtype = _NUMPY[sub_node[1][0]]
        if nodetype == _ARRAY:
            return lambda v: (np.zeros(length, dtype=dtype) if v is None
                              else np.asarray(v, dtype=dtype).reshape(length))
        return lambda v: np.zeros(0, dtype=dtype) if v is None else np.asarray(v, dtype=dtype).reshape(-1)
    item = _compile_field(ts, *sub_node)
    if nodetype == _ARRAY:
        return lambda v: [item(x) for x in (v if v is not None else [None] * length)]
    return lambda v: [item(x) for x in (v or [])]


_BUILDERS: dict = {}


def _builder(ts, msgtype):
    key = (id(ts), msgtype)
    b = _BUILDERS.get(key)
    if b is not None:
        return b
    cls = ts.types[msgtype]
    _consts, fdefs = ts.fielddefs[msgtype]
    slots = []

    def build(value):
        value = value or {}
        return cls(**{name: conv(value.get(name)) for name, conv in slots})

    _BUILDERS[key] = build      # registered before compiling the fields (recursive types)
    for name, (node, desc) in fdefs:
        slots.append((name, _compile_field(ts, node, desc)))
    return build


def build(msgtype: str, fields: dict, ts=None):
    """A rosbags message object of `msgtype` from nested plain dicts (missing fields: defaults)."""
    ts = ts or typestore()
    if msgtype not in ts.types:
        raise KeyError(f'unknown message type {msgtype}')
    return _builder(ts, msgtype)(fields)


# ---------------------------------------------------------------- fast paths (checked in tests)
def _pack_float64(fields):
    return struct.pack('<4sd', _CDR_LE, float(fields.get('data', 0.0)))


def _pack_uint8(fields):
    return struct.pack('<4sB', _CDR_LE, int(fields.get('data', 0)) & 0xFF)


def _pack_bool(fields):
    return struct.pack('<4s?', _CDR_LE, bool(fields.get('data', False)))


def _pack_header(out: bytearray, header: dict) -> None:
    stamp = header.get('stamp', {})
    frame = str(header.get('frame_id', '')).encode()
    out += struct.pack('<iII', int(stamp.get('sec', 0)), int(stamp.get('nanosec', 0)), len(frame) + 1)
    out += frame + b'\x00'


def _align(out: bytearray, n: int) -> None:
    pad = (-(len(out) - 4)) % n       # CDR alignment counts from after the encapsulation header
    out += b'\x00' * pad


def _pack_vector3_stamped(fields):
    out = bytearray(_CDR_LE)
    _pack_header(out, fields.get('header', {}))
    _align(out, 8)
    v = fields.get('vector', {})
    out += struct.pack('<3d', float(v.get('x', 0.0)), float(v.get('y', 0.0)), float(v.get('z', 0.0)))
    return bytes(out)


def _pack_twist_stamped(fields):
    out = bytearray(_CDR_LE)
    _pack_header(out, fields.get('header', {}))
    _align(out, 8)
    tw = fields.get('twist', {})
    for part in ('linear', 'angular'):
        v = tw.get(part, {})
        out += struct.pack('<3d', float(v.get('x', 0.0)), float(v.get('y', 0.0)), float(v.get('z', 0.0)))
    return bytes(out)


_U32 = struct.Struct('<I').pack
_ZEROS = (b'', b'\x00', b'\x00\x00', b'\x00\x00\x00')


def _pack_strings(out: bytearray, texts) -> None:
    """CDR strings one after the other (each: 4-aligned uint32 length incl. NUL, bytes, NUL)."""
    for text in texts:
        data = text.encode() if isinstance(text, str) else str(text).encode()
        pad = -(len(out) - 4) & 3
        if pad:
            out += _ZEROS[pad]
        out += _U32(len(data) + 1)
        out += data
        out.append(0)


def _pack_status_into(out: bytearray, st: dict) -> None:
    out.append(int(st.get('level', 0)) & 0xFF)
    _pack_strings(out, (st.get('name', ''), st.get('message', ''), st.get('hardware_id', '')))
    values = st.get('values') or []
    pad = -(len(out) - 4) & 3
    if pad:
        out += _ZEROS[pad]
    out += _U32(len(values))
    flat = []
    for kv in values:
        flat.append(kv.get('key', ''))
        flat.append(kv.get('value', ''))
    _pack_strings(out, flat)


def _pack_diagnostic_status(fields):
    out = bytearray(_CDR_LE)
    _pack_status_into(out, fields)
    return bytes(out)


def _pack_diagnostic_array(fields):
    out = bytearray(_CDR_LE)
    _pack_header(out, fields.get('header', {}))
    status = fields.get('status') or []
    _align(out, 4)
    out += struct.pack('<I', len(status))
    for st in status:
        _pack_status_into(out, st)
    return bytes(out)


_STATE_FIGURES = ('max_speed_m_s', 'static_margin_deg', 'energy_margin_j', 'time_to_rollover_s', 'rops_energy_j',
                  'rops_energy_ratio', 'rops_rating_j', 'tilt_deg')
_STATE_ESTIMATE = ('roll_rad', 'roll_std_rad', 'pitch_rad', 'pitch_std_rad', 'roll_rate_rad_s', 'speed_m_s',
                   'yaw_rate_rad_s')
_D8 = struct.Struct('<8d').pack
_D7 = struct.Struct('<7d').pack


def _pack_rollover_state(fields):
    """rollover_monitor_msgs/RolloverState (field order of the .msg: CDR order)."""
    out = bytearray(_CDR_LE)
    _pack_header(out, fields.get('header', {}))
    out.append(int(fields.get('level', 0)) & 0xFF)
    _pack_strings(out, (fields.get('level_name', ''),))
    reasons = fields.get('reasons') or []
    _align(out, 4)
    out += _U32(len(reasons))
    _pack_strings(out, reasons)
    out.append(1 if fields.get('stop_request', False) else 0)
    _align(out, 8)
    g = fields.get
    out += _D8(*(float(g(k, 0.0)) for k in _STATE_FIGURES))
    _pack_strings(out, (g('side', ''),))
    out.append(1 if g('continuous_rolling', False) else 0)
    _align(out, 8)
    out += _D7(*(float(g(k, 0.0)) for k in _STATE_ESTIMATE))
    return bytes(out)


FAST = {
    state_definition.STATE_TYPE: _pack_rollover_state,
    'std_msgs/msg/Float64': _pack_float64,
    'std_msgs/msg/UInt8': _pack_uint8,
    'std_msgs/msg/Bool': _pack_bool,
    'geometry_msgs/msg/Vector3Stamped': _pack_vector3_stamped,
    'geometry_msgs/msg/TwistStamped': _pack_twist_stamped,
    'diagnostic_msgs/msg/DiagnosticStatus': _pack_diagnostic_status,
    'diagnostic_msgs/msg/DiagnosticArray': _pack_diagnostic_array,
}


def serialize(msgtype: str, fields: dict, ts=None, fast: bool = True) -> bytes:
    """CDR bytes (little endian, as rosbag2 stores them) of a message given as plain dicts."""
    if fast and msgtype in FAST:
        return FAST[msgtype](fields)
    ts = ts or typestore()
    return bytes(ts.serialize_cdr(build(msgtype, fields, ts), msgtype))


def deserialize(raw, msgtype: str, ts=None):
    """A rosbags message object from CDR bytes."""
    ts = ts or typestore()
    return ts.deserialize_cdr(raw, msgtype)


def has_header(msgtype: str, ts=None) -> bool:
    """True when the first field of `msgtype` is a std_msgs/Header (its stamp is at CDR bytes 4..12)."""
    ts = ts or typestore()
    try:
        _consts, fdefs = ts.fielddefs[msgtype]
    except KeyError:
        return False
    if not fdefs:
        return False
    _name, (node, desc) = fdefs[0]
    return int(node) == _NAME and desc == 'std_msgs/msg/Header'


def header_stamp_ns(raw) -> int | None:
    """Header stamp of a CDR message whose first field is a std_msgs/Header (None if too short)."""
    if len(raw) < 12:
        return None
    little = raw[1] == 1
    sec, nsec = struct.unpack_from('<iI' if little else '>iI', raw, 4)
    return sec * 1_000_000_000 + nsec


def header_stamp_parts(raw) -> tuple[int, int] | None:
    """(sec, nanosec) of a CDR message whose first field is a std_msgs/Header, as stored."""
    if len(raw) < 12:
        return None
    return struct.unpack_from('<iI' if raw[1] == 1 else '>iI', raw, 4)


def with_header_stamp(raw, stamp_ns: int) -> bytes:
    """A copy of CDR bytes with the std_msgs/Header stamp replaced (same length, same layout)."""
    out = bytearray(raw)
    little = out[1] == 1
    struct.pack_into('<iI' if little else '>iI', out, 4, int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000))
    return bytes(out)


# ---------------------------------------------------------------- the IMU input, read straight
_HEADER = struct.Struct('<iII')       # stamp.sec, stamp.nanosec, frame_id length (incl. NUL)
_VEC3 = struct.Struct('<3d')
#: the bytes after the header (8-aligned): orientation (4 float64), its covariance (9), angular
#: velocity (3), its covariance (9), linear acceleration (3), its covariance (9)
_IMU_BODY = 37 * 8
_LITTLE = sys.byteorder == 'little'
#: an ImuSample from all its fields at once, without the named tuple's Python-level constructor
_new = tuple.__new__


def imu_sample_of_cdr(raw):
    """``(ImuSample, frame_id)`` of the CDR bytes of a sensor_msgs/Imu, equal to
    ``conversions.imu_sample`` of rosbags' message and its ``header.frame_id``; None when the bytes
    are not the plain little-endian layout of exactly one message (a big-endian bag, an empty or
    unterminated frame_id, a size that does not match), and then rosbags' deserialiser reads it
    (and refuses what is corrupt)."""
    fields = imu_fields_of_cdr(raw)
    return None if fields is None else imu_sample_of_fields(fields)


def imu_sample_of_fields(fields):
    """``(ImuSample, frame_id)`` of ``imu_fields_of_cdr``'s plain values."""
    stamp, gyro, accel, gyro_cov, accel_cov, frame_id = fields
    return _new(ImuSample, (stamp, gyro, accel, covariance_of_bytes(gyro_cov), covariance_of_bytes(accel_cov))), frame_id


def imu_fields_of_cdr(raw):
    """The plain values ``imu_sample_of_cdr`` reads (stamp ns, gyro and accel as lists of three
    floats, the 72 bytes of each covariance, frame_id), or None: cheap to send to another
    process."""
    n = len(raw)
    if not _LITTLE or n < 16 + _IMU_BODY or raw[0] != 0 or raw[1] != 1:
        return None
    sec, nanosec, length = _HEADER.unpack_from(raw, 4)
    end = 16 + length
    if length == 0 or end > n or raw[end - 1] != 0:
        return None
    body = 4 + ((end - 4 + 7) & ~7)
    if body + _IMU_BODY != n:
        return None
    try:
        frame_id = bytes(raw[16:end - 1]).decode()
    except UnicodeDecodeError:
        return None
    raw = bytes(raw)
    g = body + 104                    # angular velocity; its covariance at + 24
    a = body + 200                    # linear acceleration; its covariance at + 24
    return (sec * 1_000_000_000 + nanosec, list(_VEC3.unpack_from(raw, g)), list(_VEC3.unpack_from(raw, a)),
            raw[g + 24:g + 96], raw[a + 24:a + 96], frame_id)
