"""CAN log files with bad lines and bad clocks: every line counted, the source never ended by one
line, ``.asc`` written by the project read back exactly on any machine, and the live node never
re-reads a log it has read."""
import math
import os
import subprocess
import sys
import time

import pytest

from conftest import ROOT
from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
from rollover_monitor.canbus import CanFrame, read_log, write_log

# every line of a log is one of these
LINE_PARTS = ('frames', 'error_frames', 'remote_frames', 'bad_lines', 'bad_timestamps', 'timestamp_outliers',
              'other_lines')

DEMO = ROOT / 'bags' / 'demo'
DEMO_CAN = ROOT / 'bags' / 'demo_can.log'
SSI2 = encode_ssi2(math.radians(5.0), 0.0)
T0 = 1_700_000_100_000_000_000


def _good(n=20, t0=T0, step=10_000_000):
    return [CanFrame(t0 + i * step, SSI2[0], SSI2[1], True) for i in range(n)]


def _line(frame):
    sec, ns = divmod(frame.stamp_ns, 1_000_000_000)
    return f'({sec}.{ns // 1000:06d}) can0 {frame.arbitration_id:08X}#{frame.data.hex().upper()}\n'


def _accounted(counters):
    return counters['lines'] == sum(counters[k] for k in LINE_PARTS)


BAD_CANDUMP_LINES = {
    'too-few-fields': '(1700000100.500000) can0\n',
    'no-hash': '(1700000100.500000) can0 0CF02980\n',
    'odd-hex': '(1700000100.500000) can0 0CF02980#ABC\n',
    'bad-id': '(1700000100.500000) can0 XYZ#00\n',
    'not-text': '\xff\xfe garbage\n',
    'no-parenthesis': '1700000100.500000 can0 0CF02980#00\n',
    'empty-stamp': '() can0 0CF02980#00\n',
}


@pytest.mark.parametrize('where', ['first', 'middle', 'last'])
@pytest.mark.parametrize('bad', sorted(BAD_CANDUMP_LINES))
def test_a_bad_candump_line_is_skipped_and_counted(tmp_path, bad, where):
    good = _good()
    lines = [_line(f) for f in good]
    at = {'first': 0, 'middle': 10, 'last': len(lines)}[where]
    lines.insert(at, BAD_CANDUMP_LINES[bad])
    path = tmp_path / 'bus.log'
    path.write_bytes(''.join(lines).encode('latin-1'))
    frames = read_log(path)
    assert list(frames) == good
    c = frames.counters
    assert c['lines'] == 21 and c['frames'] == 20 and c['bad_lines'] + c['bad_timestamps'] == 1
    assert _accounted(c)


def test_negative_nan_and_far_future_timestamps(tmp_path):
    good = _good(30)
    lines = [_line(f) for f in good]
    lines.insert(5, '(-5.000000) can0 0CF02980#00807E00807A1100\n')
    lines.insert(10, '(nan) can0 0CF02980#00807E00807A1100\n')
    lines.insert(15, '(2200000000.000000) can0 0CF02980#00807E00807A1100\n')      # 2039, one frame
    lines.insert(20, '(99999999999999999999.0) can0 0CF02980#00807E00807A1100\n')  # beyond int64 ns
    path = tmp_path / 'bus.log'
    path.write_text(''.join(lines))
    frames = read_log(path)
    assert list(frames) == good
    c = frames.counters
    assert c['bad_timestamps'] == 3 and c['timestamp_outliers'] == 1 and _accounted(c)


def test_a_gap_the_next_frames_confirm_is_kept(tmp_path):
    frames = _good(10) + _good(10, t0=T0 + 7200 * 10**9)          # logging resumed two hours later
    path = tmp_path / 'bus.log'
    path.write_text(''.join(_line(f) for f in frames))
    got = read_log(path)
    assert list(got) == frames and got.counters['timestamp_outliers'] == 0


def test_a_500_mb_line_is_skipped_with_bounded_memory(tmp_path):
    """Measured, not timed: the peak memory of a subprocess reading it (VmHWM)."""
    path = tmp_path / 'long.log'
    good = _good(5)
    with open(path, 'w') as fh:
        fh.write(_line(good[0]) + _line(good[1]))
        block = 'A' * (1 << 20)
        fh.write('(1700000100.020000) can0 0CF02980#')
        for _ in range(500):
            fh.write(block)
        fh.write('\n' + ''.join(_line(f) for f in good[2:]))
    # VmHWM is this process's own peak (ru_maxrss would carry the forking pytest's peak across exec)
    code = ('import sys; from rollover_monitor.canbus import read_log; r = read_log(sys.argv[1]); '
            'n = sum(1 for _ in r); '
            'hwm = [int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM:")][0]; '
            'print(n, r.counters["long_lines"], hwm)')
    out = subprocess.run([sys.executable, '-c', code, str(path)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    n, long_lines, maxrss_kb = map(int, out.stdout.split())
    assert n == 5 and long_lines == 1
    assert maxrss_kb < 400_000          # far below the 500 MB line (python + numpy alone: ~100 MB)


ASC_CASES = [
    (T0 + 7_123_000, 'start millisecond below 100'),         # log stamps have microseconds
    (T0 + 50_456_000, 'start millisecond 50'),
    (T0 + 999_999_000, 'start millisecond 999'),
    (T0, 'on the second'),
]


@pytest.mark.parametrize('tz', ['UTC', 'America/New_York', 'Asia/Kolkata'])
@pytest.mark.parametrize('start, _why', ASC_CASES)
def test_asc_written_by_the_project_round_trips_exactly_in_any_time_zone(tmp_path, start, _why, tz):
    frames = _good(5, t0=start, step=1_234_567_000)
    path = tmp_path / 'bus.asc'
    code = ('import sys; from rollover_monitor.canbus import read_log, write_log, CanFrame; '
            f'frames = [CanFrame(*f) for f in {[tuple(f) for f in frames]!r}]; '
            'write_log(sys.argv[1], frames) if sys.argv[2] == "w" else print(list(read_log(sys.argv[1])) == frames)')
    env = dict(os.environ, TZ=tz)
    w = subprocess.run([sys.executable, '-c', code, str(path), 'w'], env={**os.environ, 'TZ': 'Europe/Berlin'},
                       capture_output=True, text=True, timeout=60)
    assert w.returncode == 0, w.stderr
    r = subprocess.run([sys.executable, '-c', code, str(path), 'r'], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.stdout.strip() == 'True', r.stdout + r.stderr


def test_asc_written_by_python_can_reads_its_unpadded_milliseconds(tmp_path):
    """python-can's ASCWriter writes 50 ms as "...:00.50"; that file reads back at 50 ms, not 500."""
    path = tmp_path / 'pc.asc'
    start = 1_700_000_100.050                     # a UTC time; python-can writes local time
    env = {**os.environ, 'TZ': 'UTC'}
    code = ('import can, sys; w = can.ASCWriter(sys.argv[1]); '
            f'w.log_event("Start of measurement", {start!r}); '
            f'w.on_message_received(can.Message(timestamp={start + 0.25!r}, arbitration_id=0x0CF02980, '
            'data=bytes(8), is_extended_id=True)); w.stop()')
    subprocess.run([sys.executable, '-c', code, str(path)], env=env, check=True, timeout=60)
    assert '.50 ' in path.read_text()
    got = list(read_log(path))
    assert [f.stamp_ns for f in got] == [1_700_000_100_300_000_000]


def test_asc_error_remote_and_garbage_lines_are_counted(tmp_path):
    path = tmp_path / 'field.asc'
    path.write_text(
        'date Wed May 14 10:00:00.050 2025\n'
        'base hex  timestamps absolute\n'
        'internal events logged\n'
        'Begin Triggerblock Wed May 14 10:00:00.050 2025\n'
        '   0.000000 Start of measurement\n'
        '   0.001000 1  CF02980x        Rx   d 8 00 80 7E 00 80 7A 11 00\n'
        '   0.002000 1  ErrorFrame\n'
        '   0.003000 1  123             Rx   r\n'
        '   0.004000 1  CF02980x        Rx   d 8 00 80 7E\n'                 # fewer bytes than the DLC
        'this is not an asc line\n'
        '   0.005000 1  CF02980x        Rx   d 8 00 80 7E 00 80 7A 11 00\n'
        'End TriggerBlock\n')
    frames = read_log(path)
    got = list(frames)
    c = frames.counters
    assert [f.stamp_ns for f in got] == [1_747_216_800_051_000_000, 1_747_216_800_055_000_000]
    assert c['error_frames'] == 1 and c['remote_frames'] == 1 and c['bad_lines'] == 2
    assert _accounted(c) and c['lines'] == 12


def _replay(tmp_path, log):
    from rollover_monitor import cli
    out = tmp_path / 'out'
    code = cli.main(['replay', str(DEMO), '--can', str(log), '--out', str(out), '--quiet'])
    import json
    return code, json.loads((out / 'summary.json').read_text())


def test_replay_with_a_bad_first_line_reads_the_whole_log(tmp_path):
    log = tmp_path / 'bad.log'
    log.write_text('not a candump line\n' + DEMO_CAN.read_text() + '(1747216999.0) can0\n')
    code, sm = _replay(tmp_path, log)
    assert code == 0 and sm['complete'] is True
    n = len(DEMO_CAN.read_text().splitlines())
    assert sm['can']['frames'] == n == sm['can']['decoder']['frames']
    lines = sm['can']['log_lines']
    assert lines['bad_lines'] == 2 and lines['lines'] == n + 2
    assert sum(t['messages'] for t in sm['can']['topics'].values()) > 0


def test_live_log_with_a_bad_line_is_read_once(context, tmp_path):
    """The node's can.log_file: a bad line is skipped; the finished log is never opened again (on
    main it was reopened every 5 s and its first frames published as fresh)."""
    from rollover_monitor.ros.testing import Harness, diag_values
    wbsd = encode_wbsd(1.0)
    frames = []
    for k in range(6):
        frames += [CanFrame(T0 + k * 50_000_000, SSI2[0], SSI2[1], True),
                   CanFrame(T0 + k * 50_000_000 + 1000, wbsd[0], wbsd[1], True)]
    lines = [_line(f) for f in frames]
    lines.insert(3, '(1700000100.060000) can0 garbage\n')
    log = tmp_path / 'bus.log'
    log.write_text(''.join(lines))
    h = Harness(context, {'can.log_file': str(log), 'diagnostics.period_s': 0.1})
    try:
        assert h.spin_until(lambda: h.find_diagnostic(': can bus', lambda s: 'finished' in s.message) is not None,
                            10.0)
        end = time.monotonic() + 6.0             # longer than the 5 s retry period
        while time.monotonic() < end:
            h.spin_for(0.05)
        st = diag_values(h.find_diagnostic(': can bus'))
        assert st['opened'] == '1' and st['state'] == 'log finished', st
        assert int(st['values']) == 18 and int(st['bad_lines']) == 1    # 6 x (roll, pitch, speed), once
    finally:
        h.close()


def test_write_log_then_read_log_candump_is_exact(tmp_path):
    frames = _good(50, step=123_457_000)
    path = tmp_path / 'x.log'
    assert write_log(path, frames) == 50
    assert list(read_log(path)) == frames


@pytest.mark.parametrize('block', [1, 7, 64, 1 << 20])
def test_lines_split_across_read_blocks_read_the_same(tmp_path, monkeypatch, block):
    from rollover_monitor.canbus import logfiles
    good = _good(40)
    lines = [_line(f) for f in good]
    lines.insert(7, '(1700000100.070000) can0 0CF02980#' + 'AB' * 3000 + '\n')      # > MAX_LINE
    lines.insert(20, '\n')
    text = ''.join(lines) + _line(_good(1, t0=T0 + 10**9)[0]).rstrip('\n')        # no final newline
    path = tmp_path / 'bus.log'
    path.write_text(text)
    monkeypatch.setattr(logfiles, '_BLOCK', block)
    frames = read_log(path)
    assert list(frames) == good + _good(1, t0=T0 + 10**9)
    c = frames.counters
    assert c['lines'] == 43 and c['long_lines'] == 1 and c['bad_lines'] == 1 and c['other_lines'] == 1
    assert _accounted(c)


def test_a_log_python_can_cannot_finish_is_blamed_on_the_log_not_the_bag(tmp_path, capsys):
    """Formats other than .log / .asc are read by python-can, which stops at a bad line: the
    replay names the CAN log, replays the whole bag, and says incomplete (exit 2)."""
    import json

    from rollover_monitor import cli
    log = tmp_path / 'bus.csv'
    write_log(log, _good(20, t0=1_747_216_800_000_000_000))
    lines = log.read_text().splitlines()
    lines.insert(10, 'garbage,line')
    log.write_text('\n'.join(lines) + '\n')
    code = cli.main(['replay', str(DEMO), '--can', str(log), '--out', str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err
    assert code == 2 and str(log) in err and 'the bag was replayed to its end' in err
    sm = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert sm['complete'] is False
    assert sm['recording']['messages_replayed'] >= sm['recording']['messages_in_index']
