"""The library of candidate effects: what physics, parameter or sensor error may be missing.

Each candidate is a mechanism with its own parameters (base value = the base model, bounds,
typical scale). Physics candidates enter the model through the impact-law / initial-state
interface of `physics/` (`RolloverModel.with_laws`, `simulate(phi0, omega0)`); parameter
candidates change the tractor description; sensor candidates change only the measurement, so
they need no new simulation. The base model is the inelastic one (hard wheel impact, hard
ROPS, eq. 2.10) with the tractor file and the slope given on the command line.

| name | kind | parameters | mechanism |
|---|---|---|---|
| tyre_elasticity | physics | ke, bulge_m | `TyreSidewall(bulge_m, RestitutionImpact(ke))` at C: the sidewall under the cm bounces the tractor off, it flies with its roll rate kept |
| rops_sliding | physics | mu | `RestitutionImpact(mu=mu)` at E (= `SlidingRopsImpact`): the ROPS point slides with Coulomb friction |
| ground_absorption | physics | duration_s | soft soil yields under the ROPS: impact E spread over a duration |
| rops_springback | physics | restitution | `RestitutionImpact(e)` at E: the ROPS springs back, the roll rate after E partly reversed |
| initial_velocity | physics | omega0 | released with a roll rate instead of from rest |
| slope_offset | physics | delta_slope_deg | the slope differs from the one given |
| cm_height | parameter | delta_m | the cm is higher or lower than in the tractor file |
| roll_inertia | parameter | factor | I_cm is a factor off |
| mass | parameter | factor | the mass is a factor off (with I_cm kept) |
| gyro_bias | sensor | bias | constant offset of the roll-rate gyro |
| gyro_scale | sensor | scale_error | gain error of the roll-rate gyro |
| time_offset | sensor | lag_s | the gyro lags the accelerometer by a constant time |
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Param:
    name: str          # key in the candidate's `values`
    base: float        # value of the base model (effect absent)
    lower: float
    upper: float
    scale: float       # typical size of a change (conditioning of the fit)
    start: float       # first guess of a fit
    unit: str = ''
    cheap: bool = False  # True: changes only the measurement / post-processing, no new simulation
    relevant: float = 0.0  # smallest change from `base` that matters to a test engineer


@dataclass(frozen=True)
class Candidate:
    name: str
    kind: str          # 'physics' | 'parameter' | 'sensor'
    params: tuple
    description: str
    sentence: str      # plain-language phrase of what it means for the test
    acts_on: str = 'all'   # 'C' (the wheel impact), 'E' (the ROPS impact) or 'all' (the whole motion)


CANDIDATES = (
    Candidate('tyre_elasticity', 'physics',
              (Param('ke', 0.0, 0.0, 1.0, 0.1, 0.5, relevant=0.1),
               Param('bulge_m', 0.0, 0.0, 0.08, 0.01, 0.0, 'm', relevant=0.01)),
              'elastic tyre at the wheel-face impact C: the sidewall bulges bulge_m out of the wheel face '
              'under the cm (TyreSidewall, a fourth contact) and returns its normal approach speed by the '
              'restitution ke (RestitutionImpact; 0 hard, 1 elastic): the tractor bounces off and flies, '
              'roll rate kept, until the ROPS or the wheel edge lands',
              'the tyres returned part of the wheel-impact energy', acts_on='C'),
    Candidate('rops_sliding', 'physics',
              (Param('mu', 1.6, 0.0, 1.6, 0.2, 0.6, relevant=0.3),),
              'the ROPS point slides on the ground at E with Coulomb friction mu (SlidingRopsImpact); '
              'mu >= 1.59 sticks (= base)',
              'the ROPS slid on the ground instead of pivoting', acts_on='E'),
    Candidate('ground_absorption', 'physics',
              (Param('duration_s', 0.0, 0.0, 0.12, 0.02, 0.03, 's', cheap=True, relevant=0.008),),
              'soft ground under the ROPS yields during E: the ROPS impact lasts duration_s instead of '
              'being instantaneous: the roll rate relaxes into the rigid post-impact motion with this time constant (the energy split ground/ROPS is not observable from an IMU)',
              'the ground yielded under the ROPS and spread the ROPS impact over time', acts_on='E'),
    Candidate('rops_springback', 'physics',
              (Param('restitution', 0.0, 0.0, 0.98, 0.1, 0.3, relevant=0.1),),
              'the ROPS springs back elastically at E: Newton restitution at the ROPS point '
              '(RestitutionImpact at P3)',
              'the ROPS sprang back and returned part of the impact', acts_on='E'),
    Candidate('initial_velocity', 'physics',
              (Param('omega0', 0.0, 0.0, 1.5, 0.1, 0.02, 'rad/s', relevant=0.05),),
              'released with a roll rate omega0 (rad/s) instead of from rest',
              'the machine was released with a roll rate, not from rest'),
    Candidate('slope_offset', 'physics',
              (Param('delta_slope_deg', 0.0, -6.0, 6.0, 0.5, 0.0, 'deg', relevant=1.0),),
              'the slope differs from the one given by delta_slope_deg',
              'the slope differs from the one given'),
    Candidate('cm_height', 'parameter',
              (Param('delta_m', 0.0, -0.2, 0.3, 0.02, 0.0, 'm', relevant=0.02),),
              'the cm height differs from the tractor file by delta_m',
              'the centre of mass is not where the tractor file puts it'),
    Candidate('roll_inertia', 'parameter',
              (Param('factor', 1.0, 0.3, 3.0, 0.1, 1.0, relevant=0.05),),
              'the roll inertia about the cm is factor times the tractor file value',
              'the roll inertia in the tractor file is off'),
    Candidate('mass', 'parameter',
              (Param('factor', 1.0, 0.5, 2.0, 0.1, 1.0, relevant=0.05),),
              'the mass is factor times the tractor file value (roll inertia about the cm kept)',
              'the mass in the tractor file is off'),
    Candidate('gyro_bias', 'sensor',
              (Param('bias', 0.0, -0.3, 0.3, 0.005, 0.0, 'rad/s', cheap=True, relevant=0.003),),
              'constant offset of the roll-rate gyro (rad/s)',
              'the roll-rate gyro has an offset'),
    Candidate('gyro_scale', 'sensor',
              (Param('scale_error', 0.0, -0.3, 0.3, 0.02, 0.0, cheap=True, relevant=0.01),),
              'relative gain error of the roll-rate gyro',
              'the roll-rate gyro has a gain error'),
    Candidate('time_offset', 'sensor',
              (Param('lag_s', 0.0, -0.15, 0.15, 0.005, 0.0, 's', cheap=True, relevant=0.004),),
              'the gyro channel lags the accelerometer channel by lag_s (s)',
              'the gyro and the accelerometer are not in time with each other'),
)

BY_NAME = {c.name: c for c in CANDIDATES}

#: nuisance parameters fitted in every model, the base one included
NUISANCE = (
    Param('t_release', 0.0, -1.0, 1.0, 0.02, 0.0, 's', cheap=True),       # relative to the detected release
    Param('ln_delta', np.log(0.005), np.log(2e-5), np.log(0.08), 0.5, np.log(0.005)),  # ln(rad past the tipping point)
    Param('contact_s', 0.004, 0.0005, 0.02, 0.002, 0.004, 's', cheap=True),   # contact duration (smoothing)
    # roll rate at the release below the relevant size of initial_velocity: the kick of any real
    # release (a hold let go, a jack pulled away); initial_velocity replaces it
    Param('release_rate', 0.0, 0.0, 0.05, 0.01, 0.01, 'rad/s'),
)
