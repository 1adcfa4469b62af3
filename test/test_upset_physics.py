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


def test_an_elastic_sidewall_throws_the_tractor_into_flight_with_its_roll_rate_kept(tractor):
    """The tyre sidewall under the cm bounces the tractor: roll rate about kept, flight until the ROPS lands."""
    from rollover_monitor.physics.impacts import HardImpact
    from rollover_monitor.physics.upset import TyreSidewall
    phi0 = tractor.static_tip_angle + np.radians(0.5)
    hard = simulate_upset(RolloverModel(tractor, HardImpact(), RestitutionImpact(0.0)), SLOPE, phi0, 0.0, t_end=2.5)
    tyre = TyreSidewall(0.03, RestitutionImpact(0.7, loss_name='tyres'))
    run = simulate_upset(RolloverModel(tractor, HardImpact(), RestitutionImpact(0.0), sidewall=tyre),
                         SLOPE, phi0, 0.0, t_end=2.5)
    c = run.wheel_impact
    assert c['point'] == 'SW' and c['separates']
    assert c['t'] < hard.wheel_impact['t']                        # the bulge touches first
    i_c = run.impacts.index(c)
    rate_before = float(np.interp(c['t'] - 1e-4, run.t, run.omega))
    assert abs(c['omega_after'] - rate_before) < 0.1 * rate_before  # the hard face takes a third
    assert hard.wheel_impact['omega_after'] < 0.75 * float(np.interp(hard.wheel_impact['t'] - 1e-4, hard.t, hard.omega))
    assert run.impacts[i_c + 1]['point'] == 'P3'                   # it flies until the ROPS lands
    assert c['ke_before'] - c['ke_after'] == pytest.approx(c['losses']['tyres'], rel=1e-6)
    assert run.tyre_loss < 0.5 * hard.tyre_loss and run.e_rops > 1.5 * hard.e_rops


def test_a_hard_sidewall_bulge_is_pivoted_over(tractor):
    """Restitution 0: no bounce, the tractor turns about the bulge until the next point lands."""
    from rollover_monitor.physics.impacts import HardImpact
    from rollover_monitor.physics.upset import TyreSidewall
    tyre = TyreSidewall(0.03, RestitutionImpact(0.0, loss_name='tyres'))
    run = simulate_upset(RolloverModel(tractor, HardImpact(), RestitutionImpact(0.0), sidewall=tyre),
                         SLOPE, tractor.static_tip_angle + np.radians(0.5), 0.0, t_end=2.5)
    c = run.impacts[0]
    assert c['point'] == 'SW' and not c['separates']
    assert 'SW' in set(run.mode) and 'flight' not in set(run.mode[run.t < run.impacts[1]['t']])
    assert run.impacts[1]['point'] in ('P2', 'P3')
