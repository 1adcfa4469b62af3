"""Player: the timeline core (pure) and the rclpy shell in-process, with a subscriber and a node on
use_sim_time following /clock."""
import threading
import time

import pytest

from rollover_monitor import topics
from rollover_monitor.recordings import bagmsg, synthetic
from rollover_monitor.recordings.playback import Playback

T0 = synthetic.T0_NS


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    base = tmp_path_factory.mktemp('play')
    msgs = synthetic.tip_messages(2.0)                     # 200 IMU, 20 slope, 40 speed
    msgs.append(('/operator/note', 'std_msgs/msg/String', T0 + 1_000_000_000, {'data': 'hello'}))
    msgs.sort(key=lambda m: m[2])
    return synthetic.write_bag(base / 'bag', msgs), msgs


def test_timeline_order_rate_and_clock(small_bag):
    pb = Playback(small_bag[0], rate=2.0, clock_hz=50.0)
    events = list(pb.timeline())
    msgs = [e for e in events if e[1] == 'message']
    clocks = [e for e in events if e[1] == 'clock']
    assert len(msgs) == len(small_bag[1])
    assert events[0][1] == 'clock' and events[0][2] == msgs[0][2].rec_ns           # /clock first
    dues = [e[0] for e in events]
    assert dues == sorted(dues)
    span = (msgs[-1][2].rec_ns - msgs[0][2].rec_ns) * 1e-9
    assert msgs[-1][0] == pytest.approx(span / 2.0)                               # rate 2: half the time
    # the clock carries recording time: wall offset x rate
    for due, _k, rec in clocks:
        assert rec == msgs[0][2].rec_ns + round(due * 2.0 * 1e9)
    assert len(clocks) == pytest.approx(span / 2.0 * 50.0, abs=2)


def test_loop_keeps_time_running_forward(small_bag):
    pb = Playback(small_bag[0], rate=100.0, loop=True, clock_hz=None, topics=[topics.IMU])
    it = pb.messages()
    got = [next(it) for _ in range(450)]
    assert {m.loop for m in got} == {0, 1, 2}
    assert all(a.rec_ns < b.rec_ns for a, b in zip(got, got[1:]))
    stamps = [bagmsg.header_stamp_ns(m.raw) for m in got]
    assert all(a < b for a, b in zip(stamps, stamps[1:]))                          # header stamps shifted too
    first, second = got[0], got[200]
    assert second.loop == 1
    offset = second.rec_ns - first.rec_ns
    assert stamps[200] - stamps[0] == offset
    imu = bagmsg.deserialize(second.raw, 'sensor_msgs/msg/Imu')
    assert imu.linear_acceleration.z == bagmsg.deserialize(first.raw, 'sensor_msgs/msg/Imu').linear_acceleration.z


def test_player_publishes_with_clock_in_process(small_bag, monkeypatch):
    """Publish at 4x; a raw subscriber gets every IMU message byte for byte, /clock runs through the
    recording's time, and a node with use_sim_time follows it."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from rollover_monitor.ros.player import Player

    from rollover_monitor.ros.testing import init_context
    ctx = init_context()             # a per-process DDS domain: parallel test runs do not meet
    try:
        sub_node = rclpy.create_node('test_player_sub', context=ctx)
        sim_node = rclpy.create_node('test_player_sim', context=ctx,
                                     parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        got, clocks, best_effort = [], [], []
        sub_node.create_subscription(Imu, topics.IMU, lambda raw: got.append(raw), QoSProfile(depth=500), raw=True)
        sensor_qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)    # like the node's inputs
        sub_node.create_subscription(Imu, topics.IMU, lambda m: best_effort.append(m), sensor_qos)
        sub_node.create_subscription(Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                     QoSProfile(depth=1000))
        play_node = rclpy.create_node('test_player', context=ctx)
        pb = Playback(small_bag[0], rate=4.0, clock_hz=100.0)
        player = Player(play_node, pb)
        ex = SingleThreadedExecutor(context=ctx)
        for n in (sub_node, sim_node, play_node):
            ex.add_node(n)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not player.wait_for_subscribers([topics.IMU, '/clock'], 0.05):
            ex.spin_once(timeout_sec=0.05)
        result = {}
        th = threading.Thread(target=lambda: result.setdefault('n', player.run()))
        t_start = time.monotonic()
        th.start()
        while th.is_alive() or time.monotonic() < t_start + 0.1:
            ex.spin_once(timeout_sec=0.02)
        wall = time.monotonic() - t_start
        end = time.monotonic() + 1.0
        while time.monotonic() < end and len(got) < 200:
            ex.spin_once(timeout_sec=0.02)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        sim_now = sim_node.get_clock().now().nanoseconds
        assert 'skipped' not in result
        assert result['n'] == len(small_bag[1]) and player.published[topics.IMU] == 200
        assert len(got) == 200
        src = [bagmsg.serialize(mt, f) for tp, mt, _t, f in small_bag[1] if tp == topics.IMU]
        assert [bytes(g) for g in got] == src
        span = 1.99                                     # s of recording
        assert span / 4.0 - 0.05 < wall < span / 4.0 + 5.0        # paced: never early; late only if loaded
        assert len(clocks) >= 30 and clocks == sorted(clocks)
        assert T0 <= clocks[0] and clocks[-1] <= T0 + 2_000_000_000
        assert T0 + 1_500_000_000 <= sim_now <= T0 + 2_000_000_000      # use_sim_time follows /clock
        assert best_effort and best_effort[-1].header.stamp.sec == (T0 + 1_990_000_000) // 10**9
        assert '/operator/note' in player.pubs                            # an unknown topic with a known type
        ex.shutdown()
        for n in (sub_node, sim_node, play_node):
            n.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_player_main_reports_bad_bag(tmp_path, capsys):
    from rollover_monitor.ros import player
    rc = player.main([str(tmp_path / 'missing')])
    assert rc == 2 and 'no such bag' in capsys.readouterr().err
    assert player.message_class('sensor_msgs/msg/Imu').__name__ == 'Imu'
    assert player.message_class('nope_msgs/msg/Thing') is None


def test_node_on_sim_time_follows_the_player(tmp_path):
    """End to end: the player, in its own process, publishes a tip recording at 2x with /clock; the
    monitor node (use_sim_time, CAN from /can/* topics) warns in the same order as the offline
    replay of the same bag, and fuses what it receives (a ratio, not a count: best-effort inputs on
    a loaded machine may drop messages, and each drop is counted)."""
    import os
    import subprocess
    import sys

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.recordings.replay import replay
    from rollover_monitor.ros.messages import message_class, qos_for_topic
    from rollover_monitor.ros.node import RolloverMonitorNode
    from rollover_monitor.ros.testing import init_context, test_domain_id
    from rollover_monitor.tractor import load_tractor

    bag = synthetic.write_bag(tmp_path / 'tip', synthetic.tip_messages(10.0))
    offline = replay(bag, tmp_path / 'out', tractor=load_tractor(default_tractor_file()))
    offline_seq = [c['to'] for c in offline.summary['levels']['changes']]
    ctx = init_context()
    player = None
    try:
        node = RolloverMonitorNode(context=ctx, parameter_overrides=[
            Parameter('use_sim_time', value=True), Parameter('can.enabled', value=False),
            Parameter('blackbox.enabled', value=False),
            # a loaded machine may starve the node for a while: this test is about the order of
            # the risk levels and the fusion ratio (timeouts: test_node_faults.py, on stepped sim time)
            Parameter('inputs.imu_timeout_s', value=1.0), Parameter('inputs.speed_timeout_s', value=2.0)])
        probe = rclpy.create_node('test_player_probe', context=ctx)
        levels = []
        probe.create_subscription(message_class(topics.OUTPUT_TOPICS[topics.LEVEL]), topics.LEVEL,
                                  lambda m: levels.append(m.data), qos_for_topic(topics.LEVEL))
        ex = SingleThreadedExecutor(context=ctx)
        for n in (node, probe):
            ex.add_node(n)
        env = dict(os.environ, ROS_DOMAIN_ID=str(test_domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        wait = [a for t in (topics.IMU, topics.CAN_WHEEL_SPEED, topics.CAN_SLOPE)
                for a in ('--wait-for-subscriber', t)]
        player = subprocess.Popen([sys.executable, '-m', 'rollover_monitor.ros.player', str(bag), '--rate', '2',
                                   '--quiet', '--wait-timeout', '30', *wait], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 90.0
        while player.poll() is None and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.005)
        assert player.poll() == 0, player.communicate()
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.005)
        seq = []
        for lv in levels:
            if lv != 4 and (not seq or seq[-1] != lv):       # risk levels in order, SENSOR_FAULT aside
                seq.append(lv)
        names = [['OK', 'CAUTION', 'WARNING', 'DANGER', 'SENSOR_FAULT'][x] for x in seq]
        assert names[-4:] == offline_seq[-4:] == ['OK', 'CAUTION', 'WARNING', 'DANGER'], (names, offline_seq)
        assert node.get_clock().now().nanoseconds >= T0 + 9_000_000_000       # the node ran on the bag's time
        imu = node.monitor.counts()['imu']
        assert imu['processed'] >= 0.95 * imu['received'], imu            # what arrives is fused
        # every drop between two received messages is counted from the stamp gaps (drops before the
        # first or after the last received one cannot be seen that way)
        assert imu['received'] + imu['missed'] >= 950, imu
        ex.shutdown()
        for n in (node, probe):
            n.destroy_node()
    finally:
        if player is not None and player.poll() is None:
            player.kill()
            player.wait()
        rclpy.shutdown(context=ctx)
