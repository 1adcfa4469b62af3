"""Replay of bad recordings: nothing is lost (input = processed + rejected), unknown topics pass
through, out-of-order stamps are reported, a truncated bag is replayed up to the damage and ends
with a one-line error (exit 2), a missing IMU topic names the topics present."""
import json
import math
import shutil
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from rollover_monitor import cli, topics
from rollover_monitor.recordings import bagmsg, synthetic
from rollover_monitor.recordings.errors import (BagOpenError, DamagedRecordingError, RecordingError,
                                                TopicTypeError)
from rollover_monitor.recordings.replay import replay

G = synthetic.G
T0 = synthetic.T0_NS
HITCH_DEF = 'float64 height\nbool raised\n'


@pytest.fixture(scope='module')
def tractor():
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.tractor import load_tractor
    return load_tractor(default_tractor_file())


def _imu(s, accel=(0.0, 0.0, G)):
    return (topics.IMU, topics.INPUT_TOPICS[topics.IMU], s, synthetic.imu_fields(s, (0, 0, 0), accel))


def bad_messages():
    """8 s of a tractor standing on 5 deg, with injected faults. Returns (messages, expectations)."""
    msgs = synthetic.tip_messages(8.0, profile=lambda t: (math.radians(5.0), 0.0))
    imu = [m for m in msgs if m[0] == topics.IMU]
    other = [m for m in msgs if m[0] != topics.IMU]
    # a 1.5 s IMU gap from 5.0 s to 6.5 s
    imu = [m for m in imu if not (T0 + 5_000_000_000 <= m[2] < T0 + 6_500_000_000)]
    out = list(imu)
    out.append(_imu(T0 + 1_000_000_000 + 2_500_000, (math.nan, 0.0, G)))            # NaN IMU
    out.append(_imu(T0 + 2_000_000_000 + 2_500_000, (0.0, 0.0, 1e6)))               # saturated
    s = T0 + 3_000_000_000 + 2_500_000
    back = _imu(s - 1_000_000_000)
    out.append((back[0], back[1], s, back[3]))                                         # stamp 1 s backwards
    out.append((topics.IMU, topics.INPUT_TOPICS[topics.IMU], T0 + 4_002_500_000, b'\x00\x01\x00\x00garbage'))
    s = T0 + 2_500_000_000 + 1_000_000
    nan_slope = synthetic.slope_fields(s, math.nan, math.nan)
    other.append((topics.CAN_SLOPE, topics.INPUT_TOPICS[topics.CAN_SLOPE], s, nan_slope))
    for i in range(5):                                                               # unknown topic, known type
        s = T0 + i * 1_000_000_000 + 500_000_000
        other.append(('/operator/note', 'std_msgs/msg/String', s, {'data': f'note {i}'}))
    for i in range(10):                                                              # a type Jazzy does not know
        s = T0 + i * 700_000_000 + 100_000
        other.append(('/hitch', 'tractor_msgs/msg/Hitch', s, {'height': 0.1 * i, 'raised': bool(i % 2)}))
    for i in range(3):                                                               # recorded monitor output
        s = T0 + i * 1_000_000_000
        other.append((topics.LEVEL, 'std_msgs/msg/UInt8', s, {'data': 0}))
    out += other
    out.sort(key=lambda m: m[2])
    return out


@pytest.fixture(scope='module')
def bad_bag(tmp_path_factory):
    base = tmp_path_factory.mktemp('bad')
    msgs = bad_messages()
    return synthetic.write_bag(base / 'bad', msgs, extra_types={'tractor_msgs/msg/Hitch': HITCH_DEF}), msgs


@pytest.fixture(scope='module')
def bad_replay(bad_bag, tractor, tmp_path_factory):
    out = tmp_path_factory.mktemp('bad_out')
    return replay(bad_bag[0], out, tractor=tractor), out


def test_nothing_is_lost(bad_replay, bad_bag):
    res, _ = bad_replay
    sm = res.summary
    c = sm['counts']
    n_imu = sum(1 for m in bad_bag[1] if m[0] == topics.IMU)
    imu = c['/imu/data']
    assert imu['messages'] == n_imu == imu['processed'] + imu['rejected']
    assert imu['rejected_reasons'].get('invalid', 0) >= 2          # NaN and saturated
    assert imu['rejected_reasons'].get('undecodable') == 1
    slope = c['/can/slope']
    assert slope['messages'] == 81 == slope['processed'] + slope['rejected']
    assert slope['rejected_reasons']['invalid'] == 1      # (and what the filter refused after its clock reset)
    for topic in c.values():
        if topic['role'] == 'input':
            assert topic['messages'] == topic['processed'] + topic['rejected']
    assert sm['inputs_accounted'] is True
    assert sum(c[t]['messages'] for t in c) == sm['recording']['messages_replayed'] == len(bad_bag[1])


def test_bad_input_read_in_the_helper_gives_the_same_outputs(bad_bag, tractor, tmp_path):
    """NaN and saturated readings, an undecodable message, an out-of-order stamp and passed-through
    topics, read by the replay's helper process (a long replay's path): the same summary and the
    same files as read here."""
    from bag_files import files, no_helper_left
    out = {}
    for wp in (False, True):
        res = replay(bad_bag[0], tmp_path / 'out', tractor=tractor, writer_process=wp, names={'bag': 'bad'})
        out[wp] = (res.summary, files(tmp_path / 'out'), res.helper)
    assert no_helper_left()
    assert 'read_s' in out[True][2]
    assert out[True][0]['counts']['/imu/data']['rejected_reasons'].get('undecodable') == 1
    assert out[True][0] == out[False][0]
    assert [n for n in out[False][1] if out[False][1][n] != out[True][1].get(n)] == []


def test_out_of_order_and_resets_reported(bad_replay):
    sm = bad_replay[0].summary
    ooo = sm['out_of_order']
    assert ooo['count'] == 1 and sm['counts']['/imu/data']['out_of_order'] == 1
    ex = ooo['examples'][0]
    assert ex['topic'] == '/imu/data' and ex['step_s'] == pytest.approx(-1.0, abs=0.02)
    fr = sm['filter_resets']
    # the backwards stamp is refused before the filter: no reset
    assert fr['time_backwards'] == 0
    assert sm['counts']['/imu/data']['rejected_reasons'].get('stamp_not_advancing') == 1
    assert 'out-of-order stamps: 1' in bad_replay[0].text


def test_imu_gap_is_a_sensor_fault_on_the_tick_grid(bad_replay):
    changes = bad_replay[0].summary['levels']['changes']
    into_fault = [c for c in changes if c['to'] == 'SENSOR_FAULT']
    assert into_fault, changes
    gap = [c for c in into_fault if 5.0 < c['t_s'] < 5.3]
    assert gap and gap[0]['source'] == 'tick'
    # last IMU sample before the gap at 4.99 s; timeout 0.1 s; ticks every 20 ms
    assert gap[0]['t_s'] == pytest.approx(5.10, abs=0.021)
    assert any('imu silent' in r for r in gap[0]['reasons'])
    back = [c for c in changes if c['from'] == 'SENSOR_FAULT' and c['t_s'] > 6.4]
    assert back, changes


def test_unknown_topics_pass_through(bad_replay, bad_bag):
    res, out = bad_replay
    c = res.summary['counts']
    assert c['/operator/note'] == {'type': 'std_msgs/msg/String', 'source': 'bag', 'role': 'passed through',
                                   'messages': 5, 'passed_through': 5}
    assert c['/hitch']['passed_through'] == 10
    assert c[topics.LEVEL]['written_as'] == '/recorded/rollover/level'
    with AnyReader([out / 'output_bag'], default_typestore=bagmsg.typestore()) as r:
        conns = {x.topic: x for x in r.connections}
        assert conns['/hitch'].msgtype == 'tractor_msgs/msg/Hitch' and 'float64 height' in conns['/hitch'].msgdef.data
        got = {t: [] for t in ('/operator/note', '/hitch', '/recorded/rollover/level')}
        for conn, t, raw in r.messages(connections=[conns[k] for k in got]):
            got[conn.topic].append((t, bytes(raw)))
        hitch = [r.deserialize(raw, 'tractor_msgs/msg/Hitch') for _t, raw in got['/hitch']]
    src = {t: [(m[2], bagmsg.serialize(m[1], m[3])) for m in bad_bag[1] if m[0] == t] for t in ('/operator/note',)}
    assert got['/operator/note'] == src['/operator/note']
    assert [round(h.height, 3) for h in hitch] == [round(0.1 * i, 3) for i in range(10)]
    assert len(got['/recorded/rollover/level']) == 3


def test_truncated_mcap_replays_up_to_the_damage(bad_bag, tmp_path, capsys):
    bag = tmp_path / 'cut'
    shutil.copytree(bad_bag[0], bag)
    f = next(bag.glob('*.mcap'))
    data = f.read_bytes()
    f.write_bytes(data[:len(data) // 2])
    out = tmp_path / 'out'
    rc = cli.main(['replay', str(bag), '--out', str(out), '--quiet'])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and 'damaged mcap' in lines[0] and 'truncated' in lines[0], err
    sm = json.loads((out / 'summary.json').read_text())
    assert sm['complete'] is False and sm['truncated'] is True and 'damaged mcap' in sm['error']
    n = sm['recording']['messages_replayed']
    assert 0 < n < len(bad_bag[1])
    assert sm['recording']['read_by'].startswith('salvage')
    for topic in sm['counts'].values():
        if topic['role'] == 'input':
            assert topic['messages'] == topic['processed'] + topic['rejected']
    # the partial outputs are usable
    with AnyReader([out / 'output_bag'], default_typestore=bagmsg.typestore()) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
    assert counts['/imu/data'] == sm['counts']['/imu/data']['messages'] > 0
    assert counts[topics.LEVEL] > 0
    assert (out / 'report' / 'overview.png').is_file() and (out / 'summary.txt').read_text()


def test_truncated_mcap_raises_with_result(bad_bag, tmp_path, tractor):
    bag = tmp_path / 'cut.mcap'
    data = next(Path(bad_bag[0]).glob('*.mcap')).read_bytes()
    bag.write_bytes(data[:int(len(data) * 0.7)])
    with pytest.raises(DamagedRecordingError) as exc:
        replay(bag, tmp_path / 'out', tractor=tractor)
    assert isinstance(exc.value, RecordingError)
    assert exc.value.result.summary['truncated'] is True
    assert exc.value.offset is not None


def test_mcap_without_footer_but_complete_data_is_replayed(bad_bag, tmp_path, tractor):
    bag = tmp_path / 'nofooter.mcap'
    data = next(Path(bad_bag[0]).glob('*.mcap')).read_bytes()
    bag.write_bytes(data[:-37])          # the footer record and the closing magic
    res = replay(bag, tmp_path / 'out', tractor=tractor)
    assert res.summary['complete'] and res.summary['recording']['messages_replayed'] == len(bad_bag[1])


def test_truncated_sqlite3_is_a_clear_error(tmp_path, capsys):
    bag = synthetic.write_bag(tmp_path / 'db', synthetic.tip_messages(3.0), storage='sqlite3')
    f = next(Path(bag).glob('*.db3'))
    data = f.read_bytes()
    f.write_bytes(data[:len(data) // 2])
    rc = cli.main(['replay', str(bag), '--out', str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and 'cannot open the sqlite3 bag' in err[0] and 'malformed' in err[0]


def test_missing_imu_topic_lists_the_topics(tmp_path, capsys):
    msgs = [m for m in synthetic.tip_messages(2.0) if m[0] != topics.IMU]
    bag = synthetic.write_bag(tmp_path / 'noimu', msgs)
    rc = cli.main(['replay', str(bag), '--out', str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert 'no /imu/data' in err[0] and '/can/slope (geometry_msgs/msg/Vector3Stamped, 20 msgs)' in err[0]
    assert '/can/wheel_speed' in err[0]


def test_wrong_type_and_missing_bag(tmp_path, tractor):
    msgs = [(topics.IMU, 'std_msgs/msg/String', T0, {'data': 'x'})]
    bag = synthetic.write_bag(tmp_path / 'wrong', msgs)
    with pytest.raises(TopicTypeError, match='std_msgs/msg/String'):
        replay(bag, tmp_path / 'out', tractor=tractor)
    with pytest.raises(BagOpenError, match='no such bag'):
        replay(tmp_path / 'nothing', tmp_path / 'out', tractor=tractor)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagOpenError, match='not a rosbag2 bag'):
        replay(tmp_path / 'empty', tmp_path / 'out', tractor=tractor)


def test_cli_errors_are_one_line(tmp_path, capsys):
    bag = synthetic.write_bag(tmp_path / 'ok', synthetic.tip_messages(1.0))
    for argv, needle in ((['replay', str(bag), '--out', str(tmp_path / 'o'), '--remap', 'imu'], 'remap rule'),
                         (['replay', str(bag), '--out', str(tmp_path / 'o'), '--can', str(tmp_path / 'no.log')],
                          'CAN log not found')):
        rc = cli.main(argv + ['--quiet'])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and needle in err[0], err


def test_salvage_of_a_cut_compressed_mcap_gives_the_intact_chunks(tmp_path):
    from rollover_monitor.recordings.bag import BagReader, BagWriter
    msgs = synthetic.tip_messages(60.0, imu_rate=200.0)
    w = BagWriter(tmp_path / 'z', 'mcap', compress=True)
    for topic, msgtype, t, fields in msgs:
        w.write(topic, msgtype, t, bagmsg.serialize(msgtype, fields))
    w.close()
    full = [(m.topic, m.log_ns, m.raw) for m in BagReader(tmp_path / 'z').messages()]
    f = next((tmp_path / 'z').glob('*.mcap'))
    data = f.read_bytes()
    f.write_bytes(data[:len(data) * 6 // 10])
    reader = BagReader(tmp_path / 'z')
    assert reader.damaged and reader.topics['/imu/data'].count > 0
    got = []
    with pytest.raises(DamagedRecordingError, match='runs past the end of the file'):
        for m in reader.messages():
            got.append((m.topic, m.log_ns, m.raw))
    assert 0 < len(got) < len(full) and got == full[:len(got)]


def _checksum_chunks_and_corrupt(mcap: Path, corrupt_chunk: int) -> int:
    """Give every (uncompressed) chunk its CRC, as recorders such as ros2 bag do, then flip bytes
    inside chunk number `corrupt_chunk` (1-based). Returns the number of chunks."""
    import struct
    import zlib
    from rollover_monitor.recordings.mcap_salvage import MAGIC
    b = bytearray(mcap.read_bytes())
    off, n = len(MAGIC), 0
    while off < len(b):
        op, length = struct.unpack_from('<BQ', b, off)
        if op == 0x06:                                  # chunk: start, end, usize, crc, compression, csize
            c = off + 9
            comp_len = struct.unpack_from('<I', b, c + 28)[0]
            csize = struct.unpack_from('<Q', b, c + 32 + comp_len)[0]
            data_at = c + 40 + comp_len
            struct.pack_into('<I', b, c + 24, zlib.crc32(bytes(b[data_at:data_at + csize])))
            n += 1
            if n == corrupt_chunk:
                for i in range(data_at + 100, data_at + 140):
                    b[i] ^= 0x5A
        if op in (0x0F, 0x02):
            break
        off += 9 + length
    mcap.write_bytes(bytes(b))
    return n


def test_corrupt_chunk_replays_up_to_the_damage(tmp_path, capsys):
    """Bytes flipped inside a checksummed chunk: the chunks before it are replayed, outputs are kept,
    the summary says truncated, and the command ends with one line and exit code 2."""
    bag = synthetic.write_bag(tmp_path / 'crc', synthetic.tip_messages(30.0))
    mcap = next(Path(bag).glob('*.mcap'))
    assert _checksum_chunks_and_corrupt(mcap, 2) >= 2
    rc = cli.main(['replay', str(bag), '--out', str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and 'checksum' in err[0].lower()
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['complete'] is False and summary['truncated'] is True
    assert (tmp_path / 'out' / 'report' / 'overview.png').is_file()
    assert summary['counts']['/imu/data']['messages'] > 1000          # the first chunk was replayed


# ---------------------------------------------------------------- hostile stamps
def _stamped(messages, header):
    """Messages with the header stamp of each input replaced by header(i, topic, stamp) -> (sec, nsec)."""
    import struct
    out = []
    for i, (topic, msgtype, s, fields) in enumerate(messages):
        raw = bytearray(bagmsg.serialize(msgtype, fields))
        struct.pack_into('<iI', raw, 4, *header(i, topic, s))
        out.append((topic, msgtype, s, bytes(raw)))
    return out


def _standing(duration_s=4.0):
    return synthetic.tip_messages(duration_s, profile=lambda t: (math.radians(5.0), 0.0))


def _same(i, topic, s):
    return s // 1_000_000_000, s % 1_000_000_000


STAMP_CASES = {
    # all stamps negative: a struct.error traceback on main
    'all-negative': (lambda i, t, s: (-(s // 1_000_000_000), 5), 'negative_stamp'),
    # every header zero (an unstamped driver): minutes on main
    'all-zero': (lambda i, t, s: (0, 0), 'zero_stamp'),
    # nanosec >= 1e9 on every 7th message: accepted on main
    'nanosec-1e9': (lambda i, t, s: (s // 1_000_000_000, 1_500_000_000) if i % 7 == 0 else _same(i, t, s), 'bad_stamp'),
    # one IMU message stamped 12 years ahead (2038): the tick loop took 113 s on main
    'one-far-future': (lambda i, t, s: (s // 1_000_000_000 + 400_000_000, 0) if i == 101 else _same(i, t, s),
                       'stamp_far_from_receive_time'),
}


@pytest.mark.parametrize('case', sorted(STAMP_CASES))
def test_unusable_stamps_are_rejected_counted_and_quick(case, tmp_path, tractor):
    import time
    header, reason = STAMP_CASES[case]
    msgs = _stamped(_standing(), header)
    bag = synthetic.write_bag(tmp_path / 'bag', msgs)
    cpu0 = time.process_time()
    res = replay(bag, tmp_path / 'out', tractor=tractor)
    cpu = time.process_time() - cpu0
    sm = res.summary
    assert sm['complete'] is True and sm['inputs_accounted'] is True
    rejected = sum(c['rejected_reasons'].get(reason, 0) for c in sm['counts'].values() if c['role'] == 'input')
    bad = sum(1 for i, m in enumerate(msgs) if header(i, m[0], m[2]) != _same(i, m[0], m[2]))
    assert rejected == bad > 0
    # the tick grid follows the recording (4 s / 20 ms), not the stamps
    assert 195 <= sm['ticks'] <= 205
    times = sm['levels']['time_in_level_s']
    assert all(v >= 0 for v in times.values()) and sum(times.values()) <= 4.0 + 1e-6
    assert cpu < 60          # CPU seconds, not wall time: main spent minutes stepping empty time
    with AnyReader([bag]) as r:           # the rejected inputs are kept in the output bag
        n_in = sum(1 for _ in r.messages())
    with AnyReader([tmp_path / 'out' / 'output_bag']) as r:
        kept = sum(1 for c, _, _ in r.messages() if c.topic in topics.INPUT_TOPICS)
    assert kept == n_in


def test_frozen_and_reversed_stamps_are_counted_and_add_no_time(tmp_path, tractor):
    frozen_from = 150

    def header(i, topic, s):
        if topic == topics.IMU and i > frozen_from:
            return (T0 + 1_000_000_000) // 1_000_000_000, 0      # a stuck driver re-sending 1.0 s
        return _same(i, topic, s)

    msgs = _stamped(_standing(), header)
    res = replay(synthetic.write_bag(tmp_path / 'bag', msgs), tmp_path / 'out', tractor=tractor)
    sm = res.summary
    stuck = sum(1 for i, m in enumerate(msgs) if m[0] == topics.IMU and i > frozen_from) - 1
    assert sm['counts']['/imu/data']['out_of_order'] >= stuck
    times = sm['levels']['time_in_level_s']
    assert all(v >= 0 for v in times.values())
    assert sum(times.values()) <= 4.0 + 1e-6


def test_diagnostics_schedule_does_not_step_through_empty_time(tractor):
    import time

    from rollover_monitor.monitor import Monitor
    from rollover_monitor.recordings.schedule import OutputSchedule
    from rollover_monitor.settings import build_settings, defaults
    mon = Monitor(tractor, build_settings(defaults()))
    sch = OutputSchedule(mon, 1.0)
    cpu0 = time.process_time()
    sch.after_tick(mon.tick(T0))
    far = T0 + 400_000_000 * 1_000_000_000 + 123
    sch.after_tick(mon.tick(far))
    assert sch.next_diag_ns == T0 + 400_000_001 * 1_000_000_000
    assert time.process_time() - cpu0 < 10


def test_sqlite_bag_with_its_topics_table_emptied_is_not_complete(tmp_path, capsys):
    import sqlite3
    bag = synthetic.write_bag(tmp_path / 'sq', _standing(2.0), storage='sqlite3')
    db = next(bag.glob('*.db3'))
    con = sqlite3.connect(db)
    total = con.execute('SELECT COUNT(*) FROM messages').fetchone()[0]
    con.execute('DELETE FROM topics')
    con.commit()
    con.close()
    code = cli.main(['replay', str(bag), '--out', str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err
    assert code == 2 and f'holds {total} messages, 0 could be read' in err
    sm = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert sm['complete'] is False


def test_mcap_data_area_corruption_that_loses_messages_is_not_complete(tmp_path, tractor):
    """Zeroed bytes inside an uncompressed chunk: rosbags skips the broken records silently."""
    bag = synthetic.write_bag(tmp_path / 'bag', _standing(3.0))
    mcap = next(bag.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 3000] = bytes(3000)
    mcap.write_bytes(bytes(data))
    with pytest.raises(DamagedRecordingError) as info:
        replay(bag, tmp_path / 'out', tractor=tractor)
    sm = info.value.result.summary
    assert sm['complete'] is False
    assert sm['recording']['messages_replayed'] < sm['recording']['messages_in_index']


# ---------------------------------------------------------------- params, output bag, split bags
def test_params_sections_merge_in_file_order_like_rcl(tmp_path):
    """'/**' and 'rollover_monitor:' both apply; the later section wins (rcl's rule, checked on a node)."""
    import subprocess
    import sys

    from rollover_monitor.settings import load_params_file
    wild = '/**:\n  ros__parameters:\n    hardware_id: wild\n    blackbox:\n      pre_s: 3.0\n'
    own = 'rollover_monitor:\n  ros__parameters:\n    hardware_id: own\n    diagnostics:\n      period_s: 0.5\n'
    for name, text, expected in (('wild_first', wild + own, 'own'), ('own_first', own + wild, 'wild')):
        path = tmp_path / f'{name}.yaml'
        path.write_text(text)
        replay_values = load_params_file(path)
        code = ('import json, sys, rclpy\nfrom rollover_monitor.ros.node import RolloverMonitorNode\n'
                'rclpy.init(args=sys.argv)\nn = RolloverMonitorNode()\nprint(json.dumps(n.values))\n'
                'n.destroy_node()\nrclpy.shutdown()\n')
        proc = subprocess.run([sys.executable, '-c', code, '--ros-args', '--params-file', str(path),
                               '-p', 'can.enabled:=false'], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr[-1500:]
        node_values = json.loads(proc.stdout.strip().splitlines()[-1])
        node_values['can.enabled'] = replay_values['can.enabled']        # set on the command line above
        assert replay_values['hardware_id'] == node_values['hardware_id'] == expected
        assert replay_values['blackbox.pre_s'] == node_values['blackbox.pre_s'] == 3.0
        assert replay_values['diagnostics.period_s'] == node_values['diagnostics.period_s'] == 0.5
        assert replay_values == node_values


def test_qos_overrides_are_refused_by_replay_and_node(tmp_path, capsys):
    import subprocess
    import sys
    path = tmp_path / 'qos.yaml'
    path.write_text('rollover_monitor:\n  ros__parameters:\n    qos_overrides:\n      /imu/data:\n'
                    '        subscription:\n          reliability: reliable\n')
    code = cli.main(['replay', str(ROOT_DEMO), '--params', str(path), '--out', str(tmp_path / 'o'), '--quiet'])
    err = capsys.readouterr().err
    assert code == 2 and 'QoS overrides are not supported' in err
    proc = subprocess.run([sys.executable, '-m', 'rollover_monitor.ros.node', '--ros-args', '--params-file',
                           str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'QoS overrides are not supported' in proc.stderr + proc.stdout


ROOT_DEMO = Path(__file__).resolve().parent.parent / 'bags' / 'demo'


def test_outputs_are_logged_at_or_after_their_input_with_offered_qos(tmp_path, tractor):
    msgs = synthetic.tip_messages(2.0)
    late = [(t, mt, s + 3_000_000, f) for t, mt, s, f in msgs]          # received 3 ms after the stamp
    res = replay(synthetic.write_bag(tmp_path / 'bag', late), tmp_path / 'out', tractor=tractor)
    assert res.complete
    with AnyReader([tmp_path / 'out' / 'output_bag']) as r:
        last_imu_log = None
        states = 0
        for conn, log_ns, raw in r.messages():
            if conn.topic == topics.IMU:
                last_imu_log = log_ns
            elif conn.topic == topics.STATE:
                assert last_imu_log is not None and log_ns >= last_imu_log
                states += 1
        assert states > 50          # 2 s at output_rate_hz = 50
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
    assert qos[topics.LEVEL][0].durability.name == 'TRANSIENT_LOCAL' and qos[topics.LEVEL][0].depth == 1
    assert qos[topics.IMU][0].reliability.name == 'BEST_EFFORT'
    assert qos[topics.DIAGNOSTICS][0].depth == 10


def _split_bag(tmp_path, damage_second=False):
    """A bag directory of two mcap files without metadata.yaml (a recorder stopped before writing it)."""
    msgs = synthetic.tip_messages(4.0)
    half = len(msgs) // 2
    a = synthetic.write_bag(tmp_path / 'a', msgs[:half])
    b = synthetic.write_bag(tmp_path / 'b', msgs[half:])
    bag = tmp_path / 'split'
    bag.mkdir()
    shutil.move(str(next(a.glob('*.mcap'))), bag / 'split_0.mcap')
    second = bag / 'split_1.mcap'
    shutil.move(str(next(b.glob('*.mcap'))), second)
    if damage_second:
        data = second.read_bytes()
        second.write_bytes(data[:200])
    return bag, msgs, half


def test_split_bag_is_read_across_all_its_files(tmp_path, tractor):
    bag, msgs, _ = _split_bag(tmp_path)
    res = replay(bag, tmp_path / 'out', tractor=tractor)
    assert res.complete and res.summary['recording']['messages_replayed'] == len(msgs)


def test_split_bag_with_a_damaged_later_file_is_reported(tmp_path, tractor):
    bag, msgs, half = _split_bag(tmp_path, damage_second=True)
    with pytest.raises(DamagedRecordingError) as info:
        replay(bag, tmp_path / 'out', tractor=tractor)
    assert 'split_1.mcap' in str(info.value)
    sm = info.value.result.summary
    assert sm['complete'] is False and sm['recording']['messages_replayed'] >= half
