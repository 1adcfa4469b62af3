"""The `rollover-monitor` command line, run as a subprocess (python -m rollover_monitor.cli)."""
import csv
import re
import struct
import subprocess
import sys

import numpy as np
import pytest
import yaml

from conftest import ROOT, THESIS_TRACTOR

PHYSICS_COMMANDS = {
    'simulate': {'--tractor', '--slope', '--model', '--tyre-elasticity', '--rops-friction', '--omega0', '--dt',
                 '--out'},
    'sweep': {'--tractor', '--slope-max', '--slope-step', '--ke-steps', '--out'},
    'oecd': {'--tractor', '--json'},
    'calibrate': {'--tractor', '--slope', '--tyre-loss', '--e-rops'},
}


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, '-m', 'rollover_monitor.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=120)


def _subcommand_options():
    """Every subcommand of the parser with its long option strings (found by introspection)."""
    from rollover_monitor.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == '_SubParsersAction')
    return {name: {s for a in p._actions for s in a.option_strings if s.startswith('--') and s != '--help'}
            for name, p in sub.choices.items()}


SUBCOMMANDS = _subcommand_options()


def test_physics_subcommands_have_the_documented_options():
    for name, options in PHYSICS_COMMANDS.items():
        assert SUBCOMMANDS[name] == options, name


def test_top_level_help_lists_every_subcommand():
    proc = run('--help')
    assert proc.returncode == 0 and proc.stderr == ''
    for name in SUBCOMMANDS:
        assert name in proc.stdout


@pytest.mark.parametrize('command', sorted(SUBCOMMANDS))
def test_subcommand_help_lists_every_option(command):
    proc = run(command, '--help')
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ''
    assert f'usage: rollover-monitor {command}' in proc.stdout
    for option in SUBCOMMANDS[command] | {'--help'}:
        pattern = rf'^\s+(-\w, )?{re.escape(option)}\b'
        assert re.search(pattern, proc.stdout, re.M), f'{command}: {option} not in --help'


# ---------------------------------------------------------------- simulate

@pytest.fixture(scope='module')
def simulate_out(tmp_path_factory):
    out = tmp_path_factory.mktemp('simulate')
    proc = run('simulate', '--tractor', THESIS_TRACTOR, '--out', out)
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_simulate_reports_outcome(simulate_out):
    _, proc = simulate_out
    assert 'mixed model: non-continuous rolling' in proc.stdout
    assert re.search(r'E_ROPS = \d+ J', proc.stdout)
    assert proc.stderr == ''


def test_simulate_csv(simulate_out):
    out, _ = simulate_out
    with open(out / 'simulation.csv', newline='') as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert header == ['t_s', 'phase', 'roll_deg', 'roll_rate_rad_s', 'kinetic_J', 'potential_J',
                      'loss_tyres_J', 'loss_rops_J', 'loss_ground_J', 'loss_sliding_J']
    assert len(body) > 100
    col = {name: i for i, name in enumerate(header)}
    t = np.array([float(r[col['t_s']]) for r in body])
    assert t[0] == 0.0
    assert np.all(np.diff(t) >= 0), 'time must not go backwards'
    assert t[-1] > 1.0
    phases = [r[col['phase']] for r in body]
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order == ['B', 'C', 'D', 'E', 'F']          # released at the tipping point: no phase A
    roll = np.array([float(r[col['roll_deg']]) for r in body])
    assert np.all(np.diff(roll) >= -1e-9)               # rolls one way until it stops on the ROPS
    numbers = np.array([[float(x) for i, x in enumerate(r) if i != col['phase']] for r in body])
    assert np.all(np.isfinite(numbers))
    rops = np.array([float(r[col['loss_rops_J']]) for r in body])
    assert rops[0] == 0.0 and rops[-1] > 500.0


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    assert data[12:16] == b'IHDR'
    return struct.unpack('>II', data[16:24])


def test_simulate_png(simulate_out):
    import matplotlib.image as mpimg
    out, _ = simulate_out
    png = out / 'simulation.png'
    assert png.stat().st_size > 10_000
    width, height = _png_size(png)
    img = mpimg.imread(png)
    assert img.shape[:2] == (height, width)
    assert width >= 600 and height >= 600
    assert img.std() > 0.01          # not a blank image


# ---------------------------------------------------------------- sweep

@pytest.fixture(scope='module')
def sweep_out(tmp_path_factory):
    out = tmp_path_factory.mktemp('sweep')
    proc = run('sweep', '--tractor', THESIS_TRACTOR, '--slope-max', 35, '--slope-step', 1, '--ke-steps', 11,
               '--out', out)
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_sweep_writes_its_files(sweep_out):
    out, proc = sweep_out
    for name in ('sweep.png', 'sweep.csv', 'exceedances.txt'):
        assert (out / name).is_file(), name
        assert name in proc.stdout
    assert (out / 'sweep.png').stat().st_size > 10_000
    _png_size(out / 'sweep.png')


def test_sweep_csv_and_exceedances_agree(sweep_out):
    out, _ = sweep_out
    with open(out / 'sweep.csv', newline='') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 36 * 11
    assert {float(r['slope_deg']) for r in rows} == set(float(s) for s in range(36))
    n_over = sum(r['exceeds_test_energy'] == '1' for r in rows)
    assert all((float(r['e_rops_J']) > 2003.8) == (r['exceeds_test_energy'] == '1') for r in rows)
    text = (out / 'exceedances.txt').read_text()
    m = re.search(r'test energy (\d+) J \((\d+) of (\d+) grid points\)', text)
    assert m and int(m.group(1)) == 2004 and int(m.group(2)) == n_over and int(m.group(3)) == len(rows)
    assert n_over > 0    # thesis Fig. 6.5: elastic tyres on steep slopes exceed the 2004 J


# ---------------------------------------------------------------- errors: exit 2, one line, no traceback

def _bad_tractor(tmp_path):
    data = yaml.safe_load(THESIS_TRACTOR.read_text())
    data['impact']['tyre_elasticity'] = 1.5
    path = tmp_path / 'bad_tractor.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


ERROR_CASES = {
    'slope-not-a-number': (['simulate', '--slope', 'steep'], '--slope'),
    'slope-out-of-range': (['simulate', '--slope', '75'], '--slope'),
    'nan-dt': (['simulate', '--dt', 'nan'], '--dt'),
    'bad-model-choice': (['simulate', '--model', 'bouncy'], '--model'),
    'ke-steps-too-few': (['sweep', '--ke-steps', '1'], '--ke-steps'),
    'ke-steps-not-int': (['sweep', '--ke-steps', '2.5'], '--ke-steps'),
    'unknown-option': (['simulate', '--slpoe', '12'], '--slpoe'),
    'unknown-subcommand': (['simulat'], 'simulat'),
    'no-subcommand': ([], 'COMMAND'),
    'missing-tractor-file': (['oecd', '--tractor', 'does/not/exist.yaml'], 'exist.yaml'),
    'invalid-tractor-file': (['simulate', '--tractor', '{bad}', '--out', '{tmp}/o'], 'impact.tyre_elasticity'),
    'invalid-tractor-sweep': (['sweep', '--tractor', '{bad}', '--out', '{tmp}/o'], 'impact.tyre_elasticity'),
    'out-is-a-file': (['simulate', '--out', '{tmp}/bad_tractor.yaml'], 'bad_tractor.yaml'),
}


@pytest.mark.parametrize('argv, mentions', list(ERROR_CASES.values()), ids=list(ERROR_CASES))
def test_bad_input_exits_2_with_one_line(tmp_path, argv, mentions):
    bad = _bad_tractor(tmp_path)
    argv = [a.replace('{bad}', str(bad)).replace('{tmp}', str(tmp_path)) for a in argv]
    proc = run(*argv, cwd=tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert 'Traceback' not in proc.stderr and 'Traceback' not in proc.stdout
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith('rollover-monitor')
    assert 'error' in lines[0] and mentions in lines[0]
    assert not (tmp_path / 'o').exists()     # nothing written on a bad tractor file


def test_simulate_reports_static_tipping_angle_on_the_slope(tmp_path):
    """Cm over the lower wheel edge at atan(0.688/0.6) = 48.9 deg from level: 36.9 deg left on 12 deg."""
    import json
    import math
    import subprocess
    import sys
    res = subprocess.run([sys.executable, '-m', 'rollover_monitor.cli', 'simulate', '--slope', '12',
                          '--out', str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / 'summary.json').read_text())
    tip = math.degrees(math.atan2(0.688, 0.6))
    assert summary['static_tip_angle_deg'] == pytest.approx(tip)
    assert summary['static_margin_on_slope_deg'] == pytest.approx(tip - 12.0)
    assert '36.9 deg of tilt left' in res.stdout
