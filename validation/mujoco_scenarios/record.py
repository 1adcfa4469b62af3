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
import sys
from pathlib import Path

import numpy as np

VALIDATION = Path(__file__).resolve().parent.parent
if str(VALIDATION) not in sys.path:
    sys.path.insert(0, str(VALIDATION))

from sim_recording import write_recording  # noqa: E402

START_EPOCH_S = 1_760_000_000
TILT_CLIP = 1.2          # rad: SSI2 range is +-250 deg; keep clear of wrap-around


def write(truth: dict, name: str, out_dir: Path, seed: int, label: dict) -> dict:
    rng = np.random.default_rng(seed + 1000)
    t0_ns = START_EPOCH_S * 1_000_000_000
    t = truth['t']
    write_recording(truth, rng, t0_ns, out_dir, name,
                    ('scenario.generator', f'validation/mujoco_scenarios/generate.py --only {name}'), TILT_CLIP)
    keep = slice(None, None, 4)
    np.savez_compressed(out_dir / f'{name}_truth.npz', t_s=t[keep],
                        **{k: truth[k][keep].astype(np.float32)
                           for k in ('roll', 'pitch', 'yaw', 'speed', 'yaw_rate', 'x', 'y')},
                        t0_ns=np.int64(t0_ns))
    label = dict(label, t0_ns=t0_ns, duration_s=float(t[-1]))
    (out_dir / f'{name}.label.json').write_text(json.dumps(label, indent=1, sort_keys=True) + '\n')
    return label
