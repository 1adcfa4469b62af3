"""Replay with its output side in a helper process (recordings.output_process): every output file
byte-identical to the in-process writer's, with either start method, with the bag read here (the
black box on) or in the helper, the outputs serialised in the helper; the helper's failures
(disk full, killed, bag directory removed) raised in the replay's process, naming the cause, with
no process left behind; data a bag cannot store stops both paths at the same message."""
import errno
import os
import shutil
import signal
from pathlib import Path

import pytest

from rollover_monitor import topics
from rollover_monitor.plots import report_files
from rollover_monitor.recordings import output_process, synthetic
from rollover_monitor.recordings import replay as replay_mod
from rollover_monitor.recordings.bag import BagWriter
from rollover_monitor.recordings.errors import DamagedRecordingError
from rollover_monitor.recordings.output_process import OutputProcessError
from rollover_monitor.recordings.replay import replay

from bag_files import files, no_helper_left, read_all  # noqa: I100 - the tests' own helpers

T0 = synthetic.T0_NS


@pytest.fixture(scope='module')
def bag(mixed_bag):
    return mixed_bag


@pytest.mark.parametrize('method', ['fork', 'forkserver'])
@pytest.mark.parametrize('blackbox', [True, False], ids=['black box: read here', 'read in the helper'])
def test_helper_process_writes_the_same_bytes(bag, module_tractor, tmp_path, monkeypatch, method, blackbox):
    monkeypatch.setattr(output_process, 'CHUNK_RECORDS', 97)          # many chunks, uneven
    monkeypatch.setattr(output_process, 'CHUNK_EVENTS', 41)
    monkeypatch.setattr(output_process, 'start_method', lambda: method)
    kw = dict(tractor=module_tractor, blackbox=blackbox, names={'bag': 'op'})
    a = replay(bag, tmp_path / 'here', writer_process=False, **kw)
    serialised_here = []
    real = replay_mod.bagmsg.serialize
    monkeypatch.setattr(replay_mod.bagmsg, 'serialize', lambda *x, **k: serialised_here.append(x[0]) or real(*x, **k))
    b = replay(bag, tmp_path / 'helper', writer_process=True, **kw)
    monkeypatch.setattr(replay_mod.bagmsg, 'serialize', real)
    # the outputs are serialised in the helper, unless the black box needs their bytes here
    assert (topics.STATE_TYPE in serialised_here) is blackbox
    assert no_helper_left()
    assert a.helper is None
    assert ('read_s' in b.helper) is not blackbox       # the black box keeps the bytes: the bag is read here
    assert b.helper['start_method'] == method and b.helper['report'] == list(report_files.FIGURE_NAMES)
    assert b.helper['report_forked'] == list(output_process.FORKED_FIGURES)
    conns_a, msgs_a = read_all(tmp_path / 'here' / 'output_bag')
    conns_b, msgs_b = read_all(tmp_path / 'helper' / 'output_bag')
    assert conns_a == conns_b and msgs_a == msgs_b
    assert b.helper['records'] == len(msgs_b)
    assert {'/hitch', '/operator/note', '/recorded' + topics.LEVEL, topics.STATE} <= {c[0] for c in conns_b}
    assert bool(a.summary['blackbox']) is blackbox and a.summary == b.summary
    fa, fb = files(tmp_path / 'here'), files(tmp_path / 'helper')
    assert sorted(fa) == sorted(fb)
    assert {'summary.json', 'summary.txt', 'report/overview.png', 'report/levels.png'} <= set(fa)
    different = [name for name in fa if fa[name] != fb[name]]
    assert different == []                  # output bag, black boxes, every PNG, summary.json and .txt


def test_the_replay_process_does_not_load_matplotlib_when_the_helper_draws(bag, tmp_path):
    """The helper imports matplotlib and draws; the replay's own process only waits for it."""
    import subprocess
    import sys
    code = ('import sys\n'
            'from rollover_monitor.paths import default_tractor_file\n'
            'from rollover_monitor.tractor import load_tractor\n'
            'from rollover_monitor.recordings.replay import replay\n'
            f'r = replay({str(bag)!r}, {str(tmp_path / "out")!r}, tractor=load_tractor(default_tractor_file()), '
            'writer_process=True)\n'
            'print(len(r.helper["report"]), "matplotlib" in sys.modules)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).resolve().parent.parent)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['6', 'False']
    assert len(list((tmp_path / 'out' / 'report').glob('*.png'))) == 6


def test_automatic_choice_by_message_count(bag, module_tractor, tmp_path, monkeypatch):
    small = replay(bag, tmp_path / 'a', tractor=module_tractor)
    assert small.helper is None             # below WRITER_PROCESS_MIN_MESSAGES: today's in-process writer
    monkeypatch.setattr(replay_mod, 'WRITER_PROCESS_MIN_MESSAGES', 100)
    big = replay(bag, tmp_path / 'b', tractor=module_tractor)
    assert big.helper is not None and big.summary == small.summary
    assert no_helper_left()


def _in_helper_after(n, action, monkeypatch, method_name='write'):
    """Patch BagWriter.<method_name> so that, in the (forked) helper only, call number `n` runs `action`."""
    parent = os.getpid()
    real = getattr(BagWriter, method_name)
    calls = [0]

    def patched(self, *a, **k):
        if os.getpid() != parent:
            calls[0] += 1
            if calls[0] == n:
                action(self)
        return real(self, *a, **k)
    monkeypatch.setattr(BagWriter, method_name, patched)
    monkeypatch.setattr(output_process, 'start_method', lambda: 'fork')     # the helper inherits the patch


def test_disk_full_in_the_helper_is_raised_with_its_cause(bag, module_tractor, tmp_path, monkeypatch):
    def full(_writer):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    _in_helper_after(301, full, monkeypatch)
    with pytest.raises(OutputProcessError) as info:
        replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    text = str(info.value)
    assert 'output_bag' in text and 'while writing (300 records written)' in text
    assert 'OSError: [Errno 28] No space left on device' in text
    assert not (tmp_path / 'out' / 'summary.json').exists()      # no summary of a replay whose outputs failed
    assert no_helper_left()


def test_command_line_gives_one_line_and_exit_code_2(bag, tmp_path, monkeypatch, capsys):
    from rollover_monitor import cli

    def full(_writer):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    _in_helper_after(50, full, monkeypatch)
    monkeypatch.setattr(replay_mod, 'WRITER_PROCESS_MIN_MESSAGES', 1)
    rc = cli.main(['replay', str(bag), '--out', str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and 'No space left on device' in err[0]
    assert no_helper_left()


def test_killed_helper_is_raised(bag, module_tractor, tmp_path, monkeypatch):
    _in_helper_after(200, lambda _w: os.kill(os.getpid(), signal.SIGKILL), monkeypatch)
    with pytest.raises(OutputProcessError, match="output process was killed by signal 9"):
        replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    assert no_helper_left()


@pytest.mark.parametrize('how', ['raises', 'killed'])
def test_a_failed_figure_process_is_named(bag, module_tractor, tmp_path, monkeypatch, how):
    """The helper draws FORKED_FIGURES in a forked child: its failure is raised and named."""
    from rollover_monitor.plots import recording
    parent, real = os.getpid(), recording.plot_report

    def broken(**kw):
        if os.getpid() != parent and kw.get('names') == list(output_process.FORKED_FIGURES):
            if how == 'killed':
                os.kill(os.getpid(), signal.SIGKILL)
            raise ValueError('a broken figure')
        return real(**kw)
    monkeypatch.setattr(recording, 'plot_report', broken)
    monkeypatch.setattr(output_process, 'start_method', lambda: 'fork')     # the helper inherits the patch
    with pytest.raises(OutputProcessError) as info:
        replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    text = str(info.value)
    assert 'while drawing the report' in text and f'the process drawing {", ".join(output_process.FORKED_FIGURES)}' in text
    if how == 'killed':
        assert 'was killed by signal 9' in text
    else:
        assert 'exited with code 1: ValueError: a broken figure' in text
    assert not (tmp_path / 'out' / 'summary.json').exists()
    assert no_helper_left()


def _running(pid: int) -> bool:
    """True while process `pid` exists and is not a zombie (a killed orphan may wait to be reaped)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state not in ('Z', 'X')


def test_the_figure_child_dies_with_a_killed_helper(bag, module_tractor, tmp_path, monkeypatch):
    """A helper killed while its forked child draws takes the child with it: no process is left
    writing figures into the report after the replay has failed."""
    import time
    from rollover_monitor.plots import recording
    parent, real = os.getpid(), recording.plot_report
    pidfile = tmp_path / 'child.pid'

    def slow(**kw):
        if os.getpid() != parent:
            if kw.get('names') == list(output_process.FORKED_FIGURES):        # the child
                pidfile.write_text(str(os.getpid()))
                time.sleep(60)
            else:                                                              # the helper, while the child draws
                deadline = time.monotonic() + 30
                while not pidfile.exists() and time.monotonic() < deadline:
                    time.sleep(0.01)
                time.sleep(0.2)
                os.kill(os.getpid(), signal.SIGKILL)
        return real(**kw)
    monkeypatch.setattr(recording, 'plot_report', slow)
    monkeypatch.setattr(output_process, 'start_method', lambda: 'fork')     # the helper inherits the patch
    with pytest.raises(OutputProcessError, match='killed by signal 9'):
        replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    child = int(pidfile.read_text())
    deadline = time.monotonic() + 10
    while _running(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(child)
    assert not (tmp_path / 'out' / 'report' / 'overview.png').exists()
    assert no_helper_left()


def test_bag_directory_removed_before_the_helper_closes_it(bag, module_tractor, tmp_path, monkeypatch):
    _in_helper_after(1, lambda w: shutil.rmtree(w.path), monkeypatch, 'close')
    with pytest.raises(OutputProcessError) as info:
        replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    text = str(info.value)
    assert 'while closing the bag' in text and 'cannot finish bag' in text and 'No such file or directory' in text
    assert no_helper_left()


def test_an_exception_in_the_replay_stops_the_helper(bag, module_tractor, tmp_path, monkeypatch):
    real = replay_mod.Replayer._pass_through
    calls = [0]

    def interrupted(self, m):
        calls[0] += 1
        if calls[0] == 10:
            raise KeyboardInterrupt
        return real(self, m)
    monkeypatch.setattr(replay_mod.Replayer, '_pass_through', interrupted)
    with pytest.raises(KeyboardInterrupt):
        replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    assert no_helper_left()


def test_a_time_no_bag_can_store_stops_both_paths_at_the_same_message(module_tractor, tmp_path, monkeypatch):
    """A CAN log frame stamped before 1970 (a corrupt log): the bag refuses its time. It is the first
    wheel-speed frame, so the refused message's connection is in the bag either way."""
    from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
    monkeypatch.setattr(output_process, 'CHUNK_RECORDS', 50)
    bag = synthetic.write_bag(tmp_path / 'bag', synthetic.tip_messages(6.0))
    frames = []
    for i in range(60):
        s = T0 + i * 100_000_000 + 3_000_000
        frames.append((s, *encode_ssi2(synthetic.roll_profile(i * 0.1)[0], 0.0), True))
    frames.sort()
    frames.insert(30, (-5_000_000, *encode_wbsd(1.0), True))
    results = {}
    out = tmp_path / 'out'          # one directory: the error names the output bag
    for wp in (False, True):
        with pytest.raises(DamagedRecordingError) as info:
            replay(bag, out, tractor=module_tractor, can_frames=iter(frames), can_name='x.log', writer_process=wp)
        results[wp] = (str(info.value), info.value.result.summary, files(out))
    assert no_helper_left()
    text = results[False][0]
    assert 'corrupt data after' in text and 'a bag time cannot be negative' in text
    assert results[True][0] == text and results[True][1] == results[False][1]
    assert results[True][2] == results[False][2]
    _conns, msgs = read_all(out / 'output_bag')
    assert topics.CAN_WHEEL_SPEED in {c[0] for c in _conns}
    assert topics.CAN_WHEEL_SPEED not in {m[0] for m in msgs}


def test_report_figures_drawn_apart_are_the_figures_drawn_together(tmp_path):
    from rollover_monitor.plots import recording
    with pytest.raises(ValueError, match='unknown report figures'):
        recording.plot_report(replay_mod.Series(), tmp_path, None, 0.0, names=['nope.png'])
    assert [p.name for p in recording.report_paths(tmp_path)] == list(recording.FIGURES)
    assert list(report_files.FIGURE_NAMES) == list(recording.FIGURES)      # named without matplotlib
