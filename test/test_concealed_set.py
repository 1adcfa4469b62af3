"""The concealed upset set (bags/concealed/): regenerates byte for byte, follows its contract,
and its truth labels hold against the project's rigid model and the upset test.

The recordings come from MuJoCo (validation/mujoco_upset/), not from the project's model; the
reference values are the thesis' measured energies (890 J tyres, 1095 J ROPS) and the rigid
inelastic model started from the same release state.
"""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
SET = ROOT / 'bags' / 'concealed'
GENERATOR = ROOT / 'validation' / 'mujoco_upset' / 'generate.py'
HEADER = 't,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z'
CASES = {'null', 'tyre_elasticity', 'rops_sliding', 'ground_absorption', 'rops_springback',
         'initial_velocity', 'slope_offset', 'cm_height', 'gyro_bias', 'compensating', 'thesis'}
EFFECTS = CASES - {'null', 'compensating', 'thesis'}
TRUTH_KEYS = {'case', 'effects', 'slope_deg_nominal', 'slope_deg_true', 'tractor', 'release_time_s',
              'rate_hz', 'roll_side', 'imu_site', 'params', 'e_rops_J', 'tyre_loss_J',
              'ke_before_wheel_impact_J', 'outcome', 'mujoco_version', 'seed'}
ACC_FULL_SCALE = 16 * 9.80665
GYRO_FULL_SCALE = math.radians(2000)


def truth(case):
    return json.loads((SET / f'{case}.truth.json').read_text())


def samples(case):
    return np.loadtxt(SET / f'{case}.csv', delimiter=',', skiprows=1)


@pytest.mark.parametrize('case', ['gyro_bias', 'compensating'])
def test_regenerated_case_is_byte_identical(tmp_path, case):
    subprocess.run([sys.executable, str(GENERATOR), '--case', case, '--out', str(tmp_path)],
                   check=True, capture_output=True)
    for name in (f'{case}.csv', f'{case}.truth.json'):
        assert (tmp_path / name).read_bytes() == (SET / name).read_bytes(), name


def test_unknown_case_is_refused(tmp_path):
    res = subprocess.run([sys.executable, str(GENERATOR), '--case', 'nope', '--out', str(tmp_path)],
                         capture_output=True, text=True)
    assert res.returncode == 2 and 'nope' in res.stderr


def test_set_holds_every_case_with_a_valid_truth_file():
    assert {p.name[:-len('.csv')] for p in SET.glob('*.csv')} == CASES
    rates = set()
    for case in CASES:
        tr = truth(case)
        assert TRUTH_KEYS <= set(tr), case
        assert tr['case'] == case
        assert set(tr['effects']) <= EFFECTS
        assert tr['slope_deg_nominal'] == 12.0
        assert (ROOT / tr['tractor']).is_file()
        assert tr['roll_side'] in ('left', 'right')
        assert len(tr['imu_site']) == 3
        assert tr['outcome'] in ('non-continuous rolling', 'continuous rolling')
        for key in ('e_rops_J', 'tyre_loss_J', 'ke_before_wheel_impact_J'):
            assert tr[key] > 0, (case, key)
        rates.add(tr['rate_hz'])
    assert truth('null')['effects'] == [] and truth('null')['imu']['gyro_bias_rad_s'] == [0, 0, 0]
    assert {100, 200, 500, 1000} <= rates
    assert {truth(c)['roll_side'] for c in CASES} == {'left', 'right'}


@pytest.mark.parametrize('case', sorted(CASES))
def test_recording_follows_the_contract(case):
    """Header, sample rate, a still hold of >= 1.5 s before the release, the roll side in the
    sign of gyro_x (REP-103: a roll onto the left side is negative), clipped at full scale."""
    tr = truth(case)
    assert (SET / f'{case}.csv').read_text().split('\n', 1)[0] == HEADER
    d = samples(case)
    t = d[:, 0]
    assert d.shape[1] == 7
    assert np.allclose(np.diff(t), 1.0 / tr['rate_hz'], atol=2e-6)
    still = t < tr['release_time_s']
    assert t[still][-1] - t[0] >= 1.5
    bias = tr['imu']['gyro_bias_rad_s'][0]
    assert np.abs(d[still, 1] - bias).max() < 0.02        # noise 0.003 rad/s: held still
    falling = (t > tr['release_time_s']) & (t < tr['t_wheel_impact_s'])
    sign = -1 if tr['roll_side'] == 'left' else 1
    assert sign * (d[falling, 1][-1] - bias) > 1.5       # rad/s just before the wheel impact
    assert np.abs(d[:, 4:7]).max() <= ACC_FULL_SCALE + 1e-4
    assert np.abs(d[:, 1:4]).max() <= GYRO_FULL_SCALE + 1e-6


@pytest.mark.parametrize('case', sorted(CASES))
def test_off_axis_gyro_is_noise_around_its_bias(case):
    """The motion is planar about the body x axis: gyro_y and gyro_z carry only noise (and bias)."""
    tr = truth(case)
    d = samples(case)
    bias = tr['imu']['gyro_bias_rad_s']
    for axis in (1, 2):
        assert abs(d[:, 1 + axis].mean() - bias[axis]) < 0.001
        assert 0.002 < d[:, 1 + axis].std() < 0.004


def test_impacts_clip_the_accelerometer_somewhere():
    clipped = sum(int(np.sum(np.abs(samples(c)[:, 4:7]) >= ACC_FULL_SCALE - 1e-4)) for c in CASES)
    assert clipped > 0


def test_gyro_bias_case_shows_its_bias_at_rest():
    tr = truth('gyro_bias')
    d = samples('gyro_bias')
    still = d[:, 0] < tr['release_time_s']
    assert d[still, 1].mean() == pytest.approx(0.03, abs=0.002)


def test_null_case_agrees_with_the_rigid_inelastic_model(tractor):
    """Tolerances: 1 % on the kinetic energy before the wheel impact, 2 % on the tyre loss, 3 % on
    E_ROPS, 15 ms on the impact times (the engine's contacts are stiff but not rigid)."""
    tr = truth('null')
    traj = simulate(RolloverModel.preset(tractor, 'inelastic'), math.radians(tr['slope_deg_true']),
                    phi0=math.radians(tr['held_roll_deg']), omega0=0.0, dt=0.0005)
    c, e = traj.events
    assert tr['ke_before_wheel_impact_J'] == pytest.approx(c['ke_before'], rel=0.01)
    assert tr['tyre_loss_J'] == pytest.approx(c['losses']['tyres'], rel=0.02)
    assert tr['e_rops_J'] == pytest.approx(traj.e_rops, rel=0.03)
    assert tr['t_wheel_impact_s'] - tr['release_time_s'] == pytest.approx(c['t'], abs=0.015)
    assert tr['t_rops_impact_s'] - tr['release_time_s'] == pytest.approx(e['t'], abs=0.015)


def test_thesis_case_reproduces_the_upset_test():
    tr = truth('thesis')
    assert tr['effects'] == ['tyre_elasticity', 'rops_sliding']
    assert tr['tyre_loss_J'] == pytest.approx(890, rel=0.02)
    assert tr['e_rops_J'] == pytest.approx(1095, rel=0.02)


def test_compensating_case_hides_in_the_total_but_not_in_time():
    null, comp = truth('null'), truth('compensating')
    assert len(comp['effects']) == 2
    assert comp['e_rops_J'] == pytest.approx(null['e_rops_J'], rel=0.02)
    assert comp['tyre_loss_J'] < 0.5 * null['tyre_loss_J']
    assert comp['ground_J'] > 500


def test_rolling_left_or_right_is_the_same_physics():
    """The same elastic tyre, rolled to the right (tyre_elasticity) and left (thesis)."""
    assert truth('tyre_elasticity')['tyre_loss_J'] == pytest.approx(truth('thesis')['tyre_loss_J'], rel=1e-3)
