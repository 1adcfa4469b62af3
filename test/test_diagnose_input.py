"""`rollover-monitor diagnose` on bad input: one line naming the problem, exit code 2, no traceback."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

HEADER = 't,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z'
CONCEALED = ROOT / 'bags' / 'concealed'


def run(*args):
    return subprocess.run([sys.executable, '-m', 'rollover_monitor.cli', 'diagnose', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)


def _null_rows():
    """The concealed null recording as an array (a real upset, MuJoCo-made)."""
    return np.loadtxt(CONCEALED / 'null.csv', delimiter=',', skiprows=1)


def _write(path, rows, header=HEADER):
    with open(path, 'w') as fh:
        fh.write(header + '\n')
        for r in rows:
            fh.write(','.join(f'{x:.6f}' for x in r) + '\n')
    return path


def _check_one_line_error(res, *words):
    assert res.returncode == 2, res.stdout + res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert 'Traceback' not in res.stderr
    for w in words:
        assert w in lines[0], lines[0]


def test_wrong_columns(tmp_path):
    rows = _null_rows()[:2000]
    f = _write(tmp_path / 'cols.csv', rows, header='t,gx,gyro_y,gyro_z,acc_x,acc_y,acc_z')
    _check_one_line_error(run(f, '--out', tmp_path / 'o'), 'header', 'gyro_x')


def test_nan_run(tmp_path):
    rows = _null_rows()
    i = len(rows) // 2
    rows[i:i + 40, 1] = np.nan         # 80 ms of missing gyro_x at 500 Hz
    f = _write(tmp_path / 'nan.csv', rows)
    _check_one_line_error(run(f, '--out', tmp_path / 'o'), 'gyro_x', 'non-finite')


def test_too_short(tmp_path):
    rows = _null_rows()[:400]          # 0.8 s
    f = _write(tmp_path / 'short.csv', rows)
    _check_one_line_error(run(f, '--out', tmp_path / 'o'), 'too short')


def test_no_release(tmp_path):
    rows = _null_rows()[:800].copy()   # the still part only, repeated to 3.2 s
    still = np.concatenate([rows] * 4)
    still[:, 0] = np.arange(len(still)) * 0.002
    f = _write(tmp_path / 'still.csv', still)
    _check_one_line_error(run(f, '--out', tmp_path / 'o'), 'no upset found')


def test_saturated_still_part(tmp_path):
    rows = _null_rows()
    top = np.max(np.abs(rows[:, 6])) + 50.0
    rows[100:900, 6] = top             # acc_z stuck at its extreme while the machine is held
    f = _write(tmp_path / 'sat.csv', rows)
    _check_one_line_error(run(f, '--out', tmp_path / 'o'), 'saturated')


def test_missing_file(tmp_path):
    _check_one_line_error(run(tmp_path / 'nothing.csv', '--out', tmp_path / 'o'), 'no such')


@pytest.mark.parametrize('text', ['t,gyro_x\n', '', 'garbage'])
def test_not_a_recording(tmp_path, text):
    f = tmp_path / 'bad.csv'
    f.write_text(text)
    res = run(f, '--out', tmp_path / 'o')
    _check_one_line_error(res)
