"""Drive the MuJoCo tractor along a route and record the true motion at the IMU rate.

A pure-pursuit driver (look-ahead 4 m + 0.8 s of travel, Ackermann front steering, the rear
wheels driven by velocity servos at the route's speed with an electronic differential) runs at
50 Hz. Mud patches are time windows in which the tyre-ground friction drops and the driver
pushes harder: the driven wheels spin up the slope and the tractor slides sideways down it, so
the wheel-based speed parts from the ground speed.

Recorded every 5 ms (the IMU rate), from the engine only: the gyro and accelerometer of the
IMU site (sampled at the 1 kHz engine rate, low-passed at 25 Hz as a MEMS IMU's digital
filter does, then taken every 5th sample), the chassis attitude (ZYX roll, pitch, yaw), its forward ground speed (body-x velocity of
the rear-axle centre) and the mean angular velocity of the rear wheels.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, lfilter, lfilter_zi

import vehicle

SUBSTEPS = 5            # 1 ms engine steps per IMU sample (200 Hz)
CONTROL_EVERY = 4       # IMU samples per driver update (50 Hz)
IMU_BANDWIDTH_HZ = 25.0 # the IMU's digital low-pass filter
SETTLE_STEPS = 3000     # 3 s at rest (brakes on) before the recording starts


@dataclass(frozen=True)
class MudPatch:
    start_s: float
    duration_s: float
    friction: float
    push: float          # extra wheel speed asked for (m/s)


def _rpy(quat):
    w, x, y, z = quat
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def run(route, duration_s: float, seed: int, mud=()):
    """Simulate; returns a dict of arrays on the 200 Hz grid (see module docstring)."""
    import mujoco
    model, data = vehicle.build(seed)
    grid = vehicle.terrain_grid(seed)
    pts, vref, s_ref = route.arrays()
    x0, y0 = pts[0]
    h0 = math.atan2(pts[5, 1] - y0, pts[5, 0] - x0)
    data.qpos[:3] = [x0, y0, vehicle.ground_height(x0, y0, grid) + vehicle.WHEEL_RADIUS + 0.02]
    data.qpos[3:7] = [math.cos(h0 / 2), 0, 0, math.sin(h0 / 2)]
    mujoco.mj_forward(model, data)
    for _ in range(SETTLE_STEPS):            # land and come to rest before the recording starts
        mujoco.mj_step(model, data)
    jid = {n: model.joint(n).id for n in ('rear_left', 'rear_right')}
    dof = {n: model.jnt_dofadr[j] for n, j in jid.items()}
    act = {n: model.actuator(n).id for n in ('drive_left', 'drive_right', 'steer_left', 'steer_right')}
    chassis = model.body('chassis').id
    ground = model.geom('ground').id
    wheel_geoms = [model.body(n).geomadr[0] for n in ('rear_left', 'rear_right', 'front_left', 'front_right')]
    n = int(round(duration_s * 1000 / SUBSTEPS))
    out = {k: np.empty(n) for k in ('t', 'roll', 'pitch', 'yaw', 'speed', 'wheel_omega', 'x', 'y',
                                    'yaw_rate', 'friction', 'lateral_speed')}
    raw = np.empty((n * SUBSTEPS, 6))       # gyro, accelerometer at the 1 kHz engine rate
    idx = 0
    v_cmd = 0.0
    ht, L, r = vehicle.TRACK / 2, vehicle.WHEELBASE, vehicle.WHEEL_RADIUS
    rot = np.zeros(9)
    for i in range(n):
        t = i * SUBSTEPS * vehicle.TIMESTEP
        if i % CONTROL_EVERY == 0:
            friction, push = vehicle.FRICTION, 0.0
            for m in mud:
                if m.start_s <= t < m.start_s + m.duration_s:
                    friction, push = m.friction, m.push
            for g in [ground] + wheel_geoms:
                model.geom_friction[g, 0] = friction
            px, py = data.xpos[chassis, :2]
            mujoco.mju_quat2Mat(rot, data.xquat[chassis])
            fwd = rot.reshape(3, 3)[:, 0]
            yaw = math.atan2(fwd[1], fwd[0])
            lo, hi = max(0, idx - 20), min(len(pts), idx + 200)
            idx = lo + int(np.argmin(np.hypot(pts[lo:hi, 0] - px, pts[lo:hi, 1] - py)))
            look = 4.0 + 0.8 * max(v_cmd, 0.0)
            j = min(len(pts) - 1, int(np.searchsorted(s_ref, s_ref[idx] + look)))
            dx, dy = pts[j, 0] - px, pts[j, 1] - py
            alpha = math.atan2(dy, dx) - yaw
            ld = max(math.hypot(dx, dy), 1.0)
            kappa = 2.0 * math.sin(alpha) / ld
            ramp = min(1.0, t / 5.0)
            target = float(vref[idx]) * ramp
            v_cmd += max(-0.04, min(0.04, target - v_cmd))          # <= 2 m/s^2 at 50 Hz
            delta = math.atan(L * kappa)
            delta = max(-0.6, min(0.6, delta))
            if abs(delta) > 1e-4:
                rad = L / math.tan(delta)
                dl, dr = math.atan(L / (rad - ht)), math.atan(L / (rad + ht))
            else:
                dl = dr = delta
            data.ctrl[act['steer_left']] = dl
            data.ctrl[act['steer_right']] = dr
            k = math.tan(delta) / L
            vw = v_cmd + push
            data.ctrl[act['drive_left']] = vw * (1 - ht * k) / r
            data.ctrl[act['drive_right']] = vw * (1 + ht * k) / r
        for k in range(SUBSTEPS):
            mujoco.mj_step(model, data)
            raw[i * SUBSTEPS + k] = data.sensordata[:6]
        roll, pitch, yaw = _rpy(data.xquat[chassis])
        mujoco.mju_quat2Mat(rot, data.xquat[chassis])
        R = rot.reshape(3, 3)
        v_world = data.qvel[0:3]                 # free joint: linear velocity of the body origin (world)
        v_body = R.T @ v_world
        out['t'][i] = (i + 1) * SUBSTEPS * vehicle.TIMESTEP
        out['roll'][i], out['pitch'][i], out['yaw'][i] = roll, pitch, yaw
        out['speed'][i] = v_body[0]
        out['lateral_speed'][i] = v_body[1]
        out['wheel_omega'][i] = 0.5 * (data.qvel[dof['rear_left']] + data.qvel[dof['rear_right']])
        out['x'][i], out['y'][i] = data.xpos[chassis, :2]
        out['yaw_rate'][i] = data.qvel[5]
        out['friction'][i] = model.geom_friction[ground, 0]
    # the IMU's digital low-pass (2nd-order Butterworth, causal) at 1 kHz, then every 5th sample
    b, a = butter(2, IMU_BANDWIDTH_HZ, fs=1.0 / vehicle.TIMESTEP)
    zi = lfilter_zi(b, a)[:, None] * raw[0][None, :]
    filt, _ = lfilter(b, a, raw, axis=0, zi=zi)
    out['gyro'] = filt[SUBSTEPS - 1::SUBSTEPS, 0:3].copy()
    out['accel'] = filt[SUBSTEPS - 1::SUBSTEPS, 3:6].copy()
    return out
