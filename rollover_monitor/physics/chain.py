"""Closed-form energy chain of a lateral rollover, vectorised over scenarios.

Between impacts the tractor rotates about a fixed pivot under gravity alone, so energy is
conserved and the state at each contact follows from the cm heights (eq. 5.4-5.9 integrated
exactly); the impacts C and E apply the model's impact laws. Every input broadcasts: a sweep
over slope x tyre elasticity is one call with (S, 1) and (1, K) arrays.

Effects (time-dependent extra torques) need the time-domain simulation; `energy_chain`
refuses a model that has any.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rollover_monitor.errors import ModelError
from rollover_monitor.physics.geometry import ContactChain, downhill, ground_normal
from rollover_monitor.physics.impacts import ImpactContext

G = 9.80665


@dataclass
class ChainResult:
    """Energies (J) and flags per scenario; arrays of the broadcast shape."""

    slope: np.ndarray
    ke_before_wheel: np.ndarray    # kinetic energy just before the wheel impact C
    tyre_loss: np.ndarray          # dissipated at C
    ke_after_wheel: np.ndarray
    reaches_rops: np.ndarray       # bool: phase D ends with the ROPS touching
    ke_before_rops: np.ndarray
    e_rops: np.ndarray             # absorbed by the ROPS at E (0 if it never touches)
    ground: np.ndarray             # absorbed by the ground at E
    sliding: np.ndarray            # translational energy left after E, lost by sliding
    ke_after_rops: np.ndarray      # rotational kinetic energy about P3 after E
    continuous: np.ndarray         # bool: the cm passes over the ROPS point (continuous rolling)
    ke_max: np.ndarray             # maximum kinetic energy during the rollover
    tips: np.ndarray               # bool: the cm passes over P1 at all

    def summary(self) -> dict:
        return {k: np.asarray(v).tolist() for k, v in self.__dict__.items()}


def _context(t, chain, k, phi, omega):
    n = ground_normal(chain.slope)
    return ImpactContext(mass=t.mass, inertia_cm=t.roll_inertia_cm, omega=omega,
                         arm_old=chain.cm_arm(k, phi), arm_new=chain.cm_arm(k + 1, phi),
                         normal=n, tangent=downhill(chain.slope))


def energy_chain(model, slope, phi0=None, omega0=0.0, **law_overrides) -> ChainResult:
    """Energies of a rollover starting at roll angle phi0 (rad) with roll rate omega0 (rad/s).

    phi0 defaults to the static tipping point (cm over P1). `law_overrides` replace law
    parameters by name for a sweep, e.g. `ke=array` for the wheel law or `mu=array` for
    the ROPS law.
    """
    if model.effects:
        raise ModelError('energy_chain has no effects; use simulate() for a model with effects')
    t = model.tractor
    wheel, rops = model.wheel_impact, model.rops_impact
    wheel = replace(wheel, **{k: v for k, v in law_overrides.items() if hasattr(wheel, k)})
    rops = replace(rops, **{k: v for k, v in law_overrides.items() if hasattr(rops, k)})
    slope = np.asarray(slope, float)
    shape = np.broadcast_shapes(slope.shape, *[np.shape(v) for v in law_overrides.values()],
                                np.shape(phi0) if phi0 is not None else (), np.shape(omega0))
    slope = np.broadcast_to(slope, shape)
    chain = ContactChain(t.contact_points, t.cm, slope)
    mg = t.mass * G
    i1, i2, i3 = (t.inertia_about(p) for p in t.contact_points)
    top1 = chain.top(0)
    phi0 = top1 if phi0 is None else np.broadcast_to(np.asarray(phi0, float), shape)
    omega0 = np.broadcast_to(np.asarray(omega0, float), shape)
    ke0 = 0.5 * i1 * omega0 ** 2
    y0 = chain.cm_height(0, phi0)
    # Phase A: climb to the tipping point (if not already past it).
    barrier_a = np.where(phi0 < top1, mg * (chain.cm_height(0, top1) - y0), 0.0)
    tips = ke0 >= barrier_a - 1e-12
    # Phase B: free rotation about P1 to the wheel-face contact.
    phi_c = chain.contact[0]
    ke_b = np.maximum(ke0 + mg * (y0 - chain.cm_height(0, phi_c)), 0.0)
    omega_b = np.sqrt(2 * ke_b / i1)
    out_c = wheel.apply(_context(t, chain, 0, phi_c, omega_b))
    tyre = sum(out_c.losses.values())
    ke_c = 0.5 * i2 * out_c.omega ** 2
    # Phase D: rotation about P2 until the ROPS touches; the cm may have to climb first.
    phi_e = chain.contact[1]
    top2 = chain.top(1)
    y_c = chain.cm_height(1, phi_c)
    y_e = chain.cm_height(1, phi_e)
    y_peak = np.where((top2 > phi_c) & (top2 < phi_e), chain.cm_height(1, top2), np.maximum(y_c, y_e))
    reaches = tips & (out_c.omega > 0) & (ke_c >= mg * (y_peak - y_c))
    ke_d = np.where(reaches, ke_c + mg * (y_c - y_e), 0.0)
    omega_d = np.sqrt(2 * np.maximum(ke_d, 0) / i2)
    out_e = rops.apply(_context(t, chain, 1, phi_e, omega_d))
    zero = np.zeros(shape)
    e_rops = np.where(reaches, out_e.rops_energy, zero)
    ground = np.where(reaches, out_e.losses.get('ground', zero), zero)
    sliding = np.where(reaches, out_e.losses.get('sliding', zero), zero)
    ke_f = np.where(reaches, 0.5 * i3 * out_e.omega ** 2, zero)
    # Phase F: continuous rolling if the cm passes over the ROPS point.
    top3 = chain.top(2)
    barrier_f = np.where(top3 > phi_e, mg * (chain.cm_height(2, top3) - chain.cm_height(2, phi_e)), 0.0)
    continuous = reaches & (out_e.omega > 0) & (ke_f > barrier_f)
    ke_max = np.where(tips, np.maximum.reduce([ke0 + zero, ke_b, np.where(reaches, ke_d, ke_c)]), ke0 + zero)
    return ChainResult(slope=slope,
                       ke_before_wheel=np.where(tips, ke_b, zero),
                       tyre_loss=np.where(tips, tyre, zero),
                       ke_after_wheel=np.where(tips, ke_c, zero),
                       reaches_rops=reaches, ke_before_rops=ke_d, e_rops=e_rops, ground=ground,
                       sliding=sliding, ke_after_rops=ke_f, continuous=continuous, ke_max=ke_max,
                       tips=tips)
