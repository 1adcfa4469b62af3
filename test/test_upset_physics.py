"""The upset simulation with bounces and flight (physics/upset.py) and the restitution impact law."""
import numpy as np
import pytest

from rollover_monitor.physics.impacts import ImpactContext, RestitutionImpact, SlidingRopsImpact
from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.simulate import simulate
from rollover_monitor.physics.upset import simulate_upset

SLOPE = np.radians(12.0)


@pytest.mark.parametrize('case', ['inelastic', 'mixed'])
def test_without_bounces_it_equals_the_chain_simulation(tractor, case):
    model = RolloverModel.preset(tractor, case)
    phi0 = tractor.static_tip_angle + np.radians(0.5)
    ref = simulate(model, SLOPE, phi0=phi0, omega0=0.0, dt=0.002, t_max=3.0)
    run = simulate_upset(model, SLOPE, phi0, 0.0, t_end=3.0, dt=0.002)
    assert run.e_rops == pytest.approx(ref.e_rops, rel=1e-6)
    for point, phase in (('P2', 'C'), ('P3', 'E')):
        ours = run.first(point)
        theirs = next(e for e in ref.events if e['phase'] == phase)
        assert ours['t'] == pytest.approx(theirs['t'], abs=1e-6)
        assert ours['ke_after'] == pytest.approx(theirs['ke_after'], rel=1e-6)


def test_restitution_zero_is_the_hard_and_the_sliding_impact(tractor):
    ctx = ImpactContext(mass=tractor.mass, inertia_cm=tractor.roll_inertia_cm, omega=np.float64(1.76),
                        arm_old=(-0.5, 0.6), arm_new=(0.7, 0.5), normal=(-np.sin(SLOPE), np.cos(SLOPE)),
                        tangent=(-np.cos(SLOPE), -np.sin(SLOPE)))
    for mu in (0.3, 0.8):
        a = RestitutionImpact(0.0, mu).apply(ctx)
        b = SlidingRopsImpact(mu=mu).apply(ctx)
        assert float(a.losses['rops']) == pytest.approx(float(b.losses['rops']), rel=1e-9)


def test_a_springing_back_rops_throws_the_tractor_into_flight(tractor):
    """After a rebound at E the roll rate is reversed and constant until the next contact."""
    from rollover_monitor.physics.impacts import HardImpact
    model = RolloverModel(tractor, HardImpact(), RestitutionImpact(0.7))
    run = simulate_upset(model, SLOPE, tractor.static_tip_angle + 0.01, 0.0, t_end=3.0)
    e = run.first('P3')
    assert e['separates'] and e['omega_after'] < 0
    flying = run.mode == 'flight'
    assert flying.any()
    seg = run.omega[flying]
    assert np.ptp(seg[: max(len(seg) // 3, 2)]) < 1e-9
    # energy: the spring-back returns energy, so the ROPS keeps less than after a plastic impact
    hard = simulate_upset(RolloverModel(tractor, HardImpact(), RestitutionImpact(0.0)), SLOPE,
                          tractor.static_tip_angle + 0.01, 0.0, t_end=3.0)
    assert run.e_rops < hard.e_rops


def test_convex_sliding_leaves_the_ground_with_mu_times_the_slip_speed(tractor):
    n = (-np.sin(SLOPE), np.cos(SLOPE))
    t = (-np.cos(SLOPE), -np.sin(SLOPE))
    ctx = ImpactContext(mass=tractor.mass, inertia_cm=tractor.roll_inertia_cm, omega=np.float64(1.76),
                        arm_old=(-0.5, 0.6), arm_new=(0.7, 0.5), normal=n, tangent=t)
    mu = 0.4
    out = RestitutionImpact(0.0, mu, convex=True).apply(ctx)
    r = (-0.7, -0.5)
    u = (out.velocity[0] - float(out.omega) * r[1], out.velocity[1] + float(out.omega) * r[0])
    un = u[0] * n[0] + u[1] * n[1]
    ut = u[0] * t[0] + u[1] * t[1]
    assert abs(ut) > 0.01
    assert un == pytest.approx(mu * abs(ut), rel=1e-6)
