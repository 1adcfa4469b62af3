"""Calibration: fit the tyre elasticity and the ROPS friction to measured energies.

The tyre loss at the wheel impact C depends on the tyre elasticity only, and E_ROPS then
on the ROPS friction, so the fit is two one-dimensional root searches (scipy's brentq),
each monotone over its bracket. Used to reproduce the upset test of thesis chapter 4
(tyres dissipated 890 J, ROPS absorbed 1095 J).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from rollover_monitor.errors import ModelError
from rollover_monitor.physics.chain import energy_chain
from rollover_monitor.physics.impacts import ElasticTyreImpact, SlidingRopsImpact


@dataclass(frozen=True)
class Calibration:
    tyre_elasticity: float
    rops_friction: float
    tyre_loss: float      # J, model with the fitted values
    e_rops: float         # J, model with the fitted values


def calibrate(model, slope, measured_tyre_loss, measured_e_rops, mu_max=5.0) -> Calibration:
    """Fit ke in [0, 1] to the tyre loss and mu in [0, mu_max] to E_ROPS, on `slope` (rad)."""
    base = model.with_laws(ElasticTyreImpact(ke=0.5),
                           SlidingRopsImpact(mu=1.0, ground_absorption=model.tractor.impact.ground_absorption))

    def tyre(ke):
        return float(energy_chain(base, slope, ke=ke).tyre_loss) - measured_tyre_loss

    lo, hi = tyre(0.0), tyre(1.0)
    if lo * hi > 0:
        raise ModelError(f'measured tyre loss {measured_tyre_loss:.0f} J is outside the model range '
                         f'{hi + measured_tyre_loss:.0f}..{lo + measured_tyre_loss:.0f} J')
    ke = brentq(tyre, 0.0, 1.0, xtol=1e-12)
    fitted = base.with_laws(replace(base.wheel_impact, ke=ke))

    def rops(mu):
        return float(energy_chain(fitted, slope, mu=mu).e_rops) - measured_e_rops

    lo, hi = rops(0.0), rops(mu_max)
    if lo * hi > 0:
        raise ModelError(f'measured E_ROPS {measured_e_rops:.0f} J is outside the model range '
                         f'{lo + measured_e_rops:.0f}..{hi + measured_e_rops:.0f} J for ke = {ke:.3f}')
    mu = brentq(rops, 0.0, mu_max, xtol=1e-12)
    res = energy_chain(fitted, slope, mu=mu)
    return Calibration(float(ke), float(mu), float(np.asarray(res.tyre_loss)), float(np.asarray(res.e_rops)))
