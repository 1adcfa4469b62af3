"""The warning's confidence rules (risk/confirm.py) against cases worked out by hand, alone and
through the risk assessment: a roll-rate spike from a stone, a PNR predicted at one stamp, an
uncertain roll."""
import math

import pytest

from rollover_monitor.paths import default_tractor_file
from rollover_monitor.risk.assess import RiskAssessor
from rollover_monitor.risk.confirm import Confirm, WarningSettings, WindowMax, WindowRate
from rollover_monitor.risk.levels import Level
from rollover_monitor.tractor import load_tractor

T0 = 10**18
MS = 1_000_000


def test_window_rate_follows_a_ramp_and_flattens_a_spike():
    w = WindowRate(0.2)
    # a ramp of 10 deg/s sampled at 200 Hz: after the window has filled, (a - a0) / span = 10 deg/s
    for k in range(100):
        r = w.update(T0 + 5 * k * MS, math.radians(0.05 * k), 123.0)
    assert math.degrees(r) == pytest.approx(10.0, rel=1e-9)
    # a spike: the angle jumps 1 deg for 20 ms (rate 50 deg/s) and comes back
    w = WindowRate(0.2)
    rates = []
    for k in range(100):
        angle = math.radians(1.0) if 60 <= k < 64 else 0.0
        rates.append(w.update(T0 + 5 * k * MS, angle, 0.0))
    # during the spike the window sees 1 deg over 0.2 s: 5 deg/s, a tenth of the instantaneous
    assert max(math.degrees(r) for r in rates[50:]) == pytest.approx(5.0, rel=1e-9)


def test_window_rate_before_the_window_fills_is_the_given_rate():
    w = WindowRate(0.2)
    assert w.update(T0, 0.0, 0.7) == 0.7
    assert w.update(T0 + 50 * MS, 0.1, 0.8) == 0.8          # 50 ms < half the window
    assert w.update(T0 + 100 * MS, 0.2, 0.9) == pytest.approx(0.2 / 0.1)


def test_window_max_needs_the_whole_window():
    w = WindowMax(0.3)
    out = [w.update(T0 + 5 * k * MS, 0.0 if k == 80 else math.inf) for k in range(120)]
    assert all(math.isinf(v) for v in out)                  # one stamp predicting a PNR confirms nothing
    w = WindowMax(0.3)
    out = [(k, w.update(T0 + 5 * k * MS, 1.0)) for k in range(120)]
    # predicted from the first stamp: confirmed once 0.3 s of stamps (60 steps of 5 ms) have seen it
    first = next(k for k, v in out if v == 1.0)
    assert first == 60


def test_uncertain_roll_is_judged_nearer_upright():
    c = Confirm(WarningSettings(max_roll_std_deg=3.0, uncertain_shrink=2.0))
    # std 5 deg, 2 deg beyond the bound: 2 x 2 = 4 deg nearer upright, either side
    assert math.degrees(c.judged_roll(math.radians(40.0), math.radians(5.0))) == pytest.approx(36.0)
    assert math.degrees(c.judged_roll(math.radians(-40.0), math.radians(5.0))) == pytest.approx(-36.0)
    assert c.judged_roll(math.radians(40.0), math.radians(2.9)) == math.radians(40.0)
    assert c.judged_roll(math.radians(1.0), math.radians(10.0)) == 0.0


def _stone(warning):
    """20 deg contour at 2 m/s; a wheel over a stone throws the roll rate to 150 deg/s for 20 ms
    (the roll itself moves 0.5 deg and back)."""
    ra = RiskAssessor(load_tractor(default_tractor_file()), warning=warning)
    levels = []
    for k in range(1000):
        spike = 400 <= k < 404
        roll = math.radians(20.5 if spike else 20.0)
        rate = math.radians(150.0) if spike else 0.0
        levels.append(ra.assess(T0 + 5 * k * MS, roll, rate, 2.0, 0.0).level)
    return levels


def test_a_stone_spike_raises_no_warning_with_the_tilt_trend():
    # instantaneous: 0.5 I w^2 at 150 deg/s exceeds the barrier left at 20 deg: DANGER at once
    assert max(_stone(WarningSettings(trend_window_s=0.0))) == Level.DANGER
    # the trend over 0.2 s sees 0.5 deg / 0.2 s = 2.5 deg/s; the static margin 48.9 - 20.5 = 28.4 deg
    # is above CAUTION's 18 deg: OK throughout
    assert max(_stone(WarningSettings())) == Level.OK
