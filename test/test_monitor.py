"""The monitor pipeline (pure core): staleness, fault levels, counts, determinism."""
import math

from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
from rollover_monitor.monitor import DIAG_ERROR, DIAG_WARN, Monitor
from rollover_monitor.paths import default_tractor_file
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import build_settings, defaults
from rollover_monitor.tractor import load_tractor

G = 9.80665
MS = 1_000_000


def imu(stamp_ns, roll=0.0, rate=0.0):
    return ImuSample(stamp_ns, [rate, 0.0, 0.0], [0.0, G * math.sin(roll), G * math.cos(roll)])


def run_level_ok(m, seconds=1.0, t0=0):
    out = None
    for i in range(int(seconds * 200)):
        s = t0 + i * 5 * MS
        out = m.update_imu(imu(s))
        if i % 10 == 0:
            m.update_measurement(ScalarMeasurement(s, 'speed', 0.0))
    return out, s


def make(**over):
    values = defaults()
    values.update(over)
    return Monitor(load_tractor(default_tractor_file()), build_settings(values))


def test_no_data_is_a_sensor_fault_never_ok():
    m = make()
    assert m.tick(0).level == Level.SENSOR_FAULT
    diags = {d.name: d for d in m.diagnostics(0)}
    assert diags['rollover_monitor: imu'].level == DIAG_ERROR       # silent and required: ERROR, not STALE
    assert diags['rollover_monitor: can slope'].level == DIAG_WARN  # silent and optional


def test_silent_imu_gives_sensor_fault_within_timeout():
    m = make()
    out, last = run_level_ok(m)
    assert out.level == Level.OK
    assert m.tick(last + 90 * MS).level == Level.OK            # within the 0.1 s timeout
    out = m.tick(last + 101 * MS)
    assert out.level == Level.SENSOR_FAULT and out.risk.stop_request
    assert 'imu silent' in out.risk.reasons[0]
    d = {d.name: d for d in m.diagnostics(last + 101 * MS)}
    assert d['rollover_monitor: imu'].level == DIAG_ERROR
    assert d['rollover_monitor: rollover risk'].level == DIAG_ERROR


def test_speed_required_or_not():
    strict, lax = make(), make(**{'inputs.require_speed': False})
    for m in (strict, lax):
        for i in range(200):
            out = m.update_imu(imu(i * 5 * MS))
    assert strict.last.level == Level.SENSOR_FAULT
    assert lax.last.level == Level.OK
    d = {d.name: d for d in lax.diagnostics(lax.clock_ns)}
    assert d['rollover_monitor: can speed'].level == 1        # WARN: optional input missing, said loudly
    assert out is lax.last


def test_every_input_is_counted_processed_or_rejected():
    m = make()
    run_level_ok(m)
    base = m.clock_ns
    bad = [ImuSample(base + 5 * MS, [math.nan, 0, 0], [0, 0, G]),
           ImuSample(base + 10 * MS, [0, 0, 0], [0, 0, math.inf]),
           ImuSample(base + 15 * MS, [50.0, 0, 0], [0, 0, G])]   # saturated gyro
    for b in bad:
        out = m.update_imu(b)
        assert not out.accepted and out.reason == 'invalid'
    m.update_measurement(ScalarMeasurement(base + 20 * MS, 'roll', math.nan))
    c = m.counts()
    for name, st in c.items():
        assert st['received'] == st['processed'] + st['rejected'], name
    assert c['imu']['rejected'] == 3 and c['imu']['reasons'] == {'invalid': 3}
    assert c['slope']['rejected'] == 1


def test_backwards_stamp_is_refused_counted_and_changes_nothing():
    m = make()
    _, last = run_level_ok(m)
    before = m.filter.state()
    out = m.update_imu(imu(last - 500 * MS, roll=0.5), arrival_ns=last + 5 * MS)
    assert not out.accepted and out.reason == 'stamp_not_advancing' and out.level == Level.OK
    assert m.filter.state().roll == before.roll and m.filter.counters['time_reset'] == 0
    c = m.counts()['imu']
    assert c['reasons']['stamp_not_advancing'] == 1 and c['received'] == c['processed'] + c['rejected']


def test_same_inputs_same_outputs():
    def run():
        m = make()
        levels = []
        for i in range(2000):
            s = i * 5 * MS
            roll = math.radians(min(0.0 + i * 0.01, 50))
            levels.append((m.update_imu(imu(s, roll, math.radians(2))).level, round(m.last.risk.static_margin_deg, 9)
                           if math.isfinite(m.last.risk.static_margin_deg) else None))
            if i % 10 == 0:
                m.update_measurement(ScalarMeasurement(s, 'speed', 0.0))
        return levels
    assert run() == run()


def test_ground_speed_preferred_over_wheel_speed():
    m = make()
    run_level_ok(m)
    s = m.clock_ns
    m.update_measurement(ScalarMeasurement(s + 1 * MS, 'ground_speed', 0.0))
    out = m.update_measurement(ScalarMeasurement(s + 2 * MS, 'wheel_speed', 0.3))   # spinning wheels
    assert out.reason == 'superseded'
    c = m.counts()['speed']
    assert c['reasons']['superseded'] == 1 and c['received'] == c['processed'] + c['rejected']
    # without a fresh ground speed the wheel speed is fused
    later = s + 2000 * MS
    for i in range(1, 401):
        m.update_imu(imu(s + i * 5 * MS))
    assert m.update_measurement(ScalarMeasurement(later, 'wheel_speed', 0.0)).reason == 'ok'


def test_a_stamp_from_the_future_is_rejected_and_counted():
    """One IMU stamp an hour ahead of the clock: rejected ('stamp_ahead'), counted, the clock
    (arrival time) does not move, and the level does not flicker afterwards."""
    m = make()
    _, last = run_level_ok(m)
    out = m.update_imu(imu(last + 3600 * 1_000_000_000), arrival_ns=last + 1 * MS)
    assert out.reason == 'stamp_ahead' and m.clock_ns == last + 1 * MS
    levels = []
    for i in range(1, 200):
        s = last + i * 5 * MS
        levels.append(m.update_imu(imu(s), arrival_ns=s).level)
        if i % 10 == 0:
            m.update_measurement(ScalarMeasurement(s, 'speed', 0.0), arrival_ns=s)
        levels.append(m.tick(s + 1 * MS).level)
    assert set(levels) == {Level.OK}
    assert m.counts()['imu']['reasons']['stamp_ahead'] == 1


def test_negative_stamp_is_rejected_and_does_not_move_the_clock():
    m = make()
    _, last = run_level_ok(m)
    out = m.update_imu(ImuSample(-5_000_000_000, [0, 0, 0], [0, 0, G]))
    assert not out.accepted and out.stamp_ns == last and m.clock_ns == last
    assert m.counts()['imu']['reasons'].get('invalid') == 1


def test_required_slope_silence_is_a_sensor_fault():
    m = make(**{'inputs.require_slope': True})
    out, last = run_level_ok(m)
    assert out.level == Level.SENSOR_FAULT and 'slope never received' in out.risk.reasons[0]
    for i in range(1, 121):                    # valid for the recovery hold (0.5 s) and more
        s = last + i * 5 * MS
        m.update_measurement(ScalarMeasurement(s, 'roll', 0.0))
        m.update_measurement(ScalarMeasurement(s, 'pitch', 0.0))
        if i % 10 == 0:
            m.update_measurement(ScalarMeasurement(s, 'speed', 0.0))
        out = m.update_imu(imu(s))
    assert out.level == Level.OK
    out = m.tick(s + 501 * MS)                 # slope silent past its 0.5 s timeout (IMU too)
    assert out.level == Level.SENSOR_FAULT and 'slope silent' in out.risk.reasons[0]


def _tipping_run(m):
    """A tractor tilting from level to past its tipping angle at 200 Hz (CAN speed at 20 Hz): the
    levels rise through CAUTION and WARNING to DANGER. (level, time to the point of no return) per step,
    and whether each level change was judged on a prediction made at that step."""
    seq, fresh_at_change = [], []
    for i in range(1600):
        s = i * 5 * MS
        roll = math.radians(min(60.0, 0.04 * i))
        if i % 10 == 0:
            m.update_measurement(ScalarMeasurement(s, 'speed', 1.0))
        before = m.risk.levels.level
        out = m.update_imu(imu(s, roll, math.radians(0.04 * 200)))
        seq.append((out.level, out.risk.time_to_pnr_s))
        if i and out.level != before:
            fresh_at_change.append(not m.risk.schedule.held)
    return seq, fresh_at_change


def test_prediction_runs_on_the_output_grid_and_at_every_level_change():
    m = make(output_rate_hz=50.0)
    seq, fresh = _tipping_run(m)
    levels = {lv for lv, _ in seq}
    assert {Level.CAUTION, Level.WARNING, Level.DANGER} <= levels
    assert fresh and all(fresh)                     # no level change rests on a held prediction
    assert m.risk.schedule.runs < len(seq) / 2             # 50 Hz grid against a 200 Hz IMU, plus the changes
    again, _ = _tipping_run(make(output_rate_hz=50.0))
    assert again == seq                             # deterministic: the same inputs, the same steps


def test_a_tick_keeps_the_last_figures_while_inputs_are_valid():
    """A tick brings no estimate: with every input valid it keeps the level and figures of the last
    step (the trend windows and the level's hold see input steps only), and it still raises
    SENSOR_FAULT on the tick that finds the IMU silent."""
    m = make()
    out, last = run_level_ok(m)
    ticked = m.tick(last + 20 * MS)
    assert ticked.source == 'tick' and ticked.level == out.level
    assert ticked.risk is out.risk and ticked.estimate is out.estimate
    assert ticked.clock_ns == last + 20 * MS
    assert m.tick(last + 101 * MS).level == Level.SENSOR_FAULT


def test_fault_reason_is_every_required_input_absence_joined():
    """The fault text at every step of a drive with silences and recoveries of the IMU and of the
    speed (both required) is the inputs' own reasons joined, and '' exactly when the level may
    leave SENSOR_FAULT: all required inputs valid and the estimator initialised."""
    m = make(**{'inputs.require_speed': True})
    seen = set()
    for i in range(1200):
        s = i * 5 * MS
        imu_silent = 300 <= i < 360
        speed_silent = 700 <= i < 800
        if not imu_silent:
            m.update_imu(imu(s))
        if i % 10 == 0 and not speed_silent:
            m.update_measurement(ScalarMeasurement(s, 'speed', 1.0))
        m.tick(s)
        why = m.fault_reason(s)
        joined = [w for n in ('imu', 'speed') if (w := m._absent(n, s))]
        if not m.filter.initialised:
            joined.append('estimator not initialised')
        assert why == '; '.join(joined)
        seen.add(why.split(' ')[0] + (' ' + why.split(' ')[1] if why else ''))
    assert {'', 'imu silent', 'imu recovering:', 'speed silent', 'speed recovering:'} <= seen, seen
