"""Plain dicts (rollover_monitor.conversions) -> rclpy messages, and the QoS profile of each kind.

``conversions`` builds every output as ``(topic, msgtype, stamp_ns, fields)`` with nested dicts,
so the node and the offline replay publish the same content. Here the fields become rclpy
message objects: a generic recursive setter driven by each class's
``get_fields_and_field_types()`` (nested messages, ``sequence<pkg/Type>`` lists such as the
KeyValues of a DiagnosticStatus, ``octet`` fields such as ``DiagnosticStatus.level`` which rclpy
wants as ``bytes``). The per-type plan is computed once and cached.
"""
from __future__ import annotations

import importlib
from functools import lru_cache

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)

from rollover_monitor import topics

__all__ = ['message_class', 'to_message', 'qos_profile', 'qos_for_topic', 'state_qos', 'QOS_KINDS']


# ---------------------------------------------------------------- QoS
def _latched() -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _diagnostics() -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _state() -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


QOS_KINDS = {
    'sensor': lambda: qos_profile_sensor_data,   # best effort, keep last 5
    'latched': _latched,                         # reliable, transient local, keep last 1
    'diagnostics': _diagnostics,                 # reliable, volatile, keep last 10
    'state': _state,                             # reliable, volatile, keep last 10 (+ deadline: state_qos)
}


def state_qos(deadline_s: float) -> QoSProfile:
    """QoS of /rollover/state with its deadline: the publisher promises a message at least every
    `deadline_s`; a subscriber asking for a deadline >= that gets a 'requested deadline missed'
    event when the monitor falls silent (a consumer's fault signal)."""
    from rclpy.duration import Duration
    qos = _state()
    qos.deadline = Duration(nanoseconds=int(round(deadline_s * 1e9)))
    return qos


def qos_profile(kind: str) -> QoSProfile:
    """The QoS profile of a kind of topics.py ('sensor', 'latched', 'diagnostics')."""
    try:
        return QOS_KINDS[kind]()
    except KeyError:
        raise ValueError(f'unknown QoS kind {kind!r}; expected one of {sorted(QOS_KINDS)}') from None


def qos_for_topic(topic: str) -> QoSProfile:
    """The QoS profile topics.QOS gives a topic."""
    return qos_profile(topics.QOS[topic])


# ---------------------------------------------------------------- message classes
@lru_cache(maxsize=None)
def message_class(msgtype: str):
    """'sensor_msgs/msg/Imu' (or 'sensor_msgs/Imu') -> the rclpy class sensor_msgs.msg.Imu."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f'not a message type: {msgtype!r}')
    pkg, sub, name = parts
    try:
        module = importlib.import_module(f'{pkg}.{sub}')
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {msgtype!r} is not installed') from None


_BYTE_TYPES = ('octet', 'byte')
_INT_TYPES = ('int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'char')
_FLOAT_TYPES = ('float', 'double', 'float32', 'float64')


def _kind(type_str: str):
    """Classify a field type string of get_fields_and_field_types()."""
    if type_str.startswith('sequence<') and type_str.endswith('>'):
        inner = type_str[len('sequence<'):-1].split(',')[0].strip()
        if '/' in inner:
            return ('msg_seq', inner)
        return ('array', inner)
    if type_str.endswith(']') and '[' in type_str:
        inner = type_str[:type_str.index('[')]
        if '/' in inner:
            return ('msg_seq', inner)
        return ('array', inner)
    if '/' in type_str:
        return ('msg', type_str)
    if type_str in _BYTE_TYPES:
        return ('byte', type_str)
    if type_str in _INT_TYPES:
        return ('int', type_str)
    if type_str in _FLOAT_TYPES:
        return ('float', type_str)
    if type_str == 'boolean':
        return ('bool', type_str)
    return ('plain', type_str)      # string, wstring, bounded strings


@lru_cache(maxsize=None)
def _plan(cls) -> dict:
    return {name: _kind(t) for name, t in cls.get_fields_and_field_types().items()}


def _byte(value) -> bytes:
    if isinstance(value, (bytes, bytearray)):
        return bytes(value[:1])
    return bytes([int(value) & 0xFF])


def _fill(msg, fields: dict):
    plan = _plan(type(msg))
    for name, value in fields.items():
        try:
            kind, sub = plan[name]
        except KeyError:
            raise ValueError(f'{type(msg).__name__} has no field {name!r}') from None
        if kind == 'msg':
            if isinstance(value, dict):
                _fill(getattr(msg, name), value)
            else:
                setattr(msg, name, value)
        elif kind == 'msg_seq':
            cls = message_class(sub)
            setattr(msg, name, [_fill(cls(), v) if isinstance(v, dict) else v for v in value])
        elif kind == 'byte':
            setattr(msg, name, _byte(value))
        elif kind == 'float':
            setattr(msg, name, float(value))
        elif kind == 'int':
            setattr(msg, name, int(value))
        elif kind == 'bool':
            setattr(msg, name, bool(value))
        elif kind == 'array':
            if sub in _BYTE_TYPES:
                value = [_byte(v) for v in value]
            elif sub in _FLOAT_TYPES:
                value = [float(v) for v in value]
            setattr(msg, name, value)
        else:
            setattr(msg, name, value)
    return msg


def to_message(msgtype: str, fields: dict):
    """Build an rclpy message of `msgtype` from nested plain fields (missing fields keep defaults)."""
    return _fill(message_class(msgtype)(), fields)


def from_plain(item: tuple):
    """(topic, msgtype, stamp_ns, fields) -> (topic, rclpy message)."""
    topic, msgtype, _stamp, fields = item
    return topic, to_message(msgtype, fields)

