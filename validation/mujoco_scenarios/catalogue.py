"""The scenarios: what is driven where, benign or dangerous, each with its own seed.

Slope-world scenarios (``world.Terrain`` + a route along +x, ground rising to the left) cover
the short benign manoeuvres and every dangerous one; the long benign field-work runs are driven
on the hill of the field recordings (``mujoco_field``), with seeded routes.

``hazard`` of a dangerous scenario says when the machine meets what tips it: ``('x', x0, dx)``
when the wheel ahead of the cm by ``dx`` (m, along the heading) reaches station ``x0`` (a ditch,
a log, hidden from inertial sensors until then), or ``None`` when the hazard builds up in
plain view (a steepening slope, a turn too fast): the label's ``sensible_before_pnr`` is true
when the hazard reaches the machine at least ``SENSIBLE_LEAD_S`` before the point of no return.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import world
from world import Feature, Terrain

FIELD = Path(__file__).resolve().parent.parent / 'mujoco_field'
if str(FIELD) not in sys.path:
    sys.path.insert(0, str(FIELD))

import route as routes  # noqa: E402

SENSIBLE_LEAD_S = 0.25


@dataclass(frozen=True)
class Scenario:
    name: str
    kind: str                  # benign | dangerous
    family: str
    seed: int
    duration_s: float
    terrain: Terrain | None = None      # None: the field hill
    route: object = None                # () -> route.Route
    hazard: tuple | None = None
    note: str = ''
    mud: tuple = field(default_factory=tuple)


def _line(length, speed, y=0.0, weave=0.0, waves=0.0):
    """A contour run along +x with a gentle weave (lateral offset in m, number of waves)."""
    def make():
        r = routes.Route(-15.0, y, 0.0)
        n = int(length / 2.0)
        for k in range(n):
            s = (k + 1) / n
            r._add(-15.0 + length * s, y + weave * np.sin(2 * np.pi * waves * s), speed)
        return r
    return make


def _turn(speed, radius, turn_deg, lead=25.0, after=5.0):
    """Straight along the contour, then an arc (positive = left, towards the uphill side)."""
    def make():
        r = routes.Route(-15.0, 0.0, 0.0)
        r.straight(lead, speed)
        r.arc(radius, turn_deg, speed)
        r.straight(after, speed)
        return r
    return make


def _fieldwork(speed, seed):
    """Field work on the slope: a weaving contour run with speed changes, then a sharp uphill turn."""
    def make():
        rng = np.random.default_rng(seed)
        r = routes.Route(-15.0, 0.0, 0.0)
        x = -15.0
        while x < 85.0:
            step = 2.0
            x += step
            y = 0.8 * np.sin(x / 9.0) + 0.3 * np.sin(x / 3.7 + rng.uniform(0, 6))
            r._add(x, y, speed * (0.8 + 0.2 * np.sin(x / 17.0)))
        r.arc(5.0, 80, speed + 3.0)
        r.straight(4, speed + 3.0)
        return r
    return make


def _hill(seed, laps=3):
    """Seeded contour work round the field hill, both directions, U-turns and fall-line runs."""
    def make():
        rng = np.random.default_rng(seed)
        r = routes.Route(0.0, -95.0, 0.0)
        r.straight(8, 2.0)
        for _ in range(laps):
            r.contour(+1, rng.uniform(250, 400), rng.uniform(38, 48), rng.uniform(2.8, 3.8),
                      wobble=rng.uniform(1, 5), waves=rng.integers(1, 4))
            r.arc(rng.uniform(7, 9), -180, 2.0)
            r.contour(-1, rng.uniform(150, 300), rng.uniform(28, 45), rng.uniform(2.5, 3.5),
                      wobble=rng.uniform(1, 5), waves=rng.integers(1, 3))
            r.arc(8.0, 90, 2.0)
            r.straight(rng.uniform(15, 25), rng.uniform(2.0, 3.0))
            r.arc(9.0, 90, 2.0)
            r.contour(+1, rng.uniform(150, 250), rng.uniform(60, 85), rng.uniform(3.5, 4.5),
                      wobble=rng.uniform(0, 3), waves=1)
            r.arc(8.0, 90, 2.0)
            r.straight(rng.uniform(10, 18), 2.0)
            r.arc(8.0, -90, 2.0)
            r.contour(+1, rng.uniform(120, 200), rng.uniform(40, 80), rng.uniform(3.0, 4.0))
        return r
    return make


def _flat(deg):
    return Terrain(slope_x=(0.0,), slope_deg=(deg,))


BENIGN = [
    Scenario('contour_15', 'benign', 'contour', 101, 45, _flat(15), _line(140, 3.0, weave=1.0, waves=2)),
    Scenario('contour_20', 'benign', 'contour', 102, 50, _flat(20), _line(140, 2.8, weave=1.5, waves=3)),
    Scenario('contour_25', 'benign', 'contour', 103, 55, _flat(25), _line(140, 2.5, weave=1.0, waves=2),
             note='the working limit of the set'),
    Scenario('contour_25_fast', 'benign', 'contour', 104, 40, _flat(25), _line(140, 3.8, weave=0.5, waves=1)),
    Scenario('turn_flat_left', 'benign', 'turn', 111, 35, _flat(0), _turn(4.5, 9.0, 160)),
    Scenario('turn_flat_right', 'benign', 'turn', 112, 35, _flat(0), _turn(4.5, 9.0, -160)),
    Scenario('turn_flat_tight', 'benign', 'turn', 113, 35, _flat(0), _turn(3.5, 5.0, 170)),
    Scenario('turn_slope_up', 'benign', 'turn', 114, 35, _flat(12), _turn(2.5, 9.0, 120)),
    Scenario('turn_slope_down', 'benign', 'turn', 115, 35, _flat(12), _turn(3.0, 9.0, -120)),
    Scenario('turn_slope_up_18', 'benign', 'turn', 116, 35, _flat(18), _turn(2.0, 10.0, 90)),
    Scenario('bumps', 'benign', 'bump', 121, 45,
             Terrain((0.0,), (6.0,), features=tuple(Feature('bump', x0=x, r=0.05) for x in (20, 45, 70, 95))),
             _line(140, 2.5)),
    Scenario('bumps_slope', 'benign', 'bump', 122, 50,
             Terrain((0.0,), (15.0,), features=tuple(Feature('bump', x0=x, r=0.05) for x in (25, 55, 85))),
             _line(140, 2.2)),
    Scenario('ruts', 'benign', 'rut', 123, 50,
             Terrain((0.0,), (12.0,), features=(Feature('rut', x0=20, x1=100, y=-0.35, width=0.45, depth=0.12),)),
             _line(140, 2.8)),
    Scenario('ruts_uphill', 'benign', 'rut', 124, 50,
             Terrain((0.0,), (18.0,), features=(Feature('rut', x0=30, x1=90, y=0.35, width=0.45, depth=0.10),)),
             _line(140, 2.5)),
    Scenario('stone_left', 'benign', 'stone', 125, 45,
             Terrain((0.0,), (15.0,), features=(Feature('stone', x0=40, y=0.555, r=0.18),
                                               Feature('stone', x0=80, y=0.555, r=0.14))),
             _line(140, 2.5)),
    Scenario('stone_right', 'benign', 'stone', 126, 45,
             Terrain((0.0,), (20.0,), features=(Feature('stone', x0=40, y=-0.555, r=0.16),)),
             _line(140, 2.0)),
    # Near the limit, and benign: the slower counterparts of the hazards (the fast_turn manoeuvre at
    # 5.4-5.7 m/s instead of 6.5-7.0, on four wheels; contour work at 32-33 deg, 9-10 deg from the
    # engine tractor's tipping slope; a slope that steepens to 32-33 deg and stays there).
    Scenario('turn_limit_a', 'benign', 'turn_limit', 131, 30, _flat(12), _turn(5.0, 4.5, 120)),
    Scenario('turn_limit_b', 'benign', 'turn_limit', 132, 30, _flat(13), _turn(5.0, 4.5, 120)),
    Scenario('turn_limit_c', 'benign', 'turn_limit', 133, 30, _flat(14), _turn(4.9, 4.5, 120)),
    Scenario('turn_limit_d', 'benign', 'turn_limit', 134, 30, _flat(12), _turn(5.1, 4.5, 120)),
    Scenario('contour_steep_a', 'benign', 'contour_steep', 105, 50, _flat(32), _line(140, 3.0, weave=1.5, waves=3)),
    Scenario('contour_steep_b', 'benign', 'contour_steep', 106, 60, _flat(33), _line(140, 2.2, weave=0.5, waves=1)),
    Scenario('steep_patch_a', 'benign', 'steep_patch', 141, 80, Terrain((0.0, 15.0, 75.0), (10.0, 10.0, 33.0)),
             _line(150, 2.0)),
    Scenario('steep_patch_b', 'benign', 'steep_patch', 142, 65, Terrain((0.0, 20.0, 70.0), (12.0, 12.0, 32.0)),
             _line(150, 2.6)),
] + [Scenario(f'fieldwork_{k}', 'benign', 'fieldwork', 200 + k, 610, None, _hill(200 + k)) for k in range(6)]

DANGEROUS = [
    Scenario('steepening_a', 'dangerous', 'steepening', 301, 70, Terrain((0.0, 15.0, 95.0), (10.0, 10.0, 50.0)),
             _line(150, 2.0)),
    Scenario('steepening_b', 'dangerous', 'steepening', 302, 90, Terrain((0.0, 10.0, 110.0), (8.0, 8.0, 48.0)),
             _line(150, 1.5, weave=0.5, waves=2)),
    Scenario('steepening_c', 'dangerous', 'steepening', 303, 60, Terrain((0.0, 20.0, 80.0), (12.0, 15.0, 50.0)),
             _line(150, 2.6)),
    Scenario('fast_turn_a', 'dangerous', 'fast_turn', 311, 30, _flat(15), _turn(6.5, 4.5, 120)),
    Scenario('fast_turn_b', 'dangerous', 'fast_turn', 312, 30, _flat(12), _turn(7.0, 4.5, 120)),
    Scenario('fast_turn_c', 'dangerous', 'fast_turn', 313, 30, _flat(14), _turn(6.5, 4.0, 120)),
    Scenario('fast_turn_d', 'dangerous', 'fast_turn', 314, 30, _flat(13), _turn(6.8, 4.5, 120)),
    Scenario('steepening_d', 'dangerous', 'steepening', 304, 80, Terrain((0.0, 15.0, 105.0), (10.0, 12.0, 48.0)),
             _line(150, 1.8, weave=1.0, waves=3)),
    Scenario('ditch_a', 'dangerous', 'ditch', 321, 40,
             Terrain((0.0,), (16.0,), features=(Feature('ditch', x0=45, x1=80, y=-0.35, width=0.9, depth=0.6),)),
             _line(150, 2.5), hazard=('x', 45.0, 1.39)),
    Scenario('ditch_b', 'dangerous', 'ditch', 322, 40,
             Terrain((0.0,), (20.0,), features=(Feature('ditch', x0=40, x1=80, y=-0.25, width=1.0, depth=0.75),)),
             _line(150, 2.0), hazard=('x', 40.0, 1.39)),
    Scenario('log_a', 'dangerous', 'log', 331, 40,
             Terrain((0.0,), (22.0,), features=(Feature('log', x0=45, x1=52, y=0.555, r=0.27),)),
             _line(150, 2.0), hazard=('x', 45.0 - 0.27, 1.39)),
    Scenario('log_b', 'dangerous', 'log', 332, 40,
             Terrain((0.0,), (25.0,), features=(Feature('log', x0=40, x1=47, y=0.555, r=0.26),)),
             _line(150, 1.6), hazard=('x', 40.0 - 0.26, 1.39)),
    Scenario('fieldwork_roll_a', 'dangerous', 'fieldwork_roll', 341, 60, Terrain((0.0, 50.0, 100.0), (10.0, 20.0, 28.0)),
             _fieldwork(2.5, 341)),
    Scenario('fieldwork_roll_b', 'dangerous', 'fieldwork_roll', 342, 60, Terrain((0.0, 40.0, 100.0), (14.0, 22.0, 25.0)),
             _fieldwork(2.8, 342)),
]

ALL = {s.name: s for s in BENIGN + DANGEROUS}


def half_of(name: str) -> str:
    """'tune' or 'test': the scenarios alternate within each family (sorted by name)."""
    s = ALL[name]
    fam = sorted(x.name for x in ALL.values() if x.family == s.family)
    return 'tune' if fam.index(name) % 2 == 0 else 'test'
