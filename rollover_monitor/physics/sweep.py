"""Sweeps of the energy chain over slope x tyre elasticity (thesis Fig. 6.1 and 6.5).

One vectorised call of `energy_chain` over the whole grid: no Python loop over scenarios.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollover_monitor.physics.chain import energy_chain


@dataclass
class SweepResult:
    slopes_deg: np.ndarray        # (S,)
    elasticities: np.ndarray      # (K,)
    e_rops: np.ndarray            # (S, K) J
    ke_max: np.ndarray            # (S, K) J
    continuous: np.ndarray        # (S, K) bool
    test_energy: float            # J, the ROPS rating the results are compared with

    def exceedances(self):
        """Rows (slope_deg, ke, e_rops, ratio) where E_ROPS exceeds the test energy."""
        s, k = np.nonzero(self.e_rops > self.test_energy)
        return [(float(self.slopes_deg[i]), float(self.elasticities[j]), float(self.e_rops[i, j]),
                 float(self.e_rops[i, j] / self.test_energy)) for i, j in zip(s, k)]

    def onset_table(self):
        """For each elasticity: the lowest slope (deg) at which E_ROPS exceeds the test energy, or None."""
        rows = []
        for j, ke in enumerate(self.elasticities):
            over = np.nonzero(self.e_rops[:, j] > self.test_energy)[0]
            rows.append((float(ke), float(self.slopes_deg[over[0]]) if len(over) else None,
                         float(self.e_rops[:, j].max())))
        return rows

    def write_csv(self, path) -> None:
        with open(path, 'w') as fh:
            fh.write('slope_deg,tyre_elasticity,e_rops_J,ke_max_J,continuous,exceeds_test_energy\n')
            for i, s in enumerate(self.slopes_deg):
                for j, ke in enumerate(self.elasticities):
                    fh.write(f'{s:.3f},{ke:.4f},{self.e_rops[i, j]:.3f},{self.ke_max[i, j]:.3f},'
                             f'{int(self.continuous[i, j])},{int(self.e_rops[i, j] > self.test_energy)}\n')


def sweep(model, slopes_deg, elasticities, test_energy) -> SweepResult:
    """E_ROPS and maximum kinetic energy over the slope x tyre-elasticity grid (vectorised)."""
    slopes_deg = np.asarray(slopes_deg, float)
    elasticities = np.asarray(elasticities, float)
    res = energy_chain(model, np.radians(slopes_deg)[:, None], ke=elasticities[None, :])
    return SweepResult(slopes_deg, elasticities, res.e_rops, res.ke_max, res.continuous, float(test_energy))


def sweep_loop(model, slopes_deg, elasticities, test_energy) -> SweepResult:
    """The same sweep as a plain per-scenario loop (the benchmark's baseline)."""
    S, K = len(slopes_deg), len(elasticities)
    e = np.zeros((S, K))
    km = np.zeros((S, K))
    c = np.zeros((S, K), bool)
    for i, s in enumerate(slopes_deg):
        for j, ke in enumerate(elasticities):
            r = energy_chain(model, np.radians(float(s)), ke=float(ke))
            e[i, j], km[i, j], c[i, j] = float(r.e_rops), float(r.ke_max), bool(r.continuous)
    return SweepResult(np.asarray(slopes_deg, float), np.asarray(elasticities, float), e, km, c, float(test_energy))
