"""`rollover-monitor diagnose` on the concealed set: upsets made by an independent engine (MuJoCo)
with hidden effects. The tool is run as a user runs it (the CLI, in a subprocess) and never sees
the truth files; this test compares its diagnosis.json with them.

Each case runs the whole diagnosis once (about 5-60 s on a busy 2-core machine).
"""
import json
import subprocess
import sys

import pytest

from conftest import ROOT

CONCEALED = ROOT / 'bags' / 'concealed'
CASES = sorted(p.name[:-len('.truth.json')] for p in CONCEALED.glob('*.truth.json'))
_RESULTS = {}


def diagnosis(case, tmp_path_factory):
    """Run the CLI on one concealed recording (once per session) and return (truth, result, stdout)."""
    if case not in _RESULTS:
        truth = json.loads((CONCEALED / f'{case}.truth.json').read_text())
        out = tmp_path_factory.mktemp(f'diag_{case}')
        res = subprocess.run([sys.executable, '-m', 'rollover_monitor.cli', 'diagnose',
                              str(CONCEALED / f'{case}.csv'), '--slope', str(truth['slope_deg_nominal']),
                              '--tractor', str(ROOT / truth['tractor']), '--out', str(out)],
                             capture_output=True, text=True, cwd=ROOT, timeout=600)
        assert res.returncode == 0, res.stderr
        doc = json.loads((out / 'diagnosis.json').read_text())
        _RESULTS[case] = (truth, doc, res.stdout, out)
    return _RESULTS[case]


def test_the_set_is_there():
    assert 'null' in CASES and 'thesis' in CASES and len(CASES) >= 8


@pytest.mark.parametrize('case', CASES)
def test_names_nothing_that_is_not_there(case, tmp_path_factory):
    """Naming a wrong effect is worse than naming none."""
    truth, doc, stdout, out = diagnosis(case, tmp_path_factory)
    wrong = sorted({e['name'] for e in doc['effects']} - set(truth['effects']))
    assert wrong == [], (doc['sentence'], doc['selection']['reasons'])
    if not truth['effects']:
        assert doc['verdict'] == 'no significant mismatch' and doc['effects'] == []


@pytest.mark.parametrize('case', CASES)
def test_names_every_hidden_effect(case, tmp_path_factory):
    truth, doc, stdout, out = diagnosis(case, tmp_path_factory)
    named = sorted(e['name'] for e in doc['effects'])
    assert named == sorted(truth['effects']), (doc['sentence'], doc['selection']['reasons'])
    assert doc['verdict'] == ('mismatch' if truth['effects'] else 'no significant mismatch')


@pytest.mark.parametrize('case', CASES)
def test_report_and_fit_improvement(case, tmp_path_factory):
    truth, doc, stdout, out = diagnosis(case, tmp_path_factory)
    assert doc['sentence'] in stdout
    for e in doc['effects']:
        assert e['kind'] in ('physics', 'parameter', 'sensor')
        assert set(e['values']) >= set(e['uncertainties'])
    if doc['effects']:
        assert doc['residual']['after'] < doc['residual']['before']
        assert doc['residual']['reduction_percent'] > 0
    assert set(doc['residual']['per_phase_before']) >= {'A', 'B', 'C'}
    assert (out / 'comparison.png').stat().st_size > 0 and (out / 'residuals.png').stat().st_size > 0


def test_thesis_loop(tmp_path_factory):
    """The thesis story: inelastic base -> elastic tyres + sliding ROPS, E_ROPS within 5 % of 1095 J
    (the fitted model's figure, reported with its standard error)."""
    truth, doc, _, _ = diagnosis('thesis', tmp_path_factory)
    assert sorted(e['name'] for e in doc['effects']) == ['rops_sliding', 'tyre_elasticity']
    assert doc['ambiguous'] == []
    assert abs(doc['rops_energy_J']['fitted'] - 1095.0) <= 0.05 * 1095.0, doc['rops_energy_J']
    assert 0 < doc['rops_energy_J']['fitted_uncertainty'] < 0.5 * doc['rops_energy_J']['fitted']
    assert abs(doc['rops_energy_J']['base'] - 1095.0) > 0.05 * 1095.0
    assert 'tyre_elasticity' in doc['sentence'] and 'rops_sliding' in doc['sentence']
