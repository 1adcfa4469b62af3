"""A MEMS IMU read from the simulation: decimation, bias, white noise, saturation.

The simulation gives ideal gyro and accelerometer values at every step (4 kHz). The IMU
averages each block of steps down to its output rate (its internal low-pass), adds a constant
bias and white Gaussian noise, and clips at its full scale, as a real MEMS part saturates:
accelerometer +-16 g, gyro +-2000 deg/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from upset_model import G, TIMESTEP

ACC_FULL_SCALE = 16.0 * G                   # m/s^2
GYRO_FULL_SCALE = math.radians(2000.0)      # rad/s


@dataclass(frozen=True)
class ImuSpec:
    rate_hz: int
    gyro_noise: float = 0.003                 # rad/s, 1 sigma per output sample
    acc_noise: float = 0.05                   # m/s^2, 1 sigma per output sample
    gyro_bias: tuple = (0.0, 0.0, 0.0)        # rad/s, body x, y, z
    acc_bias: tuple = (0.0, 0.0, 0.0)         # m/s^2


def sample(t, gyro, acc, spec: ImuSpec, rng: np.random.Generator):
    """Output samples (t, gyro (N, 3), acc (N, 3)) of the IMU `spec`, clipped at full scale.

    t, gyro, acc are the per-step simulation values; the sample time is the end of its block.
    """
    n = int(round(1.0 / (spec.rate_hz * TIMESTEP)))
    if abs(n * spec.rate_hz * TIMESTEP - 1.0) > 1e-9:
        raise ValueError(f'rate {spec.rate_hz} Hz is not a whole divisor of the simulation rate')
    k = len(t) // n
    ts = t[n - 1:k * n:n] + TIMESTEP
    g = gyro[:k * n].reshape(k, n, 3).mean(axis=1)
    a = acc[:k * n].reshape(k, n, 3).mean(axis=1)
    g = g + np.asarray(spec.gyro_bias) + rng.normal(0.0, spec.gyro_noise, g.shape)
    a = a + np.asarray(spec.acc_bias) + rng.normal(0.0, spec.acc_noise, a.shape)
    return ts, np.clip(g, -GYRO_FULL_SCALE, GYRO_FULL_SCALE), np.clip(a, -ACC_FULL_SCALE, ACC_FULL_SCALE)
