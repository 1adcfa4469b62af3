"""The world of the scenario set: the field tractor of ``mujoco_field/vehicle.py`` on a side
slope with features, instead of the hill.

Terrain: a heightfield (contacts a little softer than the engine's default, for the tyres' give;
seeded roughness correlated over about a metre) over x in [-20, 140] m, y in [-20, 20] m (0.25 m cells). The tractor
drives along +x near y = 0; the ground rises towards +y (left side up) by the side slope
``slope_deg(x)``, which may change along the way (a slope that steepens). Features:

* ``ditch``: a channel along x on the downhill (right, -y) side: from ``x0`` to ``x1``, its
  near edge at ``y_edge``, ``width`` wide and ``depth`` deep;
* ``rut``: a shallow channel under one wheel track (same fields as a ditch);
* ``log``: a capsule lying along x under the uphill (left) wheel, radius ``r``, from ``x0`` to ``x1``;
* ``stone``: a sphere of radius ``r`` at ``(x, y)``, buried so that 0.7 r stands out;
* ``bump``: a capsule lying across the path (along y), radius ``r``, at ``x``.

The tractor (bodies, joints, actuators, IMU site) is the MJCF of ``vehicle.mjcf()`` unchanged;
only the heightfield asset is swapped and the feature geoms are added to the world body.
"""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FIELD = Path(__file__).resolve().parent.parent / 'mujoco_field'
if str(FIELD) not in sys.path:
    sys.path.insert(0, str(FIELD))

import vehicle  # noqa: E402

X_MIN, X_MAX = -20.0, 140.0
Y_HALF = 20.0
CELL = 0.25
NX = int(round((X_MAX - X_MIN) / CELL)) + 1
NY = int(round(2 * Y_HALF / CELL)) + 1
Z_BASE = 40.0          # heights are offset by this so the heightfield stays positive
Z_MAX = 80.0
SMOOTH_PASSES = 6
ROUGH_GAIN = 3.0            # after the smoothing the spread is about half of ``roughness``
STONE_OUT = 0.7             # a stone stands 0.7 r out of the ground
GROUND_SOLREF = '0.05 1'    # softer than the default: the tyres' give, mixed with the wheels' contact


@dataclass(frozen=True)
class Feature:
    kind: str                        # ditch, rut, log, stone, bump
    x0: float = 0.0
    x1: float = 0.0
    y: float = 0.0                   # stone: centre y; ditch/rut: near edge y
    width: float = 0.5
    depth: float = 0.3
    r: float = 0.15


@dataclass(frozen=True)
class Terrain:
    """Side slope (deg) at stations ``slope_x`` (m), linear in between; features on top."""

    slope_x: tuple = (0.0,)
    slope_deg: tuple = (10.0,)
    roughness: float = 0.015
    features: tuple = field(default_factory=tuple)

    def slope_at(self, x):
        return np.radians(np.interp(x, self.slope_x, self.slope_deg))

    def height(self, x, y):
        """Smooth height (m, before the offset) at (x, y): the side slope integrated across y."""
        return np.tan(self.slope_at(x)) * y


def grid(terrain: Terrain, seed: int) -> np.ndarray:
    """Heights (NY rows along y, NX columns along x), offset by Z_BASE."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(X_MIN, X_MAX, NX)
    ys = np.linspace(-Y_HALF, Y_HALF, NY)
    x, y = np.meshgrid(xs, ys)
    z = terrain.height(x, y)
    rough = rng.normal(0.0, terrain.roughness, z.shape)
    k = np.array([0.25, 0.5, 0.25])
    for _ in range(SMOOTH_PASSES):          # correlated over about a metre, as a worked field
        for axis in (0, 1):
            rough = np.apply_along_axis(lambda r: np.convolve(r, k, mode='same'), axis, rough)
    z = z + rough * ROUGH_GAIN
    for f in terrain.features:
        if f.kind in ('ditch', 'rut'):
            # near edge at f.y, extends away from the path centre by f.width
            lo, hi = (f.y - f.width, f.y) if f.y < 0 else (f.y, f.y + f.width)
            inside = (x >= f.x0) & (x <= f.x1) & (y >= lo) & (y <= hi)
            z = np.where(inside, z - f.depth, z)
    return z + Z_BASE


def _feature_geoms(terrain: Terrain) -> str:
    out = []
    for k, f in enumerate(terrain.features):
        fr = f'friction="{vehicle.FRICTION} 0.01 0.001" condim="6" solref="{GROUND_SOLREF}"'
        if f.kind == 'log':
            z0 = terrain.height(f.x0, f.y) + Z_BASE + f.r * 0.8
            z1 = terrain.height(f.x1, f.y) + Z_BASE + f.r * 0.8
            out.append(f'<geom name="log{k}" type="capsule" fromto="{f.x0} {f.y} {z0:.4f} {f.x1} {f.y} {z1:.4f}" '
                       f'size="{f.r}" {fr}/>')
        elif f.kind == 'stone':
            z = terrain.height(f.x0, f.y) + Z_BASE + f.r * (STONE_OUT - 1.0)
            out.append(f'<geom name="stone{k}" type="sphere" pos="{f.x0} {f.y} {z:.4f}" size="{f.r}" {fr}/>')
        elif f.kind == 'bump':
            za = terrain.height(f.x0, -3.0) + Z_BASE
            zb = terrain.height(f.x0, 3.0) + Z_BASE
            out.append(f'<geom name="bump{k}" type="capsule" fromto="{f.x0} -3 {za:.4f} {f.x0} 3 {zb:.4f}" '
                       f'size="{f.r}" {fr}/>')
    return '\n    '.join(out)


def mjcf(terrain: Terrain) -> str:
    text = vehicle.mjcf()
    half_x = (X_MAX - X_MIN) / 2
    text, n = re.subn(r'<hfield name="terrain"[^>]*/>',
                      f'<hfield name="terrain" nrow="{NY}" ncol="{NX}" size="{half_x} {Y_HALF} {Z_MAX} 1"/>', text)
    assert n == 1, 'vehicle.mjcf() has no terrain heightfield'
    cx = (X_MAX + X_MIN) / 2
    text, n = re.subn(r'(<geom name="ground" type="hfield")', rf'\1 pos="{cx} 0 0" solref="{GROUND_SOLREF}"', text)
    assert n == 1
    text = text.replace('<body name="chassis"', _feature_geoms(terrain) + '\n    <body name="chassis"', 1)
    return text


def build(terrain: Terrain, seed: int):
    """(model, data, grid) of the world with the tractor not yet placed."""
    import mujoco
    model = mujoco.MjModel.from_xml_string(mjcf(terrain))
    z = grid(terrain, seed)
    model.hfield_data[:] = np.clip(z / Z_MAX, 0.0, 1.0).reshape(-1)
    return model, mujoco.MjData(model), z


def ground_height(x: float, y: float, z: np.ndarray) -> float:
    """Bilinear height of the grid at (x, y) (world z)."""
    cx = (x - X_MIN) / CELL
    cy = (y + Y_HALF) / CELL
    ix = int(min(max(math.floor(cx), 0), NX - 2))
    iy = int(min(max(math.floor(cy), 0), NY - 2))
    fx, fy = cx - ix, cy - iy
    return float((1 - fy) * ((1 - fx) * z[iy, ix] + fx * z[iy, ix + 1])
                 + fy * ((1 - fx) * z[iy + 1, ix] + fx * z[iy + 1, ix + 1]))
