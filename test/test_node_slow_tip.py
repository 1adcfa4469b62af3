"""Slow static tip on a slope, end to end through rclpy and a python-can virtual bus.

The IMU (200 Hz, /imu/data) reports a roll rising at 2 deg/s (REP-103: positive roll = right side
down; specific force f = (0, g sin(roll), g cos(roll)), see estimation/filter.py); the CAN bus
carries J1939 SSI2 (roll, pitch) and ISO 11783 WBSD (1 m/s) frames decoded by the node itself.
/rollover/level must go CAUTION -> WARNING -> DANGER, each before the static tipping angle of
the thesis tractor, atan(0.688 / 0.6) = 48.9 deg.
"""
import math
import time

import can
import pytest

from rollover_monitor import topics
from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.testing import Harness, unique

TIP_DEG = math.degrees(math.atan2(0.688, 0.6))
START_DEG, HOLD_S, RATE_DEG_S = 24.0, 1.0, 2.0


def roll_deg_at(t):
    return START_DEG if t < HOLD_S else START_DEG + RATE_DEG_S * (t - HOLD_S)


def test_slow_tip_raises_caution_warning_danger_before_tipping(context, tmp_path):
    assert TIP_DEG == pytest.approx(48.9, abs=0.05)
    channel = unique('rollover_slow_tip')
    record = tuple(topics.OUTPUT_TOPICS) + (topics.CAN_SLOPE, topics.CAN_WHEEL_SPEED)
    # The IMU is published in real time from this loop; a loaded machine can stall it for more
    # than the 0.1 s IMU timeout, which is tested on sim time in test_node_faults.py. Here the
    # timeouts are generous so the test checks the order of the warnings only.
    params = {'can.interface': 'virtual', 'can.channel': channel,
              'inputs.imu_timeout_s': 1.0, 'inputs.speed_timeout_s': 2.0,
              'blackbox.directory': str(tmp_path), 'blackbox.pre_s': 2.0, 'blackbox.post_s': 0.5}
    h = Harness(context, params, record=record)
    bus = can.Bus(interface='virtual', channel=channel)
    try:
        first_seen = {}          # level -> commanded roll (deg) when it was first received
        t0 = time.monotonic()
        next_imu = next_can = t0
        end_t = HOLD_S + (TIP_DEG + 1.0 - START_DEG) / RATE_DEG_S
        while True:
            now = time.monotonic()
            t = now - t0
            if t > end_t:
                break
            roll = math.radians(roll_deg_at(t))
            rate = 0.0 if t < HOLD_S else math.radians(RATE_DEG_S)
            if now >= next_can:
                for arb, data in (encode_ssi2(roll, 0.0), encode_wbsd(1.0)):
                    bus.send(can.Message(arbitration_id=arb, data=data, is_extended_id=True))
                next_can += 0.05
            if now >= next_imu:
                h.publish_imu(roll, roll_rate=rate, speed=1.0)
                next_imu += 0.005
            n = len(h.received[topics.STATE])
            h.spin_once()
            for rx in h.received[topics.STATE][n:]:
                first_seen.setdefault(rx.msg.level, roll_deg_at(time.monotonic() - t0))
            if Level.DANGER in first_seen:
                break
        seq = h.level_sequence()
        risk = []
        for lv in seq:                      # risk levels in order, a fault episode aside
            if lv != Level.SENSOR_FAULT and (not risk or risk[-1] != lv):
                risk.append(lv)
        assert risk[:4] == [Level.OK, Level.CAUTION, Level.WARNING, Level.DANGER], seq
        for lv in (Level.CAUTION, Level.WARNING, Level.DANGER):
            assert first_seen[lv] < TIP_DEG, (lv, first_seen)
        assert first_seen[Level.CAUTION] < first_seen[Level.WARNING] < first_seen[Level.DANGER]
        # the CAN values came through the node's decoder and were published for the bag
        assert h.node.can.counters()['values'] > 0
        slope = h.received[topics.CAN_SLOPE][-1].msg
        assert slope.vector.x == pytest.approx(math.radians(first_seen[Level.DANGER]), abs=math.radians(1.0))
        assert h.received[topics.CAN_WHEEL_SPEED][-1].msg.twist.linear.x == pytest.approx(1.0, abs=1e-3)
        assert h.node.monitor.counts()['slope']['processed'] > 0
        assert h.node.monitor.counts()['speed']['processed'] > 0
        print('first seen at roll (deg):', {Level(k).name: round(v, 2) for k, v in first_seen.items()})
    finally:
        bus.shutdown()
        h.close()                    # flushes the black box
    # the black box wrote the seconds around WARNING (and DANGER, which extends the same event)
    bags = sorted(p.name for p in tmp_path.iterdir())
    assert bags and all(b.startswith('blackbox_') for b in bags), bags
    assert any('WARNING' in b for b in bags), bags
    assert h.node.blackbox.values()['blackbox_errors'] == 0
    _check_blackbox_bag(tmp_path / [b for b in bags if 'WARNING' in b][0])


def _check_blackbox_bag(path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        names = {c.topic for c in reader.connections}
        assert {topics.IMU, topics.LEVEL, topics.CAN_SLOPE, topics.DIAGNOSTICS} <= names, names
        imu = [c for c in reader.connections if c.topic == topics.IMU]
        stamps = [t for _, t, _ in reader.messages(connections=imu)]
        assert (stamps[-1] - stamps[0]) * 1e-9 > 1.5            # about pre_s of IMU before the trigger
        conn, _, raw = next(iter(reader.messages(connections=imu)))
        msg = reader.deserialize(raw, conn.msgtype)
        assert msg.linear_acceleration.z > 0
