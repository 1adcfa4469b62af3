"""Black box: ring buffer by stamp, bags written around triggers and read back with rosbags."""
import math
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from rollover_monitor import topics
from rollover_monitor.recordings import bagmsg, synthetic
from rollover_monitor.recordings.blackbox import BlackBox, should_trigger, stamp_label
from rollover_monitor.recordings.replay import replay
from rollover_monitor.risk.levels import Level

T0 = synthetic.T0_NS
S = 1_000_000_000
FLOAT_TOPIC = '/test/value'      # any std_msgs/Float64 topic beside the IMU


def feed(bb, t_from_s, t_to_s, rate=100, on_step=None):
    """IMU + a Float64 per step, stamps on a 1/rate grid."""
    n0, n1 = int(t_from_s * rate), int(t_to_s * rate)
    for i in range(n0, n1):
        s = T0 + i * S // rate
        raw = bagmsg.serialize('sensor_msgs/msg/Imu', synthetic.imu_fields(s, (0, 0, 0), (0, 0, 9.8)))
        bb.add(topics.IMU, 'sensor_msgs/msg/Imu', s, raw)
        bb.add(FLOAT_TOPIC, 'std_msgs/msg/Float64', s, bagmsg.serialize('std_msgs/msg/Float64', {'data': i}))
        if on_step:
            on_step(i, s)


def read(bag):
    with AnyReader([Path(bag)], default_typestore=bagmsg.typestore()) as r:
        msgs = [(c.topic, t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages()]
    meta = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return msgs, meta.get('custom_data') or {}


def test_one_event_pre_and_post(tmp_path):
    bb = BlackBox(2.0, 1.0, tmp_path / 'bb')
    feed(bb, 0, 10.0)
    assert not bb.written and len(bb.buffer) <= 2 * 201          # ring buffer bounded by pre_s
    bb.trigger(T0 + 10 * S, 'WARNING')
    feed(bb, 10.0, 11.0)
    assert not bb.written                                        # still inside the post window
    feed(bb, 11.0, 11.05)
    assert len(bb.written) == 1
    path = bb.written[0]
    assert path.name == f'blackbox_{stamp_label(T0 + 10 * S)}_WARNING' and path.name.startswith('blackbox_20231114T')
    msgs, custom = read(path)
    stamps = [t for _tp, t, _m in msgs]
    assert min(stamps) == T0 + 8 * S and max(stamps) == T0 + 11 * S
    imu = [m for tp, _t, m in msgs if tp == topics.IMU]
    assert len(imu) == 301 and {tp for tp, _t, _m in msgs} == {topics.IMU, FLOAT_TOPIC}
    assert custom['blackbox.reasons'] == 'WARNING' and custom['blackbox.trigger_ns'] == str(T0 + 10 * S)
    assert imu[0].header.stamp.sec == (T0 + 8 * S) // S


def test_overlapping_triggers_extend_the_window(tmp_path):
    bb = BlackBox(1.0, 1.0, tmp_path / 'bb')
    feed(bb, 0, 5.0)
    bb.trigger(T0 + 5 * S, 'WARNING')
    feed(bb, 5.0, 5.5)
    bb.trigger(T0 + 5_500_000_000, 'DANGER')
    feed(bb, 5.5, 8.0)
    assert len(bb.written) == 1
    msgs, custom = read(bb.written[0])
    stamps = [t for _tp, t, _m in msgs]
    assert min(stamps) == T0 + 4 * S and max(stamps) == T0 + 6_500_000_000
    assert custom['blackbox.reasons'] == 'WARNING; DANGER'
    assert bb.written[0].name.endswith('_WARNING_DANGER')


def test_separate_events_and_flush(tmp_path):
    bb = BlackBox(1.0, 0.5, tmp_path / 'bb', storage='sqlite3')
    feed(bb, 0, 3.0)
    bb.trigger(T0 + 3 * S, 'WARNING')
    feed(bb, 3.0, 6.0)
    bb.trigger(T0 + 6 * S, 'DANGER static margin 3.1 deg')
    feed(bb, 6.0, 6.2)
    assert len(bb.written) == 1 and bb.active
    written = bb.flush()                                         # shutdown: write what it has
    assert len(written) == 2 and not bb.active
    assert written[1].name.endswith('_DANGER_static_margin_3_1_deg')
    assert list(written[1].glob('*.db3'))
    msgs, _ = read(written[1])
    stamps = [t for _tp, t, _m in msgs]
    assert min(stamps) == T0 + 5 * S and max(stamps) == T0 + 6_190_000_000
    # the second event's pre-history came through the first one's window
    first, _ = read(written[0])
    assert max(t for _tp, t, _m in first) == T0 + 3_500_000_000


def test_memory_bound_and_split(tmp_path):
    bb = BlackBox(100.0, 100.0, tmp_path / 'bb', max_messages=500)
    feed(bb, 0, 5.0)
    assert len(bb.buffer) == 500 and bb.dropped == 500
    bb.trigger(T0 + 5 * S, 'WARNING')
    feed(bb, 5.0, 10.0)
    assert len(bb.written) >= 2 and bb.written[1].name.endswith('_part1')
    bb.flush()
    total = sum(len(read(p)[0]) for p in bb.written)
    assert total == 500 + 1000                                   # nothing inside the event is lost


def test_background_writer(tmp_path):
    bb = BlackBox(0.5, 0.5, tmp_path / 'bb', background=True)
    feed(bb, 0, 2.0)
    bb.trigger(T0 + 2 * S, 'WARNING')
    feed(bb, 2.0, 3.0)
    paths = bb.flush()
    assert len(paths) == 1 and not bb.errors
    assert len(read(paths[0])[0]) == 2 * 101


def test_should_trigger():
    assert should_trigger(Level.OK, Level.WARNING) and should_trigger(Level.CAUTION, Level.DANGER)
    assert should_trigger(Level.WARNING, Level.DANGER)
    assert not should_trigger(Level.DANGER, Level.WARNING)        # falling
    assert not should_trigger(Level.OK, Level.CAUTION)
    assert not should_trigger(None, Level.SENSOR_FAULT)           # start-up fault
    assert should_trigger(Level.OK, Level.SENSOR_FAULT)           # a sensor lost while running
    assert should_trigger(Level.SENSOR_FAULT, Level.WARNING)
    assert not should_trigger(Level.WARNING, Level.WARNING)
    with pytest.raises(ValueError):
        BlackBox(-1, 1, '/tmp/x')


def test_replay_writes_black_boxes(tmp_path):
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.settings import defaults
    from rollover_monitor.tractor import load_tractor
    bag = synthetic.write_bag(tmp_path / 'tip', synthetic.tip_messages(10.0))
    values = dict(defaults(), **{'blackbox.pre_s': 2.0, 'blackbox.post_s': 2.0})
    res = replay(bag, tmp_path / 'out', tractor=load_tractor(default_tractor_file()), values=values, blackbox=True)
    boxes = res.summary['blackbox']
    assert len(boxes) == 1 and boxes[0].startswith('blackbox/blackbox_') and 'WARNING' in boxes[0]
    msgs, custom = read(tmp_path / 'out' / boxes[0])
    got = {tp for tp, _t, _m in msgs}
    assert {topics.IMU, topics.CAN_SLOPE, topics.LEVEL, topics.STATE} <= got
    warning_at = next(c['stamp_ns'] for c in res.summary['levels']['changes'] if c['to'] == 'WARNING')
    assert min(t for _tp, t, _m in msgs) >= warning_at - 2 * S
    assert 'DANGER' in custom['blackbox.reasons']                 # DANGER came within the post window
    levels = [m.data for tp, _t, m in msgs if tp == topics.LEVEL]
    assert int(Level.WARNING) in levels and int(Level.DANGER) in levels
    assert not math.isnan(float(custom['blackbox.trigger_ns']))
