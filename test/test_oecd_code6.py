"""OECD Code 6 formulas (thesis chapter 1, eq. 1.1-1.7) against hand arithmetic, and the checks."""
import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, THESIS_TRACTOR
from rollover_monitor.physics.chain import energy_chain
from rollover_monitor.physics.model import CASES, RolloverModel
from rollover_monitor.standards import oecd_code6 as c6

M = 1478.0          # kg, thesis tractor (Table 4.1), also its reference mass
B, B6 = 1.376, 0.756  # m, tractor file (B6 chosen so that eq. 1.4 gives the thesis' 2004 J)
F = (B6 + B) / (2 * B)  # = 2.132 / 2.752 = 0.774709...


def test_eq_1_1_longitudinal_energy():
    assert float(c6.longitudinal_energy(M)) == pytest.approx(500 + 739)   # 1239 J
    assert float(c6.longitudinal_energy(M)) == pytest.approx(1239.0)
    assert float(c6.longitudinal_energy(3000)) == pytest.approx(2000.0)


def test_eq_1_2_longitudinal_pendulum_height_below_and_above_2000_kg():
    assert float(c6.longitudinal_pendulum_height(M)) == pytest.approx(25 + 103.46)       # 128.46 mm
    assert float(c6.longitudinal_pendulum_height(2500)) == pytest.approx(125 + 50)        # 175 mm
    # Both lines meet at 2000 kg: 25 + 140 = 125 + 40 = 165 mm.
    assert float(c6.longitudinal_pendulum_height(2000)) == pytest.approx(165.0)


def test_eq_1_3_crushing_force():
    assert float(c6.crushing_force(M)) == pytest.approx(29560.0)   # 20 * 1478 N


def test_eq_1_4_side_energy_on_thesis_tractor(tractor):
    """1.75 * 1478 * (0.756 + 1.376) / (2 * 1.376) = 2586.5 * 0.77471 = 2003.8 J (thesis: 2004 J)."""
    assert tractor.rops.overall_width == B and tractor.rops.impact_width == B6
    e = float(c6.side_energy(tractor.rops.reference_mass, tractor.rops.overall_width, tractor.rops.impact_width))
    assert e == pytest.approx(2003.8, abs=0.1)
    assert e == pytest.approx(2004.0, rel=0.01)
    assert c6.rops_rating(tractor) == pytest.approx(e)
    assert float(c6.side_factor(B, B6)) == pytest.approx(0.7747, abs=1e-4)


def test_eq_1_6_reversible_driver_position_is_1_75_m():
    assert float(c6.side_energy(M, B, B6, reversible=True)) == pytest.approx(1.75 * M)   # 2586.5 J
    assert c6.side_factor(B, B6, reversible=True) == 1.0


def test_eq_1_5_side_pendulum_height_below_2000_kg():
    assert float(c6.side_pendulum_height(M, B, B6)) == pytest.approx(25 + 0.2 * 1478 * F)  # 254.0 mm
    assert float(c6.side_pendulum_height(M, B, B6)) == pytest.approx(254.0, abs=0.05)


def test_eq_1_5_and_1_7_second_line_applies_above_2000_kg():
    """The thesis prints "M < 2000" on both lines of eq. 1.5 and 1.7; the second is for M > 2000 kg."""
    m = 2500.0
    h = float(c6.side_pendulum_height(m, B, B6))
    assert h == pytest.approx(125 + 0.15 * 2500 * F)          # 415.5 mm
    assert h != pytest.approx(25 + 0.2 * 2500 * F, abs=1.0)  # 412.4 mm would be the first line
    h_rev = float(c6.side_pendulum_height(m, B, B6, reversible=True))
    assert h_rev == pytest.approx(125 + 375)                  # eq. 1.7: 500 mm, not 25 + 500 = 525 mm
    assert float(c6.side_pendulum_height(1000, B, B6, reversible=True)) == pytest.approx(225.0)


def test_pendulum_energy():
    assert float(c6.pendulum_energy(100.0)) == pytest.approx(2000 * 9.80665 * 0.1)


def test_formulas_broadcast_over_arrays():
    masses = np.array([1000.0, 2500.0])
    np.testing.assert_allclose(c6.longitudinal_pendulum_height(masses), [95.0, 175.0])
    np.testing.assert_allclose(c6.side_energy(masses, B, B6), 1.75 * masses * F)


@pytest.mark.parametrize('track, mass, narrow', [
    (1.110, 1478, True),     # the thesis tractor
    (1.149, 1478, True),
    (1.150, 1478, False),    # "less than 1150 mm"
    (1.151, 1478, False),
    (1.110, 400.0, False),   # "greater than 400 kg"
    (1.110, 400.1, True),
    (1.110, 3499.9, True),
    (1.110, 3500.0, False),  # "less than 3500 kg"
])
def test_narrow_track_classification_edges(track, mass, narrow):
    assert c6.is_narrow_track(track, mass) is narrow


@pytest.mark.parametrize('max_mass, ok', [
    (None, None),
    (2000.0, True),
    (2586.0, True),
    (2586.5, True),    # ratio exactly 1.75: "does not exceed 1.75"
    (2587.0, False),
])
def test_mass_ratio_rule(max_mass, ok):
    assert c6.mass_ratio_ok(max_mass, M) is ok


def _report_check(report, name):
    return next(c for c in report.checks if c[0].startswith(name))


def _with_tip_angle(tractor, deg):
    """Same tractor with the cm moved across so that atan(cm_x / cm_y) = deg."""
    cm = np.array([0.600 * math.tan(math.radians(deg)), 0.600])
    return dataclasses.replace(tractor, cm=cm)


def test_lateral_stability_at_least_38_deg(tractor):
    # Thesis tractor: atan(0.688 / 0.600) = 48.9 deg.
    rep = c6.code6_report(tractor)
    assert _report_check(rep, 'lateral stability')[1] is True
    assert '48.9' in _report_check(rep, 'lateral stability')[2]
    assert _report_check(c6.code6_report(_with_tip_angle(tractor, 38.01)), 'lateral stability')[1] is True
    assert _report_check(c6.code6_report(_with_tip_angle(tractor, 37.99)), 'lateral stability')[1] is False


def test_report_checks_on_thesis_tractor(tractor):
    rep = c6.code6_report(tractor)
    assert _report_check(rep, 'narrow-track')[1] is True
    assert _report_check(rep, 'mass ratio')[1] is None   # maximum permissible mass not in the thesis
    rows = {r[0]: r[1] for r in rep.rows}
    assert rows['longitudinal energy'] == pytest.approx(1239.0)
    assert rows['crushing force'] == pytest.approx(29560.0)
    assert rows['side energy'] == pytest.approx(2004.0, rel=0.01)


def test_certified_energy_overrides_the_rating(tractor):
    t = dataclasses.replace(tractor, rops=dataclasses.replace(tractor.rops, certified_side_energy=2500.0))
    assert c6.rops_rating(t) == 2500.0
    assert any(r[0] == 'certified side energy' for r in c6.code6_report(t).rows)


def test_non_continuous_slope_is_1_in_1_5():
    assert math.tan(c6.NON_CONTINUOUS_SLOPE) == pytest.approx(1 / 1.5)
    assert math.degrees(c6.NON_CONTINUOUS_SLOPE) == pytest.approx(33.69, abs=0.01)


def _barrier_over_rops(tractor, slope):
    """Hand geometry: energy (J) to lift the cm from the ROPS contact pose to above P3.

    At the ROPS contact the segment P2 -> P3 lies along the slope; rotating about P3 the cm
    must rise to |cm - P3| above P3."""
    p2, p3, cm = tractor.upper_wheel_edge, tractor.rops_impact, tractor.cm
    d = p3 - p2
    phi = math.pi + slope - math.atan2(d[1], d[0])
    a = cm - p3
    height_now = math.sin(phi) * a[0] + math.cos(phi) * a[1]
    return float(tractor.mass * 9.80665 * (math.hypot(*a) - height_now))


@pytest.mark.parametrize('case', sorted(CASES))
def test_non_continuous_rolling_on_1_in_1_5_via_energy_chain(tractor, case):
    slope = c6.NON_CONTINUOUS_SLOPE
    res = energy_chain(RolloverModel.preset(tractor, case), slope)
    assert bool(res.reaches_rops)
    barrier = _barrier_over_rops(tractor, slope)
    continuous = float(res.ke_after_rops) > barrier
    assert bool(res.continuous) is continuous
    check = _report_check(c6.code6_report(tractor, {case: res}), 'non-continuous rolling')
    assert check[1] is (not continuous)
    assert f'{float(res.e_rops):.0f} J' in check[2]


def test_non_continuous_rolling_outcomes_for_thesis_tractor(tractor):
    """Measured: the hard and the mixed models stop on the ROPS on 1:1.5; totally elastic tyres
    with a hard ROPS roll on (KE after the ROPS impact above the barrier over P3)."""
    slope = c6.NON_CONTINUOUS_SLOPE
    barrier = _barrier_over_rops(tractor, slope)
    out = {case: energy_chain(RolloverModel.preset(tractor, case), slope) for case in CASES}
    assert not bool(out['inelastic'].continuous) and not bool(out['mixed'].continuous)
    assert bool(out['elastic'].continuous)
    assert float(out['elastic'].ke_after_rops) > barrier > float(out['mixed'].ke_after_rops)


def _run_oecd(*args):
    proc = subprocess.run([sys.executable, '-m', 'rollover_monitor.cli', 'oecd', '--tractor', str(THESIS_TRACTOR),
                           *args], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_cli_oecd_json_reports_side_energy_2004_j():
    data = json.loads(_run_oecd('--json'))
    rows = {r['quantity']: r for r in data['rows']}
    assert rows['side energy']['value'] == pytest.approx(2004.0, rel=0.01)
    assert rows['side energy']['unit'] == 'J' and rows['side energy']['source'] == 'eq. 1.4'
    assert rows['longitudinal energy']['value'] == pytest.approx(1239.0)
    checks = {c['check']: c['passed'] for c in data['checks']}
    assert checks['narrow-track tractor'] is True
    assert checks['mass ratio'] is None
    assert sum('non-continuous rolling' in k for k in checks) == len(CASES)


def test_cli_oecd_table_reports_side_energy_2004_j():
    out = _run_oecd()
    line = next(ln for ln in out.splitlines() if ln.startswith('side energy'))
    value = float(line.split()[2])
    assert value == pytest.approx(2004.0, rel=0.01)
    assert 'eq. 1.4' in line
