"""What the model predicts the gyro reads: simulate, continue past the end, soften, measure.

1. Physics: `simulate_upset()` of the planar model (phases A-F, with bounces, flights and the
   swing back after F) from the release, with the impact laws and initial state of the
   candidate effects; results cached by the physics values.
2. (The whole comparison window is covered: the run goes on past F.)
3. Contact softness: the rigid model's instantaneous impacts are smoothed over `contact_s`
   (a Gaussian kernel); ground absorption replaces impact E by a ramp of `duration_s`.
4. Measurement: gyro = (1 + scale_error) * w(t - lag) + bias, in the recording's time base.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from rollover_monitor.physics.impacts import HardImpact, RestitutionImpact
from rollover_monitor.physics.model import RolloverModel
from rollover_monitor.physics.upset import TyreSidewall, simulate_upset

LANDING_DV = 0.15   # m/s: a contact after E changing the cm velocity by less is no landing an accelerometer shows
SIM_DT = 0.004      # s, output step of simulate(); impacts are located exactly whatever the step
FINE_DT = 0.0005    # s, grid of the smoothed prediction

PHYSICS_KEYS = ('tyre_elasticity.ke', 'tyre_elasticity.bulge_m', 'rops_sliding.mu', 'rops_springback.restitution',
                'initial_velocity.omega0', 'slope_offset.delta_slope_deg', 'cm_height.delta_m',
                'roll_inertia.factor', 'mass.factor', 'ln_delta', 'release_rate')


@dataclass
class Physics:
    """One simulated upset on the model's own time axis (0 = release)."""

    t: np.ndarray
    omega: np.ndarray
    t_c: float | None
    t_e: float | None
    t_next: float | None         # the first landing after E (the next contact that the accelerometer shows)
    e_rops: float
    tyre_loss: float
    events: list
    outcome: str
    model: RolloverModel
    slope: float
    phi0: float


def tractor_of(tractor, values):
    dh = values.get('cm_height.delta_m', 0.0)
    fi = values.get('roll_inertia.factor', 1.0)
    fm = values.get('mass.factor', 1.0)
    if dh == 0.0 and fi == 1.0 and fm == 1.0:
        return tractor
    cm = np.array([tractor.cm[0], tractor.cm[1] + dh])
    return replace(tractor, cm=cm, cm_height=tractor.cm_height + dh,
                   roll_inertia_cm=tractor.roll_inertia_cm * fi, mass=tractor.mass * fm)


def model_of(tractor, values) -> RolloverModel:
    """The planar model with the candidate laws (base: plastic, sticking impacts = eq. 2.10)."""
    tr = tractor_of(tractor, values)
    ke = values.get('tyre_elasticity.ke', 0.0)
    bulge = values.get('tyre_elasticity.bulge_m', 0.0)
    sidewall = None
    if ke > 0 or bulge > 0:
        # the elastic tyre: a sidewall contact under the cm that bounces the tractor off (restitution ke)
        sidewall = TyreSidewall(bulge, RestitutionImpact(restitution=ke, loss_name='tyres', name='tyre_sidewall'))
    rops = RestitutionImpact(restitution=values.get('rops_springback.restitution', 0.0),
                             mu=values.get('rops_sliding.mu'), loss_name='rops', convex=True, name='rops')
    return RolloverModel(tr, HardImpact(), rops, sidewall=sidewall)


def run_physics(tractor, slope_deg, values, t_span) -> Physics:
    model = model_of(tractor, values)
    tr = model.tractor
    slope = np.radians(slope_deg + values.get('slope_offset.delta_slope_deg', 0.0))
    slope = float(np.clip(slope, 0.0, np.radians(59)))
    phi0 = float(tr.static_tip_angle) + float(np.exp(values['ln_delta']))
    omega0 = float(values.get('initial_velocity.omega0', values.get('release_rate', 0.0)))
    run = simulate_upset(model, slope, phi0, omega0, t_end=t_span, dt=SIM_DT)
    c = run.wheel_impact
    e = run.first('P3')
    nxt = next((i for i in run.impacts if e and i['t'] > e['t'] and i['dv_cm'] > LANDING_DV), None)
    return Physics(t=run.t, omega=run.omega, t_c=c['t'] if c else None, t_e=e['t'] if e else None,
                   t_next=nxt['t'] if nxt else None,
                   e_rops=float(run.e_rops), tyre_loss=float(run.tyre_loss), events=run.impacts,
                   outcome='', model=model, slope=slope, phi0=phi0)


def fine_rate(phys: Physics, values, t_data0, t_data1):
    """Smoothed roll rate on a uniform grid of the recording's time base, before the sensor model.

    Returns (grid, omega); the model's release is at `values['t_release_abs']`.
    """
    t_rel = values['t_release_abs']
    grid = np.arange(t_data0 - 0.1, t_data1 + 0.1, FINE_DT)
    tm = grid - t_rel
    w = np.interp(tm, phys.t, phys.omega, left=0.0, right=phys.omega[-1])
    w[tm < 0] = 0.0
    dur = values.get('ground_absorption.duration_s', 0.0)
    if dur > 0 and phys.t_e is not None:
        # Soft ground: the soil under the ROPS yields and stops it gradually; the roll rate
        # relaxes from its value at contact into the rigid post-impact motion with the time
        # constant `dur` (a damped, yielding support: first-order decay of the excess rate).
        i_e = int(np.searchsorted(phys.t, phys.t_e))
        w_before = phys.omega[i_e]
        w_after = phys.omega[min(i_e + 1, len(phys.omega) - 1)]
        late = tm >= phys.t_e
        w[late] = w[late] + (w_before - w_after) * np.exp(-(tm[late] - phys.t_e) / dur)
    sig = values['contact_s'] / FINE_DT
    if sig > 0.3:
        w = gaussian_filter1d(w, sig, mode='nearest')
    return grid, w


def measured(grid, w, values, t_samples):
    """Gyro roll-rate reading at the sample times (sensor model)."""
    lag = values.get('time_offset.lag_s', 0.0)
    scale = 1.0 + values.get('gyro_scale.scale_error', 0.0)
    bias = values.get('gyro_bias.bias', 0.0)
    return scale * np.interp(t_samples - lag, grid, w) + bias
