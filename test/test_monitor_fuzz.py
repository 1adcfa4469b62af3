"""Property-based test of the monitor (hypothesis): any sequence of IMU samples, speeds, ticks and
lost-message reports, with any stamps (advancing, repeated, zero, far ahead, far behind, negative,
non-integer) and any values (NaN, inf, saturated, covariances of every kind), keeps the invariants:

* no exception escapes;
* never a level other than SENSOR_FAULT without valid fresh data: a finite, unsaturated IMU
  sample with a plausible stamp within the IMU timeout, and a valid speed within its timeout;
* a level falls only by its own rules: held at least ``min_hold_s`` on the monitor clock, and
  with the figures clear of the falling level's thresholds by the hysteresis band; leaving
  SENSOR_FAULT never goes below the level in force before the fault;
* every input is counted: sent = processed + rejected + lost (received = processed + rejected).

The thresholds below are the defaults of config/monitor.yaml, written out here.
"""
import math

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from rollover_monitor.estimation.samples import NOT_PROVIDED, ImuSample, ScalarMeasurement
from rollover_monitor.monitor import Monitor
from rollover_monitor.paths import default_tractor_file
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import build_settings, defaults
from rollover_monitor.tractor import load_tractor

G = 9.80665
MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000
IMU_TIMEOUT, SPEED_TIMEOUT, WINDOW = 100 * MS, 500 * MS, 1000 * MS
MIN_HOLD = 1_000 * MS
# level -> (margin deg, time to rollover s) at or below which it holds; hysteresis 2 deg, 0.5 s
ENTER = {Level.DANGER: (4.0, 1.0), Level.WARNING: (10.0, 2.0), Level.CAUTION: (18.0, 3.0)}
TRACTOR = load_tractor(default_tractor_file())

imu_mode = st.sampled_from(['good'] * 8 + ['lag', 'repeat', 'zero', 'ahead', 'behind', 'negative', 'float',
                            'nan', 'saturated', 'silent', 'drop_half', 'one_ahead', 'one_repeat'])
speed_mode = st.sampled_from(['good'] * 5 + ['silent', 'nan', 'slip', 'ahead', 'ground'])
cov = st.sampled_from([None, NOT_PROVIDED, [0.0] * 9, [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4],
                       [math.nan] * 9, [-1.0] + [0.0] * 8, [1.0, 2.0]])
# one segment: a stretch of steady driving at one roll (rad) and roll rate, with its faults
roll = st.one_of(st.floats(-0.95, 0.95), st.sampled_from([0.0, 0.3, 0.55, 0.72, -0.74, 0.82]))
segment = st.tuples(st.integers(50, 1500), roll, st.floats(-0.6, 0.6), imu_mode, speed_mode,
                    st.sampled_from([None] * 4 + [0]) | cov, cov, st.integers(0, 5), st.booleans())
segments = st.lists(segment, min_size=1, max_size=10)


def stamp_for(kind, clock, last):
    return {'lag': clock - 150 * MS, 'repeat': last, 'zero': 0, 'ahead': clock + 10**12,
            'behind': clock - 10**11, 'negative': -5, 'float': clock + 0.5}.get(kind, clock)


def imu_sample(ev, stamp):
    """The IMU sample of an ('imu', stamp kind, roll, rate, gyro cov, accel cov) event."""
    _, sk, roll, rate, gcov, acov = ev
    gyro = [rate, 0.0, 0.0]
    accel = [0.0, G * math.sin(roll), G * math.cos(roll)]
    if sk == 'nan':
        accel[1] = math.nan
    elif sk == 'saturated':
        gyro[2] = 40.0
    return ImuSample(stamp, gyro, accel, gcov, acov)


def expand(segs):
    """Segments -> events (dt_ns, kind, ...): IMU at 200 Hz, speed at 20 Hz, a tick every 20 ms."""
    out = []
    for dur_ms, roll, rate, imode, smode, gcov, acov, lost, jitter in segs:
        gcov = None if gcov == 0 else gcov
        for i in range(dur_ms // 5):
            dt = 5 * MS + (i % 3 - 1) * 400_000 * jitter
            sub = []
            if not (imode == 'silent' or imode == 'drop_half' and i % 2):
                k = imode
                if imode in ('one_ahead', 'one_repeat'):
                    k = ('ahead' if imode == 'one_ahead' else 'repeat') if i == 3 else 'good'
                sub.append(('imu', k, roll, rate, gcov, acov))
            if i % 10 == 0 and smode != 'silent':
                sub.append(('speed', smode))
            if i % 4 == 0:
                sub.append(('tick',))
            if i == 0 and lost:
                sub.append(('lost', 'imu', lost))
            out.append((dt, sub))
    return out


class Oracle:
    """What the test knows independently of the monitor: recent plausibly valid inputs and the
    published level history."""

    def __init__(self):
        self.imu_ok_at = None          # arrival of the last finite, unsaturated, plausibly stamped IMU
        self.speed_ok_at = None
        self.level, self.since = None, None
        self.before_fault = None

    @staticmethod
    def plausible(stamp, clock):
        return isinstance(stamp, int) and stamp >= 0 and abs(stamp - clock) <= WINDOW

    def check(self, out, clock):
        lv = out.level
        if lv != Level.SENSOR_FAULT:
            assert self.imu_ok_at is not None and clock - self.imu_ok_at <= IMU_TIMEOUT, 'not OK without IMU data'
            assert self.speed_ok_at is not None and clock - self.speed_ok_at <= SPEED_TIMEOUT, 'no speed data'
        old = self.level
        if old is not None and lv != old:
            if old == Level.SENSOR_FAULT:
                if self.before_fault is not None:
                    assert lv >= self.before_fault, f'left the fault below {self.before_fault.name}'
            elif lv < old:
                assert clock - self.since >= MIN_HOLD, f'{old.name} -> {lv.name} before the hold'
                margin, ttr = ENTER[old]
                r = out.risk
                assert r.static_margin_deg > margin + 2.0 and r.time_to_rollover_s > ttr + 0.5, \
                    f'{old.name} -> {lv.name} inside the hysteresis band'
                assert r.energy_margin_j > 0 or old != Level.DANGER
            if lv == Level.SENSOR_FAULT:
                self.before_fault = old
            self.since = clock
        elif old is None:
            self.since = clock
        self.level = lv


# a DANGER, the IMU silent past the filter's gap reset, then level ground: the fault is left to
# DANGER (held anew), never straight to OK
DANGER_FAULT_OK = [(1500, 0.82, 0.0, 'good', 'good', None, None, 0, False),
                   (800, 0.0, 0.0, 'silent', 'good', None, None, 0, False),
                   (2500, 0.0, 0.0, 'good', 'good', None, None, 0, False)]


# every risk level on the way up and down (CAUTION at 31.5 deg, WARNING at 41 deg of roll)
UP_AND_DOWN = [(1500, 0.0, 0.0, 'good', 'good', None, None, 0, False),
               (1500, 0.55, 0.0, 'good', 'good', None, None, 0, False),
               (1500, 0.72, 0.0, 'good', 'good', None, None, 0, True),
               (1500, 0.82, 0.0, 'good', 'ground', None, None, 2, False),
               (1500, 0.72, 0.0, 'one_repeat', 'good', None, None, 0, False),
               (1500, 0.0, 0.0, 'good', 'good', None, None, 0, False)]


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(segments)
@example(DANGER_FAULT_OK)
@example(UP_AND_DOWN)
def test_monitor_invariants_hold_for_any_input(segs):
    m = Monitor(TRACTOR, build_settings(defaults()))
    oracle = Oracle()
    clock, last_stamp = T0, T0
    sent = {'imu': 0, 'speed': 0, 'slope': 0}          # messages a sender put out (delivered or lost)
    for dt, sub in expand(segs):
        clock += int(dt)
        for ev in sub:
            kind = ev[0]
            if kind == 'imu':
                stamp = stamp_for(ev[1], clock, last_stamp)
                sample = imu_sample(ev, stamp)
                gyro, accel = sample.gyro, sample.accel
                out = m.update_imu(sample, arrival_ns=clock)
                sent['imu'] += 1
                finite = all(math.isfinite(x) for x in gyro + accel)
                unsaturated = finite and max(abs(x) for x in gyro) < 35.0
                if unsaturated and Oracle.plausible(stamp, clock):
                    oracle.imu_ok_at = clock
                if isinstance(stamp, int) and stamp > last_stamp:
                    last_stamp = stamp
            elif kind == 'speed':
                mode = ev[1]
                v = {'nan': math.nan, 'slip': 6.0}.get(mode, 1.0)
                stamp = clock + 10**12 if mode == 'ahead' else clock
                quantity = 'ground_speed' if mode == 'ground' else 'wheel_speed'
                out = m.update_measurement(ScalarMeasurement(stamp, quantity, v), arrival_ns=clock)
                sent['speed'] += 1
                if math.isfinite(v) and Oracle.plausible(stamp, clock):
                    oracle.speed_ok_at = clock
            elif kind == 'tick':
                out = m.tick(clock)
            else:
                m.message_lost(ev[1], ev[2])          # the transport lost these: never delivered
                sent[ev[1]] += ev[2]
                continue
            oracle.check(out, out.clock_ns)
            assert out.clock_ns == clock
            SEEN[out.level] = SEEN.get(out.level, 0) + 1
    m.diagnostics(clock)
    for name, c in m.counts().items():
        assert c['received'] == c['processed'] + c['rejected'], name
        assert sent[name] == c['processed'] + c['rejected'] + c['lost'], name


SEEN = {}


def test_the_fuzzing_reaches_every_level():
    """The property test above is only worth something if its inputs drive the monitor through
    the levels: after it ran, every level has been seen."""
    if not SEEN:
        test_monitor_invariants_hold_for_any_input()
    assert set(SEEN) == set(Level), SEEN
