"""Risk figures and warning levels (pure core)."""
import math

import numpy as np
import pytest

from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.simulate import simulate
from rollover_monitor.risk.assess import RiskAssessor
from rollover_monitor.risk.levels import Level, LevelMachine, Thresholds
from rollover_monitor.risk.stability import G, TipGeometry, effective_tilt

S = 1_000_000_000


def test_effective_tilt_signs_rep103():
    """Left turn (yaw rate > 0) at forward speed pushes the tractor to the right (positive roll side)."""
    phi, g = effective_tilt(0.0, 5.0, 0.4)
    assert phi == pytest.approx(math.atan2(2.0, G))
    assert g == pytest.approx(math.hypot(2.0, G))
    assert effective_tilt(0.0, 5.0, -0.4)[0] == pytest.approx(-math.atan2(2.0, G))
    assert effective_tilt(math.radians(20), 0.0, 0.7)[0] == pytest.approx(math.radians(20))


def test_static_margin_and_barrier_from_geometry(tractor):
    """Tip angle atan(0.688/0.6); the barrier is m g |r| (1 - cos(margin)) (hand arithmetic)."""
    geo = TipGeometry(tractor)
    assert geo.tip_angle == pytest.approx(math.atan2(0.688, 0.6))
    r = math.hypot(0.688, 0.6)
    tilt = math.radians(30)
    assert geo.barrier(tilt) == pytest.approx(1478 * G * r * (1 - math.cos(geo.tip_angle - tilt)))
    assert geo.barrier(geo.tip_angle + 0.1) == 0.0


def test_time_to_rollover_matches_time_domain_simulation(tractor):
    """The quadrature time to tip agrees with the ODE integration of phase A (independent method)."""
    geo = TipGeometry(tractor)
    model = RolloverModel.preset(tractor, 'mixed')
    tilt = geo.tip_angle - math.radians(10)
    for rate in (0.8, 1.2, 2.0):
        ttr = geo.time_to_tip(tilt, rate)
        traj = simulate(model, math.radians(5), phi0=tilt, omega0=rate, dt=1e-4)
        t_over = traj.t[np.argmax(traj.phi >= geo.tip_angle)]
        assert ttr == pytest.approx(t_over, abs=2e-4)
    # Too slow to climb the barrier: never tips by itself.
    assert math.isinf(geo.time_to_tip(tilt, 0.3))
    assert geo.time_to_tip(geo.tip_angle + 0.01, 0.0) == 0.0


def _feed(machine, seq, dt_s=0.1):
    out = []
    for i, (m, ttr) in enumerate(seq):
        out.append(machine.update(int(i * dt_s * S), m, ttr, 1e3, 0.5, False))
    return out


def test_levels_rise_at_once_and_fall_with_hysteresis_and_hold():
    th = Thresholds(min_hold_s=1.0, margin_hysteresis_deg=2.0)
    lm = LevelMachine(th)
    # margin 30 -> 17 (CAUTION at once) -> 9 (WARNING at once) -> 11 (within hysteresis: stay) -> 13 (falls after hold)
    seq = [(30, math.inf)] * 3 + [(17, math.inf)] * 3 + [(9, math.inf)] * 3 + [(11, math.inf)] * 15 + [(13, math.inf)] * 15
    levels = _feed(lm, seq)
    assert levels[3] == Level.CAUTION and levels[6] == Level.WARNING
    assert all(lv == Level.WARNING for lv in levels[6:24])        # 11 deg: not clear of 10 + 2
    first_fall = next(i for i, lv in enumerate(levels) if i >= 24 and lv == Level.CAUTION)
    assert first_fall == 24                                        # hold of 1 s already served
    # flicker around a threshold does not toggle the published level
    lm2 = LevelMachine(th)
    flick = _feed(lm2, [(12.0, math.inf)] + [(10.5 if i % 2 else 9.5, math.inf) for i in range(40)])
    assert flick[0] == Level.CAUTION
    assert all(lv == Level.WARNING for lv in flick[1:])          # one transition, then steady


def test_min_hold_keeps_a_short_danger_visible():
    lm = LevelMachine(Thresholds(min_hold_s=1.0))
    levels = _feed(lm, [(40, math.inf), (3, math.inf)] + [(40, math.inf)] * 20)
    assert levels[1] == Level.DANGER
    assert all(lv == Level.DANGER for lv in levels[1:11])          # held 1 s
    assert levels[-1] == Level.OK


def test_time_to_rollover_drives_levels(tractor):
    """A fast roll towards the tip with a large margin still gives DANGER through time to rollover."""
    ra = RiskAssessor(tractor)
    f = ra.assess(0, math.radians(30), 2.0, 0.0, 0.0)
    assert f.time_to_rollover_s < 1.0 and f.level == Level.DANGER and f.stop_request
    assert f.recommended_max_speed == 0.0


def test_turn_raises_risk_at_same_roll(tractor):
    stand = RiskAssessor(tractor).assess(0, math.radians(25), 0.0, 0.0, 0.0)
    turn = RiskAssessor(tractor).assess(0, math.radians(25), 0.0, 5.0, 0.5)
    assert stand.level == Level.OK
    assert turn.level > stand.level
    assert turn.static_margin_deg < stand.static_margin_deg - 10


def test_expected_rops_energy_uses_the_physics_chain(tractor):
    """Standing on 12 deg, a tip now would load the ROPS like the thesis' mixed case on 12 deg."""
    from rollover_monitor.physics.chain import energy_chain
    f = RiskAssessor(tractor).assess(0, math.radians(12), 0.0, 0.0, 0.0)
    direct = float(energy_chain(RolloverModel.preset(tractor, 'mixed'), math.radians(12)).e_rops)
    assert f.expected_rops_energy_j == pytest.approx(direct, rel=0.02)
    assert f.rops_energy_ratio == pytest.approx(direct / 2003.8, rel=0.02)


def test_sensor_fault_level_and_stop(tractor):
    f = RiskAssessor(tractor).assess(0, 0.0, 0.0, 0.0, 0.0, fault=True, fault_reason='imu silent')
    assert f.level == Level.SENSOR_FAULT and f.stop_request and f.reasons == ['imu silent']
    assert math.isnan(f.static_margin_deg)


def test_speed_advice_in_turn_keeps_reserve(tractor):
    """Advised speed keeps the effective tilt at tip - reserve in the current turn."""
    ra = RiskAssessor(tractor)
    f = ra.assess(0, math.radians(25), 0.0, 1.0, 1.5)
    allowed = ra.geo.tip_angle - math.radians(ra.advice.turn_reserve_deg)
    v = f.recommended_max_speed
    assert v < ra.advice.max_speed
    assert effective_tilt(math.radians(25), v, 1.5)[0] == pytest.approx(allowed, abs=1e-6)


def test_speed_advice_replaced_at_run_time_takes_effect(tractor):
    """The node replaces the advice when a parameter changes: the next step keeps the new
    reserve, as an assessor built with it does (and a right turn limits by the left side)."""
    from dataclasses import replace
    ra = RiskAssessor(tractor)
    wider = replace(ra.advice, turn_reserve_deg=20.0)
    ra.assess(0, math.radians(25), 0.0, 1.0, 1.5)
    ra.advice = wider
    for yaw, roll in ((1.5, 25.0), (-1.5, -25.0)):
        v = ra.assess(10_000_000, math.radians(roll), 0.0, 1.0, yaw).recommended_max_speed
        fresh = RiskAssessor(tractor, advice=wider).assess(10_000_000, math.radians(roll), 0.0, 1.0, yaw)
        assert v == fresh.recommended_max_speed < wider.max_speed
        allowed = ra.geo.tip_angle - math.radians(20.0)
        assert abs(effective_tilt(math.radians(roll), v, yaw)[0]) == pytest.approx(allowed, abs=1e-6)


def test_decide_then_commit_is_update():
    """A decision taken with ``decide`` and published with ``commit`` does what ``update`` does,
    through a rise, the hold and the fall with hysteresis."""
    th = Thresholds(min_hold_s=0.5)
    a, b = LevelMachine(th), LevelMachine(th)
    steps = [(0, 30.0), (10, 5.0), (200, 11.5), (700, 11.5), (800, 13.0), (1400, 25.0), (2100, 25.0)]
    for ms, margin in steps:
        t = ms * 1_000_000
        d = a.decide(t, margin, math.inf, 1e4, 0.1)
        assert a.level == a.level and d[0] == a.peek(t, margin, math.inf, 1e4, 0.1)
        assert a.commit(d) == b.update(t, margin, math.inf, 1e4, 0.1, False)
        assert (a.level, a.since_ns, a.transitions) == (b.level, b.since_ns, b.transitions)
    assert a.transitions >= 3


def test_a_predicted_point_of_no_return_raises_warning_never_danger():
    """The forecast meets the CAUTION and WARNING times; DANGER needs the present state."""
    from rollover_monitor.risk.levels import raw_level
    th = Thresholds()
    wide = dict(margin_deg=30.0, ttr_s=math.inf, energy_margin=1e4, rops_ratio=0.1)
    assert raw_level(th, **wide, pnr_s=math.inf) == Level.OK
    assert raw_level(th, **wide, pnr_s=th.caution_ttr_s - 0.1) == Level.CAUTION
    assert raw_level(th, **wide, pnr_s=th.warning_ttr_s - 0.1) == Level.WARNING
    assert raw_level(th, **wide, pnr_s=0.0) == Level.WARNING
    assert raw_level(th, **{**wide, 'ttr_s': 0.5}, pnr_s=0.0) == Level.DANGER


def test_peek_tells_the_level_without_changing_it():
    lm = LevelMachine(Thresholds(min_hold_s=1.0))
    lm.update(0, 30.0, math.inf, 1e4, 0.1, False)
    assert lm.peek(10_000_000, 5.0, math.inf, 1e4, 0.1) == Level.WARNING
    assert lm.level == Level.OK and lm.transitions == 0
    assert lm.update(10_000_000, 5.0, math.inf, 1e4, 0.1, False) == Level.WARNING


def test_compiled_figures_equal_independent_formulations(tractor):
    """figures.py against formulations written apart from it: the pendulum time by scipy's
    adaptive quadrature of the energy integral, the heading sweep on a numpy grid, the ROPS table
    by scipy's bilinear interpolator, the planar call against its parts."""
    from scipy.integrate import quad
    from scipy.interpolate import RegularGridInterpolator
    from rollover_monitor.risk import figures
    from rollover_monitor.risk.rops_table import RopsEnergyTable

    geo = TipGeometry(tractor)
    tilt, rate = geo.tip_angle - math.radians(12), 1.5
    k = 2.0 * geo.mass * G * geo.arm / geo.inertia

    def dt_dtheta(theta):
        return 1.0 / math.sqrt(rate ** 2 - k * (math.cos(geo.tip_angle - theta) - math.cos(geo.tip_angle - tilt)))
    t_quad = quad(dt_dtheta, tilt, geo.tip_angle)[0]
    assert figures.pendulum_time_to_tip(geo.tip_angle, geo.arm, geo.inertia, geo.mass, tilt, rate, G, 10.0) \
        == pytest.approx(t_quad, rel=1e-6)

    roll, pitch, v, r = math.radians(10), math.radians(44), 4.0, 0.3     # a turn across a steep slope
    t = np.arange(0.0, 10.0 + 1e-9, 0.02)
    gx, gy, gz = -G * math.sin(pitch), G * math.sin(roll) * math.cos(pitch), G * math.cos(roll) * math.cos(pitch)
    eff = np.abs(np.arctan2(math.hypot(gx, gy) * np.sin(math.atan2(gy, gx) - r * t) + v * r, gz))
    first = int(np.flatnonzero(eff >= geo.tip_angle)[0])
    assert first > 0
    got = figures.heading_time_to_tip(roll, pitch, v, r, geo.tip_angle, 0.0, 10.0)
    assert t[first - 1] <= got <= t[first]

    table = RopsEnergyTable(RolloverModel.preset(tractor, 'mixed'))
    interp = RegularGridInterpolator((table.slopes, table.kes), table.e_rops)
    for slope, ke in ((0.21, 1234.0), (0.05, 0.0), (0.3, 19000.0)):
        assert table.lookup(slope, ke)[0] == pytest.approx(float(interp([[slope, ke]])[0]), rel=1e-12)

    out = figures.planar_figures(roll, 0.4, v, r, pitch, 0.0, geo.tip_angle, geo.arm, geo.inertia, geo.mass,
                                 table.e_rops, table.continuous, table.slope_step, table.ke_step)
    sign, tilt_eff, margin, energy_margin = out[0], out[1], out[2], out[3]
    phi, g_eff = effective_tilt(roll, v, r)
    assert sign == 1.0 and tilt_eff == pytest.approx(abs(phi)) and margin == pytest.approx(geo.tip_angle - abs(phi))
    assert energy_margin == pytest.approx(geo.barrier(abs(phi), g_eff) - geo.kinetic(0.4))
