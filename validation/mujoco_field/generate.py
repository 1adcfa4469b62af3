"""Regenerate the MuJoCo field recordings under bags/field/ (deterministic from the seed).

    .venv/bin/python validation/mujoco_field/generate.py            # both runs
    .venv/bin/python validation/mujoco_field/generate.py --only short

Each run writes ``bags/field/<name>/`` (rosbag2 mcap, zstd: /imu/data and the decoded /can/*
topics), ``bags/field/<name>_can.log`` (candump: the raw J1939 frames) and
``bags/field/<name>_truth.npz`` (the engine's truth at 50 Hz: t_s from the first IMU stamp,
roll, pitch, yaw rad, speed and wheel_speed m/s, yaw_rate rad/s, friction; never given to the
monitor). The runs:

* ``field``: 600 s of contour work round a hill with side slopes up to 25 deg, both directions,
  U-turns across the fall line, straight runs up and down it, and four mud patches (friction
  0.5-0.55 for 6 s while the driver pushes) where the rear wheels slip;
* ``short``: 120 s: onto the 25 deg contour, a mud patch, a U-turn, the opposite contour.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO))

import drive  # noqa: E402
import route  # noqa: E402
import sensors  # noqa: E402
from rollover_monitor import conversions, topics  # noqa: E402
from rollover_monitor.can.decode import J1939Decoder  # noqa: E402
from rollover_monitor.can.encode import J1939Encoder  # noqa: E402
from rollover_monitor.canbus.logs import write_log  # noqa: E402
from rollover_monitor.recordings import bagmsg  # noqa: E402
from rollover_monitor.recordings.bag import BagWriter  # noqa: E402

START_EPOCH_S = 1_750_000_000
RUNS = {
    'field': dict(route=route.field_route, duration_s=600.0, seed=11,
                  mud=(drive.MudPatch(40, 6, 0.55, 1.0), drive.MudPatch(190, 6, 0.5, 1.2),
                       drive.MudPatch(330, 6, 0.55, 1.0), drive.MudPatch(470, 6, 0.5, 1.2))),
    'short': dict(route=route.short_route, duration_s=120.0, seed=5,
                  mud=(drive.MudPatch(40, 6, 0.55, 1.0),)),
}
IMU_COV_GYRO = [0.004 ** 2, 0, 0, 0, 0.004 ** 2, 0, 0, 0, 0.004 ** 2]
IMU_COV_ACCEL = [0.04 ** 2, 0, 0, 0, 0.04 ** 2, 0, 0, 0, 0.04 ** 2]


def make(name: str, out_dir: Path) -> dict:
    spec = RUNS[name]
    truth = drive.run(spec['route'](), spec['duration_s'], spec['seed'], spec['mud'])
    rng = np.random.default_rng(spec['seed'] + 1000)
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
        import shutil
        shutil.rmtree(bag)
    w = BagWriter(bag, 'mcap', compress=True)
    try:
        w.set_custom_data('field.generator', f'validation/mujoco_field/generate.py --only {name}')
        for topic, msgtype, log_ns, raw in messages:
            w.write(topic, msgtype, log_ns, raw)
    finally:
        w.close()
    write_log(out_dir / f'{name}_can.log', can_frames)
    keep = slice(None, None, 4)                                     # 50 Hz truth
    np.savez_compressed(
        out_dir / f'{name}_truth.npz', t_s=t[keep].astype(np.float64),
        roll=truth['roll'][keep].astype(np.float32), pitch=truth['pitch'][keep].astype(np.float32),
        yaw=truth['yaw'][keep].astype(np.float32), speed=truth['speed'][keep].astype(np.float32),
        wheel_speed=(truth['wheel_omega'][keep] * 0.43).astype(np.float32),
        yaw_rate=truth['yaw_rate'][keep].astype(np.float32),
        friction=truth['friction'][keep].astype(np.float32),
        t0_ns=np.int64(t0_ns))
    return {'name': name, 'imu': len(t), 'can_frames': len(can_frames),
            'max_roll_deg': math.degrees(float(np.abs(truth['roll']).max())),
            'max_pitch_deg': math.degrees(float(np.abs(truth['pitch']).max())),
            'max_slip_m_s': float(np.abs(truth['wheel_omega'] * 0.43 - truth['speed']).max())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--only', choices=sorted(RUNS), help='regenerate one run')
    p.add_argument('--out', type=Path, default=REPO / 'bags' / 'field')
    a = p.parse_args(argv)
    for name in ([a.only] if a.only else list(RUNS)):
        info = make(name, a.out)
        print(' '.join(f'{k}={v:.2f}' if isinstance(v, float) else f'{k}={v}' for k, v in info.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
