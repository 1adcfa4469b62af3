"""Sensor models on top of the MuJoCo truth: the IMU on /imu/data and the CAN frames.

* IMU, 200 Hz (REP-145 specific force, REP-103 axes, frame ``imu_link`` = base axes): the
  engine's gyro and accelerometer plus white noise (gyro 0.004 rad/s, accelerometer 0.04 m/s^2),
  a gyro bias (constant plus a random walk), engine vibration (a 28 Hz line whose amplitude grows
  with speed), quantised to 16-bit ranges (gyro 1000 deg/s, accelerometer 8 g); header stamp =
  sample time, receive (log) time 0.3-1.5 ms later. The message covariances state the white noise.
* Inclinometer, J1939 SSI2 at 10 Hz: an accelerometer-based sensor (not compensated): the tilt of
  the true specific force low-passed with a 0.2 s time constant, read 40 ms before it is sent,
  plus 0.05 deg noise. In a turn or under acceleration it reads the push as tilt, as such
  sensors do.
* Wheel-based speed, ISO 11783 WBSD at 20 Hz: the mean rear-wheel angular velocity times the
  nominal radius 0.43 m (so it shows every slip, and the tyre's flattening), 0.01 m/s noise.

Frames go through the project's J1939 encoder, are stamped in microseconds (candump) and the
values decoded by the project's decoder are also put in the bag, as the node publishes them.
"""
from __future__ import annotations

import math

import numpy as np

import vehicle

G_RANGE = 8 * 9.80665
GYRO_RANGE = math.radians(1000.0)
ACCEL_LSB = 2 * G_RANGE / 65536
GYRO_LSB = 2 * GYRO_RANGE / 65536
INCLINOMETER_TAU_S = 0.2
INCLINOMETER_DELAY_S = 0.04
INCLINOMETER_RATE = 10.0
WHEEL_SPEED_RATE = 20.0


def imu_readings(truth, rng):
    """(gyro, accel) as the IMU outputs them, arrays (n, 3)."""
    n = len(truth['t'])
    dt = float(truth['t'][1] - truth['t'][0])
    speed = np.abs(truth['speed'])
    phase = np.cumsum(2 * np.pi * 28.0 * np.ones(n) * dt)
    vib = (0.3 + 0.25 * np.clip(speed, 0, 5))[:, None]
    walk = np.cumsum(rng.normal(0.0, 2e-5, (n, 3)), axis=0)           # ~0.005 rad/s in 10 min
    bias = np.array([0.004, -0.003, 0.002]) + walk
    gyro = (truth['gyro'] + bias + rng.normal(0.0, 0.004, (n, 3))
            + 0.01 * np.sin(phase + 0.7)[:, None] * vib)
    accel = (truth['accel'] + rng.normal(0.0, 0.04, (n, 3))
             + np.sin(phase)[:, None] * np.array([0.10, 0.15, 0.25]) * vib)
    gyro = np.clip(np.round(gyro / GYRO_LSB) * GYRO_LSB, -GYRO_RANGE, GYRO_RANGE)
    accel = np.clip(np.round(accel / ACCEL_LSB) * ACCEL_LSB, -G_RANGE, G_RANGE)
    return gyro, accel


def inclinometer(truth, rng):
    """(send times s, roll rad, pitch rad) of the SSI2 frames."""
    t = truth['t']
    dt = float(t[1] - t[0])
    f = truth['accel']
    a = dt / (INCLINOMETER_TAU_S + dt)
    lp = np.empty_like(f)
    state = f[0].copy()
    for i in range(len(t)):
        state += a * (f[i] - state)
        lp[i] = state
    send = np.arange(0.5, t[-1], 1.0 / INCLINOMETER_RATE)
    send = send + 0.003 + rng.uniform(0.0, 0.0008, len(send))
    send = send[send <= t[-1]]
    i = np.clip(np.searchsorted(t, send - INCLINOMETER_DELAY_S), 0, len(t) - 1)
    fx, fy, fz = lp[i].T
    roll = np.arctan2(fy, fz) + rng.normal(0.0, math.radians(0.05), len(i))
    pitch = np.arctan2(-fx, np.hypot(fy, fz)) + rng.normal(0.0, math.radians(0.05), len(i))
    return send, roll, pitch


def wheel_speed(truth, rng):
    """(send times s, wheel-based speed m/s, distance m) of the WBSD frames."""
    t = truth['t']
    send = np.arange(0.5, t[-1], 1.0 / WHEEL_SPEED_RATE) + 0.011
    send = send[send <= t[-1]]
    i = np.clip(np.searchsorted(t, send), 0, len(t) - 1)
    v = truth['wheel_omega'][i] * vehicle.WHEEL_RADIUS + rng.normal(0.0, 0.01, len(i))
    dist = np.cumsum(np.abs(v)) / WHEEL_SPEED_RATE
    return send, v, dist
