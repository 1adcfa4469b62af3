"""Benchmark: end-to-end latency of the node, IMU publish -> /rollover/level and /rollover/tilt
received, through rclpy and Fast DDS on loopback, in one process.

One SingleThreadedExecutor spins the rollover_monitor node and a probe node. A probe timer
publishes sensor_msgs/Imu at 200 Hz (a tractor at 10 deg roll driving at 2 m/s, CAN input
from topics, speed published at 20 Hz) and notes time.perf_counter_ns just before publish().
/rollover/level (the first message the node publishes after an IMU update) is matched to the
IMU sample published before it; /rollover/tilt (the last typed output) carries the IMU stamp
in its header and is matched exactly. Run twice: black box off and on (the on case serialises
every message into the recorder's ring buffer).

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
    params = {'can.enabled': False, 'blackbox.enabled': blackbox, 'blackbox.directory': str(tmpdir)}
    h = Harness(context, params, record=(topics.LEVEL, topics.TILT))
    pub_ns = {}                       # IMU stamp -> perf_counter_ns at publish
    order = []                        # (perf_counter_ns at publish) in order
    lat_level, lat_tilt = [], []
    state = {'k': 0, 'last_level_idx': 0, 'last_tilt_idx': 0}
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
        pub_ns[stamp] = t
        order.append(t)

    def on_level(_msg):
        now = time.perf_counter_ns()
        if len(order) > warmup:
            lat_level.append(now - order[-1])

    def on_tilt(msg):
        now = time.perf_counter_ns()
        st = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        t = pub_ns.pop(st, None)
        if t is not None and len(order) > warmup:
            lat_tilt.append(now - t)

    # latency callbacks on the probe (the harness' own recorders stay, they are cheap)
    from rollover_monitor.ros.messages import message_class, qos_for_topic
    h.probe.create_subscription(message_class('std_msgs/msg/UInt8'), topics.LEVEL, on_level,
                                qos_for_topic(topics.LEVEL))
    h.probe.create_subscription(message_class('geometry_msgs/msg/Vector3Stamped'), topics.TILT, on_tilt,
                                qos_for_topic(topics.TILT))
    timer = h.probe.create_timer(1.0 / RATE_HZ, publish)
    h.spin_for(0.3)                   # let the new subscriptions match
    state['k'] = 0
    order.clear()
    lat_level.clear()
    lat_tilt.clear()
    t0 = time.monotonic()
    deadline = t0 + (samples + warmup) / RATE_HZ * 1.5 + 5.0
    while (state['k'] < samples + warmup or len(lat_tilt) < samples) and time.monotonic() < deadline:
        h.executor.spin_once(timeout_sec=0.1)
    elapsed = time.monotonic() - t0
    h.probe.destroy_timer(timer)
    counts = h.node.monitor.counts()['imu']
    h.close()
    return lat_level, lat_tilt, counts, elapsed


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
    print(f'# bench_latency: IMU publish -> output received, {RATE_HZ} Hz, one process, one executor')
    rmw = os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')
    print(f'python {platform.python_version()}, rclpy {_rclpy_version()}, RMW {rmw}, '
          f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}')
    print()
    print('| path | samples | p50 ms | p99 ms | max ms |')
    print('|---|---:|---:|---:|---:|')
    for bb, lat_level, lat_tilt, counts, elapsed in results:
        tag = 'black box on' if bb else 'black box off'
        print(row(f'/imu/data -> /rollover/level ({tag})', lat_level))
        print(row(f'/imu/data -> /rollover/tilt, 10th output ({tag})', lat_tilt))
    print()
    for bb, _, lat_tilt, counts, elapsed in results:
        print(f'black box {"on " if bb else "off"}: node received {counts["received"]} IMU messages '
              f'in {elapsed:.1f} s, processed {counts["processed"]}, rejected {counts["rejected"]}')
    return 0


def _rclpy_version():
    try:
        from importlib.metadata import version
        return version('ros-jazzy-rclpy')
    except Exception:  # noqa: BLE001
        return '?'


if __name__ == '__main__':
    sys.exit(main())
