"""Drive the field tractor through a scenario world, with snapshots and counterfactual braking.

The driver is the one of the field recordings (``mujoco_field/drive.py``): pure pursuit along a
route (look-ahead 4 m + 0.8 s of travel), Ackermann steering, rear-wheel velocity servos with
an electronic differential, 50 Hz; the engine runs at 1 ms and the truth is kept at 200 Hz
(the accelerometer averaged over the five steps, as the sensor's anti-alias filter does).

Counterfactual braking (the point-of-no-return test): from a snapshot, the driver's speed
command falls at ``BRAKE_DECEL`` (0.25 g) to zero and the steering goes straight at the steering
servo's pace; the run goes on ``HOLD_S`` after the stop. A run has rolled over when the chassis
roll passes ``ROLLED_DEG`` (on its side: beyond any slope of the set).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import world

FIELD = Path(__file__).resolve().parent.parent / 'mujoco_field'
if str(FIELD) not in sys.path:
    sys.path.insert(0, str(FIELD))

import vehicle  # noqa: E402
from drive import SUBSTEPS, CONTROL_EVERY, _rpy  # noqa: E402

BRAKE_DECEL = 0.25 * 9.80665
ROLLED_DEG = 75.0
HOLD_S = 3.0
SETTLE_STEPS = 2000
SNAPSHOT_EVERY = 4          # IMU samples between snapshots (20 ms)


@dataclass
class Snapshot:
    t: float
    state: np.ndarray
    idx: int
    v_cmd: float
    delta: float


class Drive:
    """One tractor in one world, driven along one route."""

    def __init__(self, terrain: world.Terrain, route, seed: int, start_speed: float = 0.0):
        import mujoco
        self.mj = mujoco
        self.model, self.data, self.grid = world.build(terrain, seed)
        self.pts, self.vref, self.s_ref = route.arrays()
        m, d = self.model, self.data
        x0, y0 = self.pts[0]
        h0 = math.atan2(self.pts[5, 1] - y0, self.pts[5, 0] - x0)
        slope = float(terrain.slope_at(x0))
        d.qpos[:3] = [x0, y0, world.ground_height(x0, y0, self.grid) + vehicle.WHEEL_RADIUS / math.cos(slope) + 0.05]
        q_yaw = np.array([math.cos(h0 / 2), 0, 0, math.sin(h0 / 2)])
        q_roll = np.array([math.cos(slope / 2), math.sin(slope / 2), 0, 0])   # upright on the side slope
        q = np.empty(4)
        mujoco.mju_mulQuat(q, q_yaw, q_roll)
        d.qpos[3:7] = q
        mujoco.mj_forward(m, d)
        for _ in range(SETTLE_STEPS):
            mujoco.mj_step(m, d)
        self.act = {n: m.actuator(n).id for n in ('drive_left', 'drive_right', 'steer_left', 'steer_right')}
        self.dof = [m.jnt_dofadr[m.joint(n).id] for n in ('rear_left', 'rear_right')]
        self.chassis = m.body('chassis').id
        self.spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self.idx = 0
        self.v_cmd = start_speed
        self.delta = 0.0
        self.t = 0.0
        self.rot = np.zeros(9)

    # ------------------------------------------------------------- state
    def snapshot(self) -> Snapshot:
        st = np.empty(self.mj.mj_stateSize(self.model, self.spec))
        self.mj.mj_getState(self.model, self.data, st, self.spec)
        return Snapshot(self.t, st, self.idx, self.v_cmd, self.delta)

    def restore(self, snap: Snapshot) -> None:
        self.mj.mj_setState(self.model, self.data, snap.state, self.spec)
        self.mj.mj_forward(self.model, self.data)
        self.t, self.idx, self.v_cmd, self.delta = snap.t, snap.idx, snap.v_cmd, snap.delta

    # ------------------------------------------------------------- driver
    def _steer(self, delta):
        ht, L, r = vehicle.TRACK / 2, vehicle.WHEELBASE, vehicle.WHEEL_RADIUS
        if abs(delta) > 1e-4:
            rad = L / math.tan(delta)
            dl, dr = math.atan(L / (rad - ht)), math.atan(L / (rad + ht))
        else:
            dl = dr = delta
        d = self.data
        d.ctrl[self.act['steer_left']] = dl
        d.ctrl[self.act['steer_right']] = dr
        k = math.tan(delta) / L
        d.ctrl[self.act['drive_left']] = self.v_cmd * (1 - ht * k) / r
        d.ctrl[self.act['drive_right']] = self.v_cmd * (1 + ht * k) / r

    def _control(self, braking: bool):
        d = self.data
        if braking:
            self.v_cmd = max(0.0, self.v_cmd - BRAKE_DECEL * CONTROL_EVERY * SUBSTEPS * vehicle.TIMESTEP)
            step = math.radians(40.0) * CONTROL_EVERY * SUBSTEPS * vehicle.TIMESTEP   # 40 deg/s back to straight
            self.delta = math.copysign(max(0.0, abs(self.delta) - step), self.delta)
            self._steer(self.delta)
            return
        pts, s_ref = self.pts, self.s_ref
        px, py = d.xpos[self.chassis, :2]
        self.mj.mju_quat2Mat(self.rot, d.xquat[self.chassis])
        fwd = self.rot.reshape(3, 3)[:, 0]
        yaw = math.atan2(fwd[1], fwd[0])
        lo, hi = max(0, self.idx - 20), min(len(pts), self.idx + 200)
        self.idx = lo + int(np.argmin(np.hypot(pts[lo:hi, 0] - px, pts[lo:hi, 1] - py)))
        look = 4.0 + 0.8 * max(self.v_cmd, 0.0)
        j = min(len(pts) - 1, int(np.searchsorted(s_ref, s_ref[self.idx] + look)))
        dx, dy = pts[j, 0] - px, pts[j, 1] - py
        alpha = math.atan2(dy, dx) - yaw
        ld = max(math.hypot(dx, dy), 1.0)
        kappa = 2.0 * math.sin(alpha) / ld
        ramp = min(1.0, self.t / 5.0)
        target = float(self.vref[self.idx]) * ramp
        if self.idx >= len(pts) - 2:
            target = 0.0
        self.v_cmd += max(-0.04, min(0.04, target - self.v_cmd))
        self.delta = max(-0.6, min(0.6, math.atan(vehicle.WHEELBASE * kappa)))
        self._steer(self.delta)

    # ------------------------------------------------------------- loop
    def run(self, duration_s: float, braking: bool = False, record: bool = True, snapshots=None,
            stop_after_roll_s: float = 2.0):
        """Advance by up to ``duration_s``; returns (truth dict or None, rolled time or None).
        With ``braking`` the run ends ``HOLD_S`` after the machine has stopped."""
        mj, m, d = self.mj, self.model, self.data
        n = int(round(duration_s * 1000 / SUBSTEPS))
        keys = ('t', 'roll', 'pitch', 'yaw', 'speed', 'wheel_omega', 'x', 'y', 'yaw_rate', 'lateral_speed', 'v_cmd')
        out = {k: [] for k in keys} if record else None
        gyro_l, acc_l = [], []
        rolled = None
        stopped_at = None
        for i in range(n):
            step_i = int(round(self.t * 1000 / SUBSTEPS))
            if step_i % CONTROL_EVERY == 0:
                if snapshots is not None and step_i % SNAPSHOT_EVERY == 0:
                    snapshots.append(self.snapshot())
                self._control(braking)
            acc = np.zeros(3)
            gyro = np.zeros(3)
            for _ in range(SUBSTEPS):
                mj.mj_step(m, d)
                acc += d.sensordata[3:6]
                gyro += d.sensordata[0:3]
            self.t = (step_i + 1) * SUBSTEPS * vehicle.TIMESTEP
            roll, pitch, yaw = _rpy(d.xquat[self.chassis])
            if rolled is None and abs(math.degrees(roll)) > ROLLED_DEG:
                rolled = self.t
            if record:
                mj.mju_quat2Mat(self.rot, d.xquat[self.chassis])
                v_body = self.rot.reshape(3, 3).T @ d.qvel[0:3]
                for k, v in (('t', self.t), ('roll', roll), ('pitch', pitch), ('yaw', yaw), ('speed', v_body[0]),
                             ('lateral_speed', v_body[1]), ('x', d.xpos[self.chassis, 0]),
                             ('y', d.xpos[self.chassis, 1]), ('yaw_rate', d.qvel[5]), ('v_cmd', self.v_cmd),
                             ('wheel_omega', 0.5 * (d.qvel[self.dof[0]] + d.qvel[self.dof[1]]))):
                    out[k].append(v)
                gyro_l.append(gyro / SUBSTEPS)
                acc_l.append(acc / SUBSTEPS)
            if rolled is not None and self.t - rolled >= stop_after_roll_s:
                break
            if braking:
                if stopped_at is None and self.v_cmd <= 0.0:
                    stopped_at = self.t
                if stopped_at is not None and self.t - stopped_at >= HOLD_S:
                    break
                if rolled is not None:
                    break
        if record:
            out = {k: np.asarray(v, dtype=float) for k, v in out.items()}
            out['gyro'] = np.asarray(gyro_l).reshape(-1, 3)
            out['accel'] = np.asarray(acc_l).reshape(-1, 3)
        return out, rolled
