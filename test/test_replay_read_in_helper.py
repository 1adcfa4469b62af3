"""Replay with the input bag read in the helper process (recordings.output_process, ``source``):
the replay's process never reads the bag (every output file byte-identical to a replay in one
process: test_replay_output_process.py); a truncated bag, corrupt data the
reader stops on and a conversion that fails stop both at the same message with the same error and
the same files; the collector's thresholds are the caller's again afterwards."""
import gc
import os
import shutil

import pytest

from rollover_monitor import conversions, topics
from rollover_monitor.recordings import bag as bag_mod
from rollover_monitor.recordings import bagmsg, output_process
from rollover_monitor.recordings.errors import DamagedRecordingError
from rollover_monitor.recordings.replay import replay

from bag_files import files, no_helper_left  # noqa: I100 - the tests' own helpers



def _only_in_helper(monkeypatch, owner, name, action=None):
    """Patch owner.<name>: in this process it fails the test (the bag must not be read here); in the
    forked helper, `action(call number)` runs before each call."""
    parent = os.getpid()
    real = getattr(owner, name)
    calls = [0]

    def patched(*a, **k):
        if os.getpid() == parent:
            raise AssertionError(f'{name} called in the replay\'s process')
        calls[0] += 1
        if action is not None:
            action(calls[0])
        return real(*a, **k)
    monkeypatch.setattr(owner, name, patched)
    monkeypatch.setattr(output_process, 'start_method', lambda: 'fork')     # the helper inherits the patch


def _both(bag_path, tractor, out, calls=None, **kw):
    """(error text or None, summary, files, helper figures) of the replay reading here and of the
    one reading in the helper, both into `out` (the error names the output directory); `calls`:
    a patch's call counters, zeroed before each replay (the forked helper starts from the parent's)."""
    results = []
    for wp in (False, True):
        for k in (calls or {}):
            calls[k] = 0
        try:
            res = replay(bag_path, out, tractor=tractor, writer_process=wp, names={'bag': 'rh'}, **kw)
            results.append((None, res.summary, files(out), res.helper))
        except DamagedRecordingError as exc:
            results.append((str(exc), exc.result.summary, files(out), exc.result.helper))
    assert no_helper_left()
    return results



@pytest.fixture(scope='module')
def bag(mixed_bag):
    return mixed_bag


def test_the_replays_process_does_not_read_the_bag(bag, module_tractor, tmp_path, monkeypatch):
    ref = replay(bag, tmp_path / 'ref', tractor=module_tractor, writer_process=False)
    _only_in_helper(monkeypatch, bag_mod.BagReader, 'messages')
    _only_in_helper(monkeypatch, bagmsg, 'imu_fields_of_cdr')
    res = replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=True)
    assert res.summary == ref.summary
    assert no_helper_left()


def test_black_box_and_can_log_replays_read_here(bag, module_tractor, tmp_path):
    """The black box keeps the recording's bytes and a CAN log is merged here: those replays read
    the bag in their own process (the helper only writes)."""
    res = replay(bag, tmp_path / 'bb', tractor=module_tractor, writer_process=True, blackbox=True)
    assert 'read_s' not in res.helper and res.summary['blackbox']
    res = replay(bag, tmp_path / 'can', tractor=module_tractor, writer_process=True, can_frames=iter([]),
                 can_name='empty.log')
    assert 'read_s' not in res.helper
    assert no_helper_left()


def test_truncated_bag_stops_both_at_the_same_message(bag, module_tractor, tmp_path):
    cut = tmp_path / 'cut'
    shutil.copytree(bag, cut)
    f = next(cut.glob('*.mcap'))
    data = f.read_bytes()
    f.write_bytes(data[:len(data) * 2 // 3])
    here, helper = _both(cut, module_tractor, tmp_path / 'out')
    assert here[0] is not None and 'damaged mcap' in here[0]
    assert helper[0] == here[0] and helper[1] == here[1] and helper[2] == here[2]
    assert here[1]['truncated'] is True and 0 < here[1]['recording']['messages_replayed']
    assert 'read_s' in helper[3]


def test_corrupt_data_where_the_helper_reads_stops_both_at_the_same_message(bag, module_tractor, tmp_path,
                                                                           monkeypatch):
    """The IMU bytes reader fails on the 700th IMU message (corrupt bytes that look intact)."""
    real = bagmsg.imu_fields_of_cdr
    calls = {'imu': 0}

    def failing(raw):
        calls['imu'] += 1
        if calls['imu'] == 700:
            raise ValueError('garbage in an intact-looking chunk')
        return real(raw)
    monkeypatch.setattr(bagmsg, 'imu_fields_of_cdr', failing)
    monkeypatch.setattr(output_process, 'start_method', lambda: 'fork')     # the helper inherits the patch
    here, helper = _both(bag, module_tractor, tmp_path / 'out', calls)
    assert 'corrupt data after' in here[0] and '(ValueError: garbage in an intact-looking chunk)' in here[0]
    assert helper[0] == here[0] and helper[1] == here[1] and helper[2] == here[2]
    assert here[1]['counts']['/imu/data']['messages'] == 699


def test_a_failed_conversion_stops_both_at_the_same_message(bag, module_tractor, tmp_path, monkeypatch):
    """The CAN slope conversion fails on its 20th message: kept in the output bag and counted, then
    the replay stops as at corrupt data."""
    real = conversions.input_measurements
    calls = {'slope': 0}

    def failing(kind, msg):
        if kind == 'slope':
            calls['slope'] += 1
            if calls['slope'] == 20:
                raise OverflowError('a value out of range')
        return real(kind, msg)
    monkeypatch.setattr(conversions, 'input_measurements', failing)
    monkeypatch.setattr(output_process, 'start_method', lambda: 'fork')
    here, helper = _both(bag, module_tractor, tmp_path / 'out', calls)
    assert 'corrupt data after' in here[0] and '(OverflowError: a value out of range)' in here[0]
    assert helper[0] == here[0] and helper[1] == here[1] and helper[2] == here[2]
    assert here[1]['counts'][topics.CAN_SLOPE]['messages'] == 20


def test_the_collectors_thresholds_are_restored(bag, module_tractor, tmp_path, monkeypatch):
    before = gc.get_threshold()
    seen = []
    real = conversions.imu_sample

    def spy(msg):
        seen.append(gc.get_threshold()[0])
        return real(msg)
    monkeypatch.setattr(conversions, 'imu_sample', spy)
    monkeypatch.setattr(bagmsg, 'imu_fields_of_cdr', lambda raw: None)      # every IMU message through rosbags
    replay(bag, tmp_path / 'out', tractor=module_tractor, writer_process=False)
    assert seen and min(seen) >= 20_000
    assert gc.get_threshold() == before
    monkeypatch.setattr(conversions, 'imu_sample', lambda msg: 1 / 0)
    with pytest.raises(DamagedRecordingError):
        replay(bag, tmp_path / 'out2', tractor=module_tractor, writer_process=False)
    assert gc.get_threshold() == before
