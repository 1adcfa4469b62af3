"""Hostile YAML and CLI arguments: one-line errors, exit code 2, no traceback, nothing written.

The files below hang or crash PyYAML's plain ``safe_load`` (alias bombs, deep nesting) or the
code after it (non-UTF-8 text, 400-digit integers). Every YAML the package reads goes through
``rollover_monitor.yaml_file``: the tractor file, the node / replay parameter files and a bag's
metadata.yaml.
"""
import shutil
import subprocess
import sys
import time

import pytest

from conftest import ROOT
from rollover_monitor.cli import main as cli_main

DEMO = ROOT / 'bags' / 'demo'
DEMO_CAN = ROOT / 'bags' / 'demo_can.log'

ALIAS_BOMB = ''.join(
    ['l0: &l0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n']
    + [f'l{i}: &l{i} [' + ','.join([f'*l{i - 1}'] * 9) + ']\n' for i in range(1, 10)])

HOSTILE = {
    'alias-bomb': (ALIAS_BOMB.encode(), 'aliases are not accepted'),
    'deep-flow': (b'[' * 100_000 + b']' * 100_000, 'nested deeper than'),
    'deep-block': (''.join('  ' * i + f'k{i}:\n' for i in range(200)).encode() + b'  ' * 200 + b'x: 1\n',
                   'nested deeper than'),
    'not-utf8': (b'rollover_monitor:\n  ros__parameters:\n    hardware_id: "\xff\xfe"\n', 'not UTF-8'),
    'huge-integer': (b'rollover_monitor:\n  ros__parameters:\n    thresholds:\n      min_hold_s: ' + b'9' * 400 + b'\n',
                     'too large'),
    'int-beyond-int64': (b'rollover_monitor:\n  ros__parameters:\n    diagnostics:\n      period_s: '
                         b'9223372036854775808\n', 'does not fit'),
    'duplicate-key': (b'mass: 1478\nmass: 14780\n', 'appears twice'),
    'too-large': (b'# ' + b'x' * (2 << 20) + b'\n', 'bytes'),
    'syntax': (b'a: [1, 2\n', 'not valid YAML'),
}


@pytest.fixture(params=sorted(HOSTILE), ids=sorted(HOSTILE))
def hostile(request, tmp_path):
    content, expected = HOSTILE[request.param]
    path = tmp_path / f'{request.param}.yaml'
    path.write_bytes(content)
    return path, expected


def test_loader_refuses_each_hostile_file_quickly(hostile):
    from rollover_monitor.yaml_file import YamlFileError, load_yaml_file
    path, expected = hostile
    t0 = time.process_time()
    with pytest.raises(YamlFileError) as info:
        load_yaml_file(path)
    assert expected in str(info.value) and str(path) in str(info.value)
    assert '\n' not in str(info.value)
    assert time.process_time() - t0 < 30       # CPU time, not wall time; the plain loader takes minutes


def test_loader_reads_the_bundled_files_unchanged():
    import yaml

    from rollover_monitor.yaml_file import load_yaml_file
    for name in ('thesis_tractor.yaml', 'monitor.yaml'):
        path = ROOT / 'config' / name
        assert load_yaml_file(path) == yaml.safe_load(path.read_text())


def _cli(capsys, *argv):
    code = cli_main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, err


def test_tractor_file_hostile_yaml_is_one_line_exit_2(hostile, capsys, tmp_path):
    path, expected = hostile
    code, err = _cli(capsys, 'simulate', '--tractor', path, '--out', tmp_path / 'o')
    assert code == 2
    assert err.count('\n') == 1 and expected in err and 'field "<file>"' in err
    assert not (tmp_path / 'o').exists()


def test_replay_params_hostile_yaml_is_one_line_exit_2(hostile, capsys, tmp_path):
    path, expected = hostile
    code, err = _cli(capsys, 'replay', DEMO, '--params', path, '--out', tmp_path / 'o', '--quiet')
    assert code == 2
    assert err.count('\n') == 1 and expected in err
    assert not (tmp_path / 'o').exists()


def test_bag_metadata_alias_bomb_is_refused(tmp_path, capsys):
    bag = tmp_path / 'bag'
    shutil.copytree(DEMO, bag)
    (bag / 'metadata.yaml').write_text(ALIAS_BOMB)
    code, err = _cli(capsys, 'replay', bag, '--out', tmp_path / 'o', '--quiet')
    assert code == 2 and 'metadata.yaml' in err and 'aliases are not accepted' in err
    assert not (tmp_path / 'o').exists()


def _run(*argv, cwd):
    return subprocess.run([*argv], capture_output=True, text=True, cwd=cwd, timeout=120)


def _one_line_exit_2(proc, *mentions):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert 'Traceback' not in proc.stderr + proc.stdout
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    for m in mentions:
        assert m in lines[0], lines[0]


@pytest.mark.parametrize('dbc', ['missing', 'garbage'])
def test_replay_can_with_a_bad_dbc_file(tmp_path, dbc):
    path = tmp_path / 'j1939.dbc'
    if dbc == 'garbage':
        path.write_bytes(b'garbage\x00\x01 BO_ xx\n')
    params = tmp_path / 'params.yaml'
    params.write_text(f'rollover_monitor:\n  ros__parameters:\n    dbc_file: {path}\n')
    out = tmp_path / 'out'
    proc = _run(sys.executable, '-m', 'rollover_monitor.cli', 'replay', DEMO, '--can', DEMO_CAN,
                '--params', params, '--out', out, '--quiet', cwd=tmp_path)
    _one_line_exit_2(proc, 'DBC', str(path))
    assert not out.exists()                # checked before the output directory is made


def test_make_demo_negative_seed(tmp_path):
    proc = _run(sys.executable, '-m', 'rollover_monitor.cli', 'make-demo', '--seed', '-1',
                '--out', tmp_path / 'd', cwd=tmp_path)
    _one_line_exit_2(proc, '--seed')
    assert not (tmp_path / 'd').exists()


@pytest.mark.parametrize('rate', ['inf', 'nan', '0', '-2'])
def test_player_rate_must_be_finite_and_positive(tmp_path, rate):
    proc = _run(sys.executable, '-m', 'rollover_monitor.ros.player', str(DEMO), '--rate', rate, cwd=tmp_path)
    _one_line_exit_2(proc, '--rate')


def test_playback_refuses_an_infinite_rate():
    from rollover_monitor.recordings.errors import RecordingError
    from rollover_monitor.recordings.playback import Playback
    with pytest.raises(RecordingError, match='finite'):
        Playback(DEMO, rate=float('inf'))


@pytest.mark.parametrize('case', ['alias-bomb', 'deep-flow', 'not-utf8', 'huge-integer'])
def test_node_refuses_a_hostile_params_file_before_rcl_reads_it(tmp_path, case):
    path = tmp_path / f'{case}.yaml'
    path.write_bytes(HOSTILE[case][0])
    proc = _run(sys.executable, '-m', 'rollover_monitor.ros.node', '--ros-args', '--params-file', str(path),
                cwd=tmp_path)
    _one_line_exit_2(proc, 'not started', HOSTILE[case][1])
