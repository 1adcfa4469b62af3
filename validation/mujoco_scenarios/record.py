"""Write one simulated run as a recording in the project's format, with its label beside it.

The sensor models are those of the field recordings (``mujoco_field/sensors.py``: 200 Hz IMU with
white noise, bias walk, engine vibration and 16-bit quantisation, the accelerometer averaged over
the engine steps as an anti-alias filter; SSI2 inclinometer at 10 Hz low-passed with 0.2 s and
read 40 ms before it is sent; WBSD wheel speed at 20 Hz); IMU receive latency 0.3-1.5 ms, CAN
values put in the bag 0.2 ms after the frame. Files: ``<name>/`` (rosbag2 mcap, zstd),
``<name>_can.log`` (candump), ``<name>_truth.npz`` (50 Hz truth, never given to the monitor)
and ``<name>.label.json``.
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np

FIELD = Path(__file__).resolve().parent.parent / 'mujoco_field'
REPO = FIELD.parent.parent
for p in (FIELD, REPO):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import sensors  # noqa: E402
from rollover_monitor import conversions, topics  # noqa: E402
from rollover_monitor.can.decode import J1939Decoder  # noqa: E402
from rollover_monitor.can.encode import J1939Encoder  # noqa: E402
from rollover_monitor.canbus.logs import write_log  # noqa: E402
from rollover_monitor.recordings import bagmsg  # noqa: E402
from rollover_monitor.recordings.bag import BagWriter  # noqa: E402

START_EPOCH_S = 1_760_000_000
IMU_COV_GYRO = [0.004 ** 2, 0, 0, 0, 0.004 ** 2, 0, 0, 0, 0.004 ** 2]
IMU_COV_ACCEL = [0.04 ** 2, 0, 0, 0, 0.04 ** 2, 0, 0, 0, 0.04 ** 2]


def write(truth: dict, name: str, out_dir: Path, seed: int, label: dict) -> dict:
    rng = np.random.default_rng(seed + 1000)
    t0_ns = START_EPOCH_S * 1_000_000_000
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
        roll = float(np.clip(roll, -1.2, 1.2))          # SSI2 range is +-250 deg; keep clear of wrap-around
        frames.append((ts, *enc.encode_ssi2(roll, float(np.clip(pitch, -1.2, 1.2)), compensation=0,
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
        w.set_custom_data('scenario.generator', f'validation/mujoco_scenarios/generate.py --only {name}')
        for topic, msgtype, log_ns, raw in messages:
            w.write(topic, msgtype, log_ns, raw)
    finally:
        w.close()
    write_log(out_dir / f'{name}_can.log', can_frames)
    keep = slice(None, None, 4)
    np.savez_compressed(out_dir / f'{name}_truth.npz', t_s=t[keep],
                        **{k: truth[k][keep].astype(np.float32)
                           for k in ('roll', 'pitch', 'yaw', 'speed', 'yaw_rate', 'x', 'y')},
                        t0_ns=np.int64(t0_ns))
    label = dict(label, t0_ns=t0_ns, duration_s=float(t[-1]))
    (out_dir / f'{name}.label.json').write_text(json.dumps(label, indent=1, sort_keys=True) + '\n')
    return label
