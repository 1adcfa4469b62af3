"""Benchmark: per-update cost of the monitor core (Monitor.update_imu = filter + risk), with the
filter alone, the risk assessment alone and the node shell's per-update work as a breakdown.

Synthetic 200 Hz IMU on the thesis tractor: a slow tilt (0..40 deg roll back and forth) with a
left turn at 3 m/s and seeded noise, CAN speed every 10th sample (timed separately). Each call
is timed with time.perf_counter_ns (wall: includes the times the process is preempted on a shared
machine) and, for Monitor.update_imu, also with time.thread_time_ns (this thread's CPU time: the
code's own cost); p50 / p99 / max in microseconds; one core, one process; the load average is
printed. Target: Monitor.update_imu p99 <= 0.25 ms (250 µs).

    .venv/bin/python bench/bench_monitor.py [--samples 20000] [--tractor config/standard_tractor_cab.yaml]
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')   # before any rclpy import
os.environ.setdefault('ROS_DOMAIN_ID', '57')
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from rollover_monitor import conversions  # noqa: E402
from rollover_monitor.estimation.filter import RollFilter  # noqa: E402
from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement  # noqa: E402
from rollover_monitor.monitor import Monitor, risk_inputs  # noqa: E402
from rollover_monitor.paths import default_tractor_file  # noqa: E402
from rollover_monitor.risk.assess import RiskAssessor  # noqa: E402
from rollover_monitor.risk.confirm import Confirm  # noqa: E402
from rollover_monitor.risk.predict import Predictor, TipAxis  # noqa: E402
from rollover_monitor.settings import build_settings, defaults  # noqa: E402
from rollover_monitor.tractor import load_tractor  # noqa: E402

G = 9.80665
RATE_HZ = 200


def synth(n, seed=7):
    """IMU samples + CAN speed measurements (every 10th sample) of a tilting, turning tractor."""
    rng = np.random.default_rng(seed)
    dt_ns = 1_000_000_000 // RATE_HZ
    t0 = 1_700_000_000_000_000_000
    v, r = 3.0, 0.2
    imu, speed = [], []
    for k in range(n):
        t = k / RATE_HZ
        roll = math.radians(20.0 + 20.0 * math.sin(2 * math.pi * t / 30.0))
        p = math.radians(20.0) * (2 * math.pi / 30.0) * math.cos(2 * math.pi * t / 30.0)
        q = r * math.tan(roll)
        gyro = np.array([p, q, r]) + rng.normal(0, 0.003, 3)
        accel = np.array([0.0, G * math.sin(roll) + v * r, G * math.cos(roll) - v * q]) + rng.normal(0, 0.05, 3)
        stamp = t0 + k * dt_ns
        imu.append(ImuSample(stamp, gyro.tolist(), accel.tolist()))     # as the shells build them
        speed.append(ScalarMeasurement(stamp, 'speed', v + rng.normal(0, 0.05)) if k % 10 == 0 else None)
    return imu, speed


def stats_us(ns):
    a = np.asarray(ns, dtype=float) / 1000.0
    return np.percentile(a, 50), np.percentile(a, 99), a.max(), a.mean()


def bench_monitor(tractor, settings, imu, speed):
    mon = Monitor(tractor, settings)
    t_imu, t_cpu, t_speed, outs = [], [], [], []
    pc, tc = time.perf_counter_ns, time.thread_time_ns
    for s, m in zip(imu, speed):
        if m is not None:
            a = pc()
            mon.update_measurement(m)
            t_speed.append(pc() - a)
        c = tc()
        a = pc()
        out = mon.update_imu(s)
        t_imu.append(pc() - a)
        t_cpu.append(tc() - c)
        outs.append(out)
    return t_imu, t_cpu, t_speed, outs, mon


def bench_filter(settings, imu, speed, compiled_step=True):
    f = RollFilter(settings.filter)
    f.compiled_step = compiled_step
    t, ests = [], []
    pc = time.perf_counter_ns
    for s, m in zip(imu, speed):
        if m is not None:
            f.update_scalar(m)
        a = pc()
        f.update_imu(s)
        t.append(pc() - a)
        ests.append(f.state())
    bench_filter.last = f
    return t, ests


def _risk_steps(ests):
    """(stamp, RiskAssessor.assess arguments) of each initialised estimate, as the monitor feeds them."""
    return [(e.stamp_ns, risk_inputs(e)) for e in ests if e.initialised]


def bench_risk(tractor, settings, ests):
    ra = RiskAssessor.from_settings(tractor, settings)
    t = []
    pc = time.perf_counter_ns
    for stamp, k in _risk_steps(ests):
        a = pc()
        ra.assess(stamp, k['roll'], k['roll_rate'], k['speed'], k['yaw_rate'], pitch=k['pitch'],
                  pitch_rate=k['pitch_rate'])
        t.append(pc() - a)
    return t


def bench_predict(tractor, settings, ests):
    """Predictor.update alone: every call, and the calls that found a PNR within the horizon
    (those also bisect the safe speed: the worst case)."""
    pr = Predictor(TipAxis.from_tractor(tractor), settings.prediction)
    t, t_pnr = [], []
    pc = time.perf_counter_ns
    for stamp, k in _risk_steps(ests):
        a = pc()
        p = pr.update(stamp, k['roll'], k['roll_rate'], k['speed'], k['yaw_rate'])
        dt = pc() - a
        t.append(dt)
        if math.isfinite(p.time_to_pnr_s):
            t_pnr.append(dt)
    return t, t_pnr


def bench_confirm(settings, ests):
    """The warning's confidence rules alone (tilt trend, persistent PNR, uncertain roll)."""
    cf = Confirm(settings.warning)
    t = []
    pc = time.perf_counter_ns
    for e in ests:
        if not e.initialised:
            continue
        a = pc()
        cf.rates(e.stamp_ns, e.roll, e.roll_rate, e.pitch, e.pitch_rate)
        cf.judged_roll(e.roll, e.roll_std)
        cf.pnr.update(e.stamp_ns, math.inf)          # the persistent-PNR window
        t.append(pc() - a)
    return t


def bench_shell(mon, outs):
    """What the node adds per published state without DDS: plain state -> rclpy message, + serialise
    (the node publishes it at output_rate_hz, not after every sample)."""
    try:
        from rclpy.serialization import serialize_message

        from rollover_monitor.ros.messages import to_message
    except ImportError:
        return None, None
    t_build, t_ser = [], []
    pc = time.perf_counter_ns
    for out in outs[-5000:]:
        a = pc()
        item = conversions.state_message(out, 'base_link', mon.risk.rating)
        msg = to_message(item[1], item[3])
        b = pc()
        serialize_message(msg)
        t_build.append(b - a)
        t_ser.append(pc() - b)
    return t_build, t_ser


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=20000)
    ap.add_argument('--tractor', default=None, help='tractor file (default: the thesis tractor; a file with '
                                                    'axis3d data times the 3D tipping axis)')
    args = ap.parse_args(argv)
    n = max(args.samples, 1000)
    tractor = load_tractor(args.tractor or default_tractor_file())
    settings = build_settings(defaults())
    imu, speed = synth(n)
    # warm-up (imports, caches), not timed
    bench_monitor(tractor, settings, imu[:500], speed[:500])

    load_before = os.getloadavg()
    t_mon, t_cpu, t_speed, outs, mon = bench_monitor(tractor, settings, imu, speed)
    t_filt, ests = bench_filter(settings, imu, speed)
    filt = bench_filter.last
    t_filt_py, _ = bench_filter(settings, imu, speed, compiled_step=False)
    t_risk = bench_risk(tractor, settings, ests)
    t_pred, t_pred_pnr = bench_predict(tractor, settings, ests)
    t_conf = bench_confirm(settings, ests)
    t_build, t_ser = bench_shell(mon, outs)

    levels = {}
    for o in outs:
        levels[o.level.name] = levels.get(o.level.name, 0) + 1
    print(f'# bench_monitor: {n} IMU samples at {RATE_HZ} Hz (synthetic), {len(t_speed)} CAN speed updates')
    load = os.getloadavg()
    print(f'python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}; '
          f'load average {load_before[0]:.2f} before, {load[0]:.2f} after (1 min); '
          f'levels seen: {levels}; imu rejected: {mon.counts()["imu"]["rejected"]}; '
          f'predictor runs in the monitor: {mon.risk.schedule.runs} of {len(t_mon)} IMU steps; '
          f'compiled model steps: {filt.compiled_steps} of {filt.counters["imu_accepted"]} fused samples')
    print()
    print('| step | calls | p50 µs | p99 µs | max µs | mean µs |')
    print('|---|---:|---:|---:|---:|---:|')
    rows = [('Monitor.update_imu (filter + risk + level)', t_mon),
            ('Monitor.update_imu, thread CPU time (without preemption)', t_cpu),
            ('  RollFilter.update_imu (EKF predict + gyro/accel update)', t_filt),
            ('  RollFilter.update_imu, Python model around the kernel (compiled_step False, same run)', t_filt_py),
            ('  RiskAssessor.assess (margins, TTR, ROPS energy, prediction, level)', t_risk),
            ('    Predictor.update (point-of-no-return look-ahead, 3 s)', t_pred),
            ('    Predictor.update with a PNR in the horizon (+ safe-speed bisection)', t_pred_pnr or [0]),
            ('    Confirm (tilt trend, persistent PNR, uncertain roll)', t_conf),
            ('Monitor.update_measurement (CAN speed)', t_speed)]
    if t_build is not None:
        rows += [('node shell: state -> RolloverState (rclpy), per published state', t_build),
                 ('node shell: serialise the state (black box)', t_ser)]
    for name, t in rows:
        p50, p99, mx, mean = stats_us(t)
        print(f'| {name} | {len(t)} | {p50:.1f} | {p99:.1f} | {mx:.1f} | {mean:.1f} |')
    p99, p99_cpu = stats_us(t_mon)[1], stats_us(t_cpu)[1]
    print()
    print(f'Monitor.update_imu p99 {p99:.1f} µs wall, {p99_cpu:.1f} µs CPU: wall '
          f'{"meets" if p99 <= 250 else "MISSES"}, CPU {"meets" if p99_cpu <= 250 else "MISSES"} the 250 µs '
          f'target ({1e6 / 1000:.0f} µs between samples at 1 kHz).')
    return 0


if __name__ == '__main__':
    sys.exit(main())
