"""Small synthetic recordings for tests and benchmarks (the demo is ``recordings.demo``).

``tip_messages()`` gives a tractor standing on a slope that then tips slowly towards the
tipping angle: an IMU reading the exact specific force ``g (0, sin phi, cos phi)`` and roll rate
(REP-103/145), a CAN slope sensor and a wheel speed, all with header stamps = receive times.
``write_bag()`` writes any such message list (plus injected extras) with rosbags.
"""
from __future__ import annotations

import math

from rollover_monitor import conversions, topics
from rollover_monitor.recordings import bagmsg
from rollover_monitor.recordings.bag import BagWriter

G = 9.80665
T0_NS = 1_700_000_000 * 1_000_000_000


def imu_fields(stamp_ns, gyro, accel, frame_id='imu_link'):
    """An Imu as a driver without an orientation estimate publishes it: orientation covariance
    element 0 = -1 (not provided), rate and acceleration covariances all zeros (unknown)."""
    return {'header': conversions.header(stamp_ns, frame_id), 'orientation': {'w': 1.0},
            'orientation_covariance': [-1.0] + [0.0] * 8,
            'angular_velocity_covariance': [0.0] * 9, 'linear_acceleration_covariance': [0.0] * 9,
            'angular_velocity': dict(zip('xyz', map(float, gyro))),
            'linear_acceleration': dict(zip('xyz', map(float, accel)))}


def slope_fields(stamp_ns, roll, pitch):
    return {'header': conversions.header(stamp_ns), 'vector': {'x': float(roll), 'y': float(pitch), 'z': 0.0}}


def speed_fields(stamp_ns, speed):
    return {'header': conversions.header(stamp_ns), 'twist': {'linear': {'x': float(speed)}}}


def roll_profile(t, hold_s=3.0, start_deg=5.0, end_deg=46.0, ramp_s=6.0):
    """Roll (rad) and roll rate: hold, then a smooth (cosine) ramp, then hold."""
    if t <= hold_s:
        return math.radians(start_deg), 0.0
    s = min((t - hold_s) / ramp_s, 1.0)
    span = math.radians(end_deg - start_deg)
    roll = math.radians(start_deg) + span * 0.5 * (1 - math.cos(math.pi * s))
    rate = 0.0 if s >= 1.0 else span * 0.5 * math.pi / ramp_s * math.sin(math.pi * s)
    return roll, rate


def tip_messages(duration_s=10.0, imu_rate=100.0, t0_ns=T0_NS, profile=roll_profile, speed=1.0):
    """(topic, msgtype, log_ns, fields) of the tip scenario, in time order."""
    out = []
    n = int(round(duration_s * imu_rate))
    imu_dt = int(round(1e9 / imu_rate))
    for i in range(n):
        s = t0_ns + i * imu_dt
        roll, rate = profile(i / imu_rate)
        out.append((topics.IMU, topics.INPUT_TOPICS[topics.IMU], s,
                    imu_fields(s, (rate, 0.0, 0.0), (0.0, G * math.sin(roll), G * math.cos(roll)))))
    for i in range(int(duration_s * 10)):
        s = t0_ns + i * 100_000_000 + 3_000_000
        roll, _ = profile((s - t0_ns) * 1e-9)
        out.append((topics.CAN_SLOPE, topics.INPUT_TOPICS[topics.CAN_SLOPE], s, slope_fields(s, roll, 0.0)))
    for i in range(int(duration_s * 20)):
        s = t0_ns + i * 50_000_000 + 7_000_000
        out.append((topics.CAN_WHEEL_SPEED, topics.INPUT_TOPICS[topics.CAN_WHEEL_SPEED], s, speed_fields(s, speed)))
    out.sort(key=lambda m: m[2])
    return out


def turn_messages(duration_s=60.0, speed=4.5, yaw_rate=0.3, slip_every_s=10.0, slip_s=2.0, slip_speed=6.0,
                  imu_rate=200.0, t0_ns=T0_NS, seed=1):
    """Benign driving on flat ground: a steady turn at `speed` (m/s) and `yaw_rate` (rad/s,
    direction reversed every 15 s), IMU with white noise (gyro 0.004 rad/s, accelerometer
    0.05 m/s^2) and the centripetal push v·r on y; the wheel speed (20 Hz, noise 0.03 m/s) reads
    `slip_speed` for `slip_s` every `slip_every_s` (wheel slip in the turn), the ground truth
    being `speed`. Header stamps = receive times. (topic, msgtype, log_ns, fields), in time order."""
    import random
    rnd = random.Random(seed)
    out = []
    dt = int(round(1e9 / imu_rate))
    for i in range(int(round(duration_s * imu_rate))):
        s = t0_ns + i * dt
        t = i / imu_rate
        r = yaw_rate if int(t // 15.0) % 2 == 0 else -yaw_rate
        gyro = (rnd.gauss(0, 0.004), rnd.gauss(0, 0.004), r + rnd.gauss(0, 0.004))
        accel = (rnd.gauss(0, 0.05), speed * r + rnd.gauss(0, 0.05), G + rnd.gauss(0, 0.05))
        out.append((topics.IMU, topics.INPUT_TOPICS[topics.IMU], s, imu_fields(s, gyro, accel)))
    for i in range(int(duration_s * 20)):
        s = t0_ns + i * 50_000_000 + 7_000_000
        t = (s - t0_ns) * 1e-9
        slipping = slip_every_s > 0 and (t % slip_every_s) >= slip_every_s - slip_s
        v = (slip_speed if slipping else speed) + rnd.gauss(0, 0.03)
        out.append((topics.CAN_WHEEL_SPEED, topics.INPUT_TOPICS[topics.CAN_WHEEL_SPEED], s, speed_fields(s, v)))
    out.sort(key=lambda m: m[2])
    return out


def write_bag(path, messages, storage='mcap', ts=None, extra_types=None):
    """Write (topic, msgtype, log_ns, fields-or-bytes) messages; returns the path.

    `extra_types`: {msgtype: msg definition text} of types the Jazzy typestore lacks (written
    with their definitions, so readers can decode them).
    """
    ts = ts or bagmsg.typestore()
    if extra_types:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        ts = get_typestore(Stores.ROS2_JAZZY)
        for name, text in extra_types.items():
            ts.register(get_types_from_msg(text, name))
    w = BagWriter(path, storage, ts=ts)      # rosbags' public Writer
    try:
        for topic, msgtype, log_ns, fields in messages:
            is_raw = isinstance(fields, (bytes, bytearray, memoryview))
            raw = fields if is_raw else bagmsg.serialize(msgtype, fields, ts)
            w.write(topic, msgtype, log_ns, bytes(raw))
    finally:
        w.close()
    return path
