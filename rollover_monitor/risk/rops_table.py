"""Expected ROPS energy "if it tipped now", from a table computed once with the physics core.

The energy chain (physics/chain.py) is evaluated vectorised over slope x kinetic energy at
the tipping point when the monitor starts; each update then interpolates bilinearly. Same
numbers as the chain, at a fixed and small cost per update.
"""
from __future__ import annotations

import math

import numpy as np

from rollover_monitor.physics.chain import energy_chain


class RopsEnergyTable:
    def __init__(self, model, slope_max_deg: float = 45.0, slope_step_deg: float = 0.5,
                 ke_max: float = 20000.0, ke_steps: int = 41):
        self.model = model
        self.slopes = np.radians(np.arange(0.0, slope_max_deg + 1e-9, slope_step_deg))
        self.kes = np.linspace(0.0, ke_max, ke_steps)
        i1 = model.tractor.inertia_about(model.tractor.lower_wheel_edge)
        omega0 = np.sqrt(2.0 * self.kes / i1)
        res = energy_chain(model, self.slopes[:, None], omega0=omega0[None, :])
        self.e_rops = np.asarray(res.e_rops, float)
        self.continuous = np.asarray(res.continuous, float)
        # the lookup reads plain lists (indexing a numpy array element by element costs more
        # than the interpolation itself); the same float64 values
        self._e, self._c = self.e_rops.tolist(), self.continuous.tolist()
        self._s_max, self._k_max = float(self.slopes[-1]), float(self.kes[-1])
        self._ds, self._dk = float(self.slopes[1] - self.slopes[0]), float(self.kes[1] - self.kes[0])
        self._ni, self._nj = len(self.slopes) - 2, len(self.kes) - 2

    def lookup(self, slope: float, ke_at_tip: float) -> tuple[float, bool]:
        """(E_ROPS in J, continuous rolling?) for a rollover down `slope` (rad) with `ke_at_tip` J."""
        s = min(abs(slope), self._s_max)
        k = min(max(ke_at_tip, 0.0), self._k_max)
        fs = s / self._ds
        fk = k / self._dk
        i, j = min(int(fs), self._ni), min(int(fk), self._nj)
        a, b = fs - i, fk - j
        e0, e1, c0, c1 = self._e[i], self._e[i + 1], self._c[i], self._c[i + 1]
        e = (1 - a) * (1 - b) * e0[j] + a * (1 - b) * e1[j] + (1 - a) * b * e0[j + 1] + a * b * e1[j + 1]
        c = (1 - a) * (1 - b) * c0[j] + a * (1 - b) * c1[j] + (1 - a) * b * c0[j + 1] + a * b * c1[j + 1]
        return float(e), bool(c >= 0.5)

    @staticmethod
    def slope_of(roll: float, tip_angle: float) -> float:
        """The slope the tractor would roll down: its current tilt, kept below the tip angle."""
        return min(abs(roll), tip_angle - math.radians(0.5))
