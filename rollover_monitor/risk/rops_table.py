"""Expected ROPS energy "if it tipped now", from a table computed once with the physics core.

The energy chain (physics/chain.py) is evaluated vectorised over slope x kinetic energy at
the tipping point when the monitor starts; each update then interpolates bilinearly. Same
numbers as the chain, at a fixed and small cost per update.
"""
from __future__ import annotations

import math

import numpy as np

from rollover_monitor.physics.chain import energy_chain
from rollover_monitor.risk import figures


class RopsEnergyTable:
    def __init__(self, model, slope_max_deg: float = 45.0, slope_step_deg: float = 0.5,
                 ke_max: float = 20000.0, ke_steps: int = 41):
        self.model = model
        self.slopes = np.radians(np.arange(0.0, slope_max_deg + 1e-9, slope_step_deg))
        self.kes = np.linspace(0.0, ke_max, ke_steps)
        i1 = model.tractor.inertia_about(model.tractor.lower_wheel_edge)
        omega0 = np.sqrt(2.0 * self.kes / i1)
        res = energy_chain(model, self.slopes[:, None], omega0=omega0[None, :])
        self.e_rops = np.ascontiguousarray(res.e_rops, dtype=float)
        self.continuous = np.ascontiguousarray(res.continuous, dtype=float)
        self.slope_step = float(self.slopes[1] - self.slopes[0])      # rad
        self.ke_step = float(self.kes[1] - self.kes[0])              # J

    def lookup(self, slope: float, ke_at_tip: float) -> tuple[float, bool]:
        """(E_ROPS in J, continuous rolling?) for a rollover down `slope` (rad) with `ke_at_tip` J."""
        e, c = figures.table_lookup(self.e_rops, self.continuous, self.slope_step, self.ke_step, float(slope), float(ke_at_tip))
        return float(e), bool(c)

    @staticmethod
    def slope_of(roll: float, tip_angle: float) -> float:
        """The slope the tractor would roll down: its current tilt, kept below the tip angle."""
        return min(abs(roll), tip_angle - math.radians(0.5))
