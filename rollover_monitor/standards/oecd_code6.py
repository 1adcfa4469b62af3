"""OECD Code 6 (front-mounted ROPS on narrow-track tractors), thesis chapter 1.

Formulas with their thesis equation numbers. M is the reference mass (kg). Pendulum heights
are in mm (the pendulum block is 2000 kg). Eq. 1.5 and 1.7 print "M < 2000" twice; the
second line is for M > 2000 kg, as in Code 6 itself.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NARROW_TRACK_MAX = 1.150          # m, track below this is narrow (Code 6 field of application)
MASS_RANGE = (400.0, 3500.0)      # kg, unladen mass range of Code 6
MASS_RATIO_MAX = 1.75             # maximum permissible mass / reference mass must not exceed this
LATERAL_STABILITY_MIN_DEG = 38.0  # Lateral Stability Test
NON_CONTINUOUS_SLOPE = math.atan(1 / 1.5)  # rad, the 1 in 1.5 gradient of the Non-Continuous Rolling Test
PENDULUM_MASS = 2000.0            # kg


def longitudinal_energy(M):
    """Eq. 1.1: energy (J) of the longitudinal static loading test, E = 500 + 0.5 M."""
    return 500.0 + 0.5 * np.asarray(M, float)


def longitudinal_pendulum_height(M):
    """Eq. 1.2: pendulum height (mm) of the longitudinal impact: 25 + 0.07 M (M <= 2000), 125 + 0.02 M."""
    M = np.asarray(M, float)
    return np.where(M <= 2000.0, 25.0 + 0.07 * M, 125.0 + 0.02 * M)


def crushing_force(M):
    """Eq. 1.3: crushing force (N), F = 20 M."""
    return 20.0 * np.asarray(M, float)


def side_factor(B, B6, reversible=False):
    """(B6 + B) / (2 B) of eq. 1.4-1.5; 1 for a reversible driver position (eq. 1.6-1.7)."""
    return 1.0 if reversible else (B6 + B) / (2.0 * B)


def side_energy(M, B, B6, reversible=False):
    """Eq. 1.4 / 1.6: side static loading energy (J), E = 1.75 M (B6 + B) / (2 B), or 1.75 M."""
    return 1.75 * np.asarray(M, float) * side_factor(B, B6, reversible)


def side_pendulum_height(M, B, B6, reversible=False):
    """Eq. 1.5 / 1.7: side impact pendulum height (mm): 25 + 0.2 M f (M <= 2000), 125 + 0.15 M f."""
    M = np.asarray(M, float)
    f = side_factor(B, B6, reversible)
    return np.where(M <= 2000.0, 25.0 + 0.2 * M * f, 125.0 + 0.15 * M * f)


def pendulum_energy(height_mm):
    """Potential energy (J) of the 2000 kg pendulum block raised by height_mm."""
    return PENDULUM_MASS * 9.80665 * np.asarray(height_mm, float) / 1000.0


def is_narrow_track(track_m, mass_kg) -> bool:
    """Code 6 field of application: track < 1150 mm and 400 kg < unladen mass < 3500 kg."""
    return bool(track_m < NARROW_TRACK_MAX and MASS_RANGE[0] < mass_kg < MASS_RANGE[1])


def mass_ratio_ok(maximum_permissible_mass, reference_mass):
    """Reference mass rule: the mass ratio, maximum permissible mass / reference mass, must not
    exceed 1.75 (thesis ch. 1.2.2), so a ratio of exactly 1.75 passes. None if unknown."""
    if maximum_permissible_mass is None:
        return None
    return bool(maximum_permissible_mass / reference_mass <= MASS_RATIO_MAX)


@dataclass(frozen=True)
class Code6Report:
    rows: list   # (quantity, value, unit, source)
    checks: list  # (check, passed: bool | None, detail)

    def as_text(self) -> str:
        w = max(len(r[0]) for r in self.rows)
        lines = [f'{"quantity":<{w}}  {"value":>10}  unit  source']
        lines += [f'{q:<{w}}  {v:>10.4g}  {u:<4}  {s}' for q, v, u, s in self.rows]
        lines.append('')
        lines.append('checks:')
        for name, ok, detail in self.checks:
            verdict = 'n/a ' if ok is None else 'PASS' if ok else 'FAIL'
            lines.append(f'  [{verdict}] {name}: {detail}')
        return '\n'.join(lines)


def code6_report(tractor, rolling=None) -> Code6Report:
    """All Code 6 figures and checks for a tractor.

    `rolling` maps a model case name to its `ChainResult` on the 1:1.5 slope (computed by the
    caller with the physics core, so this module stays a pure formula sheet).
    """
    r = tractor.rops
    M, B, B6, rev = r.reference_mass, r.overall_width, r.impact_width, r.reversible_driver_position
    rows = [
        ('reference mass M', M, 'kg', 'tractor file'),
        ('longitudinal energy', float(longitudinal_energy(M)), 'J', 'eq. 1.1'),
        ('longitudinal pendulum height', float(longitudinal_pendulum_height(M)), 'mm', 'eq. 1.2'),
        ('crushing force', float(crushing_force(M)), 'N', 'eq. 1.3'),
        ('side factor (B6+B)/(2B)', float(side_factor(B, B6, rev)), '-', 'eq. 1.4' if not rev else 'eq. 1.6 (reversible)'),
        ('side energy', float(side_energy(M, B, B6, rev)), 'J', 'eq. 1.6' if rev else 'eq. 1.4'),
        ('side pendulum height', float(side_pendulum_height(M, B, B6, rev)), 'mm', 'eq. 1.7' if rev else 'eq. 1.5'),
    ]
    if r.certified_side_energy is not None:
        rows.append(('certified side energy', r.certified_side_energy, 'J', 'tractor file'))
    tip, how = lateral_tip_angle(tractor)
    checks = [
        ('narrow-track tractor', is_narrow_track(tractor.track, tractor.mass),
         f'track {tractor.track * 1000:.0f} mm (< 1150), mass {tractor.mass:.0f} kg (400..3500)'),
        ('mass ratio', mass_ratio_ok(r.maximum_permissible_mass, M),
         'maximum permissible mass unknown' if r.maximum_permissible_mass is None
         else f'{r.maximum_permissible_mass / M:.3f} (<= 1.75)'),
        ('lateral stability', tip >= LATERAL_STABILITY_MIN_DEG,
         f'static tipping angle {tip:.1f} deg (>= 38 deg; {how})'),
    ]
    for case, res in (rolling or {}).items():
        cont = bool(np.asarray(res.continuous))
        checks.append((f'non-continuous rolling on 1:1.5 ({math.degrees(NON_CONTINUOUS_SLOPE):.1f} deg), {case} model',
                       not cont,
                       f'{"continuous" if cont else "stops on the ROPS"}; E_ROPS {float(res.e_rops):.0f} J, '
                       f'kinetic energy after the ROPS impact {float(res.ke_after_rops):.0f} J'))
    return Code6Report(rows=rows, checks=checks)


def lateral_tip_angle(tractor) -> tuple[float, str]:
    """Static tipping angle (deg) of the Lateral Stability Test and how it was found: the 3D tipping
    axis (pivoting front axle included) when the tractor file has `axis3d:` data, else the planar model."""
    if tractor.axis3d is None:
        return math.degrees(tractor.static_tip_angle), 'planar model, cm over the lower wheel edge'
    from rollover_monitor.physics.axis3d import SIDES, SideAxes
    tip = min(SideAxes(tractor, side).static_tip_angle() for side in SIDES)
    a = tractor.axis3d
    pivot = (f', pivoting front axle D0 = {math.degrees(a.pivot_swing_angle):g} deg, H0 = {a.pivot_height:g} m'
             if a.has_pivot else '')
    return math.degrees(tip), f'3D tipping axis{pivot}'


def rops_rating(tractor) -> float:
    """The energy the ROPS is rated for: the certified value, else the Code 6 side energy."""
    r = tractor.rops
    if r.certified_side_energy is not None:
        return float(r.certified_side_energy)
    return float(side_energy(r.reference_mass, r.overall_width, r.impact_width, r.reversible_driver_position))
