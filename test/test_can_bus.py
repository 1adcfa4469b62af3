"""python-can shell: virtual bus and candump/ASC logs through CanFrameSource, then decoded.

No vcan needed: python-can's virtual interface delivers what one bus sends to every other bus on
the same channel name. Frames are built by hand from the J1939 layouts.
"""
import itertools
import math
import threading
import time
import uuid
from pathlib import Path

import can
import pytest

from rollover_monitor.can.decode import J1939Decoder
from rollover_monitor.can.errors import CanSourceError
from rollover_monitor.canbus import CanFrame, CanFrameSource, CanLogWriter, read_log, write_log

DBC = Path(__file__).resolve().parents[1] / 'config' / 'j1939_rollover.dbc'
DEG = math.pi / 180.0

SSI2_ID_SA_1C = (3 << 26) | (0xF029 << 8) | 0x1C    # 0x0CF0291C
CCVS1_ID_SA_00 = (6 << 26) | (0xFEF1 << 8) | 0x00   # 0x18FEF100
# SSI2 roll -5 deg: raw (-5 + 250) * 32768 = 0x7A8000 at byte 3; pitch +3 deg: 0x7E8000 at byte 0
SSI2_ROLL_M5 = bytes.fromhex('00807e00807a1100')
# CCVS1 36 km/h: 36 * 256 = 0x2400 at start bit 8
CCVS1_36KMH = bytes.fromhex('ff0024ffffffffff')


def channel_name():
    return f'rollover-test-{uuid.uuid4().hex}'


def wait_for(predicate, timeout=2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


# -- live virtual bus -------------------------------------------------------------------------
def test_virtual_bus_callback_thread_decodes():
    ch = channel_name()
    decoder = J1939Decoder(DBC)
    values, frames = [], []
    lock = threading.Lock()

    def on_frame(stamp_ns, arbitration_id, data, is_extended):
        with lock:
            frames.append((stamp_ns, arbitration_id, data, is_extended))
            values.extend(decoder.decode(stamp_ns, arbitration_id, data, is_extended))

    with CanFrameSource.from_bus('virtual', ch) as source, \
            can.Bus(interface='virtual', channel=ch) as tx:
        assert source.is_live and source.description == f'virtual:{ch}'
        source.start(on_frame)
        assert source.running
        t0 = time.time_ns()
        tx.send(can.Message(arbitration_id=SSI2_ID_SA_1C, data=SSI2_ROLL_M5, is_extended_id=True))
        tx.send(can.Message(arbitration_id=CCVS1_ID_SA_00, data=CCVS1_36KMH,
                            is_extended_id=True))
        tx.send(can.Message(arbitration_id=0x123, data=b'\x01\x02', is_extended_id=False))
        tx.send(can.Message(is_error_frame=True, arbitration_id=0x20000080, is_extended_id=True))
        tx.send(can.Message(is_remote_frame=True, arbitration_id=0x7FF, is_extended_id=False))
        assert wait_for(lambda: len(frames) == 3 and source.counters['remote_frames'] == 1)
        t1 = time.time_ns()
    assert not source.running
    with lock:
        assert [f[1:] for f in frames] == [(SSI2_ID_SA_1C, SSI2_ROLL_M5, True),
                                           (CCVS1_ID_SA_00, CCVS1_36KMH, True),
                                           (0x123, b'\x01\x02', False)]
        stamps = [f[0] for f in frames]
        assert all(t0 - 1_000_000 <= s <= t1 + 1_000_000 for s in stamps)
        assert stamps == sorted(stamps)
        got = {(v.source, v.quantity): v for v in values}
    assert got[('SSI2', 'roll')].value == pytest.approx(-5.0 * DEG, abs=1e-9)
    assert got[('SSI2', 'roll')].source_address == 0x1C
    assert got[('SSI2', 'pitch')].value == pytest.approx(-3.0 * DEG, abs=1e-9)
    assert got[('CCVS1', 'wheel_speed')].value == pytest.approx(10.0, abs=1e-12)
    assert decoder.counters['non_extended'] == 1
    assert source.counters == {'frames': 3, 'error_frames': 1, 'remote_frames': 1,
                               'callback_errors': 0}


def test_virtual_bus_iterator_and_other_channels_are_separate():
    ch = channel_name()
    with CanFrameSource.from_bus('virtual', ch) as source, \
            can.Bus(interface='virtual', channel=ch) as tx, \
            can.Bus(interface='virtual', channel=channel_name()) as other:
        other.send(can.Message(arbitration_id=0x1, data=b'\x00', is_extended_id=True))
        for i in range(3):
            tx.send(can.Message(arbitration_id=SSI2_ID_SA_1C, data=bytes([i] * 8),
                                is_extended_id=True))
        got = list(itertools.islice(iter(source), 3))
    assert [f.data for f in got] == [bytes([i] * 8) for i in range(3)]
    assert all(isinstance(f, CanFrame) and f.is_extended for f in got)
    with pytest.raises(CanSourceError, match='closed'):
        iter(source)


def test_callback_errors_are_counted_and_reading_goes_on():
    ch = channel_name()
    seen = []

    def flaky(stamp_ns, arbitration_id, data, is_extended):
        seen.append(data)
        if data == b'\x01':
            raise RuntimeError('boom')

    with CanFrameSource.from_bus('virtual', ch) as source, \
            can.Bus(interface='virtual', channel=ch) as tx:
        source.start(flaky)
        for b in (b'\x00', b'\x01', b'\x02'):
            tx.send(can.Message(arbitration_id=0x10, data=b, is_extended_id=True))
        assert wait_for(lambda: len(seen) == 3)
        assert source.counters['callback_errors'] == 1
        with pytest.raises(RuntimeError):
            source.start(flaky)
    source.close()  # twice is fine


def test_open_errors_name_the_source(tmp_path):
    with pytest.raises(CanSourceError, match="interface='no-such-if' channel='chan7'") as err:
        CanFrameSource.from_bus('no-such-if', 'chan7')
    assert err.value.interface == 'no-such-if' and err.value.channel == 'chan7'
    missing = tmp_path / 'missing.log'
    with pytest.raises(CanSourceError, match='missing.log') as err:
        CanFrameSource.from_log(missing)
    assert err.value.path == str(missing)
    odd = tmp_path / 'frames.xyz'
    odd.write_text('nothing\n')
    with pytest.raises(CanSourceError, match='frames.xyz'):
        CanFrameSource.from_log(odd)
    with pytest.raises(CanSourceError):
        CanFrameSource()
    with pytest.raises(CanSourceError):
        CanFrameSource(interface='virtual', path=odd)
    with pytest.raises(CanSourceError, match='frames.xyz'):
        CanLogWriter(tmp_path / 'frames.xyz')


# -- logs ------------------------------------------------------------------------------------
FRAMES = [
    CanFrame(1_700_000_000_123_456_000, SSI2_ID_SA_1C, SSI2_ROLL_M5, True),
    CanFrame(1_700_000_000_133_457_000, CCVS1_ID_SA_00, CCVS1_36KMH, True),
    CanFrame(1_700_000_000_143_458_000, 0x123, b'\x01\x02', False),
    CanFrame(1_700_000_001_500_000_000, SSI2_ID_SA_1C, SSI2_ROLL_M5, True),
]


def test_candump_log_written_by_logger_reads_back_in_order(tmp_path):
    path = tmp_path / 'raw' / 'can.log'
    assert write_log(path, FRAMES) == 4
    lines = path.read_text().splitlines()
    # candump -l format: (seconds.micros) channel ID#DATA
    assert lines[0].split()[:3] == ['(1700000000.123456)', 'can0', '0CF0291C#00807E00807A1100']
    assert lines[2].split()[2] == '123#0102'
    with CanFrameSource.from_log(path) as source:
        assert not source.is_live
        back = list(source)
    assert back == FRAMES
    decoder = J1939Decoder(DBC)
    values = decoder.decode_many(back)
    assert [(v.stamp_ns, v.source, v.quantity) for v in values] == [
        (FRAMES[0].stamp_ns, 'SSI2', 'pitch'), (FRAMES[0].stamp_ns, 'SSI2', 'roll'),
        (FRAMES[1].stamp_ns, 'CCVS1', 'wheel_speed'),
        (FRAMES[3].stamp_ns, 'SSI2', 'pitch'), (FRAMES[3].stamp_ns, 'SSI2', 'roll')]


def test_asc_written_by_logger_reads_back_in_order(tmp_path):
    path = tmp_path / 'can.asc'
    with CanLogWriter(path) as writer:
        for frame in FRAMES:
            writer.write(*frame)
        assert writer.frames_written == 4
    text = path.read_text()
    assert 'Begin Triggerblock' in text and 'CF0291Cx' in text
    assert list(read_log(path)) == FRAMES          # absolute stamps, exact to the microsecond
    relative = list(read_log(path, asc_relative=True))
    assert [f[1:] for f in relative] == [f[1:] for f in FRAMES]
    # relative to the measurement start, which is frame 0 (its microsecond)
    assert [f.stamp_ns for f in relative] == [f.stamp_ns - FRAMES[0].stamp_ns for f in FRAMES]


def test_hand_written_candump_with_error_and_remote_frames(tmp_path):
    path = tmp_path / 'field.log'
    path.write_text(
        '(1700000100.000000) can0 0CF02980#00807E00807A1100\n'
        '(1700000100.000500) can0 20000080#0000000000000000\n'     # error frame (CAN_ERR_FLAG)
        '(1700000100.001000) can0 123#R\n'                          # remote frame
        '(1700000100.010000) can0 18FEF117#FF0024FFFFFFFFFF\n')
    with CanFrameSource.from_log(path) as source:
        frames = list(source)
        assert source.counters == {'frames': 2, 'error_frames': 1, 'remote_frames': 1,
                                   'callback_errors': 0, 'lines': 4, 'bad_lines': 0, 'long_lines': 0,
                                   'bad_timestamps': 0, 'timestamp_outliers': 0, 'other_lines': 0}
    assert [(f.stamp_ns, f.arbitration_id) for f in frames] == [
        (1_700_000_100_000_000_000, 0x0CF02980), (1_700_000_100_010_000_000, 0x18FEF117)]
    values = J1939Decoder(DBC).decode_many(frames)
    assert [(v.quantity, v.source_address) for v in values] == [
        ('pitch', 0x80), ('roll', 0x80), ('wheel_speed', 0x17)]


def test_log_replay_thread_realtime_and_fast(tmp_path):
    path = tmp_path / 'timed.log'
    frames = [CanFrame(1_000_000_000 + i * 200_000_000, 0x0CF02980, SSI2_ROLL_M5, True)
              for i in range(4)]                   # 600 ms from first to last
    write_log(path, frames)
    # Pacing is checked by its lower bound (a paced replay cannot be early); the upper bounds
    # are loose so a loaded machine does not fail the test.
    for realtime, rate, low, high in ((True, 1.0, 0.57, 5.0), (True, 2.0, 0.28, 5.0),
                                      (False, 1.0, 0.0, 0.5)):
        got, ended = [], threading.Event()
        with CanFrameSource.from_log(path, realtime=realtime, rate=rate) as source:
            t0 = time.perf_counter()
            source.start(lambda *f: got.append(f), on_end=ended.set)
            assert source.join(10.0)
            elapsed = time.perf_counter() - t0
        assert ended.is_set()
        assert [g[0] for g in got] == [f.stamp_ns for f in frames]
        assert low <= elapsed < high, (realtime, rate, elapsed)


def test_realtime_replay_close_interrupts_long_gap(tmp_path):
    path = tmp_path / 'gap.log'
    write_log(path, [CanFrame(0, 0x1, b'\x00', True), CanFrame(3_000_000_000, 0x1, b'\x01', True)])
    got = []
    source = CanFrameSource.from_log(path, realtime=True)
    source.start(lambda *f: got.append(f))
    assert wait_for(lambda: len(got) == 1)
    t0 = time.perf_counter()
    source.close()
    assert time.perf_counter() - t0 < 2.0          # not the 3 s gap
    assert len(got) == 1


def test_live_source_recorded_to_log(tmp_path):
    ch = channel_name()
    path = tmp_path / 'live.log'
    with CanLogWriter(path) as writer, CanFrameSource.from_bus('virtual', ch) as source, \
            can.Bus(interface='virtual', channel=ch) as tx:
        source.start(writer.write)
        tx.send(can.Message(arbitration_id=SSI2_ID_SA_1C, data=SSI2_ROLL_M5, is_extended_id=True))
        assert wait_for(lambda: writer.frames_written == 1)
    back = list(read_log(path))
    assert [(f.arbitration_id, f.data, f.is_extended) for f in back] == [
        (SSI2_ID_SA_1C, SSI2_ROLL_M5, True)]
    assert abs(back[0].stamp_ns - time.time_ns()) < 5_000_000_000
