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


def test_roll_and_pitch_within_2_deg_rms_and_5_deg_max(run):
    for key in ('roll', 'pitch'):
        e = run.errors_deg(key)
        rms, worst = float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e)))
        assert rms <= RMS_LIMIT_DEG, f'{run.name}: {key} RMS error {rms:.2f} deg'
        assert worst <= MAX_LIMIT_DEG, f'{run.name}: {key} max error {worst:.2f} deg'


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


def test_nis_time_average_within_chi_square_bounds(run):
    """Time-averaged NIS of every input inside the two-sided 99 % chi-square interval.

    The samples are not independent (vibration, the inclinometer's low-pass, slip lasts seconds),
    so the interval is taken for an effective count of one sample per second of recording."""
    n_eff = int(run.t_s[-1])
    for name, dim in (('gyro', 3), ('accel', 3), ('can_roll', 1), ('can_pitch', 1), ('can_speed', 1)):
        mean = run.nis[name]
        lo, hi = chi2.ppf(0.005, dim * n_eff) / n_eff, chi2.ppf(0.995, dim * n_eff) / n_eff
        assert lo <= mean <= hi, f'{run.name}: {name} mean NIS {mean:.2f} outside [{lo:.2f}, {hi:.2f}]'
