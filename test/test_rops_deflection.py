"""ROPS energy from force-deflection data and the impact relations (thesis chapter 3, Annex 2).

Inputs are the thesis' raw data (Table 3.2 beam, Table 3.4 sphere, the measured impact
velocities of Table 3.8); expected values are the thesis' printed results."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rollover_monitor.cli import main
from rollover_monitor.standards.rops_deflection import (DeflectionDataError, analyse, cantilever_stiffness,
                                                        drop_impact, elastic_plastic_record,
                                                        equivalent_stiffness, impact_max_deflection,
                                                        impact_velocity, potential_energy, strain_energy,
                                                        velocity_loss_factor)

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / 'config' / 'beam_force_deflection_synthetic.csv'
# Table 3.2: UPN 80 beam, Fe360
E = 190_000e6          # Pa (190 000 N/mm^2)
I_YY = 194_000e-12     # m^4 (194 000 mm^4)
LENGTH = 1.5           # m
# Table 3.4: the sphere
MASS, G = 45.0, 9.80665
HEIGHTS = (0.20, 0.30)
V_MEASURED = (1.911, 2.362)   # m/s, high-speed camera (Table 3.8)


def test_theoretical_cantilever_stiffness_table_3_2():
    assert cantilever_stiffness(E, I_YY, LENGTH) / 1e3 == pytest.approx(32.7, rel=0.01)    # N/mm, eq. 3.3


@pytest.mark.parametrize('h,pe,v', [(0.20, 88.3, 1.981), (0.30, 132.5, 2.426)])
def test_potential_energy_and_impact_velocity_tables_3_5_3_6(h, pe, v):
    assert potential_energy(MASS, h, G) == pytest.approx(pe, rel=0.01)
    assert float(impact_velocity(h, G)) == pytest.approx(v, rel=0.01)


@pytest.mark.parametrize('h,va,loss,ke_a,dmax', [(0.20, 1.911, 0.035, 82.2, 0.071), (0.30, 2.362, 0.026, 125.7, 0.087)])
def test_measured_velocity_loss_and_max_deflection_tables_3_8_3_11(h, va, loss, ke_a, dmax):
    k = cantilever_stiffness(E, I_YY, LENGTH)
    imp = drop_impact(MASS, h, k, velocity_actual=va, g=G)
    assert 1 - imp.psi == pytest.approx(loss, abs=0.001)                     # Table 3.8, 1 - Psi
    assert imp.kinetic_actual == pytest.approx(ke_a, rel=0.01)               # Table 3.9
    assert imp.max_deflection == pytest.approx(dmax, rel=0.01)               # Table 3.11, eq. 3.35
    # eq. 3.35 in its cantilever form v sqrt(m l^3 / 3EI)
    assert float(impact_max_deflection(va, MASS, k)) == pytest.approx(va * math.sqrt(MASS * LENGTH ** 3 / (3 * E * I_YY)))
    assert float(velocity_loss_factor(va, imp.velocity_theoretical)) == pytest.approx(imp.psi)


def test_equivalent_stiffness_of_the_static_test_eq_3_5():
    # 152.5 J absorbed at the 104 mm of the static test give the thesis' k_eq of 28 N/mm
    assert float(equivalent_stiffness(152.5, 0.104)) / 1e3 == pytest.approx(28.0, rel=0.01)


def test_strain_energy_is_the_sampled_sum_eq_3_2():
    d = np.array([0.0, 0.01, 0.03, 0.02])
    f = np.array([0.0, 100.0, 300.0, 100.0])
    assert strain_energy(d, f) == pytest.approx([0.0, 1.0, 7.0, 6.0])     # the last step gives back 1 J


def test_elastic_plastic_record_analysis():
    k, dy, dm = 30e3, 0.060, 0.090
    d, f = elastic_plastic_record(k, dy, dm, 0.0002)
    a = analyse(d, f)
    fy = k * dy
    loading = 0.5 * k * dy ** 2 + fy * (dm - dy)                 # exact area under the loading branch
    assert a.k_force == pytest.approx(k, rel=1e-9)
    assert a.k_energy == pytest.approx(k, rel=0.01)               # eq. 3.2's sum is a step sum: within 1 %
    assert a.elastic_limit == pytest.approx(dy, abs=0.0002)
    assert a.loading_energy == pytest.approx(loading, rel=0.01)
    assert a.loading_energy_trapezoid == pytest.approx(loading, rel=1e-9)
    assert a.elastic_energy == pytest.approx(0.5 * fy ** 2 / k, rel=0.01)
    assert a.absorbed_energy == pytest.approx(fy * (dm - dy), rel=0.02)
    assert a.residual_deflection == pytest.approx(dm - dy) and a.residual_measured
    assert a.k_equivalent == pytest.approx(2 * a.loading_energy / dm ** 2)
    assert a.k_equivalent < a.k_force                             # softer than the elastic stiffness


def test_residual_deflection_extrapolated_when_unloading_stops_early():
    d, f = elastic_plastic_record(30e3, 0.060, 0.090, 0.0005)
    keep = f > 0.3 * f.max()
    keep[: int(np.argmax(d)) + 1] = True
    a = analyse(d[keep], f[keep])
    assert not a.residual_measured and a.residual_deflection == pytest.approx(0.030, abs=1e-6)


def test_loading_only_has_no_residual():
    d = np.linspace(0, 0.05, 50)
    a = analyse(d, 20e3 * d)
    assert not a.unloaded and a.residual_deflection is None and a.elastic_energy == 0.0
    assert a.k_force == pytest.approx(20e3)


@pytest.mark.parametrize('d,f,match', [
    ([0, 1, 2], [0, 1, 2], 'at least 4'),
    ([0, 0.01, math.nan, 0.03], [0, 1, 2, 3], 'sample 3'),
    ([0.05, 0.04, 0.03, 0.02, 0.01], [0, 1, 2, 3, 4], 'never grows'),
    ([0, 0.01, 0.02, 0.03, 0.04], [0, -1, -2, -3, -4], 'never rises'),
])
def test_bad_records_are_refused(d, f, match):
    with pytest.raises(DeflectionDataError, match=match):
        analyse(d, f)


# ---------------------------------------------------------------- the command
def test_command_reports_and_plots(tmp_path, capsys):
    rc = main(['rops-energy', str(SAMPLE), '--cantilever', str(E), str(I_YY), str(LENGTH), '--mass', '45',
               '--drop-height', '0.2', '--impact-velocity', '1.911', '--out', str(tmp_path)])
    assert rc == 0
    text = capsys.readouterr().out
    assert 'k_F' in text and 'residual deflection' in text
    rep = json.loads((tmp_path / 'rops_energy.json').read_text())
    k = 3 * E * I_YY / LENGTH ** 3                                # the sample is generated with this stiffness
    assert rep['analysis']['k_force'] == pytest.approx(k, rel=0.001)
    assert rep['analysis']['residual_deflection'] == pytest.approx(0.020, abs=1e-6)
    assert rep['analysis']['elastic_limit'] == pytest.approx(0.084, abs=1e-6)
    assert rep['drop_impact']['max_deflection'] == pytest.approx(0.071, rel=0.01)
    png = (tmp_path / 'rops_energy.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n' and len(png) > 10_000


def test_command_json_and_headerless_csv(tmp_path, capsys):
    csv = tmp_path / 'plain.csv'
    csv.write_text('\n'.join(f'{x:.4f},{25e3 * x:.2f}' for x in np.linspace(0, 0.04, 21)) + '\n')
    assert main(['rops-energy', str(csv), '--json', '--out', str(tmp_path / 'o')]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep['analysis']['k_force'] == pytest.approx(25e3, rel=1e-4)


def test_command_reads_named_columns_in_any_order(tmp_path, capsys):
    csv = tmp_path / 'named.csv'
    rows = ['time_s,force_N,deflection_m'] + [f'{i * 0.01},{25e3 * x:.2f},{x:.4f}'
                                               for i, x in enumerate(np.linspace(0, 0.04, 21))]
    csv.write_text('\n'.join(rows) + '\n')
    assert main(['rops-energy', str(csv), '--json', '--out', str(tmp_path / 'o')]) == 0
    assert json.loads(capsys.readouterr().out)['analysis']['k_force'] == pytest.approx(25e3, rel=1e-4)


@pytest.mark.parametrize('content,expected', [
    ('deflection_m,load\n0,0\n0.1,1\n0.2,2\n0.3,3\n', "lacks column 'force_N'"),
    ('deflection_m,force_N\n0,0\n0.1,x\n0.2,2\n0.3,3\n', 'line 3'),
    ('deflection_m,force_N\n0,0\n0.1,1\n', 'at least 4'),
    ('# only a comment\n', 'no data rows'),
    ('deflection_m,force_N\n0,0\n0.1,nan\n0.2,2\n0.3,3\n', 'line 3: not a finite number'),
    ('deflection_m,force_N\n0.3,0\n0.2,1\n0.1,2\n0.0,3\n', 'never grows'),
])
def test_bad_csv_gives_one_line_and_exit_2(tmp_path, capsys, content, expected):
    csv = tmp_path / 'bad.csv'
    csv.write_text(content)
    assert main(['rops-energy', str(csv), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and expected in err and 'Traceback' not in err


def test_missing_file_and_half_a_drop_test(tmp_path, capsys):
    assert main(['rops-energy', str(tmp_path / 'none.csv')]) == 2
    assert 'none.csv' in capsys.readouterr().err
    assert main(['rops-energy', str(SAMPLE), '--mass', '45', '--out', str(tmp_path)]) == 2
    assert '--drop-height' in capsys.readouterr().err
