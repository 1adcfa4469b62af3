"""/rollover/state (rollover_monitor_msgs/RolloverState): the built interface, its bytes in bags,
the set rate and the level-change rule through the running node, level and stop that never
disagree, and the deadline a consumer sees missed when the monitor falls silent."""
import math
import time
from pathlib import Path

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message, serialize_message

from rollover_monitor import topics
from rollover_monitor.recordings import bagmsg
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.messages import message_class, state_qos, to_message
from rollover_monitor.ros.testing import Harness, unique
from rollover_monitor.state_definition import DEFINITION, STATE_TYPE

ROOT = Path(__file__).resolve().parent.parent
DT = 0.005
NO_CAN = {'can.enabled': False, 'inputs.require_speed': False, 'blackbox.enabled': False}


def state_fields(level=3, reasons=('static margin 3.1 deg', 'time to rollover 0.90 s')):
    return {'header': {'stamp': {'sec': 1_700_000_123, 'nanosec': 450_000_000}, 'frame_id': 'base_link'},
            'level': level, 'level_name': Level(level).name, 'reasons': list(reasons),
            'stop_request': level >= 3, 'max_speed_m_s': 0.0, 'static_margin_deg': 3.1, 'energy_margin_j': -12.5,
            'time_to_rollover_s': math.inf, 'rops_energy_j': 1937.0, 'rops_energy_ratio': 0.967,
            'rops_rating_j': 2004.0, 'tilt_deg': 45.8, 'side': 'right', 'continuous_rolling': False,
            'roll_rad': 0.79, 'roll_std_rad': 0.004, 'pitch_rad': -0.02, 'pitch_std_rad': 0.005,
            'roll_rate_rad_s': 0.31, 'speed_m_s': 0.0, 'yaw_rate_rad_s': -0.05}


def test_definition_in_the_package_is_the_interface_file():
    assert DEFINITION == (ROOT / 'msgs' / 'rollover_monitor_msgs' / 'msg' / 'RolloverState.msg').read_text()


def test_bag_bytes_and_rclpy_bytes_read_the_same():
    """The replay packs the state by hand; the rosidl-built type (rclpy) reads those bytes back
    to the same message, and rosbags reads rclpy's bytes to the same fields (CDR padding bytes
    are left uninitialised by rclpy, so bytes are compared through the readers)."""
    cls = message_class(STATE_TYPE)
    for fields in (state_fields(), state_fields(0, ()), state_fields(4, ('imu silent 0.12 s',))):
        fields['header']['frame_id'] = 'chassis' if fields['level'] == 0 else 'base_link'
        expected = to_message(STATE_TYPE, fields)
        ours = bagmsg.serialize(STATE_TYPE, fields)
        assert ours == bagmsg.serialize(STATE_TYPE, fields, fast=False)      # rosbags' own serialiser
        assert deserialize_message(ours, cls) == expected
        back = bagmsg.deserialize(serialize_message(expected), STATE_TYPE)
        assert back.header.frame_id == fields['header']['frame_id'] and back.header.stamp.sec == 1_700_000_123
        for name, value in fields.items():
            if name != 'header':
                got = getattr(back, name)
                assert (list(got) if name == 'reasons' else got) == value, name


def run(h, seconds, roll=0.0):
    stamps = []
    for _ in range(int(round(seconds / DT))):
        h.advance(DT)
        stamps.append(h.publish_imu(roll, stamp_ns=h.sim_ns).header.stamp)
    return [s.sec * 1_000_000_000 + s.nanosec for s in stamps]


def test_state_at_the_set_rate_and_at_once_on_a_level_change(context):
    """Sim time: 200 Hz IMU, output_rate_hz 50: one state per 20 ms grid slot, stamped with an
    IMU stamp; a level change goes out at once; level and stop are latched and agree."""
    h = Harness(context, {**NO_CAN, 'output_rate_hz': 50.0}, sim_time=True)
    try:
        stamps = run(h, 2.0, roll=math.radians(46.0))           # DANGER (2.9 deg of static margin)
        h.spin_for(0.05)
        states = [rx.msg for rx in h.received[topics.STATE]]
        changes = [(a.level, b.level) for a, b in zip(states, states[1:]) if a.level != b.level]
        assert Level.DANGER in {s.level for s in states} and changes
        # 2 s of IMU at 50 Hz, plus the start-up state and one per level change
        assert 100 <= len(states) <= 101 + len(changes), len(states)
        imu_stamps = set(stamps)
        got = [s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec for s in states]
        assert sum(g in imu_stamps for g in got) >= len(got) - 1       # the first may be a tick's
        for s in states:
            assert s.stop_request == (s.level in (Level.DANGER, Level.SENSOR_FAULT))
            assert s.level_name == Level(s.level).name
        levels = [rx.msg.data for rx in h.received[topics.LEVEL]]
        stops = [rx.msg.data for rx in h.received[topics.STOP]]
        assert len(levels) == len(stops) == 1 + len(changes)           # latched, on change only
        assert levels[-1] == states[-1].level == Level.DANGER and stops[-1] is True
        assert [b for _a, b in changes] == levels[1:]
        # the change into DANGER is published by the IMU sample that caused it, off the grid
        into = next(i for i, s in enumerate(states) if s.level == Level.DANGER)
        assert states[into].reasons and 'static margin' in ' '.join(states[into].reasons)
        assert states[into].rops_rating_j > 0 and math.isfinite(states[into].roll_std_rad)
    finally:
        h.close()


def test_a_consumer_sees_the_deadline_missed_when_the_monitor_stops(context):
    """The consumer asks for the node's deadline; a node that stops publishing (here: its
    executor is no longer spun, as when it hangs) raises 'requested deadline missed' there."""
    h = Harness(context, {**NO_CAN, 'output_deadline_s': 0.1}, sim_time=False, record=(topics.STATE,))
    consumer = None
    ex = None
    try:
        consumer = rclpy.create_node(unique('consumer'), context=context)
        missed = []
        got = []
        consumer.create_subscription(message_class(STATE_TYPE), topics.STATE, got.append, state_qos(0.1),
                                     event_callbacks=SubscriptionEventCallbacks(
                                         deadline=lambda info: missed.append(info.total_count)))
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(consumer)
        end = time.monotonic() + 10.0
        while not got and time.monotonic() < end:          # the node runs: states arrive
            h.publish_imu(0.0)
            h.spin_for(DT)
            ex.spin_once(timeout_sec=0.001)
        assert got, 'no state received'
        n_before = len(missed)
        end = time.monotonic() + 10.0
        while len(missed) == n_before and time.monotonic() < end:   # the node no longer runs
            ex.spin_once(timeout_sec=0.01)
        assert len(missed) > n_before and missed[-1] >= 1
    finally:
        if ex is not None:
            ex.shutdown()
        if consumer is not None:
            consumer.destroy_node()
        h.close()
