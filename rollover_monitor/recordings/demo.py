"""The demo recording: a tractor on a side slope, synthesised by the project's own models.

Scenario (thesis test tractor, 12 deg side slope, right side downhill; REP-103: positive roll =
right side down). Times in s of recording time:

====  ==========================================================================
 0    standstill on flat ground, engine idling
 4    accelerates to 3 m/s
 9    drives onto the side slope: roll 0 -> 12 deg
 22   speeds up to 4.5 m/s and turns left at 0.95 rad/s (centrifugal push to the downhill side)
 33   the left wheel runs over a stone: a 5 deg / 2.2 Hz roll wobble and a heave bump
 36   slows to 1.5 m/s; at 40 the right wheel drops into a ditch: roll 12 -> 39.5 deg, held 1 s,
      back to 12 deg by 46.5 (a near tip that recovers)
 58   stops; at 61.5 the downhill wheels sink: roll 12 deg -> just short of the static tipping
      angle in 3 s, then the planar physics model takes over (``physics.simulate``: rotation
      about the lower wheel edge, wheel-face impact, ROPS impact, rest on the side)
====  ==========================================================================

Kinematics: a rigid-body pose (ZYX Euler roll, pitch, yaw; forward speed; heave) on a 1 kHz
grid; the IMU (in the cab, ``IMU_LEVER_ARM`` from base_link) reads the body rates and the
specific force ``f = R^T (a_imu - g_world)`` with ``g_world = (0, 0, -g)`` (REP-145: +g on the up
axis at rest; the sign conventions of ``estimation/frames.py``). During the rollover the tractor
pivots about the contact points of the planar model (Table 6.1): the IMU acceleration is
``alpha x r + omega x (omega x r)`` about the current pivot, and each impact adds its velocity jump
over one sample (clipped at the accelerometer range, 16 g, as a real sensor saturates).

Sensor models (fixed seed, numpy ``default_rng``): gyro white noise 0.004 rad/s + constant bias +
engine vibration; accelerometer white noise 0.04 m/s^2 + engine vibration (14 Hz idle, 28 Hz
driving) + terrain roughness growing with speed; IMU at 200 Hz with 0.3-1.5 ms transport delay.
CAN (J1939 / ISO 11783 frames through the project's DBC encoders): SSI2 slope sensor at 10 Hz
(an accelerometer inclinometer: low-pass 0.1 s of the true specific force, so it also reads the
turn's centrifugal push), WBSD wheel speed at 20 Hz (4 % slip), GBSD radar speed at 10 Hz.
The bag carries the CAN values decoded by the project's own decoder, exactly as the node
publishes them; the raw frames go to a candump log beside it.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from rollover_monitor import conversions, topics
from rollover_monitor.can.decode import J1939Decoder
from rollover_monitor.can.encode import J1939Encoder
from rollover_monitor.estimation.frames import rpy_to_matrix
from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.simulate import simulate
from rollover_monitor.recordings import bagmsg

G = 9.80665
START_EPOCH_S = 1_747_216_800            # 2025-05-14 10:00:00 UTC
IMU_LEVER_ARM = np.array([0.30, 0.0, 0.90])   # m, IMU position in base_link (REP-103)
ACCEL_RANGE = 16.0 * G
GYRO_RANGE = 34.9

SCENARIO = [
    (0.0, 'standstill on flat ground, engine idling'),
    (4.0, 'accelerates to 3 m/s'),
    (9.0, 'drives onto the 12 deg side slope (right side downhill)'),
    (22.0, 'speeds up to 4.5 m/s and turns left at 0.95 rad/s'),
    (33.0, 'left wheel over a stone: roll wobble and heave'),
    (36.0, 'slows to 1.5 m/s'),
    (40.0, 'right wheel drops into a ditch: roll to 39.5 deg, held, recovers by 46.5 s'),
    (58.0, 'stops'),
    (61.5, 'downhill wheels sink: roll to the tipping point in 3 s'),
    (64.5, 'lateral rollover (planar physics model): wheel impact, ROPS impact, rest on the side'),
]


@dataclass
class DemoConfig:
    seed: int = 7
    imu_rate: float = 200.0
    slope_rate: float = 10.0
    wheel_speed_rate: float = 20.0
    ground_speed_rate: float = 10.0
    slope_deg: float = 12.0
    start_epoch_s: int = START_EPOCH_S
    rest_after_s: float = 3.0
    frame_id: str = 'imu_link'


@dataclass
class DemoRecording:
    messages: list                        # (topic, msgtype, log_ns, cdr bytes), in receive order
    can_frames: list                      # (stamp_ns, arbitration_id, data, is_extended)
    scenario: list
    truth: dict = field(default_factory=dict)   # 't_s', 'roll_deg', 'speed' on the IMU grid
    outcome: str = ''
    config: DemoConfig = field(default_factory=DemoConfig)

    @property
    def duration_s(self) -> float:
        return float(self.truth['t_s'][-1]) if len(self.truth.get('t_s', [])) else 0.0

    def custom_data(self) -> dict:
        c = self.config
        return {'demo.generator': f'rollover-monitor make-demo --seed {c.seed} --imu-rate {c.imu_rate:g}',
                'demo.scenario': json.dumps([[t, s] for t, s in self.scenario]),
                'demo.outcome': self.outcome}


# ---------------------------------------------------------------- profiles
def _smooth(t, t0, t1):
    """C2 step 0 -> 1 between t0 and t1 (quintic smoothstep)."""
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return s * s * s * (s * (6 * s - 15) + 10)


def _kinematic_profiles(t, slope):
    """Roll, pitch, yaw rate, speed, heave of the driving part (arrays on grid t)."""
    d = math.radians
    v = (3.0 * _smooth(t, 4, 8) + 1.5 * _smooth(t, 22, 24) - 1.5 * _smooth(t, 28.5, 30)
         - 1.5 * _smooth(t, 36, 38) - 1.5 * _smooth(t, 58, 60.5))
    r = 0.95 * (_smooth(t, 24, 25) - _smooth(t, 27.5, 28.5))
    moving = np.clip(v / 1.5, 0.0, 1.0)
    roll = slope * _smooth(t, 9, 13)
    roll = roll + d(0.5) * moving * (np.sin(2 * np.pi * 0.37 * t) + 0.6 * np.sin(2 * np.pi * 1.1 * t + 1.0)) \
        * (1.0 - _smooth(t, 57, 60))
    roll = roll + d(0.35) * v * r                              # tyre compliance in the turn
    tb = t - 33.3
    roll = roll + d(5.0) * np.sin(2 * np.pi * 2.2 * tb) * np.exp(-(tb / 0.35) ** 2)
    heave = 0.04 * np.cos(2 * np.pi * 2.2 * tb) * np.exp(-(tb / 0.30) ** 2)
    roll = roll + d(27.5) * (_smooth(t, 40, 42.5) - _smooth(t, 43.5, 46.5))
    pitch = d(1.0) * np.sin(np.pi * np.clip((t - 9) / 4, 0, 1)) ** 2
    pitch = pitch + d(0.3) * moving * np.sin(2 * np.pi * 0.23 * t + 0.4) * (1.0 - _smooth(t, 57, 60))
    return roll, pitch, r, v, heave


def _rpy_matrices(roll, pitch, yaw):
    """Vectorised ``frames.rpy_to_matrix``: Rz(yaw) @ Ry(pitch) @ Rx(roll) for arrays of angles."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    R = np.empty((len(roll), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


def check_rotations() -> float:
    """Largest difference between ``_rpy_matrices`` and ``frames.rpy_to_matrix`` on a few angles."""
    a = np.array([0.1, -0.7, 1.3]), np.array([0.2, 0.05, -0.4]), np.array([-2.0, 0.3, 1.0])
    R = _rpy_matrices(*a)
    return max(float(np.abs(R[i] - rpy_to_matrix(a[0][i], a[1][i], a[2][i])).max()) for i in range(3))


def _kinematic_imu(t, slope):
    """True gyro (body rates) and specific force at the IMU over the driving part."""
    roll, pitch, r, v, heave = _kinematic_profiles(t, slope)
    dt = t[1] - t[0]
    yaw = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * dt)])
    R = _rpy_matrices(roll, pitch, yaw)                        # (n, 3, 3)
    fwd = R[:, :, 0] * v[:, None]
    pos = np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (fwd[1:] + fwd[:-1]) * dt, axis=0)])
    pos[:, 2] += heave
    p_imu = pos + np.einsum('nij,j->ni', R, IMU_LEVER_ARM)
    acc = np.gradient(np.gradient(p_imu, dt, axis=0), dt, axis=0)
    f_world = acc + np.array([0.0, 0.0, G])
    f_body = np.einsum('nji,nj->ni', R, f_world)               # R^T f
    droll, dpitch, dyaw = (np.gradient(x, dt) for x in (roll, pitch, yaw))
    sp, cp, sr, cr = np.sin(pitch), np.cos(pitch), np.sin(roll), np.cos(roll)
    gyro = np.stack([droll - dyaw * sp, dpitch * cr + dyaw * cp * sr, -dpitch * sr + dyaw * cp * cr], axis=1)
    return gyro, f_body, roll, v


def _hermite(t, t0, t1, a, b, mb):
    """Cubic from (a, rate 0) at t0 to (b, rate mb) at t1; value, rate, acceleration."""
    T = t1 - t0
    s = np.clip((t - t0) / T, 0.0, 1.0)
    phi = a + (b - a) * (3 * s ** 2 - 2 * s ** 3) + T * mb * (s ** 3 - s ** 2)
    rate = ((b - a) * (6 * s - 6 * s ** 2) + T * mb * (3 * s ** 2 - 2 * s)) / T
    acc = ((b - a) * (6 - 12 * s) + T * mb * (6 * s - 2)) / T ** 2
    return phi, rate, acc


def _rollover_imu(t, t_start, tractor, slope, omega_tip=0.35, ramp_s=3.0):
    """True gyro and specific force at the IMU while the tractor tips and rolls over (planar model).

    Before t_start + ramp_s: kinematic ramp about P1 to just short of the tipping angle;
    then ``physics.simulate`` (phases A-F). Returns gyro, f_body, roll, the simulation outcome.
    """
    model = RolloverModel.preset(tractor, 'mixed')
    tip = tractor.static_tip_angle
    phi_b = tip - math.radians(0.5)
    traj = simulate(model, slope, phi0=phi_b, omega0=omega_tip, dt=0.0005)
    t_sim0 = t_start + ramp_s
    # IMU in the planar body frame (Table 6.1: x inward from the downhill wheel edge, y up)
    l_planar = np.array([float(tractor.cm[0]) + IMU_LEVER_ARM[1], IMU_LEVER_ARM[2]])
    pivots = [np.asarray(p, float) for p in tractor.contact_points]
    ev_t = [t_sim0 + e['t'] for e in traj.events]
    k_of_phase = {'A': 0, 'B': 0, 'C': 1, 'D': 1, 'E': 2, 'F': 2}
    seg_rows = {k: [] for k in range(3)}
    for i, ph in enumerate(traj.phase):
        seg_rows[k_of_phase[str(ph)]].append(i)
    seg = {}
    for k, rows in seg_rows.items():
        if rows:
            rows = np.array(rows)
            ts, om = traj.t[rows] + t_sim0, traj.omega[rows]
            keep = np.concatenate([[True], np.diff(ts) > 1e-9])
            ts, ph_, om = ts[keep], traj.phi[rows][keep], om[keep]
            al = np.gradient(om, ts) if len(ts) > 2 else np.zeros_like(om)
            seg[k] = (ts, ph_, om, al)
    t_end = t_sim0 + float(traj.t[-1])

    phi = np.empty_like(t)
    omega = np.empty_like(t)
    alpha = np.empty_like(t)
    kk = np.zeros(len(t), dtype=int)
    ramp = t < t_sim0
    phi[ramp], omega[ramp], alpha[ramp] = _hermite(t[ramp], t_start, t_sim0, slope, phi_b, omega_tip)
    for i in np.flatnonzero(~ramp):
        ti = t[i]
        k = 0 if not ev_t or ti < ev_t[0] else (1 if len(ev_t) < 2 or ti < ev_t[1] else 2)
        if k not in seg:
            k = max(seg)
        ts, ph_, om, al = seg[k]
        if ti >= t_end:
            kf = max(seg)
            phi[i], omega[i], alpha[i], kk[i] = seg[kf][1][-1], 0.0, 0.0, kf
            continue
        phi[i] = np.interp(ti, ts, ph_)
        omega[i] = np.interp(ti, ts, om)
        alpha[i] = np.interp(ti, ts, al)
        kk[i] = k
    acc = np.zeros((len(t), 2))
    vel = np.zeros((len(t), 2))
    for i in range(len(t)):
        c, s_ = math.cos(phi[i]), math.sin(phi[i])
        d = l_planar - pivots[kk[i]]
        rx, ry = c * d[0] - s_ * d[1], s_ * d[0] + c * d[1]
        acc[i] = (-alpha[i] * ry - omega[i] ** 2 * rx, alpha[i] * rx - omega[i] ** 2 * ry)
        vel[i] = (-omega[i] * ry, omega[i] * rx)
    dt = t[1] - t[0]
    for te in ev_t:                     # impacts: the velocity jump within one sample
        i = int(np.searchsorted(t, te))
        if 0 < i < len(t):
            acc[i] = (vel[i] - vel[i - 1]) / dt
    # planar (X, Y) -> REP-103 world (y, z); body = Rx(phi)^T
    f_world = np.stack([np.zeros(len(t)), acc[:, 0], acc[:, 1] + G], axis=1)
    c, s_ = np.cos(phi), np.sin(phi)
    f_body = np.stack([f_world[:, 0], c * f_world[:, 1] + s_ * f_world[:, 2],
                       -s_ * f_world[:, 1] + c * f_world[:, 2]], axis=1)
    gyro = np.stack([omega, np.zeros(len(t)), np.zeros(len(t))], axis=1)
    return gyro, f_body, phi, traj.outcome


# ---------------------------------------------------------------- generator
def generate(tractor, config: DemoConfig | None = None) -> DemoRecording:
    """Synthesise the demo recording (deterministic for a given config)."""
    c = config or DemoConfig()
    rng = np.random.default_rng(c.seed)
    slope = math.radians(c.slope_deg)
    t_tip_start = 61.5
    dt_imu = 1.0 / c.imu_rate
    fine = 5 if c.imu_rate <= 400 else 1
    dt_f = dt_imu / fine

    # driving part on a fine grid, sampled at the IMU rate
    t_f = np.arange(0.0, t_tip_start + 1e-9, dt_f)
    gyro_f, fb_f, roll_f, v_f = _kinematic_imu(t_f, slope)
    idx = np.arange(0, len(t_f), fine)
    t_a = t_f[idx]
    gyro_a, fb_a, roll_a, v_a = gyro_f[idx], fb_f[idx], roll_f[idx], v_f[idx]
    # the rollover part (planar)
    # rest after the motion ends: find the simulated duration first
    t_b = np.arange(t_a[-1] + dt_imu, t_tip_start + 3.0 + 1.5 + c.rest_after_s, dt_imu)
    gyro_b, fb_b, roll_b, outcome = _rollover_imu(t_b, t_tip_start, tractor, slope)
    t = np.concatenate([t_a, t_b])
    gyro = np.concatenate([gyro_a, gyro_b])
    f_true = np.concatenate([fb_a, fb_b])
    roll_true = np.concatenate([roll_a, roll_b])
    speed = np.concatenate([v_a, np.zeros(len(t_b))])
    n = len(t)

    # sensor noise and vibration
    engine = np.where(speed > 0.05, 28.0, 14.0)
    phase = np.cumsum(2 * np.pi * engine * dt_imu)
    moving = np.clip(speed / 3.0, 0.0, 1.5)
    vib_amp = np.array([0.10, 0.15, 0.25])
    accel = (f_true + np.sin(phase)[:, None] * vib_amp[None, :] * (0.6 + moving[:, None])
             + rng.normal(0.0, 0.04, (n, 3)) + rng.normal(0.0, 0.15, (n, 3)) * moving[:, None])
    gyro_bias = np.array([0.004, -0.003, 0.002])
    gyro_meas = (gyro + gyro_bias + rng.normal(0.0, 0.004, (n, 3))
                 + np.sin(phase + 0.7)[:, None] * 0.01 * (0.5 + moving[:, None]))
    accel = np.clip(accel, -ACCEL_RANGE, ACCEL_RANGE)
    gyro_meas = np.clip(gyro_meas, -GYRO_RANGE, GYRO_RANGE)

    t0_ns = int(c.start_epoch_s) * 1_000_000_000
    stamps = t0_ns + np.round(t * 1e9).astype(np.int64)
    latency = rng.uniform(0.3e6, 1.5e6, n).astype(np.int64)
    gcov = [0.004 ** 2, 0, 0, 0, 0.004 ** 2, 0, 0, 0, 0.004 ** 2]
    acov = [0.04 ** 2, 0, 0, 0, 0.04 ** 2, 0, 0, 0, 0.04 ** 2]
    messages = []
    imu_type = topics.INPUT_TOPICS[topics.IMU]
    for i in range(n):
        s = int(stamps[i])
        fields = {'header': conversions.header(s, c.frame_id), 'orientation': {'w': 1.0},
                  'orientation_covariance': [-1.0] + [0.0] * 8,
                  'angular_velocity': dict(zip('xyz', map(float, gyro_meas[i]))), 'angular_velocity_covariance': gcov,
                  'linear_acceleration': dict(zip('xyz', map(float, accel[i]))),
                  'linear_acceleration_covariance': acov}
        messages.append((topics.IMU, imu_type, s + int(latency[i]), bagmsg.serialize(imu_type, fields)))

    # CAN: slope sensor = low-passed true specific force (an inclinometer), speeds from the profile
    f_sat = np.clip(f_true, -ACCEL_RANGE, ACCEL_RANGE)
    a_lp = dt_imu / (0.1 + dt_imu)
    f_lp = np.empty_like(f_sat)
    acc_state = f_sat[0].copy()
    for i in range(n):
        acc_state += a_lp * (f_sat[i] - acc_state)
        f_lp[i] = acc_state
    enc = J1939Encoder()
    frames = []

    def schedule(rate, offset_s):
        k = np.arange(0, int(t[-1] * rate))
        times = k / rate + offset_s + rng.uniform(0.0, 0.0008, len(k))
        return times[times <= t[-1]]

    for ts in schedule(c.slope_rate, 0.003):
        i = min(int(ts / dt_imu), n - 1)
        fx, fy, fz = f_lp[i]
        roll_s = math.atan2(fy, fz) + rng.normal(0.0, math.radians(0.05))
        pitch_s = math.atan2(-fx, math.hypot(fy, fz)) + rng.normal(0.0, math.radians(0.05))
        frames.append((ts, *enc.encode_ssi2(roll_s, pitch_s)))

    def speed_frames(rate, phase, measured, encode):
        """Frames of one speed message: the measured speed and the distance travelled so far."""
        dist = 0.0
        last = 0.0
        for ts in schedule(rate, phase):
            v = float(speed[min(int(ts / dt_imu), n - 1)])
            dist += v * (ts - last)
            last = ts
            frames.append((ts, *encode(measured(v), dist)))

    # the wheel speed reads 4 % high (tyre rolling radius); the ground-speed radar is noisier and blind at a crawl
    speed_frames(c.wheel_speed_rate, 0.011,
                 lambda v: max(v * 1.04 + (rng.normal(0.0, 0.01) if v > 0.02 else 0.0), 0.0), enc.encode_wbsd)
    speed_frames(c.ground_speed_rate, 0.037,
                 lambda v: max(v + rng.normal(0.0, 0.03), 0.0) if v > 0.1 else 0.0, enc.encode_gbsd)
    frames.sort(key=lambda f: f[0])
    can_frames = []
    decoder = J1939Decoder()
    for ts, arb, data in frames:
        stamp = t0_ns + int(round(ts * 1e6)) * 1000              # candump logs keep microseconds
        can_frames.append((stamp, arb, bytes(data), True))
        for topic, msgtype, st, fields in conversions.can_value_messages(decoder.decode(stamp, arb, data, True)):
            messages.append((topic, msgtype, st + 200_000, bagmsg.serialize(msgtype, fields)))
    messages.sort(key=lambda m: m[2])
    truth = {'t_s': t, 'roll_deg': np.degrees(roll_true), 'speed': speed}
    return DemoRecording(messages, can_frames, list(SCENARIO), truth, outcome, c)


def write_bag(rec: DemoRecording, path, storage='mcap', compress=True):
    """Write the demo bag (mcap with zstd chunks by default); returns the path."""
    from rollover_monitor.recordings.bag import BagWriter
    w = BagWriter(path, storage, compress=compress)
    try:
        for k, v in rec.custom_data().items():
            w.set_custom_data(k, v)
        for topic, msgtype, log_ns, raw in rec.messages:
            w.write(topic, msgtype, log_ns, raw)
    finally:
        w.close()
    return path
