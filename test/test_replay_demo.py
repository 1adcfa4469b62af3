"""The demo recording: deterministic generator, physically sensible IMU, the shipped files are the
generator's output, and `make demo` (rollover-monitor replay bags/demo) tells the story."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rollover_monitor import cli, topics
from rollover_monitor.recordings import bagmsg, demo
from rollover_monitor.recordings.bag import BagReader

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / 'bags' / 'demo'
DEMO_CAN = ROOT / 'bags' / 'demo_can.log'
G = 9.80665


@pytest.fixture(scope='module')
def tractor():
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.tractor import load_tractor
    return load_tractor(default_tractor_file())


@pytest.fixture(scope='module')
def rec(tractor):
    return demo.generate(tractor)


def test_generator_is_deterministic(rec, tractor):
    again = demo.generate(tractor)
    assert again.messages == rec.messages and again.can_frames == rec.can_frames
    other = demo.generate(tractor, demo.DemoConfig(seed=8))
    assert other.messages != rec.messages
    assert rec.outcome == 'non-continuous rolling'
    assert demo.check_rotations() < 1e-12


def test_demo_imu_is_physical(rec):
    """REP-145 specific force and REP-103 rates in the scenario's quiet stretches (noise averaged)."""
    imu = [(t, bagmsg.deserialize(raw, mt)) for tp, mt, t, raw in rec.messages if tp == topics.IMU]
    t0 = imu[0][1].header.stamp.sec * 10**9 + imu[0][1].header.stamp.nanosec

    def mean(field, a, b):
        vals = [getattr(m, field) for _t, m in imu
                if a <= (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec - t0) * 1e-9 < b]
        return np.array([[v.x, v.y, v.z] for v in vals]).mean(axis=0), len(vals)

    acc, n = mean('linear_acceleration', 0.5, 3.5)                    # standstill, flat
    assert n == 600 and acc == pytest.approx([0, 0, G], abs=0.03)
    acc, _ = mean('linear_acceleration', 15, 21)                     # 12 deg side slope, right side down
    assert math.degrees(math.atan2(acc[1], acc[2])) == pytest.approx(12.0, abs=0.5)
    gyro, _ = mean('angular_velocity', 25.5, 27.0)                   # left turn at 0.95 rad/s
    assert gyro[2] == pytest.approx(0.95 * math.cos(math.radians(13.5)) + 0.002, abs=0.03)
    acc, _ = mean('linear_acceleration', 25.5, 27.0)                 # centripetal: +v r on y
    assert acc[1] == pytest.approx(G * math.sin(math.radians(13.5)) + 4.5 * 0.95 * math.cos(math.radians(13.5)),
                                   abs=0.4)
    gyro, _ = mean('angular_velocity', 64.6, 65.0)                   # rolling onto the right side: +x
    assert 0.4 < gyro[0] < 1.5
    gyro, _ = mean('angular_velocity', 65.2, 65.44)                  # just before the wheel-face impact
    assert gyro[0] > 1.5
    acc, _ = mean('linear_acceleration', 67, 69)                     # at rest on the side, ~110 deg
    assert math.degrees(math.atan2(acc[1], acc[2])) == pytest.approx(110.4, abs=1.0)


def test_shipped_demo_is_the_generators_output(rec):
    """bags/demo and bags/demo_can.log are what `rollover-monitor make-demo` writes (seed 7)."""
    from rollover_monitor.canbus.logs import read_log
    size = sum(p.stat().st_size for p in DEMO.iterdir())
    assert size < 3e6
    got = [(m.topic, m.msgtype, m.log_ns, m.raw) for m in BagReader(DEMO).messages()]
    assert [g[:3] for g in got] == [r[:3] for r in rec.messages]
    # The same bytes, but for the last bits of the generated IMU readings: numpy's sin and cos
    # take SIMD paths that differ by CPU (AVX2 and AVX-512 machines differ by ~1e-11 relative
    # in a few hundred of the 16,557 messages), so those messages must agree field by field.
    differ = [(g, r) for g, r in zip(got, rec.messages) if g[3] != r[3]]
    assert len(differ) < len(got) // 20
    ts = bagmsg.typestore()
    for g, r in differ:
        assert g[1] == 'sensor_msgs/msg/Imu'
        a, b = ts.deserialize_cdr(g[3], g[1]), ts.deserialize_cdr(r[3], r[1])
        assert (a.header.stamp.sec, a.header.stamp.nanosec, a.header.frame_id) == \
            (b.header.stamp.sec, b.header.stamp.nanosec, b.header.frame_id)
        for name in ('orientation', 'angular_velocity', 'linear_acceleration'):
            va, vb = getattr(a, name), getattr(b, name)
            keys = 'xyzw' if name == 'orientation' else 'xyz'
            assert [getattr(va, k) for k in keys] == pytest.approx([getattr(vb, k) for k in keys], rel=1e-9, abs=1e-12)
        for name in ('orientation_covariance', 'angular_velocity_covariance', 'linear_acceleration_covariance'):
            assert list(getattr(a, name)) == list(getattr(b, name))
    frames = [tuple(f) for f in read_log(DEMO_CAN)]
    assert frames == [tuple(f) for f in rec.can_frames]


def test_make_demo_replay_tells_the_story(tmp_path, capsys):
    out = tmp_path / 'demo'
    rc = cli.main(['replay', str(DEMO), '--out', str(out)])
    stdout = capsys.readouterr().out
    assert rc == 0
    assert 'max level: DANGER' in stdout and 'level changes' in stdout and 'wrote' in stdout
    sm = json.loads((out / 'summary.json').read_text())
    ch = [(c['t_s'], c['from'], c['to']) for c in sm['levels']['changes']]

    def levels_between(a, b):
        return {to for t, _f, to in ch if a <= t < b}

    # the turn at speed on the slope: CAUTION at 18 deg of margin; with 13-14 deg left and the yaw rate
    # still rising, the predicted point of no return raises WARNING (a forecast never raises
    # DANGER: the driver may still ease the turn); then back
    assert levels_between(22, 30) == {'CAUTION', 'WARNING', 'OK'}
    assert [c for c in ch if c[0] < 30][-1][2] == 'OK'
    assert levels_between(30, 40) == set()                       # the bump: no warning
    assert 'WARNING' in levels_between(40, 47)                   # the near tip warns ...
    assert [c for c in ch if c[0] < 50][-1][2] == 'OK'           # ... and recovers
    assert sm['levels']['first_danger_s'] < 64.5                 # DANGER before the cm passes the tipping line
    assert sm['levels']['final'] == 'DANGER'
    assert sm['inputs_accounted'] and sm['counts']['/imu/data']['messages'] == 13800
    assert (out / 'report' / 'overview.png').stat().st_size > 50_000
