"""The monitor with a 3D tipping axis: fed IMU and CAN samples, the real Monitor pipeline."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
from rollover_monitor.monitor import Monitor
from rollover_monitor.physics.axis3d import half_width
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import build_settings, defaults
from rollover_monitor.tractor import load_tractor, tractor_from_dict

ROOT = Path(__file__).resolve().parent.parent
PLANAR = ROOT / 'config' / 'thesis_tractor.yaml'
FIXTURE = ROOT / 'test' / 'fixtures' / 'thesis_tractor_3d.yaml'
CAB = ROOT / 'config' / 'standard_tractor_cab.yaml'
G = 9.80665
MS = 1_000_000


def imu(stamp_ns, roll, pitch):
    """A tractor at rest with attitude (roll, pitch): REP-145 specific force = -gravity in the body."""
    return ImuSample(stamp_ns, [0.0, 0.0, 0.0],
                     [-G * math.sin(pitch), G * math.sin(roll) * math.cos(pitch), G * math.cos(roll) * math.cos(pitch)])


def settle(tractor, roll, pitch, seconds=3.0):
    m = Monitor(tractor, build_settings(defaults()))
    out = None
    for i in range(int(seconds * 200)):
        s = i * 5 * MS
        out = m.update_imu(imu(s, roll, pitch))
        if i % 10 == 0:
            m.update_measurement(ScalarMeasurement(s, 'speed', 0.0))
    return out


@pytest.mark.parametrize('roll_deg,pitch_deg', [(20, 0), (32, 0), (-25, 0), (30, 12), (-30, -10)])
def test_planar_equivalent_3d_file_gives_the_planar_figures(roll_deg, pitch_deg):
    a = settle(load_tractor(PLANAR), math.radians(roll_deg), math.radians(pitch_deg))
    b = settle(load_tractor(FIXTURE), math.radians(roll_deg), math.radians(pitch_deg))
    assert a.estimate.roll == b.estimate.roll                       # same estimator, same samples
    ra, rb = a.risk, b.risk
    assert rb.side == ra.side and rb.level == ra.level
    for name in ('tilt_deg', 'static_margin_deg', 'expected_rops_energy_j'):
        assert getattr(rb, name) == pytest.approx(getattr(ra, name), rel=1e-9, abs=1e-9), name
    # the barrier: only the gravity across the (longitudinal) axis lifts the cm, g cos(pitch); the
    # planar model takes the whole of g, so the two agree on level ground only
    assert rb.energy_margin_j == pytest.approx(ra.energy_margin_j * math.cos(a.estimate.pitch), rel=1e-6)


def _rigid_cab():
    data = yaml.safe_load(CAB.read_text())
    del data['axis3d']['front_axle_pivot']
    return data


def test_skewed_axis_margin_from_roll_and_pitch_by_hand():
    """Rigid front axle, wider rear track: the margin about axis 1 is the cm's angle about it,
    atan(d / h), minus the tilt seen across it, atan(tan(roll) cos F1 + ...) from the attitude."""
    data = _rigid_cab()
    t = tractor_from_dict(data, 'cab.yaml')
    a = data['axis3d']
    L = data['wheelbase']
    w_r, w_f = half_width(a['rear_track'], a['rear_tyre_width']), half_width(a['front_track'], a['front_tyre_width'])
    x_c, _, h = a['cm']
    # plan view: axis 1 from (0, -w_r) to (L, -w_f); in-plane unit vector u and outward normal nrm
    u = np.array([L, w_r - w_f]) / math.hypot(L, w_r - w_f)
    nrm = np.array([u[1], -u[0]])
    dist = float((np.array([x_c, 0.0]) - np.array([0.0, -w_r])) @ -nrm)
    for roll_deg, pitch_deg in ((25, 0), (25, 10), (25, -10)):
        out = settle(t, math.radians(roll_deg), math.radians(pitch_deg))
        phi, theta = out.estimate.roll, out.estimate.pitch
        gravity = np.array([math.sin(theta), -math.sin(phi) * math.cos(theta), -math.cos(phi) * math.cos(theta)])
        across = float(gravity[:2] @ nrm)                           # horizontal pull across the axis
        tilt = math.atan2(across, -gravity[2])
        expected = math.degrees(math.atan2(dist, h) - tilt)
        assert out.risk.side == 'right'
        assert out.risk.static_margin_deg == pytest.approx(expected, abs=1e-6)


def test_pitch_changes_the_margin_only_with_a_3d_axis():
    planar = load_tractor(PLANAR)
    cab = load_tractor(CAB)
    roll = math.radians(25)
    flat_p, nose_p = (settle(planar, roll, math.radians(p)).risk.static_margin_deg for p in (0, 10))
    flat_c, nose_c = (settle(cab, roll, math.radians(p)).risk.static_margin_deg for p in (0, 10))
    assert nose_p == pytest.approx(flat_p, abs=0.05)            # planar: pitch does not enter
    assert nose_c < flat_c - 1.0                                # 3D: nose down towards the narrower front


def test_pivoting_front_axle_lowers_the_monitor_margin():
    rigid = tractor_from_dict(_rigid_cab(), 'rigid.yaml')
    pivot = load_tractor(CAB)
    roll = math.radians(28)
    m_rigid = settle(rigid, roll, 0.0).risk.static_margin_deg
    m_pivot = settle(pivot, roll, 0.0).risk.static_margin_deg
    assert m_pivot < m_rigid - 1.0


def test_slow_tip_of_the_cab_tractor_rises_through_the_levels():
    cab = load_tractor(CAB)
    m = Monitor(cab, build_settings(defaults()))
    levels, tilt_at = [], {}
    t = 0
    for step in range(0, 50 * 200):
        roll = math.radians(min(step / 200.0, 50.0))      # 1 deg/s
        s = t + step * 5 * MS
        out = m.update_imu(ImuSample(s, [math.radians(1.0), 0.0, 0.0],
                                     [0.0, G * math.sin(roll), G * math.cos(roll)]))
        if step % 10 == 0:
            m.update_measurement(ScalarMeasurement(s, 'speed', 0.0))
        if out.level not in tilt_at:
            tilt_at[out.level] = math.degrees(out.estimate.roll)
        levels.append(out.level)
    order = [lv for lv in (Level.OK, Level.CAUTION, Level.WARNING, Level.DANGER) if lv in tilt_at]
    assert order == [Level.OK, Level.CAUTION, Level.WARNING, Level.DANGER]
    assert tilt_at[Level.CAUTION] < tilt_at[Level.WARNING] < tilt_at[Level.DANGER]
    assert out.risk.stop_request
