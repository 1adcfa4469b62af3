"""rollover_monitor_player: publish a recording in real time (or at a rate factor) with /clock.

    rollover_monitor_player BAG [--rate R] [--loop] [--remap /old=/new ...] [--clock-hz HZ]

The rclpy shell around ``rollover_monitor.recordings.playback``: one publisher per recorded topic
(the stored CDR bytes are published as they are: ``Publisher.publish`` takes serialized bytes in
Jazzy, so nothing is deserialised), and ``rosgraph_msgs/Clock`` on ``/clock`` at ``--clock-hz`` of
wall time, carrying the recording time. Run the monitor with ``use_sim_time:=true`` and it follows
the recording's clock. Topics whose type has no Python message package here are skipped (listed
at start). QoS: RELIABLE (which also serves BEST_EFFORT subscribers such as the node's sensor
inputs); the monitor's latched outputs, when a recorded output bag is played, TRANSIENT_LOCAL.
"""
from __future__ import annotations

import importlib
import sys
import threading
import time

from rollover_monitor import topics as topic_table
from rollover_monitor.commands.common import OneLineParser, finite_float, positive_float
from rollover_monitor.errors import RolloverMonitorError
from rollover_monitor.recordings.bag import parse_remap
from rollover_monitor.recordings.playback import Playback


def message_class(msgtype: str):
    """'sensor_msgs/msg/Imu' -> the rclpy message class, or None if its package is not installed."""
    pkg, _, name = msgtype.rpartition('/')
    try:
        module = importlib.import_module(pkg.replace('/', '.'))
        return getattr(module, name)
    except (ImportError, AttributeError, ValueError):
        return None


def _qos(topic: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    if topic_table.QOS.get(topic) == 'latched':
        return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class Player:
    """Publishes a Playback on a node. ``run()`` blocks until the end (or ``stop()``)."""

    def __init__(self, node, playback: Playback, clock: bool = True):
        from rosgraph_msgs.msg import Clock
        self.node = node
        self.playback = playback
        self.pubs = {}
        self.skipped = {}
        for topic, msgtype in sorted(playback.topics.items()):
            cls = message_class(msgtype)
            if cls is None:
                self.skipped[topic] = msgtype
                continue
            self.pubs[topic] = node.create_publisher(cls, topic, _qos(topic))
        self._clock_cls = Clock
        self.clock_pub = node.create_publisher(Clock, '/clock', _qos('/clock')) if clock else None
        self._stop = threading.Event()
        self.published = {t: 0 for t in self.pubs}
        self.clock_ticks = 0

    def wait_for_subscribers(self, names, timeout_s: float) -> bool:
        """Wait until each named topic (a recorded topic or /clock) has a matched subscriber."""
        deadline = time.monotonic() + timeout_s
        pubs = [self.clock_pub if n == '/clock' else self.pubs.get(n) for n in names]
        pubs = [p for p in pubs if p is not None]
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(p.get_subscription_count() > 0 for p in pubs):
                return True
            time.sleep(0.02)
        return all(p.get_subscription_count() > 0 for p in pubs)

    def stop(self) -> None:
        self._stop.set()

    _count = 0

    def _publish_clock(self, rec_ns: int) -> None:
        if self.clock_pub is None:
            return
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = int(rec_ns // 1_000_000_000), int(rec_ns % 1_000_000_000)
        self.clock_pub.publish(msg)
        self.clock_ticks += 1

    def run(self) -> int:
        """Play to the end (or until stop() / the context shuts down: SIGINT, SIGTERM); returns
        the number of messages published."""
        try:
            return self._run()
        except Exception:  # noqa: BLE001 - RCLError once rclpy's signal handler shut the context down
            if self.node.context.ok():
                raise
            return self._count

    def _run(self) -> int:
        start = time.monotonic()
        self._count = n = 0
        for due, kind, payload in self.playback.timeline():
            if self._stop.is_set():
                break
            wait = start + due - time.monotonic()
            if wait > 0 and self._stop.wait(wait):
                break
            if kind == 'clock':
                self._publish_clock(payload)
                continue
            pub = self.pubs.get(payload.topic)
            if pub is None:
                continue
            pub.publish(payload.raw)
            self.published[payload.topic] += 1
            n += 1
            self._count = n
        return n


def build_parser():
    p = OneLineParser(prog='rollover_monitor_player',
                                description='Publish a rosbag2 recording (mcap or sqlite3) in real time or at a '
                                            'rate factor, with /clock, for a node running with use_sim_time.')
    p.add_argument('bag', help='rosbag2 bag directory, or an .mcap / .db3 file')
    p.add_argument('--rate', type=positive_float, default=1.0, help='play speed factor (default 1.0 = real time)')
    p.add_argument('--loop', action='store_true', help='repeat forever (time keeps running forward)')
    p.add_argument('--remap', action='append', default=[], metavar='/OLD=/NEW', help='rename a recorded topic')
    p.add_argument('--topics', nargs='+', default=None, metavar='TOPIC', help='play only these topics (after remap)')
    p.add_argument('--clock-hz', type=positive_float, default=100.0, help='/clock rate in Hz of wall time (default 100)')
    p.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    p.add_argument('--start-offset', type=finite_float(0.0), default=0.0, metavar='S', help='skip the first S seconds')
    p.add_argument('--wait-for-subscriber', action='append', default=[], metavar='TOPIC',
                   help='before playing, wait (up to --wait-timeout) for a subscriber on TOPIC (repeatable)')
    p.add_argument('--wait-timeout', type=finite_float(0.0), default=10.0, help='seconds to wait for subscribers (default 10)')
    p.add_argument('--quiet', action='store_true', help='no start/end lines')
    return p


def main(argv=None) -> int:
    import rclpy
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv if argv is None else ['rollover_monitor_player', *argv])
    args = build_parser().parse_args(remove_ros_args(argv)[1:])
    try:
        playback = Playback(args.bag, rate=args.rate, loop=args.loop, remap=parse_remap(args.remap),
                            clock_hz=None if args.no_clock else args.clock_hz, start_offset_s=args.start_offset,
                            topics=args.topics)
    except RolloverMonitorError as exc:
        sys.stderr.write(f'rollover_monitor_player: error: {exc}\n')
        return 2
    rclpy.init(args=argv)
    node = rclpy.create_node('rollover_monitor_player')
    player = Player(node, playback, clock=not args.no_clock)
    log = node.get_logger()
    try:
        if player.skipped:
            log.warning('no message package for: ' + ', '.join(f'{t} ({m})' for t, m in player.skipped.items()))
        if args.wait_for_subscriber:
            if not player.wait_for_subscribers(args.wait_for_subscriber, args.wait_timeout):
                log.warning(f'no subscriber on all of {args.wait_for_subscriber} after {args.wait_timeout:g} s; '
                            'playing anyway')
        if not args.quiet:
            log.info(f'playing {args.bag} at {args.rate:g}x{" in a loop" if args.loop else ""}: '
                     + ', '.join(sorted(player.pubs)))
        n = player.run()
        if not rclpy.ok():
            return 0                     # stopped by SIGINT / SIGTERM
        if playback.damage is not None:
            log.error(str(playback.damage))
        if not args.quiet:
            log.info(f'published {n} messages and {player.clock_ticks} clock ticks')
        return 2 if playback.damage is not None else 0
    except KeyboardInterrupt:
        return 130
    finally:
        player.stop()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == '__main__':
    sys.exit(main())
