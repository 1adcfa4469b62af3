"""Tune the effect sizes that have a target, and print the values to put in cases.py.

    .venv/bin/python validation/mujoco_upset/tune.py

1. Tyre damping so that the wheel-face impact dissipates 890 J (the upset test's tyre loss);
   the same tyre serves every case with elastic tyres.
2. ROPS friction of the thesis case so that the ROPS absorbs 1095 J (work at the ROPS contact
   during the ROPS impact, engine.energy_labels).
3. Soil mass of the compensating case so that its ROPS energy equals the null case's.
Each is a bracketed root search (scipy brentq) over full MuJoCo runs.
"""
from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

import generate
from cases import COMPENSATING_SOIL, TYRE, by_name
from engine import energy_labels, simulate_upset
from upset_model import Contact, Physics

TYRE_TARGET = 890.0
ROPS_TARGET = 1095.0


def labels(tractor, physics: Physics) -> dict:
    return energy_labels(simulate_upset(tractor, physics, generate.imu_site(tractor, physics)))


def first_bracket(f, grid):
    """First pair of neighbouring grid points where f changes sign."""
    values = [f(x) for x in grid]
    for (a, fa), (b, fb) in zip(zip(grid, values), zip(grid[1:], values[1:])):
        if np.sign(fa) != np.sign(fb):
            return a, b
    raise RuntimeError(f'no sign change on {grid}: {values}')


def main() -> int:
    tractor = generate.load_tractor()
    thesis = by_name('thesis').physics
    null_rops = labels(tractor, by_name('null').physics)['e_rops_J']

    def tyre_loss(damping):
        return labels(tractor, replace(thesis, tyre=replace(TYRE, damping=damping)))['tyre_loss_J'] - TYRE_TARGET
    damping = brentq(tyre_loss, *first_bracket(tyre_loss, [20.0, 40.0, 60.0, 90.0, 140.0]), xtol=1e-3)
    tyre = replace(TYRE, damping=round(damping, 3))

    def rops(mu):
        return labels(tractor, replace(thesis, tyre=tyre, p3=Contact(friction=mu)))['e_rops_J'] - ROPS_TARGET
    mu = brentq(rops, *first_bracket(rops, [0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]), xtol=1e-5)

    comp = by_name('compensating').physics

    def soil(mass):
        p = replace(comp, tyre=tyre, soil=replace(COMPENSATING_SOIL, mass=mass))
        return labels(tractor, p)['e_rops_J'] - null_rops
    mass = brentq(soil, *first_bracket(soil, [40.0, 80.0, 150.0, 250.0, 400.0, 600.0]), xtol=1e-3)

    print(f'TYRE = Tyre(stiffness={tyre.stiffness:g}, damping={tyre.damping:.3f}, bulge={tyre.bulge:g})')
    print(f'THESIS_ROPS_FRICTION = {mu:.5f}')
    print(f'COMPENSATING_SOIL mass = {mass:.3f}   (null E_ROPS {null_rops:.1f} J)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
