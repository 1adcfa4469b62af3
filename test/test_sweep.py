"""The vectorised slope x tyre-elasticity sweep (thesis Fig. 6.1 / 6.5)."""
import numpy as np
import pytest

from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.sweep import sweep, sweep_loop
from rollover_monitor.standards.oecd_code6 import rops_rating

SLOPES = np.arange(0.0, 40.01, 2.5)     # deg, past the 1:1.5 slope (33.7 deg) into continuous rolling
KES = np.linspace(0.0, 1.0, 11)


@pytest.fixture
def mixed(tractor):
    return RolloverModel.preset(tractor, 'mixed')


@pytest.mark.parametrize('case', ['mixed', 'elastic'])   # sliding ROPS law / hard ROPS law
def test_vectorised_equals_loop(tractor, case):
    model = RolloverModel.preset(tractor, case)
    vec = sweep(model, SLOPES, KES, 2004.0)
    loop = sweep_loop(model, SLOPES, KES, 2004.0)
    assert vec.e_rops.shape == loop.e_rops.shape == (len(SLOPES), len(KES))
    np.testing.assert_allclose(vec.e_rops, loop.e_rops, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(vec.ke_max, loop.ke_max, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(vec.continuous, loop.continuous)
    np.testing.assert_allclose(np.array(vec.exceedances()), np.array(loop.exceedances()), rtol=1e-12)


def test_sweep_matches_single_preset_point(tractor, mixed):
    """The grid point (12 deg, ke = 0.9) equals the mixed model of the tractor file at 12 deg."""
    from rollover_monitor.physics.chain import energy_chain
    res = sweep(mixed, [12.0], [tractor.impact.tyre_elasticity], 2004.0)
    assert res.e_rops[0, 0] == pytest.approx(float(energy_chain(mixed, np.radians(12.0)).e_rops), rel=1e-12)


def test_e_rops_increases_with_slope_and_tyre_elasticity(mixed):
    """Thesis Fig. 6.5: 'when increasing both the elasticity of the tyres and the slope the energy
    absorbed by the ROPS increased'."""
    res = sweep(mixed, np.arange(0.0, 35.01, 0.5), np.linspace(0.0, 1.0, 51), 2004.0)
    assert np.all(np.diff(res.e_rops, axis=0) > 0), 'E_ROPS must grow with slope'
    assert np.all(np.diff(res.e_rops, axis=1) > 0), 'E_ROPS must grow with tyre elasticity'
    assert np.all(res.ke_max >= res.e_rops)


def test_exceedance_table_is_consistent_with_the_grid(tractor, mixed):
    test_energy = rops_rating(tractor)
    assert test_energy == pytest.approx(2004.0, rel=0.01)
    res = sweep(mixed, np.arange(0.0, 35.01, 0.5), np.linspace(0.0, 1.0, 51), test_energy)
    listed = res.exceedances()
    assert listed, 'thesis Fig. 6.5: some conditions exceed the OECD energy'
    # Every listed point exceeds the test energy and matches the grid value.
    for slope, ke, e, ratio in listed:
        i = int(np.flatnonzero(res.slopes_deg == slope)[0])
        j = int(np.flatnonzero(res.elasticities == ke)[0])
        assert e == res.e_rops[i, j] and e > test_energy
        assert ratio == pytest.approx(e / test_energy) and ratio > 1
    # None missed: the listed points are exactly the grid points above the test energy.
    over = {(float(res.slopes_deg[i]), float(res.elasticities[j])) for i, j in np.argwhere(res.e_rops > test_energy)}
    assert {(s, k) for s, k, _, _ in listed} == over
    assert len(listed) == len(over)
    # The onset table: the lowest exceeding slope per elasticity, and nothing below it exceeds.
    for j, (ke, onset, emax) in enumerate(res.onset_table()):
        assert ke == res.elasticities[j] and emax == pytest.approx(res.e_rops[:, j].max())
        column = res.e_rops[:, j] > test_energy
        if onset is None:
            assert not column.any()
        else:
            i = int(np.flatnonzero(res.slopes_deg == onset)[0])
            assert column[i] and not column[:i].any()


def test_exceedances_empty_when_rating_is_high(mixed):
    res = sweep(mixed, SLOPES, KES, 1e9)
    assert res.exceedances() == []
    assert all(onset is None for _, onset, _ in res.onset_table())


def test_write_csv_round_trip(tmp_path, mixed):
    res = sweep(mixed, SLOPES, KES, 2004.0)
    path = tmp_path / 'sweep.csv'
    res.write_csv(path)
    data = np.genfromtxt(path, delimiter=',', names=True)
    assert len(data) == res.e_rops.size
    np.testing.assert_allclose(data['e_rops_J'].reshape(res.e_rops.shape), res.e_rops, atol=1e-3)
    np.testing.assert_array_equal(data['exceeds_test_energy'].reshape(res.e_rops.shape).astype(bool),
                                  res.e_rops > 2004.0)
