"""Benchmark: end-to-end latency of the node, IMU publish -> /rollover/state received, beside a
bare rclpy relay (IMU in, one Float64 out) in the same process and the same run, through rclpy
and Fast DDS on loopback.

One SingleThreadedExecutor spins the rollover_monitor node, the relay and a probe node. A probe
timer publishes sensor_msgs/Imu at 200 Hz (a tractor at 10 deg roll driving at 2 m/s, CAN input
from topics, speed published at 20 Hz) and notes time.perf_counter_ns just before publish().
Both the node and the relay subscribe to that one publication. /rollover/state (published at
output_rate_hz, 50 Hz) carries the IMU stamp in its header; the relay's Float64 carries the
stamp's offset from the first one: each output is matched to the IMU sample it answers.
Acceptance: state p99 <= relay p99 + 1 ms. Run twice: black box off and on (the on case
serialises every message into the recorder's ring buffer).

    .venv/bin/python bench/bench_latency.py [--samples 2000]
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')   # before importing rclpy
os.environ.setdefault('ROS_DOMAIN_ID', '57')
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402

from rollover_monitor import topics  # noqa: E402
from rollover_monitor.ros.testing import Harness, imu_message, init_context  # noqa: E402

RATE_HZ = 200
ROLL = math.radians(10.0)


def run(context, samples, blackbox, tmpdir):
    from std_msgs.msg import Float64

    from rollover_monitor.ros.messages import message_class, qos_for_topic
    params = {'can.enabled': False, 'blackbox.enabled': blackbox, 'blackbox.directory': str(tmpdir),
              'output_rate_hz': 50.0}
    h = Harness(context, params, record=(topics.STATE,))
    relay = rclpy.create_node('bench_relay', context=context)
    first = {}
    relay_pub = relay.create_publisher(Float64, '/bench/relay', qos_for_topic(topics.LEVEL))

    def on_relay_imu(msg):
        st = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        relay_pub.publish(Float64(data=float(st - first.setdefault('t0', st))))
    relay.create_subscription(message_class(topics.INPUT_TOPICS[topics.IMU]), topics.IMU, on_relay_imu,
                              qos_for_topic(topics.IMU))
    h.executor.add_node(relay)
    # States the clock tick publishes (the IMU silent for a tick: the state carries the last
    # estimate's stamp, an age rather than a latency) are counted apart.
    sched = h.node.pipeline.schedule
    tick_stamps = set()
    after_tick = sched.after_tick

    def noting_tick(out):
        msgs = after_tick(out)
        for item in msgs:
            if item[0] == topics.STATE:
                tick_stamps.add(item[2])
        return msgs
    sched.after_tick = noting_tick
    pub_ns = {}                       # IMU stamp -> perf_counter_ns at publish
    lat_state, lat_relay = [], []
    state = {'k': 0, 'tick_states': 0}
    warmup = 200

    def publish():
        k = state['k']
        if k >= samples + warmup:
            return
        state['k'] = k + 1
        stamp = h.probe.get_clock().now().nanoseconds
        if k % 10 == 0:
            h.publish_speed(2.0, stamp_ns=stamp, wait=False)
        msg = imu_message(stamp, ROLL, speed=2.0)
        t = time.perf_counter_ns()
        h._pubs[topics.IMU].publish(msg)
        if k >= warmup:
            pub_ns[stamp] = t

    def on_state(msg):
        now = time.perf_counter_ns()
        st = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        t = pub_ns.get(st)
        if st in tick_stamps:
            state['tick_states'] += 1
        elif t is not None:
            lat_state.append(now - t)

    def on_relay(msg):
        now = time.perf_counter_ns()
        t = pub_ns.get(int(msg.data) + first.get('t0', 0))
        if t is not None:
            lat_relay.append(now - t)

    # latency callbacks on the probe (the harness' own recorder stays, it is cheap)
    h.probe.create_subscription(message_class(topics.STATE_TYPE), topics.STATE, on_state,
                                qos_for_topic(topics.STATE))
    h.probe.create_subscription(Float64, '/bench/relay', on_relay, qos_for_topic(topics.LEVEL))
    timer = h.probe.create_timer(1.0 / RATE_HZ, publish)
    h.spin_for(0.3)                   # let the new subscriptions match
    state['k'] = state['tick_states'] = 0
    pub_ns.clear()
    lat_state.clear()
    lat_relay.clear()
    t0 = time.monotonic()
    deadline = t0 + (samples + warmup) / RATE_HZ * 1.5 + 5.0
    while state['k'] < samples + warmup and time.monotonic() < deadline:
        h.executor.spin_once(timeout_sec=0.1)
    h.spin_for(0.2)
    elapsed = time.monotonic() - t0
    h.probe.destroy_timer(timer)
    counts = h.node.monitor.counts()['imu']
    h.executor.remove_node(relay)
    relay.destroy_node()
    h.close()
    counts = dict(counts, tick_states=state['tick_states'])
    return lat_state, lat_relay, counts, elapsed


def row(name, ns):
    a = np.asarray(ns, dtype=float) / 1e6
    return (f'| {name} | {len(a)} | {np.percentile(a, 50):.3f} | {np.percentile(a, 99):.3f} | {a.max():.3f} |')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=2000)
    args = ap.parse_args(argv)
    import tempfile
    ctx = init_context()
    try:
        results = []
        with tempfile.TemporaryDirectory(prefix='bench_blackbox_') as tmp:
            for bb in (False, True):
                results.append((bb,) + run(ctx, max(args.samples, 100), bb, tmp))
    finally:
        rclpy.shutdown(context=ctx)
    print(f'# bench_latency: IMU publish -> output received, {RATE_HZ} Hz, one process, one executor; '
          f'{platform.node()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}')
    rmw = os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')
    print(f'python {platform.python_version()}, rclpy {_rclpy_version()}, RMW {rmw}, '
          f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}')
    print()
    print('| path | samples | p50 ms | p99 ms | max ms |')
    print('|---|---:|---:|---:|---:|')
    verdicts = []
    for bb, lat_state, lat_relay, counts, elapsed in results:
        tag = 'black box on' if bb else 'black box off'
        print(row(f'/imu/data -> /rollover/state, 50 Hz ({tag})', lat_state))
        print(row('/imu/data -> bare rclpy relay Float64 (same run)', lat_relay))
        d99 = (np.percentile(lat_state, 99) - np.percentile(lat_relay, 99)) / 1e6
        verdicts.append((tag, d99))
    print()
    for tag, d99 in verdicts:
        print(f'{tag}: state p99 - relay p99 = {d99:+.3f} ms ({"meets" if d99 <= 1.0 else "MISSES"} '
              f'the <= +1 ms acceptance)')
    for bb, _, _, counts, elapsed in results:
        print(f'black box {"on " if bb else "off"}: node received {counts["received"]} IMU messages '
              f'in {elapsed:.1f} s, processed {counts["processed"]}, rejected {counts["rejected"]}; '
              f'{counts["tick_states"]} states published by the clock tick (IMU late) not counted')
    return 0


def _rclpy_version():
    try:
        from importlib.metadata import version
        return version('ros-jazzy-rclpy')
    except Exception:  # noqa: BLE001
        return '?'


if __name__ == '__main__':
    sys.exit(main())
