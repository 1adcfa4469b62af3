"""The cases of the concealed upset set: which effects are switched on, and how strongly.

Every case is the thesis test (thesis test tractor, 12 deg nominal slope, held 0.5 deg past the
static tipping point with the IMU running, then released) with some effects switched on in
the engine. The tuned values (`THESIS_*`, `COMPENSATING_*`) come from `tune.py`, which prints
them.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from imu import ImuSpec
from upset_model import Contact, Physics, Soil, Tyre

SEED = 20260712

# Effect parameters (true values in the engine; the tool is told none of them).
TYRE = Tyre(stiffness=5e4, damping=55.106, bulge=0.03)   # elastic sidewall, damping tuned: 890 J
ROPS_FRICTION = 0.40              # Coulomb friction ROPS-ground
SOIL = Soil(mass=100.0, stiffness=4.0e5, damping=2.0e4)
ROPS_SPRING_SOLREF = (0.010, 0.10)
INITIAL_ROLL_RATE = 0.40          # rad/s towards the downhill side at the release
SLOPE_TRUE = 15.0                 # deg (the tool is told 12)
CM_RAISE = 0.08                   # m above the tractor file's cm height
GYRO_BIAS = (0.03, 0.004, -0.003)  # rad/s

# Tuned by tune.py: thesis test (890 J tyres, 1095 J ROPS) and the compensating pair.
THESIS_ROPS_FRICTION = 0.72871
COMPENSATING_SOIL = Soil(mass=370.111, stiffness=4.0e5, damping=2.0e4)


@dataclass(frozen=True)
class Case:
    name: str
    effects: tuple
    physics: Physics
    rate_hz: int
    time_offset: float = 0.0                  # s added to every time stamp
    gyro_bias: tuple = (0.0, 0.0, 0.0)
    params: dict = field(default_factory=dict)
    note: str = ''


def _tyre(p: Physics, tyre=TYRE) -> Physics:
    return replace(p, tyre=tyre)


def _sliding(p: Physics, mu=ROPS_FRICTION) -> Physics:
    return replace(p, p3=Contact(friction=mu))


def _soil(p: Physics, soil=SOIL) -> Physics:
    return replace(p, soil=soil)


def _soil_params(soil: Soil) -> dict:
    return {'soil_mass_kg': soil.mass, 'soil_stiffness_N_m': soil.stiffness,
            'soil_damping_N_s_m': soil.damping}


def _tyre_params(tyre: Tyre) -> dict:
    return {'tyre_sidewall_bulge_m': tyre.bulge, 'tyre_contact_stiffness_1_s2': tyre.stiffness,
            'tyre_contact_damping_1_s': tyre.damping}


def cases() -> list[Case]:
    base = Physics()
    right = replace(base, side='right')
    return [
        Case('null', (), base, 500, note='no effect, no bias: noise and saturation only'),
        Case('tyre_elasticity', ('tyre_elasticity',), _tyre(right), 200, 1765432100.0,
             params=_tyre_params(TYRE)),
        Case('rops_sliding', ('rops_sliding',), _sliding(base), 1000,
             params={'rops_friction': ROPS_FRICTION}),
        Case('ground_absorption', ('ground_absorption',), _soil(right), 500, 12.5,
             params=_soil_params(SOIL)),
        Case('rops_springback', ('rops_springback',),
             replace(base, p3=Contact(solref=ROPS_SPRING_SOLREF)), 1000,
             params={'rops_contact_time_constant_s': ROPS_SPRING_SOLREF[0],
                     'rops_contact_damping_ratio': ROPS_SPRING_SOLREF[1]}),
        Case('initial_velocity', ('initial_velocity',), replace(right, release_roll_rate=INITIAL_ROLL_RATE),
             100, 300.0, params={'release_roll_rate_rad_s': INITIAL_ROLL_RATE}),
        Case('slope_offset', ('slope_offset',), replace(base, slope_deg=SLOPE_TRUE), 200,
             params={'slope_deg_true': SLOPE_TRUE}),
        Case('cm_height', ('cm_height',), replace(right, cm=(0.688, 0.600 + CM_RAISE)), 500, 1765432100.0,
             params={'cm_height_true_m': 0.600 + CM_RAISE, 'cm_raise_m': CM_RAISE}),
        Case('gyro_bias', ('gyro_bias',), base, 100, gyro_bias=GYRO_BIAS,
             params={'gyro_bias_rad_s': list(GYRO_BIAS)}),
        Case('compensating', ('tyre_elasticity', 'ground_absorption'),
             _soil(_tyre(right), COMPENSATING_SOIL), 200, 50.0,
             params={**_tyre_params(TYRE), **_soil_params(COMPENSATING_SOIL)},
             note='elastic tyres raise the ROPS energy, soft soil lowers it: the total matches null'),
        Case('thesis', ('tyre_elasticity', 'rops_sliding'),
             _sliding(_tyre(base), THESIS_ROPS_FRICTION), 1000,
             params={**_tyre_params(TYRE), 'rops_friction': THESIS_ROPS_FRICTION},
             note='tuned to the upset test: 890 J into the tyres, 1095 J at the ROPS'),
    ]


def by_name(name: str) -> Case:
    for c in cases():
        if c.name == name:
            return c
    raise KeyError(name)
