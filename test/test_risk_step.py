"""The compiled risk rules (risk/risk_step.py) on their array state, against plain Python
statements of the same rules written here (deques and None, as the rules are documented): the
rate window, the max window (update and peek), the level machine; random sequences with stamps
that repeat and run backwards, NaN values, windows of zero and windows longer than the arrays
first hold (so they grow and wrap)."""
from __future__ import annotations

import math
import random
from collections import deque

import pytest

from rollover_monitor.risk.confirm import WindowMax, WindowRate
from rollover_monitor.risk.levels import Level, LevelMachine, Thresholds


class RefRate:
    def __init__(self, window_s):
        self.window_ns = int(round(window_s * 1e9))
        self.h = deque()

    def update(self, stamp, angle, rate):
        h = self.h
        if h and stamp < h[-1][0]:
            h.clear()
        if not math.isfinite(angle):
            return rate
        h.append((stamp, angle))
        if self.window_ns <= 0:
            return rate
        cut = stamp - self.window_ns
        while len(h) > 1 and h[1][0] <= cut:
            h.popleft()
        t0, a0 = h[0]
        span = stamp - t0
        if 2 * span < self.window_ns:
            return rate
        return (angle - a0) / (span * 1e-9)


class RefMax:
    def __init__(self, window_s):
        self.window_ns = int(round(window_s * 1e9))
        self.q = deque()
        self.start = None

    def update(self, stamp, value):
        q = self.q
        if self.start is None or (q and stamp < q[-1][0]):
            q.clear()
            self.start = stamp
        if self.window_ns <= 0:
            return value
        while q and q[-1][1] <= value:
            q.pop()
        q.append((stamp, value))
        cut = stamp - self.window_ns
        while q[0][0] < cut:
            q.popleft()
        if stamp - self.start < self.window_ns:
            return math.inf
        return q[0][1]

    def peek(self, stamp, value):
        if value == math.inf:
            return value
        q = self.q
        if self.start is None or (q and stamp < q[-1][0]):
            start, held = stamp, []
        else:
            cut = stamp - self.window_ns
            start, held = self.start, [v for t, v in q if t >= cut]
        if self.window_ns <= 0:
            return value
        if stamp - start < self.window_ns:
            return math.inf
        return max(held + [value])


def _stamps(rng, n, step_ns):
    """Mostly advancing stamps; some repeat, some jump back (a new time line)."""
    t, out = 10**18, []
    for _ in range(n):
        u = rng.random()
        if u < 0.03:
            t -= rng.randint(1, 50) * step_ns
        elif u > 0.1:
            t += rng.randint(1, 3) * step_ns
        out.append(t)
    return out


def _same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.mark.parametrize('window_s,step_ns', [(0.2, 5_000_000), (0.0, 5_000_000), (2.0, 1_000_000), (0.3, 20_000_000)])
def test_rate_window_follows_the_rule(window_s, step_ns):
    rng = random.Random(int(window_s * 10) + step_ns)
    w, ref = WindowRate(window_s), RefRate(window_s)
    for stamp in _stamps(rng, 5000, step_ns):
        angle = math.nan if rng.random() < 0.02 else rng.uniform(-0.5, 0.5)
        rate = rng.uniform(-1, 1)
        assert _same(w.update(stamp, angle, rate), ref.update(stamp, angle, rate))
    if window_s == 2.0:
        assert len(w.t) > 64          # the 2 s window at 1 kHz outgrew the first arrays


@pytest.mark.parametrize('window_s,step_ns', [(0.3, 5_000_000), (0.0, 5_000_000), (1.5, 1_000_000)])
def test_max_window_follows_the_rule(window_s, step_ns):
    rng = random.Random(7 + step_ns)
    w, ref = WindowMax(window_s), RefMax(window_s)
    for stamp in _stamps(rng, 5000, step_ns):
        u = rng.random()
        value = math.inf if u < 0.3 else (math.nan if u < 0.32 else rng.choice([0.0, 1.0, rng.uniform(0, 3)]))
        peek_value = rng.choice([math.inf, rng.uniform(0, 3), value])
        assert _same(w.peek(stamp, peek_value), ref.peek(stamp, peek_value))
        assert _same(w.update(stamp, value), ref.update(stamp, value))


class RefLevels:
    def __init__(self, th):
        self.th, self.level, self.since, self.risk, self.transitions = th, Level.OK, None, None, 0

    def raw(self, m, t, e, r, p, mb=0.0, tb=0.0):
        th = self.th
        m, t, p = m - mb, t - tb, p - tb
        if m <= th.danger_margin_deg or t <= th.danger_ttr_s or e <= 0:
            return Level.DANGER
        if m <= th.warning_margin_deg or t <= th.warning_ttr_s or p <= th.warning_ttr_s:
            return Level.WARNING
        if m <= th.caution_margin_deg or t <= th.caution_ttr_s or p <= th.caution_ttr_s or r > th.caution_rops_ratio:
            return Level.CAUTION
        return Level.OK

    def update(self, stamp, m, t, e, r, fault, p):
        level, since, risk = self.level, self.since, self.risk
        if since is not None and stamp < since:
            since = stamp
        if fault:
            if level != Level.SENSOR_FAULT and since is not None:
                risk = level
            new = (Level.SENSOR_FAULT, stamp, risk)
        else:
            target = self.raw(m, t, e, r, p)
            if since is None:
                new = (target, stamp, risk)
            elif level == Level.SENSOR_FAULT:
                new = ((target if risk is None else max(target, risk)), stamp, None)
            elif target > level:
                new = (target, stamp, risk)
            elif target == level:
                new = (level, since, risk)
            else:
                new = (level, since, risk)
                if (stamp - since) * 1e-9 >= self.th.min_hold_s:
                    relaxed = self.raw(m, t, e, r, p, self.th.margin_hysteresis_deg, self.th.ttr_hysteresis_s)
                    if relaxed < level:
                        new = (relaxed, stamp, risk)
        if new[0] != self.level:
            self.transitions += 1
        self.level, self.since, self.risk = new
        return self.level


def test_level_machine_follows_the_rule():
    rng = random.Random(3)
    th = Thresholds()
    lm, ref = LevelMachine(th), RefLevels(th)
    for stamp in _stamps(rng, 20000, 50_000_000):
        fault = rng.random() < 0.02
        m = rng.choice([rng.uniform(0, 30), math.nan])
        t = rng.choice([math.inf, rng.uniform(0, 5)])
        e = rng.uniform(-10, 1000)
        r = rng.uniform(0, 1.5)
        p = rng.choice([math.inf, rng.uniform(0, 4)])
        if not fault and rng.random() < 0.3:
            d = lm.decide(stamp, m, t, e, r, p)
            assert d[0] == lm.peek(stamp, m, t, e, r, p)
            got = lm.commit(d)
        else:
            got = lm.update(stamp, m, t, e, r, fault, p)
        assert got == ref.update(stamp, m, t, e, r, fault, p)
        assert (lm.level, lm.since_ns, lm.transitions) == (ref.level, ref.since, ref.transitions)
    assert ref.transitions > 100


def test_the_rules_are_compiled_when_an_assessor_is_built():
    """No step pays for compilation: building an assessor loads (or compiles) every rule for the
    types its callers give, and steps (usual, fault, the classes' own calls) compile nothing new."""
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.risk import risk_step
    from rollover_monitor.risk.assess import RiskAssessor
    from rollover_monitor.tractor import load_tractor

    ra = RiskAssessor(load_tractor(default_tractor_file()))
    rules = [getattr(risk_step, n) for n in ('planar_step', 'level_step', 'rate_update', 'max_update', 'max_peek',
                                             'level_decide', 'level_commit', 'raw_level', 'schedule_get',
                                             'speed_advice', 'judged_roll', 'reason_flags')]
    before = {f.__name__: len(f.signatures) for f in rules}
    assert all(before.values()), before
    t = 1_000_000_000
    for k in range(300):
        t += 5_000_000
        ra.assess(t, 0.3 + 0.001 * k, 0.05, 2.0, 0.1, roll_std=0.01)
    ra.assess(t + 5_000_000, 0.0, 0.0, 0.0, 0.0, fault=True, fault_reason='imu silent')
    ra.assess(t + 10_000_000, 0.3, 0.0, 2.0, 0.1)
    ra.schedule.get(t + 15_000_000, 0.3, 0.0, 2.0, 0.1)
    ra.confirm.judged_roll(0.3, 0.1)
    ra.levels.peek(t + 20_000_000, 30.0, math.inf, 100.0, 0.1)
    assert {f.__name__: len(f.signatures) for f in rules} == before


def test_the_compiled_rules_get_plain_numbers(monkeypatch):
    """A level reaches the compiled rules as an int, not as a ``Level`` (numba types an IntEnum
    member through a slow Python path on every call: a fault step cost 25 us instead of 3 us)."""
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.risk import risk_step
    from rollover_monitor.risk.assess import RiskAssessor
    from rollover_monitor.tractor import load_tractor

    seen = []
    for name in ('level_commit', 'level_decide', 'speed_advice', 'level_step', 'planar_step'):
        fn = getattr(risk_step, name)

        def spy(*args, _fn=fn):
            seen.extend(type(a) for a in args)
            return _fn(*args)
        monkeypatch.setattr(risk_step, name, spy)
    ra = RiskAssessor(load_tractor(default_tractor_file()))
    t = 10**18
    for k in range(50):
        ra.assess(t + k * 5_000_000, 0.0, 0.0, 0.0, 0.0, fault=k % 10 == 0, fault_reason='imu silent')
        ra.assess(t + k * 5_000_000 + 1, 0.5, 0.1, 3.0, 0.3)
    assert seen and Level not in seen and all(not issubclass(tp, Level) for tp in seen)
