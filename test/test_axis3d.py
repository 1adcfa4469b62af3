"""3D tipping axis (thesis Annex 1): planar equivalence, different tracks, cab impact points,
pivoting front axle, inertia about a skewed axis, axis change and the slope seen by an axis."""
import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from rollover_monitor.errors import TractorFileError
from rollover_monitor.physics.axis3d import (SIDES, Axis, AxisChange, SideAxes, cos_between,
                                             inertia_about_axis, omega_after_axis_change,
                                             planar_section, slope_seen_by_axis, tip_angle_about)
from rollover_monitor.physics.chain import energy_chain
from rollover_monitor.physics.impacts import HardImpact, ImpactContext
from rollover_monitor.physics.model import CASES, RolloverModel
from rollover_monitor.tractor import load_tractor, tractor_from_dict

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = ROOT / 'test' / 'fixtures' / 'thesis_tractor_3d.yaml'
CAB = ROOT / 'config' / 'standard_tractor_cab.yaml'
SLOPE = math.radians(12.0)


def _data(path):
    return yaml.safe_load(Path(path).read_text())


def _tractor(data):
    return tractor_from_dict(data, 'test.yaml')


# ---------------------------------------------------------------- planar equivalence
@pytest.mark.parametrize('side', SIDES)
def test_equal_tracks_and_one_impact_point_give_the_planar_section(side):
    sec = planar_section(load_tractor(FIXTURE), side)
    t = sec.tractor
    # Table 6.1 points (thesis), metres
    assert t.cm == pytest.approx([0.688, 0.600], abs=1e-12)
    assert t.upper_wheel_edge == pytest.approx([0.0, 0.860], abs=1e-12)
    assert t.rops_impact == pytest.approx([0.140, 2.140], abs=1e-12)
    assert t.roll_inertia_cm == pytest.approx(223.75)
    assert sec.cos_gamma_wheel == pytest.approx(1.0) and sec.cos_gamma_rops == 1.0
    # static tipping angle atan(0.688 / 0.600) and inertia about P1 (eq. 2.11 with Table 4.1 data)
    assert math.degrees(sec.axes.static_tip_angle()) == pytest.approx(math.degrees(math.atan2(0.688, 0.6)), abs=1e-9)
    assert sec.axes.inertia_about(sec.axes.lower) == pytest.approx(223.75 + 1478 * (0.688 ** 2 + 0.6 ** 2))


@pytest.mark.parametrize('case', sorted(CASES))
def test_planar_equivalence_of_the_energy_chain(case):
    planar = load_tractor(ROOT / 'config' / 'thesis_tractor.yaml')
    sec = planar_section(load_tractor(FIXTURE), 'right')
    ref = energy_chain(RolloverModel.preset(planar, case), SLOPE)
    got = energy_chain(sec.model(case), SLOPE)
    for name in ('ke_before_wheel', 'tyre_loss', 'ke_before_rops', 'e_rops', 'ke_after_rops'):
        assert float(getattr(got, name)) == pytest.approx(float(getattr(ref, name)), rel=1e-9), name
    assert bool(got.continuous) == bool(ref.continuous)


def test_planar_file_stays_planar():
    t = load_tractor(ROOT / 'config' / 'thesis_tractor.yaml')
    assert t.axis3d is None
    with pytest.raises(ValueError, match='no axis3d'):
        SideAxes(t, 'right')


# ---------------------------------------------------------------- different tracks
def test_different_tracks_skew_the_axis_and_move_the_tipping_angle():
    data = _data(FIXTURE)
    data['axis3d'].update(front_track=0.910, rear_track=1.310)     # same mean, 0.4 m apart
    t = _tractor(data)
    ax = SideAxes(t, 'right')
    w_r, w_f = (1.310 + 0.266) / 2, (0.910 + 0.266) / 2
    assert ax.f1 == pytest.approx(math.atan((w_r - w_f) / 1.390))
    # independent plan-view geometry: the platform tilts about the tractor's x axis, so only the part
    # cos(F1) of the sideways gravity acts across the axis: tan(tip) cos(F1) = distance / height
    x_c, h = 0.538, 0.600
    pr, pf = np.array([0.0, -w_r]), np.array([1.390, -w_f])
    u = (pf - pr) / np.linalg.norm(pf - pr)
    r = np.array([x_c, 0.0]) - pr
    dist = abs(u[0] * r[1] - u[1] * r[0])
    assert math.degrees(ax.static_tip_angle()) == pytest.approx(
        math.degrees(math.atan2(dist, h * math.cos(ax.f1))), abs=1e-9)
    # the cm sits nearer the rear (0.538 of 1.390 m), where the track is wider: more stable than
    # the planar model with the mean track, less than with the rear track
    mean = math.atan2(1.110 / 2 + 0.133, 0.6)
    assert mean < ax.static_tip_angle() < math.atan2(w_r, 0.6)
    # and the section tractor carries the skewed geometry into the energy chain
    sec = planar_section(t, 'right')
    assert sec.tractor.cm[0] == pytest.approx(dist)
    assert sec.cos_gamma_wheel == pytest.approx(1.0)   # equal wheels: axis 2 parallel to axis 1


def test_pitch_matters_only_with_a_skewed_axis():
    equal = SideAxes(load_tractor(FIXTURE), 'right')
    data = _data(FIXTURE)
    data['axis3d'].update(front_track=0.910, rear_track=1.310)
    skew = SideAxes(_tractor(data), 'right')
    lateral, nose_down = -math.pi / 2, -math.pi / 2 + math.radians(5)   # gravity leaning right and forward
    assert equal.static_tip_angle(nose_down) > equal.static_tip_angle(lateral)
    # the narrower front turns the axis' outward normal forward by F1 (8.2 deg): leaning a little
    # forward (nose down) tips earlier than leaning straight sideways
    assert math.degrees(skew.f1) > 5
    assert skew.static_tip_angle(nose_down) < skew.static_tip_angle(lateral)


def test_inertia_about_a_skewed_axis_equals_a_sum_over_point_masses():
    rng = np.random.default_rng(7)
    m = rng.uniform(50, 300, 12)
    p = rng.uniform([-0.5, -0.8, 0.2], [2.0, 0.8, 2.2], (12, 3))
    cm = (m[:, None] * p).sum(0) / m.sum()
    q = p - cm
    tensor = sum(mi * (qi @ qi * np.eye(3) - np.outer(qi, qi)) for mi, qi in zip(m, q))
    point, direction = np.array([0.0, -0.7, 0.0]), np.array([1.39, 0.12, 0.05])
    n = direction / np.linalg.norm(direction)
    direct = sum(mi * np.sum(np.cross(pi - point, n) ** 2) for mi, pi in zip(m, p))
    assert inertia_about_axis(tensor, m.sum(), cm, point, direction) == pytest.approx(direct, rel=1e-12)


# ---------------------------------------------------------------- cab impact points
def _cab_equal_tracks(front_y, rear_y, front_x=0.9, rear_x=-0.4, cm_x=0.538):
    data = _data(FIXTURE)
    data['axis3d'].update(rops_impact_front=[front_x, front_y, 2.14], rops_impact_rear=[rear_x, rear_y, 2.10])
    data['axis3d']['cm'][0] = cm_x
    return _tractor(data)


def _thesis_theta(y, z):
    """Eq. 2.57-2.63 with F1 = F2 = 0: atan(distance inside the wheel face / height above the wheel top)."""
    return math.atan2(0.688 - y, z - 0.860)


def test_cab_front_point_touches_first():
    t = _cab_equal_tracks(front_y=0.60, rear_y=0.50)
    ax = SideAxes(t, 'right')
    angles = ax.impact_angles()
    assert angles['front'][0] == pytest.approx(_thesis_theta(0.60, 2.14))
    assert angles['rear'][0] == pytest.approx(_thesis_theta(0.50, 2.10))
    name, point, theta = ax.first_impact()
    assert name == 'front' and point[1] == pytest.approx(-0.60)
    # cm (0.538 m) behind the front point (0.9 m): it turns on about the rear tyre (eq. 2.74)
    assert ax.axis_after_impact(point).name == 'impact point - rear tyre'


def test_cab_rear_point_touches_first():
    t = _cab_equal_tracks(front_y=0.45, rear_y=0.62)
    ax = SideAxes(t, 'right')
    name, point, theta = ax.first_impact()
    assert name == 'rear' and theta == pytest.approx(_thesis_theta(0.62, 2.10))
    # cm ahead of the rear point: it turns on about the front tyre
    assert ax.axis_after_impact(point).name == 'impact point - front tyre'
    sec = planar_section(t, 'right')
    assert sec.impact == 'rear'
    assert sec.tractor.rops_impact == pytest.approx([0.688 - 0.62, 2.10], abs=1e-12)
    assert 0 < sec.cos_gamma_rops < 1                       # a cab changes axis at the ROPS impact


def test_standard_cab_tractor_example_file():
    t = load_tractor(CAB)
    ax = SideAxes(t, 'right')
    assert ax.f1 > 0 and ax.f2 > 0                          # wider rear track, bigger rear wheels
    assert ax.first_impact()[0] in ('front', 'rear')
    sec = planar_section(t, 'right')
    res = energy_chain(sec.model('mixed'), slope_seen_by_axis(SLOPE, ax.f1))
    assert float(res.e_rops) > 0
    # the static tipping angle of the 3D axis is below the planar rear cross-section's
    assert ax.static_tip_angle() < t.static_tip_angle


# ---------------------------------------------------------------- pivoting front axle
def test_pivoting_front_axle_lowers_the_static_tipping_angle():
    data = _data(CAB)
    rigid_data = copy.deepcopy(data)
    del rigid_data['axis3d']['front_axle_pivot']
    rigid = SideAxes(_tractor(rigid_data), 'right').static_tip_angle()
    pivot = SideAxes(_tractor(data), 'right').static_tip_angle()
    assert pivot < rigid - math.radians(1.0)
    # no swing (D0 = 0): the axle acts as a rigid one
    data['axis3d']['front_axle_pivot']['swing_angle_deg'] = 0.0
    assert SideAxes(_tractor(data), 'right').static_tip_angle() == pytest.approx(rigid, abs=1e-12)
    # a larger swing never raises it; a free axle tips as soon as the rear wheel lifts
    last = rigid
    for d0 in (2, 5, 8, 11, 20, 40):
        data['axis3d']['front_axle_pivot']['swing_angle_deg'] = d0
        ax = SideAxes(_tractor(data), 'right')
        now = ax.static_tip_angle()
        assert now <= last + 1e-12
        last = now
    assert last == pytest.approx(tip_angle_about(ax.pivot_axis, ax.cm, ax.lateral_azimuth))
    assert ax.governing_axis() is ax.pivot_axis


def test_pivot_lift_axis_by_hand():
    """Equal tracks, pivot on the ground line (H0 -> 0), free swing: the lift axis runs from the rear
    contact to the front axle centre on the ground, and the tractor goes over when the cm passes it."""
    data = _data(FIXTURE)
    data['axis3d']['front_axle_pivot'] = {'swing_angle_deg': 45.0, 'pivot_height': 1e-9}
    ax = SideAxes(_tractor(data), 'right')
    pr, o, c = np.array([0.0, -0.688]), np.array([1.39, 0.0]), np.array([0.538, 0.0])
    u = (o - pr) / np.linalg.norm(o - pr)
    dist = abs(u[0] * (c - pr)[1] - u[1] * (c - pr)[0])
    # sideways tilt: the part u[0] = cos(axis angle) of it acts across the axis
    assert ax.static_tip_angle() == pytest.approx(math.atan2(dist, 0.6 * u[0]), abs=1e-8)


# ---------------------------------------------------------------- axis change, slope seen
def test_axis_change_keeps_the_velocity_component_along_the_new_axis():
    a, b = np.array([1.0, 0, 0]), np.array([math.cos(0.3), math.sin(0.3), 0])
    assert omega_after_axis_change(2.0, a, b) == pytest.approx(2.0 * math.cos(0.3))
    assert omega_after_axis_change(2.0, a, -a) == pytest.approx(2.0)
    assert cos_between(a, np.array([0, 0, 1.0])) == pytest.approx(0.0)
    ctx = ImpactContext(mass=1478.0, inertia_cm=223.75, omega=np.array(2.0), arm_old=(0.6, 0.5),
                        arm_new=(0.7, -0.3), normal=(0.0, 1.0), tangent=(-1.0, 0.0))
    plain = HardImpact().apply(ctx)
    changed = AxisChange(HardImpact(), math.cos(0.3)).apply(ctx)
    assert changed.omega == pytest.approx(plain.omega * math.cos(0.3))
    # the kinetic energy removed by the axis change is booked on its own
    ke = 0.5 * ctx.inertia_new
    assert changed.losses['axis_change'] == pytest.approx(ke * plain.omega ** 2 * (1 - math.cos(0.3) ** 2))
    assert changed.losses['tyres'] == pytest.approx(plain.losses['tyres'])


@pytest.mark.parametrize('alpha_deg,f_deg', [(12, 2), (30, 10), (45, 30)])
def test_slope_seen_by_an_axis_in_the_slope(alpha_deg, f_deg):
    a, f = math.radians(alpha_deg), math.radians(f_deg)
    # independent: slope rising along +x; axis in the slope plane, f from the contour line
    uphill = np.array([math.cos(a), 0.0, math.sin(a)])
    d = math.cos(f) * np.array([0.0, 1.0, 0.0]) + math.sin(f) * uphill
    up, normal = np.array([0.0, 0.0, 1.0]), np.array([-math.sin(a), 0.0, math.cos(a)])
    up_p = up - (up @ d) * d
    expected = math.acos(up_p @ normal / np.linalg.norm(up_p))
    assert float(slope_seen_by_axis(a, f)) == pytest.approx(expected, abs=1e-12)
    assert float(slope_seen_by_axis(a, 0.0)) == pytest.approx(a)


def test_tilt_towards_an_axis_side():
    ax = Axis('x', np.array([0.0, -0.688, 0.0]), np.array([1.0, 0.0, 0.0]))
    assert tip_angle_about(ax, [0.5, 0.0, 0.6], -math.pi / 2) == pytest.approx(math.atan2(0.688, 0.6))
    assert tip_angle_about(ax, [0.5, -0.8, 0.6], -math.pi / 2) < 0          # cm beyond the axis


# ---------------------------------------------------------------- schema
BAD = [
    ('asymmetric-tensor', ('inertia_cm', [[223.75, 5.0, 0], [0, 1037.25, 0], [0, 0, 1100.0]]), 'axis3d.inertia_cm'),
    ('not-positive', ('inertia_cm', [[-1.0, 0, 0], [0, 1037.25, 0], [0, 0, 1100.0]]), 'axis3d.inertia_cm'),
    ('triangle', ('inertia_cm', [[100.0, 0, 0], [0, 100.0, 0], [0, 0, 1100.0]]), 'axis3d.inertia_cm'),
    ('tensor-shape', ('inertia_cm', [223.75, 1037.25, 1100.0]), 'axis3d.inertia_cm'),
    ('tensor-nan', ('inertia_cm', [[math.nan, 0, 0], [0, 1037.25, 0], [0, 0, 1100.0]]), 'axis3d.inertia_cm[0][0]'),
    ('cm-behind-rear-axle', ('cm', [-0.1, 0.0, 0.6]), 'axis3d.cm'),
    ('cm-outside-track', ('cm', [0.5, 0.6, 0.6]), 'axis3d.cm'),
    ('cm-height', ('cm', [0.5, 0.0, 0.9]), 'axis3d.cm'),
    ('negative-track', ('front_track', -1.1), 'axis3d.front_track'),
    ('missing-radius', ('rear_wheel_radius', None), 'axis3d.rear_wheel_radius'),
    ('impact-low', ('rops_impact_front', [1.2, 0.5, 0.2]), 'axis3d.rops_impact_front'),
    ('impact-right-side', ('rops_impact_front', [1.2, -0.5, 2.1]), 'axis3d.rops_impact_front'),
    ('rear-ahead-of-front', ('rops_impact_rear', [1.5, 0.5, 2.1]), 'axis3d.rops_impact_rear'),
    ('unknown', ('front_tread', 1.1), 'axis3d.front_tread'),
    ('swing-too-large', ('front_axle_pivot', {'swing_angle_deg': 60.0, 'pivot_height': 0.4}),
     'axis3d.front_axle_pivot.swing_angle_deg'),
    ('pivot-too-high', ('front_axle_pivot', {'swing_angle_deg': 10.0, 'pivot_height': 2.0}),
     'axis3d.front_axle_pivot.pivot_height'),
    ('pivot-unknown', ('front_axle_pivot', {'swing_deg': 10.0, 'pivot_height': 0.4}),
     'axis3d.front_axle_pivot.swing_deg'),
]


@pytest.mark.parametrize('label,change,field', BAD, ids=[b[0] for b in BAD])
def test_bad_axis3d_field_is_named(label, change, field):
    data = _data(FIXTURE)
    key, value = change
    if value is None:
        del data['axis3d'][key]
    else:
        data['axis3d'][key] = value
    with pytest.raises(TractorFileError) as exc:
        _tractor(data)
    assert exc.value.field == field, str(exc.value)


def test_axis3d_must_be_a_mapping():
    data = _data(FIXTURE)
    data['axis3d'] = [1, 2]
    with pytest.raises(TractorFileError) as exc:
        _tractor(data)
    assert exc.value.field == 'axis3d'


# ---------------------------------------------------------------- commands
def test_axis3d_command_and_oecd_use_the_3d_axis(tmp_path, capsys):
    import json

    from rollover_monitor.cli import main
    assert main(['axis3d', '--tractor', str(CAB), '--out', str(tmp_path)]) == 0
    rep = json.loads((tmp_path / 'axis3d.json').read_text())
    right = rep['sides']['right']
    assert right['static_tip_angle_deg'] < right['static_tip_angle_rigid_axle_deg']
    sweep = rep['track_difference_sweep']
    assert sweep['track_difference_m'][0] == 0.0
    assert (tmp_path / 'track_difference.png').read_bytes()[:4] == b'\x89PNG'
    capsys.readouterr()
    assert main(['oecd', '--tractor', str(CAB), '--json']) == 0
    checks = {c['check']: c for c in json.loads(capsys.readouterr().out)['checks']}
    assert '3D tipping axis, pivoting front axle' in checks['lateral stability']['detail']
    assert f'{right["static_tip_angle_deg"]:.1f} deg' in checks['lateral stability']['detail']


def test_axis3d_command_refuses_a_planar_file(capsys):
    from rollover_monitor.cli import main
    assert main(['axis3d', '--tractor', str(ROOT / 'config' / 'thesis_tractor.yaml')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'no axis3d section' in err


def test_upper_axis_height_eq_2_41_matches_the_tangent_points():
    from rollover_monitor.physics.axis3d import upper_axis_height
    t = load_tractor(CAB)
    ax = SideAxes(t, 'right')
    a = t.axis3d
    for x in (0.3, 0.95, 2.0):
        s = (x - ax.rear_top[0]) / (ax.front_top[0] - ax.rear_top[0])
        z_line = ax.rear_top[2] + s * (ax.front_top[2] - ax.rear_top[2])
        assert upper_axis_height(x, a.rear_wheel_radius, a.front_wheel_radius, a.wheelbase) == pytest.approx(z_line)
    # the tangent touches both wheels: each tangent point lies on its wheel circle
    assert math.hypot(ax.rear_top[0], ax.rear_top[2] - a.rear_wheel_radius) == pytest.approx(a.rear_wheel_radius)
    assert math.hypot(ax.front_top[0] - a.wheelbase, ax.front_top[2] - a.front_wheel_radius) == pytest.approx(
        a.front_wheel_radius)


def test_impact_point_beyond_the_wheel_faces_is_refused():
    from rollover_monitor.errors import ModelError
    data = _data(CAB)
    data['axis3d']['rops_impact_front'] = [0.7, 1.15, 2.72]     # outside the front wheel face (1.07 m)
    t = _tractor(data)
    assert SideAxes(t, 'right').impact_angles()['front'][0] < 0
    with pytest.raises(ModelError, match='rops_impact_front lies outside'):
        planar_section(t, 'right')


def test_simulate_on_the_cab_section_closes_the_ledger(tmp_path, capsys):
    import json

    from rollover_monitor.cli import main
    assert main(['simulate', '--tractor', str(CAB), '--out', str(tmp_path)]) == 0
    assert '3D tipping axis' in capsys.readouterr().out
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['max_ledger_residual'] < 1e-9
    assert summary['losses_J']['axis_change'] > 0            # eq. 2.52 removed energy at the axis changes
    sec = planar_section(load_tractor(CAB), 'right')
    res = energy_chain(sec.model('mixed'), slope_seen_by_axis(SLOPE, sec.axes.f1), omega0=0.01)  # simulate's default
    assert summary['e_rops_J'] == pytest.approx(float(res.e_rops), rel=1e-6)   # time domain = closed form
