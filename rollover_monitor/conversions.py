"""Messages <-> core values, without importing any ROS or bag library.

Inputs are read duck-typed (rclpy messages and rosbags messages have the same field names).
Outputs are built as plain nested dicts `(topic, msgtype, stamp_ns, fields)`; each shell turns
them into its own message classes (rclpy for the node, rosbags for bag files), so the node and
the replay publish exactly the same things.
"""
from __future__ import annotations

import math

from rollover_monitor import topics
from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement, covariance_or_none


def stamp_ns_of(msg) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def stamp_fields(stamp_ns: int) -> dict:
    return {'sec': int(stamp_ns // 1_000_000_000), 'nanosec': int(stamp_ns % 1_000_000_000)}


def header(stamp_ns: int, frame_id: str = 'base_link') -> dict:
    return {'stamp': stamp_fields(stamp_ns), 'frame_id': frame_id}


def _vec(v):
    return [float(v.x), float(v.y), float(v.z)]


def imu_sample(msg) -> ImuSample:
    """sensor_msgs/Imu -> ImuSample; covariance element 0 == -1 or NaN means 'not provided'."""
    return ImuSample(stamp_ns=stamp_ns_of(msg), gyro=_vec(msg.angular_velocity), accel=_vec(msg.linear_acceleration),
                     gyro_cov=covariance_or_none(msg.angular_velocity_covariance),
                     accel_cov=covariance_or_none(msg.linear_acceleration_covariance))


def slope_measurements(msg) -> list:
    """geometry_msgs/Vector3Stamped (x roll, y pitch) -> measurements. A NaN field is passed on
    and rejected (and counted) by the filter as 'not available'."""
    return _slope(stamp_ns_of(msg), msg.vector.x, msg.vector.y)


def _slope(stamp_ns: int, roll, pitch) -> list:
    return [ScalarMeasurement(stamp_ns, 'roll', float(roll)), ScalarMeasurement(stamp_ns, 'pitch', float(pitch))]


def speed_measurement(msg, quantity: str = 'speed') -> ScalarMeasurement:
    """geometry_msgs/TwistStamped (linear.x) -> speed measurement ('speed', 'wheel_speed' or
    'ground_speed'; the monitor prefers ground speed when both are fresh)."""
    return ScalarMeasurement(stamp_ns_of(msg), quantity, float(msg.twist.linear.x))


#: input kind of each input topic
TOPIC_KINDS = {topics.IMU: 'imu', topics.CAN_SLOPE: 'slope', topics.CAN_WHEEL_SPEED: 'wheel_speed',
               topics.CAN_GROUND_SPEED: 'ground_speed'}


def input_measurements(topic_kind: str, msg):
    """Dispatch by input kind: 'imu', 'slope', 'speed', 'wheel_speed', 'ground_speed'."""
    if topic_kind == 'imu':
        return [imu_sample(msg)]
    if topic_kind == 'slope':
        return slope_measurements(msg)
    return [speed_measurement(msg, topic_kind)]


def plain_measurements(topic_kind: str, fields: dict) -> list:
    """``input_measurements`` of a slope or speed message given as the plain dicts of
    ``can_value_messages`` (the replay of a CAN log feeds these without building the message):
    the same measurements, value for value."""
    st = fields['header']['stamp']
    s = int(st['sec']) * 1_000_000_000 + int(st['nanosec'])
    if topic_kind == 'slope':
        return _slope(s, fields['vector']['x'], fields['vector']['y'])
    return [ScalarMeasurement(s, topic_kind, float(fields['twist']['linear']['x']))]


# ---------------------------------------------------------------- CAN values -> messages
def can_value_messages(values, frame_id: str = 'base_link') -> list:
    """Decoded CAN values -> (topic, msgtype, stamp_ns, fields). Roll and pitch of one frame share a
    Vector3Stamped; a quantity missing from the frame is NaN (not available)."""
    out = []
    slope = {}
    for v in values:
        if v.quantity in ('roll', 'pitch'):
            slope.setdefault(v.stamp_ns, {})[v.quantity] = v.value
        elif v.quantity in ('wheel_speed', 'ground_speed'):
            topic = topics.CAN_WHEEL_SPEED if v.quantity == 'wheel_speed' else topics.CAN_GROUND_SPEED
            out.append((topic, topics.INPUT_TOPICS[topic], v.stamp_ns,
                        {'header': header(v.stamp_ns, frame_id),
                         'twist': {'linear': {'x': v.value, 'y': 0.0, 'z': 0.0},
                                   'angular': {'x': 0.0, 'y': 0.0, 'z': 0.0}}}))
    for stamp, q in slope.items():
        out.append((topics.CAN_SLOPE, topics.INPUT_TOPICS[topics.CAN_SLOPE], stamp,
                    {'header': header(stamp, frame_id),
                     'vector': {'x': q.get('roll', math.nan), 'y': q.get('pitch', math.nan), 'z': 0.0}}))
    return out


# ---------------------------------------------------------------- monitor outputs -> messages
_LEVEL_NAMES = ('OK', 'CAUTION', 'WARNING', 'DANGER', 'SENSOR_FAULT')


def state_stamp_ns(out) -> int:
    """The stamp of a state: the IMU stamp the estimate stands at (a tick before any estimate:
    the monitor's stamp)."""
    st = out.estimate.stamp_ns
    return int(st) if st is not None and st >= 0 else int(out.stamp_ns)


def state_fields(out, frame_id: str = 'base_link', rops_rating_j: float = math.nan) -> dict:
    """rollover_monitor_msgs/RolloverState fields of one monitor output (plain values)."""
    r, e = out.risk, out.estimate
    level = int(r.level)
    return {'header': header(state_stamp_ns(out), frame_id),
            'level': level, 'level_name': _LEVEL_NAMES[level] if 0 <= level < 5 else str(level),
            'reasons': [str(x) for x in r.reasons],
            'stop_request': bool(r.stop_request), 'max_speed_m_s': float(r.recommended_max_speed),
            'static_margin_deg': float(r.static_margin_deg), 'energy_margin_j': float(r.energy_margin_j),
            'time_to_rollover_s': float(r.time_to_rollover_s), 'rops_energy_j': float(r.expected_rops_energy_j),
            'rops_energy_ratio': float(r.rops_energy_ratio), 'rops_rating_j': float(rops_rating_j),
            'tilt_deg': float(r.tilt_deg), 'side': str(r.side), 'continuous_rolling': bool(r.continuous_rolling),
            'roll_rad': float(e.roll), 'roll_std_rad': float(e.roll_std),
            'pitch_rad': float(e.pitch), 'pitch_std_rad': float(e.pitch_std),
            'roll_rate_rad_s': float(e.roll_rate), 'speed_m_s': float(e.speed), 'yaw_rate_rad_s': float(e.yaw_rate)}


def state_message(out, frame_id: str = 'base_link', rops_rating_j: float = math.nan) -> tuple:
    return (topics.STATE, topics.STATE_TYPE, state_stamp_ns(out), state_fields(out, frame_id, rops_rating_j))


def level_messages(out) -> list:
    """/rollover/level and /rollover/stop of one monitor output (published together)."""
    r, s = out.risk, out.stamp_ns
    return [(topics.LEVEL, 'std_msgs/msg/UInt8', s, {'data': int(r.level)}),
            (topics.STOP, 'std_msgs/msg/Bool', s, {'data': bool(r.stop_request)})]


def status_fields(diag) -> dict:
    """A Diagnostic (monitor.py) -> diagnostic_msgs/DiagnosticStatus fields. level is a byte."""
    return {'level': int(diag.level), 'name': diag.name, 'message': diag.message, 'hardware_id': diag.hardware_id,
            'values': [{'key': k, 'value': v} for k, v in diag.values.items()]}


def diagnostics_message(diags, stamp_ns) -> tuple:
    return (topics.DIAGNOSTICS, topics.OUTPUT_TOPICS[topics.DIAGNOSTICS], stamp_ns,
            {'header': header(stamp_ns, ''), 'status': [status_fields(d) for d in diags]})


def stamp_problem(sec: int, nanosec: int) -> str:
    """'' for a usable header stamp, else why not: ``bad_stamp`` (nanosec >= 1e9, a malformed
    builtin_interfaces/Time), ``negative_stamp`` (ROS time is never negative) or ``zero_stamp``
    (a driver that does not stamp its messages)."""
    if not 0 <= nanosec < 1_000_000_000:
        return 'bad_stamp'
    if sec < 0:
        return 'negative_stamp'
    if sec == 0 and nanosec == 0:
        return 'zero_stamp'
    return ''
