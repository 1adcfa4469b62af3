"""Clocks and hostile stamps through the running node: use_sim_time switched at run time, stuck,
zero, re-sent, lagging and future stamps, dropped IMU messages, and the black box after a
future stamp. Sim time (the test publishes /clock) wherever the case allows, so the results do
not depend on the machine's load."""
import math
import time

import pytest
from rclpy.parameter import Parameter

from rollover_monitor import topics
from rollover_monitor.monitor import DIAG_WARN
from rollover_monitor.recordings import synthetic
from rollover_monitor.recordings.replay import replay
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.testing import Harness, diag_level, diag_values, imu_fields, imu_message
from rollover_monitor.settings import defaults

DT = 0.005
NO_SPEED = {'can.enabled': False, 'inputs.require_speed': False, 'diagnostics.period_s': 0.2}
DANGER_ROLL = math.radians(46.0)        # 2.9 deg of static margin: DANGER


@pytest.fixture
def make(context):
    made = []

    def factory(params=None, sim_time=True):
        h = Harness(context, {**NO_SPEED, **(params or {})}, sim_time=sim_time)
        made.append(h)
        return h
    yield factory
    for h in made:
        h.close()


def run(h, seconds, roll=0.0, stamp=lambda sim_ns: sim_ns, every=1):
    """Advance sim time in 5 ms steps, an IMU message every `every` steps stamped stamp(sim)."""
    for i in range(int(round(seconds / DT))):
        h.advance(DT)
        if i % every == 0:
            h.publish_imu(roll, stamp_ns=stamp(h.sim_ns))


def sequence(levels):
    out = []
    for lv in levels:
        if not out or out[-1] != lv:
            out.append(lv)
    return out


def test_use_sim_time_cannot_be_switched_on_at_run_time(make):
    """Switched on with nothing on /clock, the watchdog tick would stop: refused, and a silent
    IMU still turns into SENSOR_FAULT."""
    h = make(sim_time=False)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        h.publish_imu(0.0)
        h.spin_for(DT)
    res = h.node.set_parameters([Parameter('use_sim_time', value=True)])
    assert not res[0].successful and 'read-only' in res[0].reason
    assert h.node.get_parameter('use_sim_time').value is False
    assert h.spin_until(lambda: h.levels() and h.levels()[-1] == Level.SENSOR_FAULT, 3.0), h.level_sequence()


def test_stuck_driver_stamp_is_a_fault_that_holds(make):
    h = make()
    run(h, 0.8)
    assert h.levels()[-1] == Level.OK
    frozen = h.sim_ns
    n = len(h.received[topics.STATE])
    run(h, 1.0, stamp=lambda s: frozen)                    # one stamp re-sent at 200 Hz
    stuck = sequence(h.levels()[n:])
    assert stuck in ([Level.OK, Level.SENSOR_FAULT], [Level.SENSOR_FAULT]), stuck    # no flapping
    assert int(diag_values(h.find_diagnostic(': imu'))['rejected_stamp_not_advancing']) >= 150
    n = len(h.received[topics.STATE])
    run(h, 0.3)                                            # advancing again: still held
    assert set(h.levels()[n:]) == {Level.SENSOR_FAULT}
    run(h, 0.4)
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.OK


def test_zero_stamps_are_never_ok(make):
    h = make()
    run(h, 1.0, stamp=lambda s: 0)
    h.spin_for(0.05)
    assert h.levels() and set(h.levels()) == {Level.SENSOR_FAULT}
    assert int(diag_values(h.find_diagnostic(': imu'))['rejected_stamp_behind']) >= 150


def test_a_resent_sample_does_not_clear_a_held_danger(make):
    h = make()
    run(h, 0.8, roll=DANGER_ROLL)
    assert h.levels()[-1] == Level.DANGER
    run(h, 0.1, roll=math.radians(40.0))                   # WARNING figures, DANGER held (min_hold_s 1 s)
    last = h.sim_ns
    h.advance(DT)
    n = len(h.received[topics.STATE])
    h.publish_imu(math.radians(40.0), stamp_ns=last)       # the same sample again
    h.spin_for(0.05)
    assert h.levels()[n:] == [Level.DANGER], h.levels()[n:]
    assert [rx.msg.data for rx in h.received[topics.STOP][-1:]] == [True]
    assert diag_values(h.find_diagnostic(': estimator'))['time_resets'] == '0'


def test_imu_stamps_150ms_behind_the_node_clock_never_change_the_level(make):
    h = make()
    run(h, 2.5, stamp=lambda s: s - 150_000_000)
    h.spin_for(0.05)
    assert h.level_sequence() == [Level.SENSOR_FAULT, Level.OK]
    stops = [rx.msg.data for rx in h.received[topics.STOP]]
    assert sequence(stops) == [True, False]                # /rollover/stop does not toggle
    st = h.find_diagnostic(': imu')
    assert diag_level(st) == DIAG_WARN and float(diag_values(st)['stamp_offset_s']) == pytest.approx(-0.15, abs=1e-3)


def test_dropped_imu_messages_are_counted_and_warned(make):
    h = make({'inputs.imu_rate_hz': 200.0})
    run(h, 0.8)
    run(h, 1.2, every=3)                                   # two of three messages lost
    h.spin_for(0.05)
    st = h.find_diagnostic(': imu', lambda s: int(diag_values(s)['missed_by_stamp_gaps']) > 0)
    assert st is not None
    values = diag_values(st)
    assert int(values['missed_by_stamp_gaps']) >= 100
    assert h.find_diagnostic(': imu', lambda s: diag_level(s) == DIAG_WARN and 'lost' in s.message) is not None


def test_a_future_stamp_does_not_disable_the_black_box(make, tmp_path):
    # the roll steps to 40 deg at once (no roll rate); the predicted point of no return would call
    # that step DANGER at once, and this test needs a WARNING before the DANGER
    h = make({'blackbox.directory': str(tmp_path), 'blackbox.pre_s': 1.0, 'blackbox.post_s': 0.5,
              'prediction.enabled': False})
    run(h, 0.8)
    h.advance(DT)
    h.publish_imu(0.0, stamp_ns=h.sim_ns + 365 * 86400 * 10**9)     # a year ahead
    run(h, 0.3)
    # WARNING: a roll step with a still gyro is first gated as a bump (filter.accel_gate_recovery)
    # and then converges over a few seconds
    run(h, 4.0, roll=math.radians(40.0))
    n = len(h.received[topics.STATE])
    run(h, 2.0, roll=DANGER_ROLL)                          # WARNING -> DANGER, then past the post window
    assert Level.WARNING in h.levels()[:n] and Level.DANGER in h.levels()[n:]
    assert int(diag_values(h.find_diagnostic(': imu'))['rejected_stamp_ahead']) == 1
    assert h.spin_until(lambda: list(tmp_path.glob("blackbox_*")), 10.0), str(h.node.blackbox.values())


def test_node_and_replay_agree_with_an_offset_clock(make, tmp_path, tractor):
    """IMU stamps 150 ms behind the clock; a tip to DANGER and back. The node (sim time) and the
    replay of the same messages (bag receive time = the node's clock) give the same levels."""
    h = make()

    def roll_at(t):
        return math.radians(min(46.0, 5.0 + 20.0 * max(t - 1.0, 0.0)))

    msgs = []
    t0 = h.sim_ns
    for i in range(int(4.0 / DT)):
        h.advance(DT)
        t = (h.sim_ns - t0) * 1e-9
        roll = roll_at(t) if t < 3.0 else 0.0
        stamp = h.sim_ns - 150_000_000
        h.publish_imu(roll, stamp_ns=stamp)
        msgs.append((topics.IMU, topics.INPUT_TOPICS[topics.IMU], h.sim_ns, imu_fields(stamp, roll)))
    h.spin_for(0.05)
    node_levels = [Level(x).name for x in h.level_sequence()]
    bag = synthetic.write_bag(tmp_path / 'offset', msgs)
    values = {**defaults(), **NO_SPEED}
    res = replay(bag, tmp_path / 'out', tractor=tractor, values=values)
    changes = res.summary['levels']['changes']
    replay_levels = [changes[0]['from']] + [c['to'] for c in changes]
    assert node_levels == replay_levels
    assert 'DANGER' in node_levels


def test_imu_frame_is_checked(make):
    h = make({'imu_frame': 'imu_link'})
    run(h, 0.8)
    assert h.levels()[-1] == Level.OK
    for _ in range(40):
        h.advance(DT)
        h.publish_imu(None, msg=imu_message(h.sim_ns, 0.0, frame_id='camera_link'))
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.SENSOR_FAULT
    assert h.node.monitor.counts()['imu']['reasons']['wrong_frame'] == 40


def test_outputs_carry_the_base_frame(make):
    h = make({'base_frame': 'chassis'})
    run(h, 0.2)
    h.spin_for(0.05)
    assert {rx.msg.header.frame_id for rx in h.received[topics.STATE]} == {'chassis'}
