"""Behaviour of the roll estimator on synthetic IMU/CAN streams built from known motion.

The streams are generated here from rigid-body physics in the world frame (specific force
``f_b = R_wbᵀ (a_world + (0, 0, g))``, body rates ``ω_b = R_wbᵀ ω_world``) with this file's
own rotation matrices, so the expected values do not come from the code under test.  Signs
follow REP-103 (x forward, y left, z up; +roll = right side down, +pitch = nose down,
+yaw rate = turning left) and REP-145 (+g on the up axis at rest).
"""
import math

import numpy as np
import pytest

from rollover_monitor.estimation.errors import ConfigError
from rollover_monitor.estimation.filter import FilterConfig, RollFilter
from rollover_monitor.estimation.samples import NOT_PROVIDED, ImuSample, ScalarMeasurement, covariance_or_none

G = 9.80665
DEG = math.pi / 180.0
RATE_HZ = 100
DT_NS = 1_000_000_000 // RATE_HZ


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def attitude(roll, pitch, yaw):
    """R_world_body, ZYX Euler."""
    return rz(yaw) @ ry(pitch) @ rx(roll)


def imu_reading(r_wb, omega_world, accel_world):
    """(gyro, specific force) in the body frame of a rigid body with that world motion."""
    gyro = r_wb.T @ np.asarray(omega_world, dtype=float)
    force = r_wb.T @ (np.asarray(accel_world, dtype=float) + np.array([0.0, 0.0, G]))
    return gyro, force


class Stream:
    """Time-ordered IMU samples (and CAN values) from a motion function of time."""

    def __init__(self, motion, seconds, *, start_ns=1_000_000_000, bias=(0.0, 0.0, 0.0),
                 gyro_noise=0.003, accel_noise=0.2, mount=None, seed=7, speed_hz=0,
                 speed=None):
        self.motion, self.seconds, self.start_ns = motion, seconds, start_ns
        self.bias = np.asarray(bias, dtype=float)
        self.gyro_noise, self.accel_noise = gyro_noise, accel_noise
        self.mount = np.eye(3) if mount is None else np.asarray(mount, dtype=float)
        self.rng = np.random.default_rng(seed)
        self.speed_hz, self.speed = speed_hz, speed

    def events(self):
        n = int(self.seconds * RATE_HZ)
        speed_every = RATE_HZ // self.speed_hz if self.speed_hz else 0
        for k in range(n):
            t = k / RATE_HZ
            stamp = self.start_ns + k * DT_NS
            if speed_every and k % speed_every == 0:
                # CAN value stamped 1 ms before the IMU sample of the same tick
                yield ScalarMeasurement(stamp - 1_000_000, 'speed', float(self.speed(t)))
            r_wb, omega_w, accel_w = self.motion(t)
            gyro, force = imu_reading(r_wb, omega_w, accel_w)
            gyro = gyro + self.bias + self.rng.normal(0.0, self.gyro_noise, 3)
            force = force + self.rng.normal(0.0, self.accel_noise, 3)
            # the IMU reports in its own frame: v_imu = R_base_imuᵀ v_base
            yield ImuSample(stamp, self.mount.T @ gyro, self.mount.T @ force)


def feed(filt, events, every=None):
    """Feed events; return the list of (event, result); call ``every(filt, event)`` after each."""
    out = []
    for ev in events:
        res = filt.update_imu(ev) if isinstance(ev, ImuSample) else filt.update_scalar(ev)
        out.append((ev, res))
        if every is not None:
            every(filt, ev)
    return out


def static(roll=0.0, pitch=0.0, yaw=0.0):
    r_wb = attitude(roll, pitch, yaw)
    return lambda t: (r_wb, np.zeros(3), np.zeros(3))


def level_stream(seconds=1.0, **kw):
    return Stream(static(), seconds, **kw)


# ---------------------------------------------------------------------- sign conventions
def test_generator_matches_hand_worked_rep103_signs():
    """Worked by hand: +10° roll lifts the left side; the up-reaction then has +y in the body."""
    r_wb = attitude(10 * DEG, 0.0, 0.0)
    left_axis_in_world = r_wb @ np.array([0.0, 1.0, 0.0])
    assert left_axis_in_world[2] == pytest.approx(math.sin(10 * DEG))  # left side up
    _, f = imu_reading(r_wb, np.zeros(3), np.zeros(3))
    # g·sin10° = 1.7029, g·cos10° = 9.6577 (by hand)
    np.testing.assert_allclose(f, [0.0, 1.7029, 9.6577], atol=1e-3)
    # +5° pitch puts the nose down, so the up-reaction points backwards: f_x = -g·sin5°
    r_wb = attitude(0.0, 5 * DEG, 0.0)
    assert (r_wb @ np.array([1.0, 0.0, 0.0]))[2] < 0.0                    # nose below horizon
    _, f = imu_reading(r_wb, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(f, [-0.8547, 0.0, 9.7693], atol=1e-3)
    # left turn (yaw rate +0.3) at 5 m/s heading +x: centre of the circle on +y, a = v·r = 1.5
    accel_world = 5.0 * 0.3 * np.array([0.0, 1.0, 0.0])
    _, f = imu_reading(np.eye(3), [0.0, 0.0, 0.3], accel_world)
    np.testing.assert_allclose(f, [0.0, 1.5, G], atol=1e-12)


def test_stationary_imu_rolled_plus_10_deg_reads_plus_10_deg():
    filt = RollFilter()
    feed(filt, Stream(static(roll=10 * DEG), 3.0).events())
    est = filt.state()
    assert est.initialised
    assert math.degrees(est.roll) == pytest.approx(10.0, abs=0.3)
    assert math.degrees(est.pitch) == pytest.approx(0.0, abs=1.5)   # IMU only, see below
    assert abs(est.roll_rate) < 0.01
    assert est.roll_std < 1.0 * DEG


def test_first_sample_initialises_tilt_from_accelerometer():
    filt = RollFilter()
    res = filt.update_imu(ImuSample(5, [0, 0, 0], [0.0, 1.7029, 9.6577]))
    assert res.accepted and res.reason == 'initialised'
    assert math.degrees(filt.state().roll) == pytest.approx(10.0, abs=0.01)
    assert filt.counters['initialised'] == 1


def test_nose_down_pitch_is_positive():
    # a standing tractor reports CAN speed 0: that tells v̇ = 0, so f_x is all gravity
    filt = RollFilter()
    feed(filt, Stream(static(pitch=5 * DEG), 3.0, speed_hz=10, speed=lambda t: 0.0).events())
    est = filt.state()
    assert math.degrees(est.pitch) == pytest.approx(5.0, abs=0.3)
    assert math.degrees(est.roll) == pytest.approx(0.0, abs=0.3)
    # IMU only: f_x = v̇ - g·sinθ cannot tell pitch from forward acceleration, only the v̇
    # prior can, so pitch is looser (1-sigma about 1.7° with the defaults) but still right
    imu_only = RollFilter()
    feed(imu_only, Stream(static(pitch=5 * DEG), 3.0).events())
    assert math.degrees(imu_only.state().pitch) == pytest.approx(5.0, abs=1.5)


def test_negative_roll_right_side_up():
    filt = RollFilter()
    feed(filt, Stream(static(roll=-20 * DEG), 2.0).events())
    assert math.degrees(filt.state().roll) == pytest.approx(-20.0, abs=0.3)


# ---------------------------------------------------------------------- bias
def test_gyro_bias_is_learned_and_does_not_tilt_the_estimate():
    bias = (0.02, -0.015, 0.01)
    filt = RollFilter()
    rates = []
    feed(filt, Stream(static(roll=5 * DEG), 40.0, bias=bias, speed_hz=10,
                      speed=lambda t: 0.0).events(),
         lambda f, ev: rates.append(f.state().roll_rate) if isinstance(ev, ImuSample) else None)
    est = filt.state()
    assert est.gyro_bias[0] == pytest.approx(0.02, abs=0.002)
    assert est.gyro_bias[1] == pytest.approx(-0.015, abs=0.002)
    # the 0.02 rad/s reading is not taken as motion (mean over the last second)
    assert abs(np.mean(rates[-RATE_HZ:])) < 0.002
    assert math.degrees(est.roll) == pytest.approx(5.0, abs=0.5)
    # at standstill b_z cannot be told from a yaw rate: the filter must not claim to know it
    assert math.sqrt(filt.covariance()[9, 9]) > 0.02


# ---------------------------------------------------------------------- turns
def flat_turn(v=5.0, r=0.3, straight_s=3.0):
    """Drive straight along +x, then a left circle at yaw rate r (flat ground)."""
    def motion(t):
        if t < straight_s:
            return np.eye(3), np.zeros(3), np.zeros(3)
        psi = r * (t - straight_s)
        # centripetal acceleration v·r towards the centre: the body's left, horizontal
        centre_dir = np.array([-math.sin(psi), math.cos(psi), 0.0])
        return rz(psi), np.array([0.0, 0.0, r]), v * r * centre_dir
    return motion


def test_turn_on_flat_ground_gives_no_false_roll_but_does_without_centripetal_model():
    v, r, straight = 5.0, 0.3, 3.0
    events = list(Stream(flat_turn(v, r, straight), straight + 20.0, speed_hz=10,
                         speed=lambda t: v).events())
    worst = {True: 0.0, False: 0.0}
    final = {}
    for model in (True, False):
        filt = RollFilter(FilterConfig(model_centripetal=model))

        def track(f, ev, model=model):
            if isinstance(ev, ImuSample) and ev.stamp_ns > 1_000_000_000 + straight * 1e9:
                worst[model] = max(worst[model], abs(math.degrees(f.state().roll)))
        feed(filt, events, track)
        final[model] = filt.state()
    # with the v·r term: no false roll
    assert worst[True] < 1.5
    assert final[True].lateral_accel == pytest.approx(v * r, abs=0.1)
    assert final[True].yaw_rate == pytest.approx(r, abs=0.01)
    assert final[True].speed == pytest.approx(v, abs=0.1)
    # without it the 1.5 m/s² look like atan(1.5/9.81) = 8.7° of positive roll (right side down)
    assert math.degrees(final[False].roll) > 5.0
    assert final[False].roll > 0.0


def test_filter_started_inside_a_turn_uses_a_recent_can_speed():
    v, r = 5.0, 0.3
    events = list(Stream(flat_turn(v, r, straight_s=0.0), 0.5, speed_hz=10,
                         speed=lambda t: v, accel_noise=0.0, gyro_noise=0.0).events())
    assert isinstance(events[0], ScalarMeasurement)       # CAN speed arrives first
    filt = RollFilter()
    results = feed(filt, events[:2])
    assert results[0][1].reason == 'not_initialised'
    assert filt.counters['can_speed_not_initialised'] == 1
    assert results[1][1].reason == 'initialised'
    assert abs(math.degrees(filt.state().roll)) < 0.1    # not 8.7°


def test_turn_on_a_side_slope_does_not_fool_the_tilt_estimate():
    """Steady left circle with the body rolled +10° (banked like a slope), v = 5 m/s."""
    v, psi_dot, roll = 5.0, 0.3, 10 * DEG

    def motion(t):
        psi = psi_dot * t
        centre_dir = np.array([-math.sin(psi), math.cos(psi), 0.0])
        return attitude(roll, 0.0, psi), np.array([0.0, 0.0, psi_dot]), v * psi_dot * centre_dir
    events = list(Stream(motion, 20.0, speed_hz=10, speed=lambda t: v).events())
    filt = RollFilter()
    errors = []
    feed(filt, events, lambda f, ev: errors.append(abs(math.degrees(f.state().roll) - 10.0))
         if isinstance(ev, ImuSample) else None)
    assert max(errors[RATE_HZ:]) < 1.5
    naive = RollFilter(FilterConfig(model_centripetal=False))
    feed(naive, events)
    assert math.degrees(naive.state().roll) - 10.0 > 4.0


def test_spinning_on_the_spot_on_a_slope_keeps_roll_and_pitch():
    """Euler coupling: yaw about the world vertical while rolled 5° and pitched 8°."""
    roll, pitch, psi_dot = 5 * DEG, 8 * DEG, 0.5

    def motion(t):
        return attitude(roll, pitch, psi_dot * t), np.array([0.0, 0.0, psi_dot]), np.zeros(3)
    filt = RollFilter()
    feed(filt, Stream(motion, 10.0).events())
    est = filt.state()
    assert math.degrees(est.roll) == pytest.approx(5.0, abs=0.7)
    assert math.degrees(est.pitch) == pytest.approx(8.0, abs=0.7)
    # the gyro x reads -ψ̇·sinθ = -0.0696 rad/s, yet the roll angle does not change
    assert est.roll_rate == pytest.approx(-psi_dot * math.sin(pitch), abs=0.01)
    assert abs(est.roll_angle_rate) < 0.01


def test_sudden_real_roll_is_tracked_not_gated_out():
    """The roll rate jumps from 0 to 2 rad/s: the gate must not lock the gyro out."""
    def motion(t):
        if t < 2.0:
            return np.eye(3), np.zeros(3), np.zeros(3)
        return rx(2.0 * (t - 2.0)), np.array([2.0, 0.0, 0.0]), np.zeros(3)
    events = list(Stream(motion, 2.2).events())
    filt = RollFilter()
    feed(filt, events[:200])
    results = feed(filt, events[200:210])
    est = filt.state()
    assert est.roll_rate == pytest.approx(2.0, abs=0.05)
    assert math.degrees(est.roll) == pytest.approx(math.degrees(2.0 * 0.09), abs=1.0)
    assert sum(1 for _, r in results if 'gyro' in r.gated) <= FilterConfig().gyro_gate_recovery


# ---------------------------------------------------------------------- validation
def test_invalid_imu_samples_are_rejected_and_counted_never_raised():
    filt = RollFilter()
    feed(filt, level_stream(1.0).events())
    before = filt.state()
    stamp = 1_000_000_000 + RATE_HZ * DT_NS
    bad = [
        ImuSample(stamp, [math.nan, 0, 0], [0, 0, G]),
        ImuSample(stamp, [0, 0, 0], [0, math.inf, G]),
        ImuSample(stamp, [0, 0, -40.0], [0, 0, G]),              # beyond 35 rad/s
        ImuSample(stamp, [0, 0, 0], [0, 0, 20 * G]),             # beyond 16 g
        ImuSample(stamp, [0, 0], [0, 0, G]),                     # wrong shape
        ImuSample(stamp, 'abc', [0, 0, G]),
        ImuSample(stamp, None, [0, 0, G]),
        ImuSample(1.5e9, [0, 0, 0], [0, 0, G]),                  # float stamp
        ImuSample(-5, [0, 0, 0], [0, 0, G]),
        ImuSample(stamp, [0, 0, 0], [0, 0, G], gyro_cov=np.diag([1e-4, math.nan, 1e-4])),
        ImuSample(stamp, [0, 0, 0], [0, 0, G], accel_cov=np.diag([1e-2, -1.0, 1e-2])),
        object(),
    ]
    for sample in bad:
        res = filt.update_imu(sample)
        assert not res.accepted and res.reason == 'invalid', sample
    assert filt.counters['imu_invalid'] == len(bad)
    assert filt.counters['time_reset'] == 0
    after = filt.state()
    assert after.stamp_ns == before.stamp_ns and after.roll == before.roll
    # all zeros ("unknown") is not invalid: the default noise is used
    stamp += DT_NS
    assert filt.update_imu(ImuSample(stamp, [0, 0, 0], [0, 0, G], np.zeros((3, 3)), np.zeros((3, 3)))).accepted
    # a field "not provided" (-1 or NaN at element 0) is disregarded, the other one used
    for cov in (np.full((3, 3), -1.0), np.full((3, 3), math.nan)):
        stamp += DT_NS
        assert filt.update_imu(ImuSample(stamp, [0, 0, 0], [0, 0, G], cov, None)).accepted
        stamp += DT_NS
        assert filt.update_imu(ImuSample(stamp, [0, 0, 0], [0, 0, G], None, cov)).accepted
    assert filt.counters['gyro_disregarded'] == filt.counters['accel_disregarded'] == 2


def test_invalid_can_values_are_rejected_and_counted():
    filt = RollFilter()
    feed(filt, level_stream(1.0).events())
    stamp = filt.state().stamp_ns
    cases = [
        (ScalarMeasurement(stamp, 'roll', 100 * DEG), 'can_roll_invalid'),
        (ScalarMeasurement(stamp, 'roll', math.nan), 'can_roll_invalid'),
        (ScalarMeasurement(stamp, 'pitch', -math.inf), 'can_pitch_invalid'),
        (ScalarMeasurement(stamp, 'pitch', 0.0, variance=-1.0), 'can_pitch_invalid'),
        (ScalarMeasurement(stamp, 'speed', 40.0), 'can_speed_invalid'),
        (ScalarMeasurement(stamp, 'speed', 'fast'), 'can_speed_invalid'),
        (ScalarMeasurement(stamp, 'speed', 1.0, variance=math.nan), 'can_speed_invalid'),
        (ScalarMeasurement(0.5, 'speed', 1.0), 'can_speed_invalid'),
        (ScalarMeasurement(stamp, 'yaw', 0.0), 'can_unknown_invalid'),
    ]
    for meas, counter in cases:
        res = filt.update_scalar(meas)
        assert res.reason == 'invalid' and not res.accepted, meas
    for counter in {c for _, c in cases}:
        assert filt.counters[counter] == sum(1 for _, c in cases if c == counter)


# ---------------------------------------------------------------------- timing
def test_backward_stamp_resets_and_says_so():
    filt = RollFilter()
    feed(filt, level_stream(1.0).events())
    last = filt.state().stamp_ns
    res = filt.update_imu(ImuSample(last - 50 * DT_NS, [0, 0, 0], [0, 1.7029, 9.6577]))
    assert res.reason == 'time_reset' and not res.accepted
    assert res.detail.startswith('backwards')
    assert filt.counters['time_reset'] == 1
    assert filt.counters['time_reset_backwards'] == 1
    # re-initialised from the sample that went back
    est = filt.state()
    assert est.initialised and est.stamp_ns == last - 50 * DT_NS
    assert math.degrees(est.roll) == pytest.approx(10.0, abs=0.01)
    # a repeated stamp (dt = 0) is a reset too
    res = filt.update_imu(ImuSample(last - 50 * DT_NS, [0, 0, 0], [0, 0, G]))
    assert res.reason == 'time_reset'
    assert filt.counters['time_reset'] == 2


def test_long_gap_resets_and_says_which():
    filt = RollFilter(FilterConfig(max_gap_s=0.5))
    feed(filt, level_stream(1.0).events())
    last = filt.state().stamp_ns
    assert filt.update_imu(ImuSample(last + 400_000_000, [0, 0, 0], [0, 0, G])).reason == 'ok'
    res = filt.update_imu(ImuSample(last + 1_400_000_000, [0, 0, 0], [0, 0, G]))
    assert res.reason == 'time_reset' and res.detail.startswith('gap')
    assert filt.counters['time_reset_gap'] == 1 and filt.counters['time_reset'] == 1
    assert filt.counters['time_reset_backwards'] == 0


def test_prediction_uses_stamps_not_call_count():
    """Same motion sampled at 100 Hz and 400 Hz: a 0.1 rad/s roll for 2 s gives 0.2 rad."""
    def motion(t):
        return rx(0.1 * t), np.array([0.1, 0.0, 0.0]), np.zeros(3)
    filt = RollFilter()
    for k in range(201):                                   # 100 Hz, t = 0 .. 2 s
        t = k / 100
        gyro, force = imu_reading(*motion(t))
        filt.update_imu(ImuSample(10_000_000 * k, gyro, force))
    assert filt.state().roll == pytest.approx(0.2, abs=0.005)


def test_can_values_outside_the_time_window_are_rejected_without_reset():
    filt = RollFilter()
    feed(filt, level_stream(1.0).events())
    now = filt.state().stamp_ns
    assert filt.update_scalar(ScalarMeasurement(now + 2_000_000, 'roll', 0.0)).reason == 'ok'
    ahead = filt.update_scalar(ScalarMeasurement(now + 1_000_000_000, 'speed', 0.0))
    behind = filt.update_scalar(ScalarMeasurement(now - 1_000_000_000, 'pitch', 0.0))
    stale = filt.update_scalar(ScalarMeasurement(now + 1_000_000, 'roll', 0.0))  # before previous
    for res in (ahead, behind, stale):
        assert res.reason == 'out_of_window' and not res.accepted
    assert filt.counters['time_reset'] == 0
    assert filt.counters['can_speed_out_of_window'] == 1
    assert filt.counters['can_roll_out_of_window'] == 1
    # the IMU stamp that follows (before the CAN stamp the filter predicted to) is still fused
    assert filt.update_imu(ImuSample(now + DT_NS // 10, [0, 0, 0], [0, 0, G])).reason == 'ok'


# ---------------------------------------------------------------------- gating
def test_can_roll_spike_is_gated_and_counted():
    filt = RollFilter()
    events = list(level_stream(3.0).events())
    results = []
    for i, ev in enumerate(events):
        filt.update_imu(ev)
        if i % 10 == 5:                               # CAN roll at 10 Hz, 0° (level)
            value = 40 * DEG if i == 205 else 0.0     # one +40° spike
            results.append(filt.update_scalar(ScalarMeasurement(ev.stamp_ns + 500_000,
                                                                'roll', value)))
        if i == 205:
            assert abs(math.degrees(filt.state().roll)) < 0.5
    spike = results[20]
    assert spike.reason == 'gated' and not spike.accepted and spike.gated == ('can_roll',)
    assert spike.nis > 100.0
    assert filt.counters['can_roll_rejected'] == 1
    assert filt.counters['can_roll_accepted'] == len(results) - 1
    assert abs(math.degrees(filt.state().roll)) < 0.5


def test_accelerometer_shock_is_gated_while_gyro_is_still_fused():
    filt = RollFilter()
    feed(filt, level_stream(2.0).events())
    stamp = filt.state().stamp_ns + DT_NS
    res = filt.update_imu(ImuSample(stamp, [0.0, 0.0, 0.0], [0.0, 12.0, G + 30.0]))  # bump
    assert res.reason == 'gated' and res.gated == ('accel',)
    assert filt.counters['accel_rejected'] == 1 and filt.counters['imu_rejected'] == 1
    assert filt.counters['gyro_accepted'] == filt.counters['accel_accepted'] + 1
    assert abs(math.degrees(filt.state().roll)) < 0.5


def test_persistent_accelerometer_disagreement_breaks_the_gate_lock_out():
    """Level filter, then the accelerometer reads a 30° tilt with no rotation on the gyro."""
    tilted = [0.0, G * math.sin(30 * DEG), G * math.cos(30 * DEG)]
    for recovery in (0, 5):
        # adaptive vibration noise off: it would widen R while the step is new
        filt = RollFilter(FilterConfig(accel_gate_recovery=recovery, accel_adaptive_tau_s=0.0))
        feed(filt, level_stream(1.0, accel_noise=0.0, gyro_noise=0.0).events())
        stamp = filt.state().stamp_ns
        reasons = []
        for k in range(1, 300):
            reasons.append(filt.update_imu(ImuSample(stamp + k * DT_NS, [0, 0, 0], tilted)))
        if recovery == 0:                              # never recovers: stays level, counts
            assert all(r.gated == ('accel',) for r in reasons)
            assert filt.counters['accel_rejected'] == len(reasons)
            assert abs(math.degrees(filt.state().roll)) < 0.5
        else:                                          # 5 rejections, then re-inflate and fuse
            assert [r.reason for r in reasons[:6]] == ['gated'] * 5 + ['ok']
            assert filt.counters['accel_gate_recovered'] >= 1
            assert math.degrees(filt.state().roll) == pytest.approx(30.0, abs=1.0)


# ---------------------------------------------------------------------- mount rotation
MOUNT_CASES = {
    # IMU x to the base's left (yaw +90°): R_base_imu written out by hand
    'yaw90': ({'mount_rpy': (0.0, 0.0, math.pi / 2)},
              np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])),
    # upside down: IMU z points down, IMU y to the right, x still forward
    'upside_down': ({'mount_rpy': (math.pi, 0.0, 0.0)}, np.diag([1.0, -1.0, -1.0])),
    'upside_down_matrix': ({'mount_matrix': np.diag([1.0, -1.0, -1.0])},
                           np.diag([1.0, -1.0, -1.0])),
}


@pytest.mark.parametrize('case', sorted(MOUNT_CASES))
def test_rotated_mount_is_handled(case):
    kwargs, mount = MOUNT_CASES[case]

    def motion(t):                                    # roll from 5° at +0.1 rad/s
        return rx(5 * DEG + 0.1 * t), np.array([0.1, 0.0, 0.0]), np.zeros(3)
    stream = Stream(motion, 3.0, mount=mount)
    first = next(iter(Stream(motion, 0.1, mount=mount, gyro_noise=0, accel_noise=0).events()))
    if case == 'yaw90':
        # by hand: base roll rate +0.1 about forward = -0.1 on the IMU's y (which points back)
        assert first.gyro[1] == pytest.approx(-0.1) and abs(first.gyro[0]) < 1e-12
    else:
        assert first.accel[2] < -9.0                  # upside down reads -g on its own z
    filt = RollFilter(FilterConfig(**kwargs))
    feed(filt, stream.events())
    est = filt.state()
    roll_end = 5.0 + math.degrees(0.1 * (3.0 - 1 / RATE_HZ))
    assert math.degrees(est.roll) == pytest.approx(roll_end, abs=0.5)
    assert est.roll_rate == pytest.approx(0.1, abs=0.01)
    assert math.degrees(est.pitch) == pytest.approx(0.0, abs=1.5)
    # the same stream without the mount configured gives nonsense
    wrong = RollFilter()
    feed(wrong, stream.events())
    assert not (wrong.state().initialised
                and abs(math.degrees(wrong.state().roll) - roll_end) < 2.0)


def test_bad_mount_and_bad_config_raise_config_error():
    with pytest.raises(ConfigError) as err:
        FilterConfig(mount_matrix=np.diag([1.0, 1.0, -1.0]))     # a reflection
    assert err.value.field == 'mount_matrix'
    with pytest.raises(ConfigError):
        FilterConfig(mount_matrix=np.ones((3, 3)))
    with pytest.raises(ConfigError):
        FilterConfig(mount_rpy=(0.1, 0.0, 0.0), mount_matrix=np.eye(3))
    with pytest.raises(ConfigError) as err:
        FilterConfig(gyro_noise_std=-1.0)
    assert err.value.field == 'gyro_noise_std'
    with pytest.raises(ConfigError):
        FilterConfig(gate_probability=1.5)
    with pytest.raises(ConfigError):
        FilterConfig(accel_gate_recovery=-1)
    # a matrix mount is stored as plain tuples: configs compare and hash
    a = FilterConfig(mount_matrix=np.diag([1.0, -1.0, -1.0]))
    assert a == FilterConfig(mount_matrix=[[1, 0, 0], [0, -1, 0], [0, 0, -1]])
    assert hash(a) == hash(FilterConfig(mount_matrix=np.diag([1.0, -1.0, -1.0])))


# ---------------------------------------------------------------------- API details
def test_reset_state_before_init_and_determinism():
    filt = RollFilter()
    est = filt.state()
    assert not est.initialised and math.isnan(est.roll)
    assert filt.update_scalar(ScalarMeasurement(1, 'roll', 0.0)).reason == 'not_initialised'
    assert filt.counters['can_roll_not_initialised'] == 1
    # free fall / shock on the first sample: initialisation is deferred
    res = filt.update_imu(ImuSample(2, [0, 0, 0], [0.0, 0.0, 2.0]))
    assert res.reason == 'not_initialised' and filt.counters['imu_init_deferred'] == 1
    events = list(Stream(flat_turn(), 5.0, speed_hz=10, speed=lambda t: 5.0).events())
    feed(filt, events)
    assert filt.initialised
    filt.reset()
    assert not filt.initialised and filt.counters['reset'] == 1
    assert filt.counters['imu_accepted'] > 0                   # counters survive reset()
    twin_a, twin_b = RollFilter(), RollFilter()
    feed(twin_a, events)
    feed(twin_b, events)
    a, b = twin_a.state(), twin_b.state()
    assert (a.roll, a.pitch, a.roll_rate, a.speed) == (b.roll, b.pitch, b.roll_rate, b.speed)
    np.testing.assert_array_equal(twin_a.covariance(), twin_b.covariance())
    assert twin_a.counters == twin_b.counters


def test_message_covariance_is_used_and_rotated():
    """A large reported accel covariance on one axis slows the tilt correction on that axis."""
    def run(cov, mount_kwargs=None, mount=None):
        filt = RollFilter(FilterConfig(**(mount_kwargs or {})))
        m = np.eye(3) if mount is None else mount
        filt.update_imu(ImuSample(0, [0, 0, 0], m.T @ [0, 0, G]))  # init level
        f_base = np.array([0.0, G * math.sin(10 * DEG), G * math.cos(10 * DEG)])
        for k in range(1, 51):
            filt.update_imu(ImuSample(k * DT_NS, [0, 0, 0], m.T @ f_base, None, cov))
        return math.degrees(filt.state().roll)
    fast = run(None)
    slow = run(np.diag([1e-4, 100.0, 100.0]))
    assert fast > 2.0 * slow > 0.0
    # with the IMU upside down its y is the base's -y: the same variance must still apply
    slow_flipped = run(np.diag([1e-4, 100.0, 100.0]), {'mount_rpy': (math.pi, 0, 0)},
                       np.diag([1.0, -1.0, -1.0]))
    assert slow_flipped == pytest.approx(slow, abs=1e-6)


def test_covariance_or_none_maps_ros_markers():
    assert covariance_or_none([-1.0] + [0.0] * 8) == NOT_PROVIDED      # sensor_msgs: disregard the field
    assert covariance_or_none([math.nan] * 9) == NOT_PROVIDED           # REP-145's NaN marker
    assert covariance_or_none([0.0] * 9) is None                        # unknown: default noise
    assert covariance_or_none([1.0, 2.0]) is None
    cov = covariance_or_none([1.0, 0, 0, 0, 2.0, 0, 0, 0, 3.0])
    np.testing.assert_array_equal(np.diag(cov), [1.0, 2.0, 3.0])


def _settle(filt, n=200, gyro=(0.0, 0.0, 0.0), gyro_cov=None, accel_cov=None, t0=0):
    for i in range(n):
        filt.update_imu(ImuSample(t0 + i * 5_000_000, list(gyro), [0.0, 0.0, G], gyro_cov=gyro_cov,
                                  accel_cov=accel_cov))
    return filt


def test_a_field_marked_not_provided_is_disregarded_and_counted():
    """REP-145: angular_velocity_covariance[0] = -1 says the gyro reading is not there. A driver
    that fills the field with 0.5 rad/s of garbage must not move the roll estimate."""
    not_given = [-1.0] + [0.0] * 8
    filt = _settle(RollFilter(), gyro=(0.5, 0.0, 0.0), gyro_cov=covariance_or_none(not_given))
    est = filt.state()
    assert est.initialised and abs(est.roll) < math.radians(0.5) and abs(est.roll_rate) < 0.05
    assert filt.counters['gyro_disregarded'] == 200 and filt.counters['gyro_accepted'] == 0
    fused = _settle(RollFilter(), gyro=(0.5, 0.0, 0.0))            # the same data, gyro fused
    assert fused.counters['gyro_accepted'] > 100 and fused.counters['gyro_disregarded'] == 0


def test_all_zero_covariance_uses_the_configured_noise():
    zeros = _settle(RollFilter(), gyro=(0.01, 0.0, 0.0), gyro_cov=covariance_or_none([0.0] * 9),
                    accel_cov=covariance_or_none([0.0] * 9))
    default = _settle(RollFilter(), gyro=(0.01, 0.0, 0.0))
    np.testing.assert_array_equal(zeros.covariance(), default.covariance())
    assert zeros.counters['gyro_disregarded'] == zeros.counters['accel_disregarded'] == 0


def test_no_acceleration_provided_defers_initialisation():
    filt = _settle(RollFilter(), n=10, accel_cov=NOT_PROVIDED)
    assert not filt.initialised and filt.counters['accel_disregarded'] == 10
    both = RollFilter().update_imu(ImuSample(0, [0, 0, 0], [0, 0, G], gyro_cov=NOT_PROVIDED, accel_cov=NOT_PROVIDED))
    assert not both.accepted and both.reason == 'invalid'


def test_a_covariance_changed_in_place_is_read_again():
    """The IMU noise is remembered only for covariances that cannot change (read-only arrays, as
    covariance_or_none gives): a caller's own array changed between samples is read again."""
    import numpy as np
    f = RollFilter()
    cov = np.diag([1e-4, 1e-4, 1e-4])
    s0 = ImuSample(0, [0.0, 0.0, 0.0], [0.0, 0.0, 9.80665], gyro_cov=cov)
    assert f._parse_imu(s0)[3][0, 0] == pytest.approx(1e-4)
    cov[0, 0] = 4e-4
    assert f._parse_imu(ImuSample(5_000_000, [0.0, 0.0, 0.0], [0.0, 0.0, 9.80665], gyro_cov=cov))[3][0, 0] \
        == pytest.approx(4e-4)
    ro = covariance_or_none(np.array([2e-4, 0, 0, 0, 2e-4, 0, 0, 0, 2e-4]))
    assert ro is covariance_or_none(np.array([2e-4, 0, 0, 0, 2e-4, 0, 0, 0, 2e-4]))   # same bytes, same result
    assert not ro.flags.writeable
    assert covariance_or_none(np.array([-1.0] + [0.0] * 8)) == NOT_PROVIDED


def test_a_remembered_covariance_path_still_refuses_bad_covariances():
    """Bad covariances from a message's float64[9] (the remembered path) are refused and counted,
    every time they come, never taken as the default noise."""
    import numpy as np
    f = RollFilter()
    for k, bad in enumerate(([np.inf, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4], [-1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4])):
        for i in range(2):
            cov = covariance_or_none(np.array(bad, dtype=float))
            res = f.update_imu(ImuSample((2 * k + i) * 5_000_000, [0.0, 0.0, 0.0], [0.0, 0.0, 9.80665],
                                         gyro_cov=cov))
            assert res.reason == 'invalid' and 'gyro_cov' in res.detail
    assert f.counters['imu_invalid'] == 4 and not f.initialised


def test_the_estimate_is_its_definitions_of_the_state_and_covariance():
    """state() (one compiled call) gives the Euler roll rate, v r and the standard deviations as the
    module docstring defines them, recomputed here with numpy from x and P, on a turning, pitched
    run; and a sample the compiled step hands back (a gated gyro) leaves x and P as they were."""
    import numpy as np
    from rollover_monitor.estimation.filter import I_BX, I_P, I_PITCH, I_Q, I_R, I_ROLL, I_S, I_V
    f = RollFilter()
    t = 0
    for k in range(400):
        t = k * 5_000_000
        roll, pitch = 0.2 + 0.001 * k, -0.15
        f.update_imu(ImuSample(t, [0.05, 0.02, 0.3], [9.80665 * math.sin(pitch) * -1.0,
                                                      9.80665 * math.sin(roll) * math.cos(pitch) + 0.6,
                                                      9.80665 * math.cos(roll) * math.cos(pitch)]))
    est = f.state()
    x, P = f._ekf.x[:, 0].copy(), f.covariance()
    phi, th = x[I_ROLL], x[I_PITCH]
    euler = x[I_P] + np.tan(th) * (x[I_Q] * np.sin(phi) + x[I_R] * np.cos(phi))
    assert est.roll == x[I_ROLL] and est.pitch == x[I_PITCH] and est.speed == x[I_V]
    assert est.roll_angle_rate == pytest.approx(euler, rel=1e-12, abs=1e-15)
    assert est.lateral_accel == pytest.approx(x[I_V] * x[I_R], rel=1e-12, abs=1e-15)
    assert est.roll_std == pytest.approx(np.sqrt(P[I_ROLL, I_ROLL]), rel=1e-12)
    assert est.pitch_std == pytest.approx(np.sqrt(P[I_PITCH, I_PITCH]), rel=1e-12)
    assert est.speed_std == pytest.approx(np.sqrt(P[I_V, I_V]), rel=1e-12)
    assert est.roll_rate_std == pytest.approx(np.sqrt(P[I_P, I_P]), rel=1e-12)
    assert list(est.gyro_bias) == list(x[I_BX:I_BX + 3]) and est.wheel_slip == x[I_S]
    # the in-place step writes nothing when it hands a sample back (a gyro spike outside the gate)
    from rollover_monitor.estimation import imu_step
    ekf, adaptive = f._ekf, f._adaptive
    arrays = (ekf.x, ekf.P, f._rate_psd_extra, *adaptive['rate'], *adaptive['accel'])
    before = [a.copy() for a in arrays]
    status, nis_g, _ = imu_step.imu_step_into(*arrays, np.array([3.0, 0.02, 0.3]), np.array([0.0, 1.0, 9.7]),
                                              f._r_gyro_default, f._r_accel_default, 0.005, f._imu_pack)
    assert status == imu_step.FALLBACK and nis_g > f._gate_nis[3]
    assert all(np.array_equal(a, b) for a, b in zip(arrays, before))
