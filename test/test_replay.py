"""Replay: a bag the test writes itself (mcap and sqlite3) through the monitor; levels, counts,
output bag, report PNGs, determinism, remapping, CAN-log merge, the serialisers."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from rollover_monitor import topics
from rollover_monitor.recordings import bagmsg, synthetic
from rollover_monitor.recordings.bag import BagReader, parse_remap
from rollover_monitor.recordings.errors import MissingTopicError, RemapError
from rollover_monitor.recordings.replay import replay
from rollover_monitor.risk.levels import Level

TIP_SEQUENCE = [('SENSOR_FAULT', 'OK'), ('OK', 'CAUTION'), ('CAUTION', 'WARNING'), ('WARNING', 'DANGER')]
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def read_all(bag):
    with AnyReader([Path(bag)], default_typestore=bagmsg.typestore()) as r:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]


@pytest.fixture(scope='module')
def tip_bags(tmp_path_factory):
    base = tmp_path_factory.mktemp('tip')
    msgs = synthetic.tip_messages()
    return {s: synthetic.write_bag(base / f'tip_{s}', msgs, storage=s) for s in ('mcap', 'sqlite3')}, len(msgs)


@pytest.fixture(scope='module')
def tip_replay(tip_bags, tmp_path_factory, request):
    tractor = request.getfixturevalue('module_tractor')
    bags, _ = tip_bags
    out = {}
    for storage, bag in bags.items():
        d = tmp_path_factory.mktemp(f'out_{storage}')
        out[storage] = (replay(bag, d, tractor=tractor, storage=storage), d)
    return out


@pytest.fixture(scope='module')
def module_tractor():
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.tractor import load_tractor
    return load_tractor(default_tractor_file())


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_tip_levels_and_counts(tip_replay, tip_bags, storage):
    result, out = tip_replay[storage]
    sm = result.summary
    assert sm['complete'] and not sm['truncated']
    assert sm['recording']['storage'] == storage
    assert [(c['from'], c['to']) for c in sm['levels']['changes']] == TIP_SEQUENCE
    times = [c['t_s'] for c in sm['levels']['changes']]
    assert times == sorted(times) and 3.0 < times[1] < times[2] < times[3] < 10.0
    assert sm['levels']['max'] == 'DANGER' and sm['levels']['first_danger_s'] == pytest.approx(times[3])
    assert sm['extremes']['min_static_margin_deg']['value'] < 4.0
    c = sm['counts']
    assert c['/imu/data']['messages'] == 1000 and c['/imu/data']['processed'] == 1000
    assert c['/can/slope']['messages'] == 100 and c['/can/wheel_speed']['messages'] == 200
    for topic in c.values():
        assert topic['messages'] == topic['processed'] + topic['rejected']
    assert sm['inputs_accounted'] and sm['out_of_order']['count'] == 0
    assert result.summary['recording']['messages_replayed'] == tip_bags[1]


def test_summary_extremes_carry_exact_stamps(tip_replay):
    """Stamps near 1.7e18 ns do not fit a float64 exactly (a 256 ns step): the report's series
    keeps them as integers, so each extreme names the stamp of an IMU sample (or of a clock tick)."""
    imu = {f['header']['stamp']['sec'] * 1_000_000_000 + f['header']['stamp']['nanosec']
           for topic, _t, _log, f in synthetic.tip_messages() if topic == topics.IMU}
    assert min(imu) > 2 ** 53            # beyond float64's integers
    for storage, (result, _out) in tip_replay.items():
        extremes = result.summary['extremes']
        assert extremes
        for name, e in extremes.items():
            if e is None:
                continue
            assert e['stamp_ns'] in imu or e['stamp_ns'] % 20_000_000 == 0, (storage, name, e)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_output_bag_has_inputs_and_every_output_topic(tip_replay, tip_bags, storage):
    result, out = tip_replay[storage]
    bag = out / 'output_bag'
    assert list(bag.glob('*.mcap' if storage == 'mcap' else '*.db3'))
    msgs = read_all(bag)
    by_topic = {}
    for topic, msgtype, _t, _raw in msgs:
        by_topic.setdefault(topic, []).append(msgtype)
    for topic, msgtype in topics.OUTPUT_TOPICS.items():
        assert topic in by_topic, topic
        assert set(by_topic[topic]) == {msgtype}
    # inputs copied byte for byte
    src = [m for m in read_all(tip_bags[0][storage])]
    copied = [m for m in msgs if m[0] in topics.INPUT_TOPICS]
    assert sorted(src) == sorted(copied)
    # the state at output_rate_hz (50 Hz over 10 s of IMU) plus one per level change; level and
    # stop once at the start and on every change
    n_changes = len(result.summary['levels']['changes'])
    n_state = len(by_topic[topics.STATE])
    assert 500 <= n_state <= 501 + n_changes
    assert len(by_topic[topics.LEVEL]) == len(by_topic[topics.STOP]) == 1 + n_changes
    assert result.summary['outputs'][topics.STATE] == n_state
    # diagnostics: every 1 s of recording time plus one per level change
    n_diag = len(by_topic[topics.DIAGNOSTICS])
    assert 10 <= n_diag <= 11 + n_changes
    # the level topic carries the levels of the summary, and each state agrees with the level and
    # stop published with it
    levels = [bagmsg.deserialize(raw, mt).data for tp, mt, _t, raw in msgs if tp == topics.LEVEL]
    assert levels[0] == 4 and levels[-1] == 3
    assert [lv for lv in levels[1:]] == [getattr(Level, c['to']) for c in result.summary['levels']['changes']]
    latched, last_t, last_state = {}, None, None
    for tp, _mt, t, m in [(tp, mt, t, bagmsg.deserialize(raw, mt)) for tp, mt, t, raw in msgs] + [(None, None, None, None)]:
        if t != last_t and last_state is not None:
            # after every step: the latched level and stop say what the step's last state says
            assert (latched[topics.LEVEL], latched[topics.STOP]) == (last_state.level, last_state.stop_request)
        last_t = t
        if tp in (topics.LEVEL, topics.STOP):
            latched[tp] = m.data
        elif tp == topics.STATE:
            assert m.stop_request == (m.level in (Level.DANGER, Level.SENSOR_FAULT))
            assert m.level_name == Level(m.level).name
            last_state = m


def test_report_pngs_are_real_images(tip_replay):
    import matplotlib.image as mpimg
    result, out = tip_replay['mcap']
    pngs = sorted((out / 'report').glob('*.png'))
    names = {p.name for p in pngs}
    assert {'overview.png', 'roll_slope.png', 'margins.png', 'time_to_rollover.png', 'rops_energy.png',
            'levels.png'} <= names
    for p in pngs:
        assert p.read_bytes()[:8] == PNG_SIGNATURE
        img = mpimg.imread(p)
        h, w = img.shape[:2]
        assert w >= 800 and h >= 300, (p.name, img.shape)
        rgb = img[..., :3]
        assert float(rgb.var()) > 1e-3, p.name           # not blank
        assert float((rgb < 0.5).mean()) > 0.005, p.name   # there are lines and text on it
    assert result.summary['report'][0] == 'report/overview.png'
    assert (out / 'summary.txt').read_text().startswith('replay of ')


def test_two_replays_are_identical(tip_bags, module_tractor, tmp_path):
    bag = tip_bags[0]['mcap']
    a = replay(bag, tmp_path / 'a', tractor=module_tractor, names={'bag': 'tip'})
    b = replay(bag, tmp_path / 'b', tractor=module_tractor, names={'bag': 'tip'})
    assert (tmp_path / 'a' / 'summary.json').read_bytes() == (tmp_path / 'b' / 'summary.json').read_bytes()
    assert read_all(tmp_path / 'a' / 'output_bag') == read_all(tmp_path / 'b' / 'output_bag')
    assert a.summary == b.summary
    json.loads((tmp_path / 'a' / 'summary.json').read_text())     # valid JSON (no NaN)
    # a replay into an existing output directory replaces the earlier outputs
    c = replay(bag, tmp_path / 'a', tractor=module_tractor, names={'bag': 'tip'})
    assert c.summary == a.summary


def test_remap_and_missing_imu_lists_topics(tmp_path, module_tractor):
    msgs = [(('/xsens/imu' if t == topics.IMU else t), mt, s, f) for t, mt, s, f in synthetic.tip_messages(3.0)]
    bag = synthetic.write_bag(tmp_path / 'xsens', msgs)
    with pytest.raises(MissingTopicError) as exc:
        replay(bag, tmp_path / 'o1', tractor=module_tractor)
    text = str(exc.value)
    assert '/xsens/imu (sensor_msgs/msg/Imu, 300 msgs)' in text and '/can/slope' in text
    assert '--remap /xsens/imu=/imu/data' in text
    assert exc.value.present['/xsens/imu'] == 'sensor_msgs/msg/Imu'
    res = replay(bag, tmp_path / 'o2', tractor=module_tractor, remap=parse_remap(['/xsens/imu=/imu/data']))
    assert res.summary['counts']['/imu/data']['messages'] == 300
    assert res.summary['recording']['topics']['/imu/data']['recorded_as'] == '/xsens/imu'
    with pytest.raises(RemapError):
        parse_remap(['imu=/imu/data'])


def test_can_log_frames_are_merged_by_stamp(tmp_path, module_tractor):
    """Raw CAN frames (what --can reads from a candump log) feed the CAN inputs; the bag's own /can/*
    topics are then only passed through."""
    from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
    msgs = synthetic.tip_messages(10.0)
    bag = synthetic.write_bag(tmp_path / 'bag', msgs)
    frames = []
    for i in range(100):
        s = synthetic.T0_NS + i * 100_000_000 + 3_000_000
        roll, _ = synthetic.roll_profile((s - synthetic.T0_NS) * 1e-9)
        frames.append((s, *encode_ssi2(roll, 0.0), True))
    for i in range(200):
        s = synthetic.T0_NS + i * 50_000_000 + 7_000_000
        frames.append((s, *encode_wbsd(1.0), True))
    frames.append((synthetic.T0_NS + 5_000_000_000, 0x123, b'\x00' * 8, False))   # 11-bit: ignored
    frames.sort()
    res = replay(bag, tmp_path / 'out', tractor=module_tractor, can_frames=iter(frames), can_name='test.log')
    sm = res.summary
    can = sm['can']
    assert can['frames'] == 301 and can['decoder']['non_extended'] == 1
    assert can['topics']['/can/slope']['messages'] == 100 == can['topics']['/can/slope']['processed']
    assert can['topics']['/can/wheel_speed']['messages'] == 200
    assert sm['counts']['/can/slope']['role'] == 'passed through'
    assert sm['counts']['/can/slope']['passed_through'] == 100
    assert [(c['from'], c['to']) for c in sm['levels']['changes']] == TIP_SEQUENCE
    out = read_all(tmp_path / 'out' / 'output_bag')
    assert sum(1 for m in out if m[0] == topics.CAN_SLOPE) == 100     # decoded from the log
    assert sum(1 for m in out if m[0] == '/recorded' + topics.CAN_SLOPE) == 100   # the bag's own, renamed


def test_fast_serialisers_match_rosbags():
    strings = ['', 'a', 'ab', 'abc', 'abcd', 'grüße', 'x' * 37]
    cases = [('std_msgs/msg/Float64', {'data': v}) for v in (0.0, -1.5, math.inf, 1e300)]
    cases += [('std_msgs/msg/UInt8', {'data': v}) for v in (0, 4, 255)]
    cases += [('std_msgs/msg/Bool', {'data': v}) for v in (True, False)]
    cases += [('geometry_msgs/msg/Vector3Stamped', {'header': {'stamp': {'sec': 12, 'nanosec': 999}, 'frame_id': f},
                                                    'vector': {'x': 1.0, 'y': -2.0, 'z': 3.5}}) for f in strings]
    cases += [('geometry_msgs/msg/TwistStamped', {'header': {'stamp': {'sec': -3, 'nanosec': 7}, 'frame_id': f},
                                                  'twist': {'linear': {'x': 2.5, 'y': math.nan, 'z': 0.0},
                                                            'angular': {'x': -1.0, 'y': 0.0, 'z': 1e-300}}})
              for f in strings]
    cases.append(('geometry_msgs/msg/TwistStamped', {}))
    for a in strings:
        for b in strings[:4]:
            st = {'level': 2, 'name': a, 'message': b, 'hardware_id': a + b,
                  'values': [{'key': k, 'value': a} for k in strings[:5]]}
            cases.append(('diagnostic_msgs/msg/DiagnosticStatus', st))
            cases.append(('diagnostic_msgs/msg/DiagnosticArray',
                          {'header': {'stamp': {'sec': 1, 'nanosec': 2}, 'frame_id': b}, 'status': [st, {'level': 1}]}))
    for msgtype, fields in cases:
        assert bagmsg.serialize(msgtype, fields) == bagmsg.serialize(msgtype, fields, fast=False), (msgtype, fields)
    nan = bagmsg.serialize('std_msgs/msg/Float64', {'data': math.nan})
    assert math.isnan(bagmsg.deserialize(nan, 'std_msgs/msg/Float64').data)


def _same_sample(a, b):
    assert a.stamp_ns == b.stamp_ns
    for x, y in ((a.gyro, b.gyro), (a.accel, b.accel)):                # bit for bit, NaN too
        assert type(x) is type(y) is list and np.array(x).tobytes() == np.array(y).tobytes(), (x, y)
    for x, y in ((a.gyro_cov, b.gyro_cov), (a.accel_cov, b.accel_cov)):
        assert x is y or (isinstance(x, np.ndarray) and np.array_equal(x, y, equal_nan=True)), (x, y)


def test_imu_read_from_its_bytes_equals_rosbags():
    """The replay reads sensor_msgs/Imu straight from its CDR bytes: the same sample and frame as
    rosbags' deserialiser + conversions.imu_sample, or None (then rosbags reads it) for any
    byte layout it does not take."""
    from rollover_monitor import conversions
    imu = 'sensor_msgs/msg/Imu'
    covs = [[0.0] * 9, [-1.0] + [0.0] * 8, [math.nan] * 9, [1e-4, 0, 0, 0, 2e-4, 0, 0, 0, 3e-4],
            [1.0, 2.0, 3.0, 2.0, 5.0, 6.0, 3.0, 6.0, math.inf]]
    checked = 0
    for frame in ('', 'i', 'im', 'imu', 'imu_', 'imu_l', 'imu_li', 'imu_lin', 'imu_link', 'grüße', 'x' * 37):
        for k, cov in enumerate(covs):
            fields = {'header': {'stamp': {'sec': 1_700_000_000 + k, 'nanosec': 999_999_999 - k}, 'frame_id': frame},
                      'orientation': {'w': 1.0}, 'angular_velocity': {'x': 0.01 * k, 'y': -0.5, 'z': math.nan},
                      'angular_velocity_covariance': cov, 'linear_acceleration': {'x': 0.1, 'y': 1.5, 'z': 9.8},
                      'linear_acceleration_covariance': covs[-1 - k]}
            raw = bagmsg.serialize(imu, fields)
            msg = bagmsg.deserialize(raw, imu)
            sample, frame_id = bagmsg.imu_sample_of_cdr(raw)
            assert frame_id == msg.header.frame_id == frame
            _same_sample(sample, conversions.imu_sample(msg))
            checked += 1
    assert checked == 55
    raw = bagmsg.serialize(imu, {'header': {'stamp': {'sec': 3, 'nanosec': 4}, 'frame_id': 'imu'}})
    assert bagmsg.imu_sample_of_cdr(raw) is not None
    assert bagmsg.imu_sample_of_cdr(raw[:-8]) is None                  # too short
    assert bagmsg.imu_sample_of_cdr(raw + bytes(8)) is None            # longer than one message
    assert bagmsg.imu_sample_of_cdr(b'\x00\x00' + raw[2:]) is None     # big-endian header
    unterminated = raw[:19] + b'x' + raw[20:]                          # the frame_id's NUL overwritten
    assert bagmsg.imu_sample_of_cdr(unterminated) is None
    bad_utf8 = raw[:16] + b'\xff' + raw[17:]
    assert bagmsg.imu_sample_of_cdr(bad_utf8) is None
    with pytest.raises(Exception):
        bagmsg.deserialize(bad_utf8, imu)                              # and rosbags refuses it
    for length in (0, 2 ** 31):                                        # a string length no message has
        assert bagmsg.imu_sample_of_cdr(raw[:12] + length.to_bytes(4, 'little') + raw[16:]) is None


def test_imu_read_from_its_bytes_on_the_recordings(tip_bags):
    """Every IMU message of a recording the tests write, read both ways."""
    bags, _ = tip_bags
    n = 0
    for bag in bags.values():
        with BagReader(bag) as r:
            for m in r.messages():
                if m.msgtype == 'sensor_msgs/msg/Imu':
                    sample, frame_id = bagmsg.imu_sample_of_cdr(m.raw)
                    msg = r.deserialize(m.raw, m.msgtype)
                    assert frame_id == msg.header.frame_id
                    _same_sample(sample, conversions_imu(msg))
                    n += 1
    assert n > 1000


SWAPPED_IMU = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
"""


def _imu_bag_of_its_own_type(path, definition, n=600):
    """A bag of a tractor standing on 5 deg whose /imu/data carries `definition` as
    sensor_msgs/msg/Imu (the bag's own version of the type: the same bytes per message)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    ts = get_typestore(Stores.EMPTY)
    ts.register({k: v for k, v in bagmsg.typestore().fielddefs.items() if k != 'sensor_msgs/msg/Imu'})
    ts.register(get_types_from_msg(definition, 'sensor_msgs/msg/Imu'))
    T = ts.types
    g, roll = synthetic.G, math.radians(5.0)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(topics.IMU, 'sensor_msgs/msg/Imu', typestore=ts)
        for i in range(n):
            t = synthetic.T0_NS + i * 10_000_000
            msg = T['sensor_msgs/msg/Imu'](
                header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=t // 10 ** 9, nanosec=t % 10 ** 9),
                                                frame_id='imu_link'),
                orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.array([-1.0] + [0.0] * 8),
                linear_acceleration=T['geometry_msgs/msg/Vector3'](x=0.0, y=g * math.sin(roll), z=g * math.cos(roll)),
                linear_acceleration_covariance=np.zeros(9),
                angular_velocity=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9))
            w.write(conn, t, ts.serialize_cdr(msg, 'sensor_msgs/msg/Imu'))
    return path


def test_a_bag_with_its_own_imu_definition_is_read_by_rosbags(tmp_path, module_tractor, monkeypatch):
    """rosbags decodes with the definitions stored in the bag: when the bag's sensor_msgs/Imu is
    not the one the byte reading assumes (here the two vectors swapped: same size, other meaning),
    every IMU message goes to rosbags, and the monitor sees the bag's meaning."""
    bag = _imu_bag_of_its_own_type(tmp_path / 'swapped', SWAPPED_IMU)
    normal = synthetic.write_bag(tmp_path / 'normal', synthetic.tip_messages(2.0))
    with BagReader(bag) as r:
        assert not r.decodes_like_default('sensor_msgs/msg/Imu')
        assert r.decodes_like_default('std_msgs/msg/Header')
    with BagReader(normal) as r:
        assert r.decodes_like_default('sensor_msgs/msg/Imu')
    res = replay(bag, tmp_path / 'out', tractor=module_tractor, names={'bag': 'b'})
    imu = res.summary['counts'][topics.IMU]
    assert imu['processed'] == 600 and imu['rejected'] == 0
    last = [m for m in read_all(tmp_path / 'out' / 'output_bag') if m[0] == topics.STATE][-1]
    state = bagmsg.deserialize(last[3], last[1])
    assert math.degrees(state.roll_rad) == pytest.approx(5.0, abs=0.5)       # the bag's meaning of the fields
    monkeypatch.setattr(bagmsg, 'imu_fields_of_cdr', lambda raw: None)     # rosbags for every message
    ref = replay(bag, tmp_path / 'ref', tractor=module_tractor, names={'bag': 'b'})
    assert ref.summary == res.summary
    assert (tmp_path / 'out' / 'summary.json').read_bytes() == (tmp_path / 'ref' / 'summary.json').read_bytes()


def test_an_imu_layout_the_byte_reading_declines_is_still_fed(tmp_path, module_tractor):
    """IMU bytes with the padding rosbags allows after a message (1-3 bytes): not the plain layout,
    so rosbags reads them, and the monitor processes them like the others."""
    msgs = synthetic.tip_messages(3.0)
    raw_msgs = []
    for i, (topic, msgtype, t, fields) in enumerate(msgs):
        raw = bagmsg.serialize(msgtype, fields)
        if topic == topics.IMU and i % 3 == 0:
            raw += b'\x00\x00\x00'
            assert bagmsg.imu_fields_of_cdr(raw) is None and bagmsg.deserialize(raw, msgtype) is not None
        raw_msgs.append((topic, msgtype, t, raw))
    bag = synthetic.write_bag(tmp_path / 'padded', raw_msgs)
    res = replay(bag, tmp_path / 'out', tractor=module_tractor)
    imu = res.summary['counts'][topics.IMU]
    assert imu['messages'] == sum(1 for m in msgs if m[0] == topics.IMU)
    assert imu['rejected'] == 0 and imu['processed'] == imu['messages']


def conversions_imu(msg):
    from rollover_monitor import conversions
    return conversions.imu_sample(msg)


def test_plain_measurements_equal_those_of_the_built_message():
    """A CAN log's decoded values are fed without building the message: the same measurements."""
    from rollover_monitor import conversions
    from rollover_monitor.can.decode import CanValue
    values = [CanValue(st, q, v, 'test', 0) for st in (1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789)
              for q, v in (('roll', 0.25), ('pitch', -0.125), ('wheel_speed', 3.5), ('ground_speed', -0.75),
                           ('ground_speed', math.inf))]
    values += [CanValue(5_000_000_000, 'roll', math.nan, 'test', 0), CanValue(6_000_000_000, 'pitch', 0.5, 'test', 0)]
    n = 0
    for topic, msgtype, _st, fields in conversions.can_value_messages(values, 'base_link'):
        kind = conversions.TOPIC_KINDS[topic]
        built = conversions.input_measurements(kind, bagmsg.build(msgtype, fields))
        plain = conversions.plain_measurements(kind, fields)
        assert [(m.stamp_ns, m.quantity, np.float64(m.value).tobytes(), m.variance) for m in plain] == \
            [(m.stamp_ns, m.quantity, np.float64(m.value).tobytes(), m.variance) for m in built]
        n += 1
    assert n == 18                       # per stamp: one slope (roll and pitch), three speeds; two slopes alone


def test_builder_fills_defaults_and_nests():
    imu = bagmsg.build('sensor_msgs/msg/Imu', {'header': {'stamp': {'sec': 3}}, 'linear_acceleration': {'z': 9.8}})
    assert imu.header.stamp.sec == 3 and imu.header.frame_id == '' and imu.linear_acceleration.z == 9.8
    assert isinstance(imu.orientation_covariance, np.ndarray) and imu.orientation_covariance.shape == (9,)
    raw = bagmsg.serialize('sensor_msgs/msg/Imu', {'header': {'stamp': {'sec': 3, 'nanosec': 7}}})
    assert bagmsg.header_stamp_ns(raw) == 3_000_000_007
    moved = bagmsg.with_header_stamp(raw, 10_000_000_001)
    assert bagmsg.deserialize(moved, 'sensor_msgs/msg/Imu').header.stamp.sec == 10
    assert bagmsg.has_header('sensor_msgs/msg/Imu') and not bagmsg.has_header('std_msgs/msg/Float64')


def test_cli_replay_with_params_tractor_and_sqlite3_output(tip_bags, tmp_path, capsys):
    from rollover_monitor import cli
    root = Path(__file__).resolve().parent.parent
    out = tmp_path / 'o'
    rc = cli.main(['replay', str(tip_bags[0]['mcap']), '--params', str(root / 'config' / 'monitor.yaml'),
                   '--tractor', str(root / 'config' / 'thesis_tractor.yaml'), '--out', str(out),
                   '--storage', 'sqlite3', '--blackbox'])
    stdout = capsys.readouterr().out
    assert rc == 0 and 'max level: DANGER' in stdout and 'black box' in stdout
    sm = json.loads((out / 'summary.json').read_text())
    assert sm['settings']['params'].endswith('config/monitor.yaml')
    assert sm['settings']['tractor_file'].endswith('thesis_tractor.yaml')
    assert list((out / 'output_bag').glob('*.db3')) and sm['blackbox']
