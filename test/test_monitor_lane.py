"""The monitor's usual IMU step (``Monitor._usual_imu``: the clock, the frame and stamp checks,
the filter's compiled step and the counts in one function) gives what ``update_imu``'s full path
gives, output for output: on any input stream of the property test of the monitor (every stamp
fault, NaN and saturated readings, silences, covariances of every kind), with the records, the
counts, the filter's counters and the diagnostics compared after every step; and end to end, on
the shipped demo recording and a tip with black boxes, every output file of a replay.
The shell's side varies too (the frame: the expected one, none, another; the arrival: the clock,
none, a little behind it), and the filter's state, sums and counts are compared with the rest. The
streams must go both ways: thousands of samples by the lane, hundreds declined by it. (The
shortcuts after the lane, in the assessment and the output schedule, are the same code in both
monitors: the replays' outputs hashed bit-identical to the code before them when they came in.)"""
import math

import pytest
from hypothesis import HealthCheck, given, settings

from rollover_monitor.estimation.samples import ScalarMeasurement
from rollover_monitor.monitor import Monitor
from rollover_monitor.recordings.replay import replay
from rollover_monitor.settings import build_settings, defaults

from bag_files import files  # noqa: I100 - the tests' own helpers
from conftest import ROOT
from test_monitor_fuzz import DANGER_FAULT_OK, T0, TRACTOR, UP_AND_DOWN, expand, imu_sample, segments, stamp_for


def _without_lane(monitor):
    monitor._usual_imu = lambda *a: None       # every sample takes update_imu's full path
    return monitor


def _record(out):
    """A step's output as text (NaN compares equal to NaN as text)."""
    return repr((out.stamp_ns, out.level, tuple(out.risk), tuple(out.estimate), out.source, out.accepted,
                 out.reason, out.events, out.clock_ns))


def _state(m):
    f = m.filter
    return repr((m.counts(), f.counters, m.clock_ns, m.level_changes, m.time_resets, m.clock_jumps,
                 [vars(s) for s in m.inputs.values()], m._gate_seen, m._gate_streak, m._imu_offset_ns,
                 f._ekf.x.tolist(), f._ekf.P.tolist(), f._nis_sum, f._nis_count, f.compiled_steps, f._stamp))


def _feed(m, ev, clock, last_stamp, k):
    """Event `ev` of the fuzz at `clock`; the k-th IMU event also varies what the shell hands over:
    the frame (the expected one, none, another) and the arrival (the clock, none, a little behind)."""
    kind = ev[0]
    if kind == 'imu':
        frame = ('imu_link', 'imu_link', None, 'imu_link', 'camera_link')[k % 5]
        arrival = None if k % 11 == 3 else clock - 3_000_000 if k % 7 == 2 else clock
        return m.update_imu(imu_sample(ev, stamp_for(ev[1], clock, last_stamp)), arrival_ns=arrival, frame_id=frame)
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


def compare(segs) -> dict:
    """Both monitors through the fuzz stream of `segs`, compared after every step (and their
    diagnostics every 500 events); how often the lane took a sample and declined one."""
    values = dict(defaults(), imu_frame='imu_link')
    lane = Monitor(TRACTOR, build_settings(values))
    full = _without_lane(Monitor(TRACTOR, build_settings(values)))
    usual, taken = lane._usual_imu, {'lane': 0, 'declined': 0}

    def counted(*a):
        out = usual(*a)
        taken['lane' if out is not None else 'declined'] += 1
        return out
    lane._usual_imu = counted
    clock, last_stamp, k, n = T0, T0, 0, 0
    for dt, sub in expand(segs):
        clock += int(dt)
        for ev in sub:
            a, b = _feed(lane, ev, clock, last_stamp, k), _feed(full, ev, clock, last_stamp, k)
            n += 1
            if ev[0] == 'imu':
                k += 1
                stamp = stamp_for(ev[1], clock, last_stamp)
                if isinstance(stamp, int) and stamp > last_stamp:
                    last_stamp = stamp
            if a is not None:
                assert _record(a) == _record(b), ev
            assert _state(lane) == _state(full), ev
            if n % 500 == 0:
                assert repr(lane.diagnostics(clock)) == repr(full.diagnostics(clock))
    assert repr(lane.diagnostics(clock)) == repr(full.diagnostics(clock))
    return taken


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(segments)
def test_usual_step_equals_the_full_path_on_any_input(segs):
    compare(segs)


def test_the_lane_takes_the_usual_samples_and_declines_the_rest():
    """Only worth something if the streams go both ways: on two drives of the property test (a
    tip, a silence, levels up and down), thousands of samples by the lane, and hundreds declined
    by it (the wrong frames, the silences and what follows them until the filter and the clock are
    usual again), so the full path's rules met them."""
    taken = {'lane': 0, 'declined': 0}
    for segs in (DANGER_FAULT_OK, UP_AND_DOWN):
        for key, n in compare(segs).items():
            taken[key] += n
    assert taken['lane'] > 1000 and taken['declined'] > 300, taken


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
