"""Benchmark: how much of a fast IMU the node keeps up with, the node in its own process.

For each IMU rate (200, 500, 1000 Hz; 30 s each) a fresh node process starts
(``python -m rollover_monitor.ros.node``, CAN values from topics, black box off,
``inputs.imu_rate_hz`` = the rate), and this process publishes sensor_msgs/Imu at the rate (a
tractor at 10 deg roll driving at 2 m/s) with the CAN wheel speed at 20 Hz. At the end the node's
``/diagnostics`` ``imu`` status says what it received, processed, and lost (DDS message_lost +
stamp gaps); sent - received is what never reached it. The node's CPU share is its user + system
time from /proc over the run (1.0 = one core). A last 200 Hz run has a CPU-bound process beside
the node (one busy loop; ``--no-hog`` leaves it out). Any SENSOR_FAULT on /rollover/level after the
first OK is counted.

Acceptance: at 1000 Hz >= 99 % processed and the loss reported; at 200 Hz with the hog >= 99 %
processed and no SENSOR_FAULT.

    .venv/bin/python bench/bench_rate.py [--seconds 30] [--rates 200 500 1000] [--no-hog]
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')   # before importing rclpy
os.environ.setdefault('ROS_DOMAIN_ID', '57')
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from rollover_monitor import conversions, topics  # noqa: E402
from rollover_monitor.can.decode import CanValue  # noqa: E402
from rollover_monitor.ros.messages import message_class, qos_for_topic, to_message  # noqa: E402
from rollover_monitor.ros.testing import diag_status, diag_values, imu_message, init_context, unique  # noqa: E402

ROLL = math.radians(10.0)
HOG = 'while True: pass'


def cpu_s(pid: int) -> float:
    """user + system CPU seconds of a process (/proc/<pid>/stat)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_rate(ctx, rate_hz: float, seconds: float, hog: bool) -> dict:
    cmd = [sys.executable, '-m', 'rollover_monitor.ros.node', '--ros-args',
           '-p', 'can.enabled:=false', '-p', 'blackbox.enabled:=false', '-p', f'inputs.imu_rate_hz:={float(rate_hz)!r}',
           '-p', 'inputs.can_rate_hz:=20.0', '-p', 'diagnostics.period_s:=1.0']
    import tempfile
    err = tempfile.TemporaryFile(mode='w+')
    node = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err, text=True)
    hogs = [subprocess.Popen([sys.executable, '-c', HOG])] if hog else []
    probe = rclpy.create_node(unique('bench_rate'), context=ctx)
    got = {'diag': None, 'levels': [], 'states': 0}
    probe.create_subscription(message_class(topics.OUTPUT_TOPICS[topics.DIAGNOSTICS]), topics.DIAGNOSTICS,
                              lambda m: got.__setitem__('diag', m), qos_for_topic(topics.DIAGNOSTICS))
    probe.create_subscription(message_class(topics.OUTPUT_TOPICS[topics.LEVEL]), topics.LEVEL,
                              lambda m: got['levels'].append(m.data), qos_for_topic(topics.LEVEL))
    probe.create_subscription(message_class(topics.STATE_TYPE), topics.STATE,
                              lambda m: got.__setitem__('states', got['states'] + 1), qos_for_topic(topics.STATE))
    imu_pub = probe.create_publisher(message_class(topics.INPUT_TOPICS[topics.IMU]), topics.IMU,
                                     qos_for_topic(topics.IMU))
    speed_pub = probe.create_publisher(message_class(topics.INPUT_TOPICS[topics.CAN_WHEEL_SPEED]),
                                       topics.CAN_WHEEL_SPEED, qos_for_topic(topics.CAN_WHEEL_SPEED))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                               daemon=True)
    spinner.start()
    result = {'rate_hz': rate_hz, 'hog': hog}
    try:
        end = time.monotonic() + 30.0
        while (imu_pub.get_subscription_count() == 0 or not got['levels']) and time.monotonic() < end:
            if node.poll() is not None:
                err.seek(0)
                raise RuntimeError(f'node did not start: {err.read().strip()[-400:]}')
            time.sleep(0.05)
        clock = probe.get_clock()
        # warm-up: 1 s at the rate, not counted by us (the node counts it: subtracted below)
        sent = 0
        period = 1.0 / rate_hz
        t_start = time.monotonic()
        ros_t0 = clock.now().nanoseconds
        cpu0 = None
        phase_end = t_start + 1.0 + seconds
        k = 0
        next_t = t_start
        warm_sent = None
        while True:
            now = time.monotonic()
            if now >= phase_end:
                break
            if cpu0 is None and now >= t_start + 1.0:
                cpu0, wall0, warm_sent = cpu_s(node.pid), now, sent
            if now < next_t:
                time.sleep(min(next_t - now, 0.002))
                continue
            # stamped on the IMU's own steady grid (a real IMU's clock), not on when this
            # process got round to publishing
            stamp = ros_t0 + int(round((next_t - t_start) * 1e9))
            imu_pub.publish(imu_message(stamp, ROLL, speed=2.0))
            sent += 1
            if k % max(int(round(rate_hz / 20.0)), 1) == 0:           # CAN wheel speed at 20 Hz
                item = conversions.can_value_messages([CanValue(stamp, 'wheel_speed', 2.0, 'bench', 0)])[0]
                speed_pub.publish(to_message(item[1], item[3]))
            k += 1
            next_t += period
            if next_t < now - 0.1:                                      # far behind: do not burst
                next_t = now
        cpu1, wall1 = cpu_s(node.pid), time.monotonic()
        levels_during_run = len(got['levels'])        # the IMU stops now: the fault after it is not counted
        time.sleep(2.5)                                                 # the next /diagnostics
        diag = got['diag']
        imu = diag_values(diag_status(diag, ': imu')) if diag is not None else {}
        result.update(sent=sent, sent_measured=sent - (warm_sent or 0), cpu_share=(cpu1 - cpu0) / (wall1 - wall0),
                      achieved_hz=(sent - (warm_sent or 0)) / (wall1 - wall0),
                      received=int(imu.get('received', 0)), processed=int(imu.get('processed', 0)),
                      lost=int(imu.get('lost', 0)), missed=int(imu.get('missed_by_stamp_gaps', 0)),
                      states=got['states'])
        levels = got['levels'][:levels_during_run]
        first_ok = next((i for i, lv in enumerate(levels) if lv != 4), None)
        result['sensor_faults'] = 0 if first_ok is None else sum(1 for lv in levels[first_ok:] if lv == 4)
        result['ever_ok'] = first_ok is not None
    finally:
        stop.set()
        spinner.join(2.0)
        for p in hogs:
            p.kill()
            p.wait()
        node.send_signal(2)
        try:
            node.wait(10.0)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
        ex.shutdown()
        probe.destroy_node()
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=30.0)
    ap.add_argument('--rates', type=float, nargs='+', default=[200.0, 500.0, 1000.0])
    ap.add_argument('--no-hog', action='store_true', help='leave out the 200 Hz run with a CPU-bound process beside the node')
    args = ap.parse_args(argv)
    ctx = init_context(int(os.environ['ROS_DOMAIN_ID']))
    runs = []
    try:
        for r in args.rates:
            runs.append(run_rate(ctx, r, args.seconds, False))
        if not args.no_hog:
            runs.append(run_rate(ctx, 200.0, args.seconds, True))
    finally:
        rclpy.shutdown(context=ctx)
    print(f'# bench_rate: node in its own process, IMU from this process, CAN wheel speed at 20 Hz, '
          f'{args.seconds:g} s per run (+1 s warm-up); {platform.node()}, {os.cpu_count()} cores, '
          f'load average {os.getloadavg()[0]:.1f}')
    print()
    print('| IMU rate | beside | sent | achieved Hz | node received | processed | processed / sent | '
          'never arrived | node reports lost (DDS + stamp gaps) | states | SENSOR_FAULT | node CPU |')
    print('|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|')
    for r in runs:
        share = r['processed'] / r['sent'] if r['sent'] else 0.0
        print(f"| {r['rate_hz']:g} Hz | {'CPU hog' if r['hog'] else '-'} | {r['sent']} | {r['achieved_hz']:.0f} | "
              f"{r['received']} | {r['processed']} | {100 * share:.2f} % | {r['sent'] - r['received']} | "
              f"{r['lost']} + {r['missed']} | "
              f"{r['states']} | {r['sensor_faults']} | {100 * r['cpu_share']:.0f} % |")
    print()
    print('sent and processed include the 1 s warm-up; node CPU over the measured part (100 % = one core).')
    return 0


if __name__ == '__main__':
    sys.exit(main())
