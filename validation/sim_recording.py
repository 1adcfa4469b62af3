"""Write a simulated run as a recording in the project's format: ``<name>/`` (rosbag2 mcap, zstd:
``/imu/data`` and the decoded ``/can/*`` topics) and ``<name>_can.log`` (candump: the raw J1939
frames). Shared by the field recordings (``mujoco_field/generate.py``) and the scenario set
(``mujoco_scenarios/record.py``).

The sensor models are those of ``mujoco_field/sensors.py``, drawn from ``rng`` in a fixed order
(IMU readings, receive latency, inclinometer, wheel speed), so that a seed gives the same bytes.
IMU receive latency 0.3-1.5 ms; CAN values put in the bag 0.2 ms after their frame.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
for _p in (HERE / 'mujoco_field', HERE.parent):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import sensors  # noqa: E402
from rollover_monitor import conversions, topics  # noqa: E402
from rollover_monitor.can.decode import J1939Decoder  # noqa: E402
from rollover_monitor.can.encode import J1939Encoder  # noqa: E402
from rollover_monitor.canbus.logs import write_log  # noqa: E402
from rollover_monitor.recordings import bagmsg  # noqa: E402
from rollover_monitor.recordings.bag import BagWriter  # noqa: E402

IMU_COV_GYRO = [0.004 ** 2, 0, 0, 0, 0.004 ** 2, 0, 0, 0, 0.004 ** 2]
IMU_COV_ACCEL = [0.04 ** 2, 0, 0, 0, 0.04 ** 2, 0, 0, 0, 0.04 ** 2]


def write_recording(truth: dict, rng, t0_ns: int, out_dir: Path, name: str, generator: tuple,
                    tilt_clip: float | None = None) -> int:
    """Bag and candump log of ``truth`` (200 Hz engine truth, ``t`` from 0) stamped from ``t0_ns``.
    ``generator``: (key, command) stored in the bag's custom data; ``tilt_clip`` (rad): the
    inclinometer's roll and pitch are clipped to +-it (SSI2 wraps beyond +-250 deg).
    Returns the number of CAN frames."""
    t = truth['t']
    stamps = t0_ns + np.round(t * 1e9).astype(np.int64)
    gyro, accel = sensors.imu_readings(truth, rng)
    latency = rng.uniform(0.3e6, 1.5e6, len(t)).astype(np.int64)
    imu_type = topics.INPUT_TOPICS[topics.IMU]
    messages = []
    for i in range(len(t)):
        s = int(stamps[i])
        fields = {'header': conversions.header(s, 'imu_link'), 'orientation': {'w': 1.0},
                  'orientation_covariance': [-1.0] + [0.0] * 8,
                  'angular_velocity': dict(zip('xyz', map(float, gyro[i]))),
                  'angular_velocity_covariance': IMU_COV_GYRO,
                  'linear_acceleration': dict(zip('xyz', map(float, accel[i]))),
                  'linear_acceleration_covariance': IMU_COV_ACCEL}
        messages.append((topics.IMU, imu_type, s + int(latency[i]), bagmsg.serialize(imu_type, fields)))
    enc = J1939Encoder()
    frames = []
    for ts, roll, pitch in zip(*sensors.inclinometer(truth, rng)):
        if tilt_clip is not None:
            roll, pitch = np.clip(roll, -tilt_clip, tilt_clip), np.clip(pitch, -tilt_clip, tilt_clip)
        frames.append((ts, *enc.encode_ssi2(float(roll), float(pitch), compensation=0,
                                            latency_s=sensors.INCLINOMETER_DELAY_S)))
    for ts, v, dist in zip(*sensors.wheel_speed(truth, rng)):
        frames.append((ts, *enc.encode_wbsd(float(v), float(dist))))
    frames.sort(key=lambda f: f[0])
    decoder = J1939Decoder()
    can_frames = []
    for ts, arb, data in frames:
        stamp = t0_ns + int(round(ts * 1e6)) * 1000
        can_frames.append((stamp, arb, bytes(data), True))
        for topic, msgtype, st, flds in conversions.can_value_messages(decoder.decode(stamp, arb, data, True)):
            messages.append((topic, msgtype, st + 200_000, bagmsg.serialize(msgtype, flds)))
    messages.sort(key=lambda m: m[2])
    out_dir.mkdir(parents=True, exist_ok=True)
    bag = out_dir / name
    if bag.exists():
        shutil.rmtree(bag)
    w = BagWriter(bag, 'mcap', compress=True)
    try:
        w.set_custom_data(*generator)
        for topic, msgtype, log_ns, raw in messages:
            w.write(topic, msgtype, log_ns, raw)
    finally:
        w.close()
    write_log(out_dir / f'{name}_can.log', can_frames)
    return len(can_frames)
