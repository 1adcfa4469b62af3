"""The monitor's time base and hostile stamps (pure core, no ROS): arrival time on the monitor
clock judges silence and holds, header stamps drive the filter; stuck, zero, re-sent, future
and lagging stamps never make the level flap or fall."""
import math

from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
from rollover_monitor.monitor import DIAG_OK, DIAG_WARN, Monitor
from rollover_monitor.paths import default_tractor_file
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import build_settings, defaults
from rollover_monitor.tractor import load_tractor

G = 9.80665
MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000          # a realistic epoch clock


def make(**over):
    values = defaults()
    values.update(over)
    return Monitor(load_tractor(default_tractor_file()), build_settings(values))


def imu(stamp_ns, roll=0.0, rate=0.0, speed=0.0, yaw_rate=0.0):
    q = yaw_rate * math.tan(roll)
    return ImuSample(stamp_ns, [rate, q, yaw_rate],
                     [0.0, G * math.sin(roll) + speed * yaw_rate, G * math.cos(roll) - speed * q])


class Drive:
    """Feeds a monitor like the node does: IMU at 200 Hz, speed at 20 Hz, a tick every 20 ms,
    all arriving at `clock`; `stamp(clock)` gives the IMU header stamp."""

    def __init__(self, m, t0=T0):
        self.m, self.clock, self.levels, self.stops = m, t0, [], []

    def run(self, seconds, roll=0.0, stamp=lambda c: c, imu_on=True, speed=0.0, yaw_rate=0.0,
            wheel=None):
        m = self.m
        for i in range(int(round(seconds / 0.005))):
            self.clock += 5 * MS
            c = self.clock
            if imu_on:
                self._rec(m.update_imu(imu(stamp(c), roll, speed=speed, yaw_rate=yaw_rate), arrival_ns=c))
            if i % 10 == 0:
                w = speed if wheel is None else wheel(c)
                self._rec(m.update_measurement(ScalarMeasurement(c, 'wheel_speed', w), arrival_ns=c))
            if i % 4 == 0:
                self._rec(m.tick(c))
        return self

    def _rec(self, out):
        self.levels.append(out.level)
        self.stops.append(out.risk.stop_request)

    def changes(self):
        seq = []
        for lv in self.levels:
            if not seq or seq[-1] != lv:
                seq.append(lv)
        return seq


def test_imu_stamps_150ms_behind_the_clock_never_change_the_level():
    m = make()
    d = Drive(m).run(3.0, stamp=lambda c: c - 150 * MS)
    assert d.changes() == [Level.SENSOR_FAULT, Level.OK]            # start-up only, then steady
    assert len(m.level_changes) == 1
    diag = {x.name: x for x in m.diagnostics(d.clock)}['rollover_monitor: imu']
    assert diag.level == DIAG_WARN and 'off the clock' in diag.message
    assert float(diag.values['stamp_offset_s']) == -0.15
    assert m.counts()['imu']['rejected'] == 0


def test_stuck_stamp_is_a_fault_that_holds_until_stamps_advance_for_the_hold_time():
    m = make()
    d = Drive(m).run(1.0)
    assert d.levels[-1] == Level.OK
    frozen = d.clock
    n = len(d.levels)
    d.run(1.0, stamp=lambda c: frozen)                 # the driver re-sends one stamp at 200 Hz
    stuck = d.levels[n:]
    assert stuck[-1] == Level.SENSOR_FAULT
    first = stuck.index(Level.SENSOR_FAULT)
    assert set(stuck[first:]) == {Level.SENSOR_FAULT}               # holds: no flapping
    assert m.counts()['imu']['reasons']['stamp_not_advancing'] >= 190
    n = len(d.levels)
    d.run(0.4)                                         # stamps advance again: still held
    assert set(d.levels[n:]) == {Level.SENSOR_FAULT}
    d.run(0.3)                                         # 0.7 s > recovery_hold_s (0.5 s)
    assert d.levels[-1] == Level.OK


def test_zero_stamps_are_never_ok():
    m = make()
    d = Drive(m).run(1.0, stamp=lambda c: 0)
    assert set(d.levels) == {Level.SENSOR_FAULT}
    assert m.counts()['imu']['reasons']['stamp_behind'] == 200


def test_a_resent_sample_never_lowers_a_held_danger():
    m = make()
    d = Drive(m).run(1.0, roll=math.radians(46.0))     # beyond the DANGER margin
    assert d.levels[-1] == Level.DANGER and d.stops[-1]
    dup = m.last.stamp_ns
    for _ in range(3):                                 # the same sample sent again
        d.clock += 5 * MS
        out = m.update_imu(imu(dup, math.radians(46.0)), arrival_ns=d.clock)
        assert out.level == Level.DANGER and out.risk.stop_request and out.reason == 'stamp_not_advancing'
    assert m.filter.counters['time_reset'] == 0


def test_a_new_time_line_resets_the_filter_but_never_lowers_the_level():
    """A looping player: clock and stamps both jump back 60 s. The filter restarts; the level
    keeps DANGER and falls only by its own hold and hysteresis."""
    m = make()
    d = Drive(m).run(1.0, roll=math.radians(46.0))
    assert d.levels[-1] == Level.DANGER
    d.clock -= 60_000_000_000
    n = len(d.levels)
    d.run(0.5, roll=0.0)
    assert m.filter.counters['time_reset_backwards'] == 1
    assert set(d.levels[n:]) == {Level.DANGER}                      # held min_hold_s (1 s) anew
    d.run(1.0, roll=0.0)
    assert d.levels[-1] == Level.OK


def test_a_future_stamp_is_rejected_and_cannot_push_the_clock():
    m = make()
    d = Drive(m).run(1.0)
    out = m.update_imu(imu(d.clock + 365 * 86400 * 10**9), arrival_ns=d.clock + 1 * MS)
    assert out.reason == 'stamp_ahead' and m.clock_ns == d.clock + 1 * MS
    d.run(1.0)
    assert set(d.levels[-200:]) == {Level.OK}
    assert m.counts()['imu']['reasons']['stamp_ahead'] == 1


def test_leaving_sensor_fault_returns_to_the_level_before_it_and_then_falls_by_its_rules():
    m = make()
    d = Drive(m).run(1.0, roll=math.radians(46.0))
    assert d.levels[-1] == Level.DANGER
    n = len(d.levels)
    d.run(0.3, imu_on=False)                           # IMU silent: SENSOR_FAULT
    assert d.levels[-1] == Level.SENSOR_FAULT
    d.run(0.6, roll=0.0)                               # back, level ground, past the hold
    after = d.changes()[d.changes().index(Level.SENSOR_FAULT, 1):]
    assert after[:2] == [Level.SENSOR_FAULT, Level.DANGER], d.changes()[n:]
    d.run(1.5, roll=0.0)                               # then by hold and hysteresis
    assert d.levels[-1] == Level.OK


def test_gated_wheel_speed_in_a_turn_is_an_inconsistency_not_a_fault():
    """Benign turning at 4 m/s: for 2 s the wheels slip and the wheel speed reads 6 m/s. The gate
    rejects it (an inconsistency, with its own diagnostic); the speed input is alive, so no
    SENSOR_FAULT."""
    m = make()
    d = Drive(m).run(2.0, roll=math.radians(5.0), speed=4.0, yaw_rate=0.3)
    assert d.levels[-1] != Level.SENSOR_FAULT
    n = len(d.levels)
    d.run(2.0, roll=math.radians(5.0), speed=4.0, yaw_rate=0.3, wheel=lambda c: 6.0)
    d.run(1.0, roll=math.radians(5.0), speed=4.0, yaw_rate=0.3)
    assert Level.SENSOR_FAULT not in d.levels[n:], d.changes()
    assert m.counts()['speed']['reasons'].get('gated', 0) >= 10
    diags = {x.name: x for x in m.diagnostics(d.clock)}
    assert int(diags['rollover_monitor: consistency'].values['gated_can_speed']) >= 10
    assert diags['rollover_monitor: can speed'].level in (DIAG_OK, DIAG_WARN)


def test_stamp_gaps_count_missed_messages_and_warn_past_the_bound():
    m = make(**{'inputs.imu_rate_hz': 200.0})
    d = Drive(m).run(1.0)
    m.diagnostics(d.clock)
    for i in range(200):                               # every second IMU message lost
        d.clock += 5 * MS
        if i % 2 == 0:
            m.update_imu(imu(d.clock), arrival_ns=d.clock)
        if i % 10 == 0:
            m.update_measurement(ScalarMeasurement(d.clock, 'wheel_speed', 0.0), arrival_ns=d.clock)
    m.message_lost('imu', 3)
    diag = {x.name: x for x in m.diagnostics(d.clock)}['rollover_monitor: imu']
    assert int(diag.values['missed_by_stamp_gaps']) == 99 and int(diag.values['lost']) == 3
    assert diag.level == DIAG_WARN and 'lost' in diag.message
    c = m.counts()['imu']
    assert c['received'] == c['processed'] + c['rejected'] and c['lost'] == 3


def test_an_imu_below_its_expected_rate_is_warn_like_frequency_status():
    m = make(**{'inputs.imu_rate_hz': 200.0, 'inputs.imu_timeout_s': 0.2})
    d = Drive(m).run(1.0)
    for _ in range(3):                                 # 2 s at 40 Hz: a fifth of the expected 200 Hz
        for i in range(40):
            d.clock += 25 * MS
            m.update_imu(imu(d.clock), arrival_ns=d.clock)
            if i % 2 == 0:
                m.update_measurement(ScalarMeasurement(d.clock, 'wheel_speed', 0.0), arrival_ns=d.clock)
        diag = {x.name: x for x in m.diagnostics(d.clock)}['rollover_monitor: imu']
    assert float(diag.values['rate_hz']) == 40.0 and diag.values['expected_rate_hz'] == '200'
    assert diag.level == DIAG_WARN and 'rate' in diag.message
    assert m.last.level == Level.OK                    # a slow IMU is a warning, not a fault
