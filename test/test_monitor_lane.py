"""The monitor's usual IMU step (``Monitor._usual_imu``: the clock, the frame and stamp checks,
the filter's compiled step and the counts in one function) gives what ``update_imu``'s full path
gives, output for output: on any input stream of the property test of the monitor (every stamp
fault, NaN and saturated readings, silences, covariances of every kind), with the records, the
counts, the filter's counters and the diagnostics compared after every step; and end to end, on
the shipped demo recording and a tip with black boxes, every output file of a replay.
The streams must go both ways: thousands of samples by the lane, thousands declined by it."""
import math

import pytest
from hypothesis import HealthCheck, given, settings

from rollover_monitor.estimation.samples import ScalarMeasurement
from rollover_monitor.monitor import Monitor
from rollover_monitor.recordings.replay import replay
from rollover_monitor.settings import build_settings, defaults

from bag_files import files  # noqa: I100 - the tests' own helpers
from conftest import ROOT
from test_monitor_fuzz import T0, TRACTOR, expand, imu_sample, segments, stamp_for


def _without_lane(monitor):
    monitor._usual_imu = lambda *a: None       # every sample takes update_imu's full path
    return monitor


def _record(out):
    """A step's output as text (NaN compares equal to NaN as text)."""
    return repr((out.stamp_ns, out.level, tuple(out.risk), tuple(out.estimate), out.source, out.accepted,
                 out.reason, out.events, out.clock_ns))


def _state(m):
    return repr((m.counts(), m.filter.counters, m.clock_ns, m.level_changes, m.time_resets, m.clock_jumps,
                 [vars(s) for s in m.inputs.values()], m._gate_seen, m._gate_streak, m._imu_offset_ns))


def _feed(m, ev, clock, last_stamp):
    kind = ev[0]
    if kind == 'imu':
        return m.update_imu(imu_sample(ev, stamp_for(ev[1], clock, last_stamp)), arrival_ns=clock)
    if kind == 'speed':
        mode = ev[1]
        v = {'nan': math.nan, 'slip': 6.0}.get(mode, 1.0)
        stamp = clock + 10**12 if mode == 'ahead' else clock
        return m.update_measurement(ScalarMeasurement(stamp, 'ground_speed' if mode == 'ground' else 'wheel_speed', v),
                                    arrival_ns=clock)
    if kind == 'tick':
        return m.tick(clock)
    m.message_lost(ev[1], ev[2])
    return None


TAKEN = {'lane': 0, 'declined': 0}


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(segments)
def test_usual_step_equals_the_full_path_on_any_input(segs):
    lane = Monitor(TRACTOR, build_settings(defaults()))
    full = _without_lane(Monitor(TRACTOR, build_settings(defaults())))
    usual = lane._usual_imu

    def counted(*a):
        out = usual(*a)
        TAKEN['lane' if out is not None else 'declined'] += 1
        return out
    lane._usual_imu = counted
    clock, last_stamp = T0, T0
    for dt, sub in expand(segs):
        clock += int(dt)
        for ev in sub:
            a, b = _feed(lane, ev, clock, last_stamp), _feed(full, ev, clock, last_stamp)
            if ev[0] == 'imu':
                stamp = stamp_for(ev[1], clock, last_stamp)
                if isinstance(stamp, int) and stamp > last_stamp:
                    last_stamp = stamp
            if a is not None:
                assert _record(a) == _record(b), ev
            assert _state(lane) == _state(full), ev
    assert repr(lane.diagnostics(clock)) == repr(full.diagnostics(clock))


def test_the_lane_takes_the_usual_samples_and_declines_the_rest():
    """Only worth something if the streams above went both ways: thousands of samples by the
    lane, and thousands declined by it (the faults, and what follows them until the filter and the
    clock are usual again), so the full path's rules met them."""
    assert TAKEN['lane'] > 1000 and TAKEN['declined'] > 1000, TAKEN


@pytest.mark.parametrize('which', ['demo', 'tip'])
def test_replay_without_the_lane_gives_the_same_files(which, monkeypatch, module_tractor, mixed_bag, tmp_path):
    bag = ROOT / 'bags' / 'demo' if which == 'demo' else mixed_bag
    kw = dict(tractor=module_tractor, names={'bag': which}, blackbox=which == 'tip', writer_process=False)
    replay(bag, tmp_path / 'lane', **kw)
    monkeypatch.setattr(Monitor, '_usual_imu', lambda self, *a: None)
    replay(bag, tmp_path / 'full', **kw)
    a, b = files(tmp_path / 'lane'), files(tmp_path / 'full')
    assert a.keys() == b.keys() and len(a) > 5
    assert [k for k in a if a[k] != b[k]] == []
