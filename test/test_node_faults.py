"""Faults through the running node: each produces its diagnostic and level, and the node keeps
running (it still publishes afterwards).

Most tests run on sim time (use_sim_time, /clock published by the test) so that timeouts are
exact; the CAN ones use the system clock (the node stamps frames with its clock on receipt).
"""
import math
import time

import can
import pytest

from rollover_monitor import topics
from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
from rollover_monitor.monitor import DIAG_ERROR, DIAG_OK, DIAG_WARN
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.testing import Harness, diag_level, diag_values, imu_message, unique

ROLL = math.radians(10.0)
DT = 0.005
TOPIC_CAN = {'can.enabled': False}        # CAN values from /can/* topics, published by the test


@pytest.fixture
def make(context):
    made = []

    def factory(params=None, sim_time=True, **kw):
        h = Harness(context, params, sim_time=sim_time, **kw)
        made.append(h)
        return h
    yield factory
    for h in made:
        h.close()


def run(h, seconds, imu=True, speed=None, imu_msg=None):
    """Advance sim time in 5 ms steps; IMU every step, speed (m/s) every 10th step (20 Hz).
    Returns the sim time of the last speed message (or None)."""
    last_speed = None
    for i in range(int(round(seconds / DT))):
        h.advance(DT)
        if imu_msg is not None:
            h.publish_imu(None, msg=imu_msg(h.sim_ns))
        elif imu:
            h.publish_imu(ROLL)
        if speed is not None and i % 10 == 0:
            h.publish_speed(speed)
            last_speed = h.sim_ns
    return last_speed


def first_sim_ns(h, level, since=0):
    for rx in h.received[topics.STATE][since:]:
        if rx.msg.level == level:
            return rx.sim_ns
    return None


def still_publishing(h, seconds=0.2, sim=True, **kw):
    n = len(h.received[topics.STATE])
    if sim:
        run(h, seconds, **kw)
    else:
        for _ in range(int(seconds / DT)):
            h.publish_imu(ROLL)
            h.spin_for(DT)
    h.spin_for(0.05)
    return len(h.received[topics.STATE]) > n


# ------------------------------------------------------------------------------------------------
def test_imu_silence_is_sensor_fault_and_error_within_timeout(make):
    h = make({**TOPIC_CAN, 'inputs.require_speed': False})
    timeout = h.node.monitor.timeouts['imu']
    run(h, 0.8)
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.OK
    last_imu = h.sim_ns
    n = len(h.received[topics.STATE])
    run(h, 0.4, imu=False)
    t_fault = first_sim_ns(h, Level.SENSOR_FAULT, n)
    assert t_fault is not None, h.level_sequence()
    delay = (t_fault - last_imu) * 1e-9
    assert timeout < delay <= timeout + h.node.tick_period_s + 2 * DT, delay
    st = h.find_diagnostic(': imu', lambda s: diag_level(s) == DIAG_ERROR)   # silent + required: ERROR
    assert st is not None and st.name == 'rollover_monitor: imu'
    assert 'silent' in st.message
    risk = h.find_diagnostic(': rollover risk')
    assert risk is not None and diag_values(risk)['level'] == 'SENSOR_FAULT'
    assert h.node.monitor.last.risk.stop_request            # advice.stop_on_fault
    # back to OK when the IMU has been valid again for inputs.recovery_hold_s (0.5 s), not before
    n = len(h.received[topics.STATE])
    run(h, 0.3)
    assert set(h.levels()[n:]) == {Level.SENSOR_FAULT}
    run(h, 0.4)
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.OK


BAD_IMU = {
    'nan': lambda m: setattr(m.linear_acceleration, 'y', math.nan),
    'inf': lambda m: setattr(m.angular_velocity, 'x', math.inf),
    'saturated_gyro': lambda m: setattr(m.angular_velocity, 'z', 40.0),      # >= filter.gyro_saturation 35
    'saturated_accel': lambda m: setattr(m.linear_acceleration, 'z', 200.0),  # >= 16 g
    'nan_covariance': lambda m: m.angular_velocity_covariance.__setitem__(4, math.nan),
}


@pytest.mark.parametrize('kind', sorted(BAD_IMU))
def test_bad_imu_values_are_rejected_counted_and_never_ok(make, kind):
    h = make({**TOPIC_CAN, 'inputs.require_speed': False, 'diagnostics.period_s': 0.1})
    spoil = BAD_IMU[kind]

    def bad(stamp):
        m = imu_message(stamp, ROLL)
        if kind == 'nan_covariance':
            m.angular_velocity_covariance[0] = 0.01      # a provided covariance with a NaN inside
        spoil(m)
        return m

    run(h, 0.5, imu_msg=bad)
    h.spin_for(0.05)
    assert h.levels() and Level.OK not in h.levels(), h.level_sequence()
    assert set(h.levels()) == {Level.SENSOR_FAULT}
    st = h.find_diagnostic(': imu')
    values = diag_values(st)
    assert int(values['rejected']) >= 50 and int(values['processed']) == 0, values
    assert int(values.get('rejected_invalid', 0)) >= 50, values
    assert diag_level(st) == DIAG_ERROR                      # required, never a valid sample
    # good data -> OK; bad data alone does not keep the IMU alive -> SENSOR_FAULT again
    run(h, 0.7)
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.OK
    n = len(h.received[topics.STATE])
    run(h, 0.3, imu_msg=bad)
    assert first_sim_ns(h, Level.SENSOR_FAULT, n) is not None
    assert still_publishing(h)


def test_speed_silence_with_require_speed_is_sensor_fault(make):
    h = make({**TOPIC_CAN, 'inputs.require_speed': True, 'diagnostics.period_s': 0.1})
    last_speed = run(h, 0.8, speed=2.0)
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.OK, h.level_sequence()
    n = len(h.received[topics.STATE])
    run(h, 0.8)                                            # IMU continues, speed silent
    t_fault = first_sim_ns(h, Level.SENSOR_FAULT, n)
    assert t_fault is not None, h.level_sequence()
    delay = (t_fault - last_speed) * 1e-9
    timeout = h.node.monitor.timeouts['speed']
    assert timeout < delay <= timeout + h.node.tick_period_s + 2 * DT, delay
    st = h.find_diagnostic(': can speed', lambda s: diag_level(s) == DIAG_ERROR)
    assert st is not None and st.name == 'rollover_monitor: can speed'
    risk = h.find_diagnostic(': rollover risk', lambda s: diag_values(s)['level'] == 'SENSOR_FAULT')
    assert 'speed silent' in diag_values(risk)['fault']
    run(h, 0.7, speed=2.0)
    h.spin_for(0.05)
    assert h.levels()[-1] == Level.OK


def test_speed_silence_without_require_speed_is_only_a_warning(make):
    h = make({**TOPIC_CAN, 'inputs.require_speed': False, 'diagnostics.period_s': 0.1})
    run(h, 0.6, speed=2.0)
    run(h, 0.8)
    h.spin_for(0.05)
    assert h.level_sequence() == [Level.SENSOR_FAULT, Level.OK]        # start-up only
    st = h.find_diagnostic(': can speed')
    assert diag_level(st) == DIAG_WARN and 'silent' in st.message


def test_timestamp_going_backwards_is_refused_and_counted(make):
    h = make({**TOPIC_CAN, 'inputs.require_speed': False, 'diagnostics.period_s': 0.1})
    run(h, 0.8)
    h.publish_imu(ROLL, stamp_ns=h.sim_ns - 500_000_000)       # 0.5 s in the past
    run(h, 0.3)
    h.spin_for(0.05)
    st = h.find_diagnostic(': imu', lambda s: int(diag_values(s).get('rejected_stamp_not_advancing', 0)) >= 1)
    assert st is not None
    est = diag_values(h.find_diagnostic(': estimator'))
    assert est['time_resets'] == '0', est
    assert set(h.levels()[-60:]) == {Level.OK}                  # never left OK
    assert still_publishing(h)


# ------------------------------------------------------------------------------------------------
def _send(bus, arb, data, extended=True):
    bus.send(can.Message(arbitration_id=arb, data=data, is_extended_id=extended))


def test_malformed_and_unknown_frames_are_counted_in_can_diagnostic(make):
    channel = unique('rollover_faults')
    h = make({'can.interface': 'virtual', 'can.channel': channel, 'diagnostics.period_s': 0.1,
              'inputs.imu_timeout_s': 1.0, 'inputs.speed_timeout_s': 2.0, 'inputs.recovery_hold_s': 0.1},
             sim_time=False)
    bus = can.Bus(interface='virtual', channel=channel)
    try:
        ssi2_id, ssi2 = encode_ssi2(ROLL, 0.0)
        wbsd_id, wbsd = encode_wbsd(1.0)
        _send(bus, ssi2_id, ssi2[:3])                  # short DLC: malformed
        _send(bus, 0x18FEEE00, bytes(8))               # ET1 engine temperature: not in the DBC
        _send(bus, 0x123, bytes(8), extended=False)    # 11-bit id
        _send(bus, wbsd_id, b'\xff\xff' + wbsd[2:])    # speed 0xFFFF: not available
        # then good traffic: the node goes on
        end = time.monotonic() + 1.0
        k = 0
        while time.monotonic() < end:
            h.publish_imu(ROLL, speed=1.0)
            if k % 10 == 0:
                _send(bus, ssi2_id, ssi2)
                _send(bus, wbsd_id, wbsd)
            k += 1
            h.spin_for(DT)

        def can_diag_ok(s):
            v = diag_values(s)
            return int(v['malformed']) >= 1 and int(v['unknown_id']) >= 1
        assert h.spin_until(lambda: h.find_diagnostic(': can bus', can_diag_ok) is not None, 2.0)
        values = diag_values(h.find_diagnostic(': can bus', can_diag_ok))
        assert int(values['malformed']) == 1 and int(values['unknown_id']) == 1, values
        assert int(values['non_extended']) == 1 and int(values['not_available']) >= 1, values
        assert values['state'] == 'open' and values['source'] == f'virtual:{channel}'
        # the report right after the malformed frame was a WARN
        warn = h.find_diagnostic(': can bus', lambda s: diag_level(s) == DIAG_WARN and 'malformed' in s.message)
        assert warn is not None
        assert h.levels()[-1] == Level.OK, (h.level_sequence(), h.node.monitor.counts())
        assert h.node.can.counters()['callback_errors'] == 0
    finally:
        bus.shutdown()


def test_bus_that_cannot_be_opened_is_error_and_node_runs(make):
    h = make({'can.interface': 'socketcan', 'can.channel': unique('nosuchcan')[:15],
              'diagnostics.period_s': 0.1}, sim_time=False)
    assert h.spin_until(lambda: h.find_diagnostic(': can bus') is not None, 2.0)
    st = h.find_diagnostic(': can bus')
    assert diag_level(st) == DIAG_ERROR and 'cannot open' in st.message
    assert 'last_error' in diag_values(st)
    # no CAN speed (require_speed): SENSOR_FAULT, but the node publishes on
    for _ in range(40):
        h.publish_imu(ROLL)
        h.spin_for(DT)
    assert h.levels() and set(h.levels()) == {Level.SENSOR_FAULT}
    node = h.find_diagnostic(': node')
    assert diag_level(node) in (DIAG_OK, DIAG_WARN)
    assert diag_values(node)['callback_errors'] == '0'


def test_can_log_file_is_replayed_then_reported_finished(make, tmp_path):
    from rollover_monitor.canbus import write_log
    ssi2_id, ssi2 = encode_ssi2(ROLL, 0.0)
    wbsd_id, wbsd = encode_wbsd(1.0)
    t0 = 1_600_000_000_000_000_000              # a recording from another day: restamped on receipt
    frames = []
    for k in range(30):                          # 1.5 s of frames at 20 Hz
        frames += [(t0 + k * 50_000_000, ssi2_id, ssi2, True), (t0 + k * 50_000_000 + 1000, wbsd_id, wbsd, True)]
    log = tmp_path / 'bus.log'
    write_log(log, frames)
    # wall clock (the node stamps CAN frames on receipt): timeouts wide enough for a loaded machine
    h = make({'can.log_file': str(log), 'diagnostics.period_s': 0.1, 'inputs.imu_timeout_s': 1.0,
              'inputs.speed_timeout_s': 2.0, 'inputs.recovery_hold_s': 0.1}, sim_time=False)
    end = time.monotonic() + 1.2
    while time.monotonic() < end:
        h.publish_imu(ROLL, speed=1.0)
        h.spin_for(DT)
    assert Level.OK in h.levels(), h.level_sequence()             # CAN speed from the log
    assert h.node.monitor.counts()['speed']['processed'] >= 5
    assert h.spin_until(lambda: h.find_diagnostic(': can bus', lambda s: 'finished' in s.message) is not None, 3.0)
    st = h.find_diagnostic(': can bus', lambda s: 'finished' in s.message)
    assert diag_level(st) == DIAG_WARN and diag_values(st)['source'] == str(log)
    assert int(diag_values(st)['values']) == 90                   # 30 x (roll, pitch, speed)
    assert still_publishing(h, sim=False)


def test_out_of_range_and_nan_can_values_are_rejected_and_counted(make):
    """A slope beyond the physical range (|roll| > 90 deg), a NaN slope and an absurd speed on the
    /can/* topics are rejected, counted in their diagnostics, and never change the level."""
    h = make({**TOPIC_CAN, 'diagnostics.period_s': 0.1})
    run(h, 0.8, speed=0.0)
    assert h.levels()[-1] == Level.OK
    for bad in (math.radians(120.0), math.nan, -math.inf):
        h.publish_slope(bad, 0.0)
        h.advance(DT)
        h.publish_imu(ROLL)
    h.publish_speed(400.0)                                  # 400 m/s: not a tractor
    run(h, 0.3, speed=0.0)
    h.spin_for(0.05)
    counts = h.node.monitor.counts()
    assert counts['slope']['reasons'].get('invalid', 0) >= 3, counts
    assert counts['speed']['reasons'].get('invalid', 0) >= 1, counts
    slope = diag_values(h.find_diagnostic(': can slope', lambda s: int(diag_values(s).get('rejected', 0)) >= 3))
    assert int(slope['rejected_invalid']) >= 3, slope
    assert h.levels()[-1] == Level.OK
    assert still_publishing(h)
