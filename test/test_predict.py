"""The predictive risk: time to the point of no return against cases worked out by hand."""
import math

import pytest

from rollover_monitor.paths import default_tractor_file
from rollover_monitor.risk.predict import PredictionSettings, Predictor, TipAxis
from rollover_monitor.tractor import load_tractor

G = 9.80665
# Thesis tractor, planar section: cm 0.688 m inward of and 0.600 m above the wheel edge P1.
TIP_DEG = math.degrees(math.atan2(0.688, 0.600))        # 48.90 deg
MARGIN_DEG = 5.0
LIMIT_DEG = TIP_DEG - MARGIN_DEG


@pytest.fixture
def predictor():
    axis = TipAxis.from_tractor(load_tractor(default_tractor_file()))
    return Predictor(axis, PredictionSettings(axis_margin_deg=MARGIN_DEG))


def feed(pred, seconds, roll_of_t, speed, yaw_of_t=lambda t: 0.0, rate_of_t=None, t0=0.0):
    out = None
    n = int(round(seconds * 200))
    for k in range(n + 1):
        t = t0 + k / 200.0
        roll = roll_of_t(t)
        rate = rate_of_t(t) if rate_of_t else 0.0
        out = pred.update(int(round(t * 1e9)) + 10**18, roll, rate, speed, yaw_of_t(t))
    return out


def test_axis_from_the_tractor_file(predictor):
    assert math.degrees(predictor.axis.tip_angle) == pytest.approx(TIP_DEG, abs=1e-9)


def test_contour_on_a_steady_slope_has_no_point_of_no_return(predictor):
    p = feed(predictor, 10.0, lambda t: math.radians(20.0), 3.0)
    assert math.isinf(p.time_to_pnr_s)
    assert p.safe_speed_factor == 1.0
    # quasi-static LTR on a 20 deg slope, straight: tan(20) / tan(48.90)
    assert p.ltr == pytest.approx(math.tan(math.radians(20)) / math.tan(math.radians(TIP_DEG)), rel=1e-6)


def test_beyond_the_limit_it_is_already_past(predictor):
    p = feed(predictor, 5.0, lambda t: math.radians(LIMIT_DEG + 1.0), 1.0)
    assert p.time_to_pnr_s == 0.0


def test_steepening_slope_time_to_pnr_by_hand(predictor):
    # Roll grows 1 deg/s along the path at 2 m/s. Braking at 0.25 g from 2 m/s runs
    # v^2 / (2 a) = 0.816 m, i.e. 0.408 s of the trend, i.e. 0.408 deg more slope before the stop.
    # The last moment to brake: roll + 0.408 deg = limit.  From roll = 41 deg now:
    c = 1.0
    v = 2.0
    a = 0.25 * G
    extra = c * v / (2 * a)                                  # deg
    expected = (LIMIT_DEG - 41.0 - extra) / c                # s
    p = feed(predictor, 20.0, lambda t: math.radians(21.0 + c * t), v, rate_of_t=lambda t: math.radians(c))
    assert p.time_to_pnr_s == pytest.approx(expected, abs=0.05)
    assert 0.0 < p.safe_speed_factor < 1.0


def test_turn_too_fast_on_a_slope(predictor):
    # Steady left turn (pushing to the right, the downhill side) on a 15 deg slope: the effective
    # gravity tilts atan2(g sin15 + v r, g cos15); above the limit the machine is past its PNR
    # only if braking cannot take the push away in time: the push is there at the first instant.
    roll = math.radians(15.0)
    need = G * math.cos(roll) * math.tan(math.radians(LIMIT_DEG)) - G * math.sin(roll)   # v r at the limit
    v = 5.0
    p_below = feed(predictor, 5.0, lambda t: roll, v, lambda t: 0.9 * need / v)
    assert math.isinf(p_below.time_to_pnr_s)
    assert p_below.max_yaw_rate == pytest.approx(need / v, rel=1e-6)
    predictor.reset()
    p_above = feed(predictor, 5.0, lambda t: roll, v, lambda t: 1.05 * need / v)
    assert p_above.time_to_pnr_s == 0.0


def test_tightening_turn_is_seen_ahead(predictor):
    # The yaw rate grows steadily: the PNR is ahead, not now. It ends at 0.85 of what tips the
    # machine, growing 0.85 / 4 = 0.21 of it per second; that trend, held trend_hold_s = 1 s
    # ahead, takes it to 1.06 of it.
    assert PredictionSettings().trend_hold_s == 1.0
    roll = math.radians(15.0)
    need = G * math.cos(roll) * math.tan(math.radians(LIMIT_DEG)) - G * math.sin(roll)
    v = 5.0
    r_end = 0.85 * need / v
    p = feed(predictor, 4.0, lambda t: roll, v, lambda t: r_end * t / 4.0)
    assert 0.0 < p.time_to_pnr_s < 3.0


def test_levels_and_speed_advice_use_the_predicted_pnr():
    # The steepening slope of the hand case through the risk assessment, driven to 42.0 deg of roll:
    # static margin 48.9 - 42.0 = 6.9 deg, PNR in (43.9 - 42.0 - 0.41) / 1 = 1.49 s (1.79 s confirmed,
    # below). With the
    # WARNING margin set to 2 deg, the margin alone says CAUTION; the PNR (<= 2 s) says WARNING.
    # The speed advice is capped at the safe share of the present 2 m/s.
    from rollover_monitor.risk.assess import RiskAssessor
    from rollover_monitor.risk.levels import Level, Thresholds
    tractor = load_tractor(default_tractor_file())
    th = Thresholds(warning_margin_deg=2.0, danger_margin_deg=1.0)
    c, v = 1.0, 2.0

    def run(enabled):
        ra = RiskAssessor(tractor, th, prediction=PredictionSettings(enabled=enabled, axis_margin_deg=MARGIN_DEG))
        fig = None
        for k in range(int(21.0 * 200) + 1):
            t = k / 200.0
            fig = ra.assess(10**18 + int(t * 1e9), math.radians(21.0 + c * t), math.radians(c), v, 0.0)
        return fig

    without, fig = run(False), run(True)
    assert without.level == Level.CAUTION
    # the levels see the PNR confirmed over the last 0.3 s: the longest predicted in that window,
    # on this ramp the one predicted 0.3 s ago, 0.3 s longer
    expected = (LIMIT_DEG - 42.0 - c * v / (2 * 0.25 * G)) / c + 0.3
    assert fig.time_to_pnr_s == pytest.approx(expected, abs=0.05)
    assert fig.level == Level.WARNING
    assert any('point of no return' in r for r in fig.reasons)
    assert fig.recommended_max_speed <= fig.safe_speed_factor * v < v
    assert without.recommended_max_speed > fig.recommended_max_speed


def test_a_repeated_stamp_keeps_the_trends(predictor):
    # The monitor assesses at every input and clock tick: a CAN value or a tick often carries the
    # stamp of the IMU sample before it. Fed every stamp twice, the steepening slope of the hand
    # case above gives the same time to the PNR as fed once.
    c, v = 1.0, 2.0
    once = feed(predictor, 20.0, lambda t: math.radians(21.0 + c * t), v, rate_of_t=lambda t: math.radians(c))
    predictor.reset()
    twice = None
    for k in range(20 * 200 + 1):
        t = k / 200.0
        for _ in range(2):
            twice = predictor.update(int(round(t * 1e9)) + 10**18, math.radians(21.0 + c * t), math.radians(c), v, 0.0)
    assert math.isfinite(once.time_to_pnr_s)
    assert twice.time_to_pnr_s == pytest.approx(once.time_to_pnr_s, abs=1e-9)


def _plane_turn(gradient_deg, a_start, r, seconds):
    """Roll, pitch and their Euler rates of a machine yawing at r on a plane of the given gradient:
    gravity's horizontal part in the body, of size g sin(gradient), turns by -r t (heading_tilt.py):
    -sin(pitch) = sin(gradient) cos(a), sin(roll) cos(pitch) = sin(gradient) sin(a), a = a_start - r t."""
    sg = math.sin(math.radians(gradient_deg))

    def angles(t):
        a = a_start - r * t
        pitch = -math.asin(sg * math.cos(a))
        roll = math.asin(sg * math.sin(a) / math.cos(pitch))
        return roll, pitch
    out = []
    for k in range(int(round(seconds * 200)) + 1):
        t = k / 200.0
        (r0, p0), (r1, _) = angles(t), angles(t + 1e-4)
        out.append((t, r0, (r1 - r0) / 1e-4, p0))
    return out


def test_a_u_turn_on_a_slope_brings_at_most_its_gradient_into_roll(predictor):
    # Down the fall line of a 25 deg plane (pitch 25 deg nose down), a U-turn at 0.5 rad/s, 2 m/s:
    # the heading sweeps the gradient into roll, which rises ~10 deg/s at first. Extrapolated
    # along the path, that rate would cross the 43.9 deg limit within the 3 s horizon; on the
    # plane the roll can reach 25 deg at most (with the turn's push 2 x 0.5 = 1 m/s^2,
    # atan2(g sin 25 + 1, g cos 25) = 29.6 deg): no PNR at any moment of the turn.
    ttp = []
    for t, roll, rate, pitch in _plane_turn(25.0, math.pi, 0.5, 2.5):
        ttp.append(predictor.update(10**18 + int(round(t * 1e9)), roll, rate, 2.0, 0.5, pitch).time_to_pnr_s)
    assert all(math.isinf(v) for v in ttp)


def test_compiled_scan_equals_its_python_source():
    """The look-ahead runs compiled (numba); the same function as plain Python gives the same
    time to the PNR and peak LTR over states across the envelope, PNR found or not."""
    import numpy as np
    from rollover_monitor.risk.predict_scan import scan_horizon
    rng = np.random.default_rng(3)
    consts = (0.75, 0.85, 1400.0, 1478.0, 0.9, 2.45, 0.5, 1.5, 0.45, 0.15, 3.0, 1.5, 0.0)
    found = 0
    for _ in range(400):
        roll, rate, v, r, pitch = rng.normal(0, [0.35, 0.2, 3.0, 0.3, 0.15])
        v = abs(v)
        trends = (abs(v) + rng.normal(0, 0.3), rng.normal(0, 0.3), rng.normal(0, 0.1),
                  roll + rng.normal(0, 0.05), rng.normal(0, 0.05))
        args = (roll, rate, v, r, float(rng.uniform(0.2, 1.0)), pitch, rng.normal(0, 0.05)) + trends + consts
        args = tuple(float(a) for a in args)
        got, want = scan_horizon(*args), scan_horizon.py_func(*args)
        found += math.isfinite(want[0])
        assert got[0] == pytest.approx(want[0], abs=1e-9) and got[1] == pytest.approx(want[1], abs=1e-9)
    assert 20 < found < 380


def test_compiled_look_ahead_equals_its_python_source():
    """The predictor's whole look-ahead (trends, scan, safe-speed bisection) and its trend-only
    step run compiled; as plain Python the same functions give the same predictions and trends,
    bit for bit, over a drive with repeated stamps and gaps, PNR found or not."""
    import numpy as np
    from rollover_monitor.risk import predict_scan as ps
    rng = np.random.default_rng(11)
    consts = np.array([0.75, 0.85, 1400.0, 1478.0, 0.9, 2.45, 0.5, 1.5, 0.45, 0.15, 3.0, 1.5, 0.0, 1.0, 0.5])
    fast, slow = np.zeros(ps.TREND_SIZE), np.zeros(ps.TREND_SIZE)
    t, roll, rate, v, r, pitch = 10**12, 0.3, 0.0, 2.0, 0.0, 0.05
    found = 0
    for k in range(3000):
        t += int(rng.choice([5_000_000, 5_000_000, 0, 1_500_000_000]))
        rate = 0.98 * rate + rng.normal(0, 0.03)
        roll = float(np.clip(roll + 0.005 * rate + rng.normal(0, 0.003), -0.9, 0.9))
        v, r, pitch = abs(v + rng.normal(0, 0.05)), 0.99 * r + rng.normal(0, 0.02), 0.99 * pitch + rng.normal(0, 0.002)
        args = (t, roll, float(rate), float(v), float(r), float(pitch), consts)
        if k % 4:
            assert ps.track_trends(fast, *args) == ps.track_trends.py_func(slow, *args)
        else:
            got, want = ps.predict_pnr(fast, *args), ps.predict_pnr.py_func(slow, *args)
            assert got == want
            found += math.isfinite(want[0])
        assert np.array_equal(fast, slow)
    assert 20 < found < 730
