"""The estimator on the MuJoCo field recordings (bags/field, validation/mujoco_field).

An independent engine (MuJoCo: a four-wheel tractor on a heightfield hill, slopes up to 25 deg,
contour work, U-turns across the fall line, mud patches with wheel slip) recorded the IMU and the
J1939 inclinometer and wheel-speed frames; its truth sits beside the bag and is never given to
the monitor. The recordings are replayed through the monitor core with the default parameters.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'validation' / 'mujoco_field'))
import accuracy  # noqa: E402

from rollover_monitor.risk.levels import Level  # noqa: E402

RMS_LIMIT_DEG = 2.0
MAX_LIMIT_DEG = 5.0


@pytest.fixture(scope='module', params=['short', 'field'])
def run(request):
    return accuracy.replay(request.param)


def test_roll_and_pitch_within_2_deg_rms(run):
    for key in ('roll', 'pitch'):
        e = run.errors_deg(key)
        rms = float(np.sqrt(np.mean(e ** 2)))
        assert rms <= RMS_LIMIT_DEG, f'{run.name}: {key} RMS error {rms:.2f} deg'


def _worst(run):
    return {key: float(np.max(np.abs(run.errors_deg(key)))) for key in ('roll', 'pitch')}


def test_short_run_never_more_than_5_deg_off():
    worst = _worst(accuracy.replay('short'))
    assert max(worst.values()) <= MAX_LIMIT_DEG, worst


def test_field_run_never_more_than_5_deg_off():
    worst = _worst(accuracy.replay('field'))
    assert max(worst.values()) <= MAX_LIMIT_DEG, worst


def test_truth_covers_the_scenario(run):
    """The recording really has what the test claims: 25 deg slopes both ways, slip."""
    assert np.degrees(np.max(run.truth['roll'])) > 24.0
    assert np.degrees(np.min(run.truth['roll'])) < -20.0
    assert np.degrees(np.max(np.abs(run.truth['pitch']))) > 20.0
    slip = run.truth['wheel_speed'] - run.truth['speed']
    assert np.max(np.abs(slip)) > 0.8                   # the wheels slip by more than 0.8 m/s


def test_no_sensor_fault_and_no_warning_in_benign_driving(run):
    keep = run.t_s >= accuracy.SETTLE_S
    levels = run.level[keep]
    assert not np.any(levels == int(Level.SENSOR_FAULT)), 'SENSOR_FAULT on live sensors'
    assert levels.max() < int(Level.WARNING), f'max level {Level(int(levels.max())).name}'


def test_every_gate_reports_streaks_and_recovers(run):
    c = run.counters
    for name in ('gyro', 'accel', 'can_roll', 'can_pitch', 'can_speed'):
        assert f'{name}_max_streak' in c
        limit = getattr(run.monitor.filter.config, f'{name}_gate_recovery')
        assert limit > 0, f'{name}: gate without recovery'
        assert c[f'{name}_max_streak'] <= limit, f'{name}: streak {c[f"{name}_max_streak"]} > {limit}'


def _bounds(run, dim):
    """Two-sided 95 % chi-square interval of a time-averaged NIS of dimension ``dim``:
    chi2.ppf(0.025 / 0.975, dim * n) / n. The samples are not independent (vibration, the
    inclinometer's low-pass, a slip lasts seconds), so n is an effective count of one
    independent sample per 5 s, not the number of samples."""
    n_eff = int(run.t_s[-1] / 5.0)
    return chi2.ppf(0.025, dim * n_eff) / n_eff, chi2.ppf(0.975, dim * n_eff) / n_eff


INPUT_DIMS = (('gyro', 3), ('accel', 3), ('can_roll', 1), ('can_pitch', 1), ('can_speed', 1))


@pytest.mark.parametrize('name,dim', INPUT_DIMS)
def test_nis_time_average_within_chi_square_bounds(run, name, dim):
    """Every measurement: the time-averaged NIS inside the two-sided 95 % interval, so the
    filter over the whole run neither claims to know better than its sensors show nor wastes
    them (a NIS far below its dimension is a filter that over-states its noises)."""
    lo, hi = _bounds(run, dim)
    assert lo <= run.nis[name] <= hi, f'{run.name}: {name} mean NIS {run.nis[name]:.2f} outside [{lo:.2f}, {hi:.2f}]'


def test_heading_sweep_on_a_slope_gives_a_finite_time_to_rollover():
    """45 deg gradient, nose downhill, turning left at 0.5 rad/s and 3 m/s: no free roll motion,
    but the heading carries the gradient into roll. Expected time: where the swept tilt
    atan2(g sin(gamma) sin(r t) + v r, g cos(gamma)) (body gravity turned by the yaw) reaches the
    static tipping angle, solved here with brentq."""
    from scipy.optimize import brentq

    from rollover_monitor.risk.assess import RiskAssessor
    from rollover_monitor.tractor import load_tractor
    tractor = load_tractor(ROOT / 'config' / 'thesis_tractor.yaml')
    risk = RiskAssessor(tractor)
    gamma, r, v = math.radians(45.0), 0.5, 3.0
    tip = risk.geo.tip_angle
    g = 9.80665
    expected = brentq(lambda t: math.atan2(g * math.sin(gamma) * math.sin(r * t) + v * r,
                                           g * math.cos(gamma)) - tip, 0.0, math.pi / (2 * r))
    fig = risk.assess(0, 0.0, math.tan(gamma) * r, v, r, pitch=gamma)
    assert fig.time_to_rollover_s == pytest.approx(expected, abs=0.03)
    assert fig.tilt_rate_deg_s > 20.0
    # the same state on level ground: no heading-driven tilt, the pendulum alone says never
    flat = RiskAssessor(tractor).assess(0, 0.0, 0.0, v, r, pitch=0.0)
    assert math.isinf(flat.time_to_rollover_s)


def test_inclinometer_step_is_gated_then_readmitted_with_a_bounded_streak():
    """Monitor core at rest on a 10 deg side slope; the inclinometer then reads 16 deg (a sensor
    knocked on its mount). It is gated, re-admitted after its streak, and the streak is reported."""
    from rollover_monitor.estimation.filter import RollFilter
    from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
    filt = RollFilter()
    g = 9.80665
    roll = math.radians(10.0)
    f = [0.0, g * math.sin(roll), g * math.cos(roll)]
    t = 0
    for k in range(4000):                       # 20 s at 200 Hz; CAN at 10 Hz
        t = k * 5_000_000
        filt.update_imu(ImuSample(t, [0.0, 0.0, 0.0], f))
        if k % 20 == 3:
            value = roll if k < 2000 else math.radians(16.0)
            filt.update_scalar(ScalarMeasurement(t + 1_000_000, 'roll', value))
            filt.update_scalar(ScalarMeasurement(t + 1_000_000, 'speed', 0.0))
    c = filt.counters
    assert c['can_roll_rejected'] > 0
    assert c['can_roll_gate_recovered'] > 0
    assert 0 < c['can_roll_max_streak'] <= filt.config.can_roll_gate_recovery
    assert 'can_roll_max_streak' in filt.consistency()


def test_wheel_slip_is_reported_as_slip_not_as_a_fault(run):
    """The mud patches: wheel speeds fused while the estimated slip exceeds the report level are
    counted, and the speed input never went silent (no SENSOR_FAULT, see above)."""
    assert run.counters['wheel_slip_samples'] > 0
    assert 'wheel_slip_m_s' in run.monitor.filter.consistency()
    speed = run.monitor.inputs['speed']
    assert speed.rejected == speed.reasons.get('gated', 0)      # only disagreement, never invalid


def test_wheel_spin_is_taken_by_the_slip_and_reported_without_saw_tooth():
    """Straight run at 3 m/s on level ground; the wheels then spin 2 m/s faster for 3 s while the
    IMU feels no acceleration. The slip state takes the jump (reported as 'wheel slip'), the
    ground speed stays between ground and wheel speed with no saw-tooth, the streak is bounded."""
    from rollover_monitor.estimation.filter import RollFilter
    from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
    filt = RollFilter()
    g = 9.80665
    speeds, reported = [], False
    for k in range(200 * 12):                     # 12 s at 200 Hz, wheel speed at 20 Hz
        t = k * 5_000_000
        filt.update_imu(ImuSample(t, [0.0, 0.0, 0.0], [0.0, 0.0, g]))
        if k % 10 == 3:
            spin = 2.0 if 200 * 6 <= k < 200 * 9 else 0.0
            filt.update_scalar(ScalarMeasurement(t + 1_000_000, 'wheel_speed', 3.0 + spin))
            if spin and 'wheel slip' in filt.consistency()['inconsistent']:
                reported = True
        if 200 * 6 <= k < 200 * 9:
            speeds.append(filt.state().speed)
    speeds = np.asarray(speeds)
    assert reported
    assert filt.counters['can_speed_max_streak'] <= filt.config.can_speed_gate_recovery
    assert speeds.min() > 2.8 and speeds.max() < 5.0         # never beyond the wheel speed
    assert speeds[200] < 4.0             # one second into the spin: mostly slip (slip time constant 1 s)
    assert np.sum(np.diff(speeds) < -0.05) == 0              # no saw-tooth (no drop > 5 cm/s per sample)


@pytest.mark.parametrize('name', ['fieldwork_roll_a', 'fieldwork_roll_b'])
def test_scenario_field_work_rollover_estimate_within_5_deg_until_the_point_of_no_return(name):
    """The warning-quality recordings (validation/mujoco_scenarios, same engine and sensors):
    field work on the 25 deg hill that ends in a fast uphill turn and a rollover. Up to the
    labelled point of no return, the fused roll and pitch stay within 5 deg of the engine's
    truth (the warning rests on them)."""
    import json
    bags = ROOT / 'bags' / 'scenarios'
    label = json.loads((bags / f'{name}.label.json').read_text())
    run = accuracy.replay(name, bags=bags)
    assert run.until_s == label['pnr_time_s']
    for key in ('roll', 'pitch'):
        err = run.errors_deg(key)                  # after the first 5 s, up to the PNR
        worst = float(np.max(np.abs(err)))
        assert worst <= MAX_LIMIT_DEG, f'{name}: {key} {worst:.2f} deg off before the PNR'
