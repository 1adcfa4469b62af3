"""ROPS energy and stiffness from force-deflection data, and the impact relations (thesis chapter 3, Annex 2).

What a test lab measures on a protective structure (or the thesis' cantilever beam): a force
and a deflection sampled together. From them: the strain energy (eq. 3.1-3.2), the stiffness
from a linear fit in the elastic range (k_F) and from the energy (k_U, U = k delta^2 / 2), the
equivalent stiffness of the whole elasto-plastic loading (k_eq = 2U/delta^2, eq. 3.5), the energy given
back on unloading and the residual deflection. The impact relations of a mass dropped on a
structure: potential energy, impact velocity (eq. 3.7), velocity loss factor Psi (eq. 3.8) and
the maximum deflection of a linear spring (eq. 3.35). Pure numpy, SI units (m, N, J, kg).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rollover_monitor.errors import RolloverMonitorError

G = 9.80665


class DeflectionDataError(RolloverMonitorError):
    """Force-deflection data that cannot give an energy or a stiffness."""


# ---------------------------------------------------------------- formulas
def strain_energy(deflection, force):
    """Eq. 3.2: U = sum_i F_i (delta_i - delta_{i-1}) (J), the sampled form of U = int F d(delta).

    Returns the cumulative energy, one value per sample (0 at the first). Unloading steps
    (delta decreasing) count negative: the energy the structure gives back.
    """
    d = np.asarray(deflection, float)
    f = np.asarray(force, float)
    return np.concatenate([[0.0], np.cumsum(f[1:] * np.diff(d))])


def cantilever_stiffness(E, I, length):
    """Eq. 3.3 / 3.29: k = 3 E I / l^3 (N/m) of a cantilever loaded at its free end."""
    return 3.0 * E * I / length ** 3


def potential_energy(mass, height, g=G):
    """Table 3.5: PE = m g h (J)."""
    return mass * g * height


def impact_velocity(height, g=G):
    """Eq. 3.7: v_t = sqrt(2 g h) (m/s), free fall from the height h."""
    return np.sqrt(2.0 * g * np.asarray(height, float))


def velocity_loss_factor(v_actual, v_theoretical):
    """Eq. 3.8: Psi = v_a / v_t (the thesis tabulates 1 - Psi)."""
    return np.asarray(v_actual, float) / np.asarray(v_theoretical, float)


def kinetic_energy(mass, velocity):
    """Eq. 3.9 / 3.10: KE = m v^2 / 2 (J); with v_a = Psi v_t, KE_a = Psi^2 KE_t."""
    return 0.5 * mass * np.asarray(velocity, float) ** 2


def impact_max_deflection(velocity, mass, stiffness):
    """Eq. 3.35: delta_max = v / omega = v sqrt(m / k) (m); for a cantilever k = 3EI/l^3, so
    delta_max = v sqrt(m l^3 / (3 E I)) (printed as v sqrt(3EI m / l), a slip)."""
    return np.asarray(velocity, float) * np.sqrt(mass / stiffness)


def equivalent_stiffness(energy, deflection):
    """Eq. 3.5: k_eq = 2 U / delta^2 (N/m), the energy stiffness of the whole elasto-plastic loading,
    U the strain energy absorbed up to the maximum deflection delta."""
    return 2.0 * np.asarray(energy, float) / np.asarray(deflection, float) ** 2


def fit_force_stiffness(deflection, force):
    """Eq. 3.4, F = k_F delta: least-squares slope through the origin (N/m)."""
    d = np.asarray(deflection, float)[:, None]
    k, *_ = np.linalg.lstsq(d, np.asarray(force, float), rcond=None)
    return float(k[0])


def fit_energy_stiffness(deflection, energy):
    """Eq. 3.4 / 3.5, U = k delta^2 / 2: least-squares k (N/m) of the energy on delta^2 / 2."""
    x = 0.5 * np.asarray(deflection, float)[:, None] ** 2
    k, *_ = np.linalg.lstsq(x, np.asarray(energy, float), rcond=None)
    return float(k[0])


# ---------------------------------------------------------------- a whole record
@dataclass(frozen=True)
class DeflectionAnalysis:
    """Energies (J), stiffnesses (N/m) and deflections (m) of one force-deflection record."""

    samples: int
    max_deflection: float
    max_force: float
    elastic_limit: float          # deflection up to which F stays within the tolerance of k_F delta
    k_force: float                # k_F, linear fit in the elastic range
    k_energy: float               # k_U, from U = k delta^2 / 2 in the elastic range
    k_equivalent: float           # k_eq = 2 U / delta_max^2 over the whole loading (eq. 3.5)
    loading_energy: float         # U up to the maximum deflection (eq. 3.2)
    loading_energy_trapezoid: float  # the same by the trapezoidal rule (a check on the sampling)
    elastic_energy: float         # energy given back on unloading (0 without unloading data)
    absorbed_energy: float        # loading energy minus the energy given back
    elastic_part: float           # elastic deflection: max deflection - residual
    residual_deflection: float | None
    residual_measured: bool       # True: the record ends unloaded; False: extrapolated (or None)
    unloaded: bool                # the record contains an unloading branch

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def analyse(deflection, force, elastic_tolerance: float = 0.02, elastic_limit: float | None = None):
    """Analyse a record sampled along one loading (and optionally unloading) of a structure.

    The loading branch runs from the first sample to the maximum deflection; what follows is the
    unloading branch. The elastic range is taken up to `elastic_limit` (m) if given, else found
    from the data: k_F is first fitted where the force is below half its maximum, and the
    elastic range ends before the first sample whose force falls short of k_F delta by more than
    `elastic_tolerance`, at the last sample still within a tenth of it; k_F and k_U are then
    fitted on that range.
    """
    d = np.asarray(deflection, float)
    f = np.asarray(force, float)
    if d.ndim != 1 or d.shape != f.shape:
        raise DeflectionDataError('deflection and force must be two columns of the same length')
    if len(d) < 4:
        raise DeflectionDataError(f'{len(d)} samples: at least 4 are needed')
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(f))):
        bad = int(np.flatnonzero(~(np.isfinite(d) & np.isfinite(f)))[0])
        raise DeflectionDataError(f'sample {bad + 1} is not a finite number')
    imax = int(np.argmax(d))
    if d[imax] <= d[0] or imax < 3:
        raise DeflectionDataError('the deflection never grows: no loading branch')
    if not 0.0 < elastic_tolerance < 1.0:
        raise DeflectionDataError(f'elastic tolerance must be within (0, 1), got {elastic_tolerance}')
    d0 = d[0]
    dl, fl = d[:imax + 1] - d0, f[:imax + 1]        # loading branch, deflection from the start
    fmax = float(np.max(fl))
    if fmax <= 0:
        raise DeflectionDataError('the force never rises above zero on the loading branch')
    u = strain_energy(d - d0, f)
    u_load = u[:imax + 1]
    if elastic_limit is None:
        low = (fl <= 0.5 * fmax) & (dl > 0)
        if np.count_nonzero(low) < 2:
            raise DeflectionDataError('fewer than 2 samples below half the maximum force: cannot find the elastic range')
        k0 = fit_force_stiffness(dl[low], fl[low])
        shortfall = np.where(dl > 0, 1.0 - fl / np.maximum(k0 * dl, 1e-300), 0.0)
        short = (shortfall > elastic_tolerance) & (fl > 0.5 * fmax)
        end = int(np.argmax(short)) if np.any(short) else imax + 1
        # back from the first clear departure to the last sample still on the line (a tenth of the tolerance)
        on_line = np.flatnonzero(shortfall[:end] <= 0.1 * elastic_tolerance)
        limit = float(dl[on_line[-1]]) if on_line.size else float(dl[max(end - 1, 1)])
    else:
        limit = float(elastic_limit)
        if not 0.0 < limit <= dl[-1]:
            raise DeflectionDataError(f'elastic limit {limit} m lies outside the loading (0 .. {dl[-1]:.4g} m)')
    el = dl <= limit + 1e-15
    if np.count_nonzero(el & (dl > 0)) < 2:
        raise DeflectionDataError('fewer than 2 samples in the elastic range')
    k_f = fit_force_stiffness(dl[el], fl[el])
    k_u = fit_energy_stiffness(dl[el], u_load[el])
    loading = float(u_load[-1])
    k_eq = float(equivalent_stiffness(loading, dl[-1]))
    trap = float(np.trapezoid(fl, dl))
    unloaded = imax < len(d) - 1
    elastic = float(u_load[-1] - u[-1]) if unloaded else 0.0
    residual, measured = None, False
    if unloaded:
        du, fu = d[imax:] - d0, f[imax:]
        if fu[-1] <= 0.02 * fmax:
            residual, measured = float(du[-1]), True
        elif len(du) >= 3 and du[0] > du[-1]:
            slope, icpt = np.polyfit(du, fu, 1)
            residual = float(-icpt / slope) if slope > 0 else None
    return DeflectionAnalysis(
        samples=len(d), max_deflection=float(dl[-1]), max_force=fmax, elastic_limit=limit,
        k_force=k_f, k_energy=k_u, k_equivalent=k_eq, loading_energy=loading,
        loading_energy_trapezoid=trap, elastic_energy=elastic, absorbed_energy=loading - elastic,
        elastic_part=float(dl[-1] - residual) if residual is not None else float('nan'),
        residual_deflection=residual, residual_measured=measured, unloaded=unloaded)


@dataclass(frozen=True)
class DropImpact:
    """A mass dropped on a structure (chapter 3.3): energies and the linear-spring deflection."""

    mass: float
    height: float
    potential_energy: float       # J, m g h
    velocity_theoretical: float   # m/s, eq. 3.7
    velocity_actual: float | None  # m/s, measured (high-speed camera), if given
    psi: float | None             # eq. 3.8
    kinetic_theoretical: float    # J, eq. 3.9
    kinetic_actual: float | None  # J, eq. 3.10
    stiffness: float              # N/m used for delta_max
    max_deflection: float         # m, eq. 3.35 with the actual velocity if given, else the theoretical


def drop_impact(mass, height, stiffness, velocity_actual=None, g=G) -> DropImpact:
    """Chapter 3.3 relations for one drop test."""
    for name, v in (('mass', mass), ('height', height), ('stiffness', stiffness)):
        if not (math.isfinite(v) and v > 0):
            raise DeflectionDataError(f'{name} must be a positive number, got {v}')
    vt = float(impact_velocity(height, g))
    va = None if velocity_actual is None else float(velocity_actual)
    v = vt if va is None else va
    return DropImpact(mass=mass, height=height, potential_energy=float(potential_energy(mass, height, g)),
                      velocity_theoretical=vt, velocity_actual=va,
                      psi=None if va is None else float(velocity_loss_factor(va, vt)),
                      kinetic_theoretical=float(kinetic_energy(mass, vt)),
                      kinetic_actual=None if va is None else float(kinetic_energy(mass, va)),
                      stiffness=float(stiffness), max_deflection=float(impact_max_deflection(v, mass, stiffness)))


def elastic_plastic_record(stiffness, yield_deflection, max_deflection, step):
    """A synthetic loading-unloading record of an elastic-perfectly-plastic structure (m, N):
    F = k delta up to the yield deflection, constant to the maximum deflection, then elastic
    unloading with the same k down to zero force. For examples and tests, not a measurement."""
    if not 0 < yield_deflection < max_deflection or step <= 0 or stiffness <= 0:
        raise DeflectionDataError('need 0 < yield deflection < maximum deflection, step > 0, stiffness > 0')
    fy = stiffness * yield_deflection
    n = int(round(max_deflection / step))
    up = np.linspace(0.0, max_deflection, n + 1)
    residual = max_deflection - fy / stiffness
    m = max(int(round((max_deflection - residual) / step)), 1)
    down = np.linspace(max_deflection, residual, m + 1)[1:]
    d = np.concatenate([up, down])
    f = np.concatenate([np.minimum(stiffness * up, fy), fy - stiffness * (max_deflection - down)])
    return d, np.maximum(f, 0.0)
