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

sys.path.insert(0, str(HERE.parent))
from sim_recording import write_recording  # noqa: E402

START_EPOCH_S = 1_750_000_000
RUNS = {
    'field': dict(route=route.field_route, duration_s=600.0, seed=11,
                  mud=(drive.MudPatch(40, 6, 0.55, 1.0), drive.MudPatch(190, 6, 0.5, 1.2),
                       drive.MudPatch(330, 6, 0.55, 1.0), drive.MudPatch(470, 6, 0.5, 1.2))),
    'short': dict(route=route.short_route, duration_s=120.0, seed=5,
                  mud=(drive.MudPatch(40, 6, 0.55, 1.0),)),
}

def make(name: str, out_dir: Path) -> dict:
    spec = RUNS[name]
    truth = drive.run(spec['route'](), spec['duration_s'], spec['seed'], spec['mud'])
    rng = np.random.default_rng(spec['seed'] + 1000)
    t0_ns = START_EPOCH_S * 1_000_000_000
    t = truth['t']
    n_frames = write_recording(truth, rng, t0_ns, out_dir, name,
                               ('field.generator', f'validation/mujoco_field/generate.py --only {name}'))
    keep = slice(None, None, 4)                                     # 50 Hz truth
    np.savez_compressed(
        out_dir / f'{name}_truth.npz', t_s=t[keep].astype(np.float64),
        roll=truth['roll'][keep].astype(np.float32), pitch=truth['pitch'][keep].astype(np.float32),
        yaw=truth['yaw'][keep].astype(np.float32), speed=truth['speed'][keep].astype(np.float32),
        wheel_speed=(truth['wheel_omega'][keep] * 0.43).astype(np.float32),
        yaw_rate=truth['yaw_rate'][keep].astype(np.float32),
        friction=truth['friction'][keep].astype(np.float32),
        t0_ns=np.int64(t0_ns))
    return {'name': name, 'imu': len(t), 'can_frames': n_frames,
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
