"""The planar model reproduces the thesis for the test tractor on a 12 deg slope.

Reference values are the thesis' own (chapters 4-6) or hand arithmetic from its data
(facts.md): they are not computed by the code under test.
"""
import math

import numpy as np
import pytest

from rollover_monitor.physics.calibrate import calibrate
from rollover_monitor.physics.chain import energy_chain
from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.simulate import simulate

SLOPE = math.radians(12.0)   # slope of the upset test, chapter 4


def test_kinetic_energy_before_wheel_impact_from_geometry(tractor):
    """Tables 4.1 / 6.1 geometry: the cm drops about 0.365 m from the tipping point to the
    wheel face lying on the 12 deg slope, so KE before impact C is about 5.3 kJ."""
    r_cm = math.hypot(0.688, 0.600)                       # |P1 -> cm|, Table 6.1
    h_end = 0.688 * math.cos(SLOPE) - 0.600 * math.sin(SLOPE)   # cm height with the wheel face on the slope
    drop = r_cm - h_end
    assert drop == pytest.approx(0.365, abs=0.001)
    ke_hand = 1478 * 9.81 * drop
    res = energy_chain(RolloverModel.preset(tractor, 'inelastic'), SLOPE)
    assert float(res.ke_before_wheel) == pytest.approx(ke_hand, rel=2e-3)
    assert float(res.ke_before_wheel) == pytest.approx(5300, rel=0.01)


def test_table_6_2_inelastic_model(tractor):
    """Table 6.2 row 1: inelastic model, E_ROPS = 843 J (within 10 %)."""
    e = float(energy_chain(RolloverModel.preset(tractor, 'inelastic'), SLOPE).e_rops)
    assert e == pytest.approx(843, rel=0.10)


def test_table_6_2_elastic_factor(tractor):
    """Table 6.2 row 2: elastic factor on the wheels (ke = 1), E_ROPS = 2257 J (within 15 %)."""
    e = float(energy_chain(RolloverModel.preset(tractor, 'elastic'), SLOPE).e_rops)
    assert e == pytest.approx(2257, rel=0.15)


def test_table_6_2_translational_effect(tractor):
    """Table 6.2 row 3: with the translational (sliding ROPS) effect, E_ROPS = 1093 J (within 10 %).
    Coefficients from the tractor file: ke = 0.9 (chapter 6) and ROPS friction 0.5."""
    assert tractor.impact.tyre_elasticity == 0.9
    e = float(energy_chain(RolloverModel.preset(tractor, 'mixed'), SLOPE).e_rops)
    assert e == pytest.approx(1093, rel=0.10)


def test_table_6_2_ordering(tractor):
    """Table 6.2: inelastic < translational < elastic."""
    e = {c: float(energy_chain(RolloverModel.preset(tractor, c), SLOPE).e_rops)
         for c in ('inelastic', 'elastic', 'mixed')}
    assert e['inelastic'] < e['mixed'] < e['elastic']


def test_calibration_reproduces_upset_test(tractor):
    """Chapter 4 measurements: tyres dissipated 890 J, the ROPS absorbed 1095 J (within 1 %)."""
    cal = calibrate(RolloverModel.preset(tractor, 'mixed'), SLOPE, 890.0, 1095.0)
    fitted = tractor.with_impact(tyre_elasticity=cal.tyre_elasticity, rops_friction=cal.rops_friction)
    res = energy_chain(RolloverModel.preset(fitted, 'mixed'), SLOPE)
    assert float(res.tyre_loss) == pytest.approx(890, rel=0.01)
    assert float(res.e_rops) == pytest.approx(1095, rel=0.01)
    assert 0.0 < cal.tyre_elasticity <= 1.0 and cal.rops_friction > 0


@pytest.mark.parametrize('case', ['inelastic', 'elastic', 'mixed'])
def test_time_domain_matches_closed_form_and_ledger_closes(tractor, case):
    """The time-domain run gives the same E_ROPS as the closed-form chain, and the energy
    ledger (KE + PE + losses) closes to 1e-6 relative at every sample."""
    model = RolloverModel.preset(tractor, case)
    traj = simulate(model, SLOPE, omega0=1e-4)
    chain = energy_chain(model, SLOPE, omega0=1e-4)
    assert traj.e_rops == pytest.approx(float(chain.e_rops), rel=1e-6)
    assert traj.ledger_residual().max() < 1e-6
    assert [e['phase'] for e in traj.events] == ['C', 'E']
    assert set(traj.phase) >= {'B', 'C', 'D', 'E', 'F'}


def test_phase_labels_follow_contact_sequence(tractor):
    """Phases occur in the order A/B, C, D, E, F, and the roll angle grows through them."""
    traj = simulate(RolloverModel.preset(tractor, 'mixed'), SLOPE, phi0=tractor.static_tip_angle - 0.02, omega0=0.3)
    order = [p for i, p in enumerate(traj.phase) if i == 0 or traj.phase[i - 1] != p]
    assert order == ['A', 'B', 'C', 'D', 'E', 'F']
    # Wheel face on the ground at slope + 90 deg (B ends), ROPS at slope + 90 + atan(0.14/1.28) (D ends).
    c = next(e for e in traj.events if e['phase'] == 'C')
    e = next(e for e in traj.events if e['phase'] == 'E')
    assert c['roll_deg'] == pytest.approx(12 + 90, abs=1e-6)
    assert e['roll_deg'] == pytest.approx(12 + 90 + math.degrees(math.atan2(0.14, 1.28)), abs=1e-6)


def test_static_tipping_angle(tractor):
    """Cm over the lower wheel edge: atan(0.688 / 0.600) = 48.9 deg from upright on flat ground."""
    assert math.degrees(tractor.static_tip_angle) == pytest.approx(math.degrees(math.atan2(0.688, 0.6)))


def test_no_tip_below_the_tipping_point(tractor):
    """Released at rest 5 deg short of the tipping point, the tractor falls back: no rollover."""
    traj = simulate(RolloverModel.preset(tractor, 'mixed'), SLOPE, phi0=tractor.static_tip_angle - math.radians(5),
                    omega0=0.0)
    assert traj.outcome.startswith('no tip')
    assert traj.e_rops == 0.0
    res = energy_chain(RolloverModel.preset(tractor, 'mixed'), SLOPE, phi0=tractor.static_tip_angle - math.radians(5))
    assert not bool(res.tips) and float(res.e_rops) == 0.0


def test_effect_is_booked_in_the_ledger(tractor):
    """An added effect (viscous roll damping) dissipates energy under its own name and lowers E_ROPS."""
    from rollover_monitor.physics.effects import ViscousRollDamping
    base = RolloverModel.preset(tractor, 'mixed')
    damped = base.with_effect(ViscousRollDamping(300.0))
    t0, t1 = simulate(base, SLOPE), simulate(damped, SLOPE)
    assert t1.losses['roll_damping'][-1] > 0
    assert t1.e_rops < t0.e_rops
    assert t1.ledger_residual().max() < 1e-6


def test_elastic_factor_convention(tractor):
    """Chapter 6 convention: ke = 0 equals the hard impact (eq. 2.10); ke grows -> less tyre loss."""
    from rollover_monitor.physics.impacts import ElasticTyreImpact, HardImpact
    m_hard = RolloverModel.preset(tractor, 'inelastic')
    m_ke0 = m_hard.with_laws(wheel_impact=ElasticTyreImpact(ke=0.0))
    assert float(energy_chain(m_ke0, SLOPE).tyre_loss) == pytest.approx(float(energy_chain(m_hard, SLOPE).tyre_loss))
    kes = np.linspace(0, 1, 11)
    losses = energy_chain(m_hard.with_laws(wheel_impact=ElasticTyreImpact(ke=0.5)), SLOPE, ke=kes).tyre_loss
    assert np.all(np.diff(losses) < 0)
    assert isinstance(m_hard.wheel_impact, HardImpact)
