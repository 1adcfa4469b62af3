"""Run the node on a python-can virtual bus, in one process, with a simulated tractor.

python-can's 'virtual' interface only connects buses of the same process, so this script starts
the node in-process (can.interface=virtual), opens a second bus on the same channel as the
tractor's J1939 network (SSI2 roll/pitch and ISO 11783 WBSD speed at 20 Hz) and publishes
/imu/data at 200 Hz: the tractor stands on a slope and tilts further at --rate deg/s until
--to deg. Level changes are printed as they arrive on /rollover/level; the topics are real DDS
topics, so another process on the same ROS_DOMAIN_ID can watch them too.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=57 \\
        python -m rollover_monitor.ros.virtual_can_demo [--from 20 --to 50 --rate 2 --speed 1]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '57')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--from', dest='start', type=float, default=20.0, help='initial roll (deg, right side down)')
    ap.add_argument('--to', type=float, default=50.0, help='final roll (deg)')
    ap.add_argument('--rate', type=float, default=2.0, help='roll rate (deg/s)')
    ap.add_argument('--speed', type=float, default=1.0, help='forward speed sent as WBSD (m/s)')
    ap.add_argument('--channel', default='rollover_demo', help='virtual bus channel name')
    ap.add_argument('--blackbox-dir', default='', help='write black boxes here (default: off)')
    args = ap.parse_args(argv)

    import can
    import rclpy

    from rollover_monitor import topics
    from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
    from rollover_monitor.risk.levels import Level
    from rollover_monitor.ros.testing import Harness, init_context

    ctx = init_context(int(os.environ['ROS_DOMAIN_ID']))
    params = {'can.interface': 'virtual', 'can.channel': args.channel,
              'blackbox.enabled': bool(args.blackbox_dir)}
    if args.blackbox_dir:
        params['blackbox.directory'] = args.blackbox_dir
    h = Harness(ctx, params, record=(topics.LEVEL,))
    bus = can.Bus(interface='virtual', channel=args.channel)
    try:
        duration = max(args.to - args.start, 0.0) / max(args.rate, 1e-6) + 1.0
        t0 = time.monotonic()
        next_imu = next_can = t0
        seen = 0
        while time.monotonic() - t0 < duration:
            now = time.monotonic()
            t = now - t0
            roll_deg = args.start + args.rate * max(t - 1.0, 0.0)
            roll = math.radians(min(roll_deg, args.to))
            if now >= next_can:
                for arb, data in (encode_ssi2(roll, 0.0), encode_wbsd(args.speed)):
                    bus.send(can.Message(arbitration_id=arb, data=data, is_extended_id=True))
                next_can += 0.05
            if now >= next_imu:
                h.publish_imu(roll, roll_rate=math.radians(args.rate) if t > 1.0 else 0.0, speed=args.speed)
                next_imu += 0.005
            h.spin_once()
            levels = h.level_sequence()
            while seen < len(levels):
                margin = h.node.monitor.last.risk.static_margin_deg
                print(f't={t:6.2f} s  roll={math.degrees(roll):5.1f} deg  level {Level(levels[seen]).name:<12} '
                      f'static margin {margin:5.1f} deg', flush=True)
                seen += 1
        c = h.node.can.counters()
        print(f'CAN: {c["frames"]} frames, {c["values"]} values decoded; monitor inputs: {h.node.monitor.counts()}')
    finally:
        bus.shutdown()
        h.close()
        rclpy.shutdown(context=ctx)
    return 0


if __name__ == '__main__':
    sys.exit(main())
