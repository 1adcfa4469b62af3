"""The tractor description: one validated YAML schema used by every part of the package.

SI units throughout. The tractor uses REP-103 axes (x forward, y left, z up); the planar
lateral-rollover model uses the cross-section frame of the thesis' Table 6.1: origin at
the lower outer wheel edge on the side the tractor rolls onto, x inward, y up.

`load_tractor(path)` validates every field and raises `TractorFileError` naming the file
and the field at the first problem. Nothing should start on a bad file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from rollover_monitor.errors import TractorFileError
from rollover_monitor.yaml_file import YamlFileError, load_yaml_file

_TOP_KEYS = {'name', 'mass', 'roll_inertia_cm', 'wheel_radius', 'track', 'wheelbase', 'cm_height',
             'cm_to_rear_axle', 'planar', 'rops', 'impact'}
_PLANAR_KEYS = ('lower_wheel_edge', 'upper_wheel_edge', 'rops_impact', 'cm')
_ROPS_KEYS = {'reference_mass', 'overall_width', 'impact_width', 'reversible_driver_position',
              'certified_side_energy', 'maximum_permissible_mass'}
_IMPACT_KEYS = {'tyre_elasticity', 'rops_friction', 'ground_absorption'}
_TOP_KEYS = _TOP_KEYS | {'axis3d'}   # optional 3D section (see "3D tipping axis data" below)

#: Physical range of every numeric field (inclusive, SI units): from a small field robot to the
#: largest articulated tractor, with margin. A value outside is a typo or a unit slip (grams,
#: millimetres), and the models would run on it (inertia 1e-308 makes every roll rate infinite).
#: Keyed by the dotted field name; a section parser of its own adds its rows here.
RANGES: dict[str, tuple[float, float, str]] = {
    'mass': (10.0, 100_000.0, 'kg'),
    'roll_inertia_cm': (0.01, 2.0e6, 'kg m^2'),
    'wheel_radius': (0.05, 2.5, 'm'),
    'track': (0.1, 6.0, 'm'),
    'wheelbase': (0.1, 12.0, 'm'),
    'cm_height': (0.02, 6.0, 'm'),
    'cm_to_rear_axle': (0.0, 12.0, 'm'),
    'rops.reference_mass': (10.0, 100_000.0, 'kg'),
    'rops.overall_width': (0.1, 6.0, 'm'),
    'rops.impact_width': (0.0, 6.0, 'm'),
    'rops.certified_side_energy': (0.0, 1.0e6, 'J'),
    'rops.maximum_permissible_mass': (10.0, 200_000.0, 'kg'),
    'impact.tyre_elasticity': (0.0, 1.0, ''),
    'impact.rops_friction': (0.0, 10.0, ''),
    'impact.ground_absorption': (0.0, 1.0, ''),
    'planar.*': (-20.0, 20.0, 'm'),                       # every coordinate of a Table 6.1 point
    # the optional 3D section (thesis Annex 1), read by its own parser through _number
    'axis3d.front_track': (0.1, 6.0, 'm'),
    'axis3d.rear_track': (0.1, 6.0, 'm'),
    'axis3d.front_tyre_width': (0.02, 2.0, 'm'),
    'axis3d.rear_tyre_width': (0.02, 2.0, 'm'),
    'axis3d.front_wheel_radius': (0.05, 2.5, 'm'),
    'axis3d.rear_wheel_radius': (0.05, 2.5, 'm'),
    'axis3d.front_axle_pivot.swing_angle_deg': (0.0, 45.0, 'deg'),
    'axis3d.front_axle_pivot.pivot_height': (0.0, 5.0, 'm'),
}
#: Radius of gyration sqrt(roll_inertia_cm / mass) of a rigid vehicle: between these (m).
GYRATION_RADIUS_RANGE = (0.02, 5.0)


@dataclass(frozen=True)
class RopsData:
    """OECD Code 6 data of the protective structure (thesis chapter 1)."""

    reference_mass: float          # kg, M
    overall_width: float           # m, B: minimum overall width of the tractor
    impact_width: float            # m, B6: ROPS width between the right and left impact points
    reversible_driver_position: bool
    certified_side_energy: float | None  # J, rating from a test report, if any
    maximum_permissible_mass: float | None = None  # kg, from the identification plate, if known


@dataclass(frozen=True)
class ImpactCoefficients:
    """Coefficients of the impact laws (docs/physics.md)."""

    tyre_elasticity: float     # ke in [0, 1], 0 = hard wheel impact, 1 = elastic
    rops_friction: float       # Coulomb coefficient ROPS-ground (>= 0)
    ground_absorption: float   # kg in [0, 1]


@dataclass(frozen=True)
class Tractor:
    """A validated tractor description. Points are (x, y) in the Table 6.1 frame, metres."""

    name: str
    mass: float
    roll_inertia_cm: float
    wheel_radius: float
    track: float
    wheelbase: float
    cm_height: float
    cm_to_rear_axle: float | None
    lower_wheel_edge: np.ndarray
    upper_wheel_edge: np.ndarray
    rops_impact: np.ndarray
    cm: np.ndarray
    rops: RopsData
    impact: ImpactCoefficients
    source: str = field(default='<memory>', compare=False)
    axis3d: 'Axis3DData | None' = field(default=None, compare=False)

    @property
    def contact_points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """P1, P2, P3: the successive centres of rotation of phases B, D, F."""
        return self.lower_wheel_edge, self.upper_wheel_edge, self.rops_impact

    def inertia_about(self, point) -> float:
        """Moment of inertia about a body point (parallel axes, eq. 2.11)."""
        d = np.asarray(point, dtype=float) - self.cm
        return float(self.roll_inertia_cm + self.mass * (d @ d))

    @property
    def static_tip_angle(self) -> float:
        """Tilt (rad, from upright on flat ground) at which the cm passes over P1."""
        d = self.cm - self.lower_wheel_edge
        return math.atan2(d[0], d[1])

    def with_impact(self, **coefficients) -> 'Tractor':
        """A copy with some impact coefficients replaced (validated)."""
        imp = replace(self.impact, **coefficients)
        _check_impact(imp, self.source)
        return replace(self, impact=imp)


def _fail(path, fieldname, problem):
    raise TractorFileError(path, fieldname, problem)


def _as_float(value) -> float:
    """float(value), or inf for an integer too large for a float (YAML ints are unbounded)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _number(data, key, path, prefix='', positive=True, allow_zero=False, optional=False):
    name = prefix + key
    if key not in data or data[key] is None:
        if optional:
            return None
        _fail(path, name, 'missing')
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, name, f'must be a number, got {value!r}')
    value = _as_float(value)
    if not math.isfinite(value):
        _fail(path, name, f'must be finite, got {value}')
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        _fail(path, name, f'must be {"non-negative" if allow_zero else "positive"}, got {value}')
    _in_range(path, name, value)
    return value


def _in_range(path, name, value, key=None):
    lo, hi, unit = RANGES.get(key or name, (-math.inf, math.inf, ''))
    if not lo <= value <= hi:
        _fail(path, name, f'{value:g} {unit} is outside the physical range [{lo:g}, {hi:g}]'.replace('  ', ' '))


def _coordinates(data, key, path, name, axes, range_key=None, optional=False):
    """A list of len(axes) finite numbers (metres) at data[key]; None when optional and absent."""
    if key not in data or data[key] is None:
        if optional:
            return None
        _fail(path, name, 'missing')
    value = data[key]
    if not isinstance(value, (list, tuple)) or len(value) != len(axes):
        _fail(path, name, f'must be a list [{", ".join(axes)}] in metres, got {value!r}')
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(_as_float(v)):
            _fail(path, f'{name}[{i}]', f'must be a finite number, got {v!r}')
        if range_key:
            _in_range(path, f'{name}[{i}]', float(v), range_key)
        out.append(float(v))
    return np.array(out)


def _point(data, key, path):
    return _coordinates(data, key, path, 'planar.' + key, ('x', 'y'), range_key='planar.*')


def _unknown(data, allowed, path, prefix=''):
    for key in data:
        if key not in allowed:
            _fail(path, prefix + str(key), 'unknown field (check the spelling; see config/thesis_tractor.yaml)')


def _section(data, key, path):
    if key not in data or data[key] is None:
        _fail(path, key, 'missing section')
    if not isinstance(data[key], dict):
        _fail(path, key, 'must be a mapping')
    return data[key]


def _check_impact(imp: ImpactCoefficients, path):
    for name in ('tyre_elasticity', 'ground_absorption', 'rops_friction'):
        value = getattr(imp, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            _fail(path, f'impact.{name}', f'must be a finite number, got {value!r}')
        lo, hi, _unit = RANGES[f'impact.{name}']
        if not lo <= value <= hi:
            _fail(path, f'impact.{name}', f'must be within [{lo:g}, {hi:g}], got {value}')


# ---------------------------------------------------------------- 3D tipping axis data
# Optional section `axis3d:` (thesis Annex 1). Without it the planar model is used everywhere.
# Body frame: REP-103 (x forward, y left, z up), origin on the ground below the centre of the
# rear axle, tractor upright on flat ground. Points of the protective structure are given on
# the LEFT side (y > 0); the tractor is taken as symmetric apart from the cm, so a roll to the
# right uses their mirror image.

_AXIS3D_NUMBERS = ('front_track', 'rear_track', 'front_tyre_width', 'rear_tyre_width',
                   'front_wheel_radius', 'rear_wheel_radius')
_AXIS3D_KEYS = set(_AXIS3D_NUMBERS) | {'cm', 'inertia_cm', 'rops_impact_front', 'rops_impact_rear',
                                      'front_axle_pivot'}
_PIVOT_KEYS = {'swing_angle_deg', 'pivot_height'}


@dataclass(frozen=True)
class Axis3DData:
    """3D geometry and inertia of a tractor (REP-103 body frame, origin on the ground below the rear axle)."""

    front_track: float            # m, V_F, wheel centre to wheel centre
    rear_track: float             # m, V_R
    front_tyre_width: float       # m, RR_F
    rear_tyre_width: float        # m, RR_R
    front_wheel_radius: float     # m, R_F
    rear_wheel_radius: float      # m, R_R
    wheelbase: float              # m, L (the top-level field)
    cm: np.ndarray                # (x, y, z) m
    inertia_cm: np.ndarray        # 3x3 kg m^2 about the cm, body axes
    rops_impact_front: np.ndarray  # (x, y > 0, z) m, left side
    rops_impact_rear: np.ndarray | None = None   # second impact point of a cab (None: one point)
    pivot_swing_angle: float | None = None       # rad, D0: front axle swing from level to its stop
    pivot_height: float | None = None            # m, H0: height of the front axle pivot above the ground

    @property
    def has_pivot(self) -> bool:
        return self.pivot_swing_angle is not None


def _vector3(data, key, path, prefix, optional=False):
    return _coordinates(data, key, path, prefix + key, ('x', 'y', 'z'), optional=optional)


def _tensor(data, key, path, prefix):
    name = prefix + key
    if key not in data or data[key] is None:
        _fail(path, name, 'missing')
    rows = data[key]
    if not isinstance(rows, (list, tuple)) or len(rows) != 3 or any(
            not isinstance(r, (list, tuple)) or len(r) != 3 for r in rows):
        _fail(path, name, 'must be a 3x3 list [[Ixx, Ixy, Ixz], [Iyx, Iyy, Iyz], [Izx, Izy, Izz]] in kg m^2')
    for i, r in enumerate(rows):
        for j, v in enumerate(r):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(_as_float(v)):
                _fail(path, f'{name}[{i}][{j}]', f'must be a finite number, got {v!r}')
    t = np.array(rows, dtype=float)
    scale = float(np.max(np.abs(t))) or 1.0
    if np.max(np.abs(t - t.T)) > 1e-9 * scale:
        _fail(path, name, 'must be symmetric (Ixy = Iyx, Ixz = Izx, Iyz = Izy)')
    principal = np.linalg.eigvalsh(t)
    if principal[0] <= 0:
        _fail(path, name, f'must be positive definite (principal moments {np.round(principal, 3).tolist()})')
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9):
        _fail(path, name, 'principal moments break the triangle inequality (no rigid body has them)')
    return t


def axis3d_from_dict(data, path, wheelbase, cm_height) -> Axis3DData | None:
    """Validate the optional `axis3d:` section; None when the file has none (planar model)."""
    if data.get('axis3d') is None:
        return None
    a = _section(data, 'axis3d', path)
    pre = 'axis3d.'
    _unknown(a, _AXIS3D_KEYS, path, pre)
    nums = {k: _number(a, k, path, pre) for k in _AXIS3D_NUMBERS}
    cm = _vector3(a, 'cm', path, pre)
    if not 0.0 < cm[0] < wheelbase:
        _fail(path, pre + 'cm', f'x = {cm[0]} m must lie between the axles (0 .. wheelbase {wheelbase} m)')
    half = min(nums['front_track'], nums['rear_track']) / 2
    if abs(cm[1]) >= half:
        _fail(path, pre + 'cm', f'y = {cm[1]} m lies outside the narrower track (|y| < {half} m)')
    if abs(cm[2] - cm_height) > 0.05:
        _fail(path, pre + 'cm', f'height {cm[2]:.3f} m disagrees with cm_height {cm_height:.3f} m')
    inertia = _tensor(a, 'inertia_cm', path, pre)
    top = 2 * max(nums['front_wheel_radius'], nums['rear_wheel_radius'])
    outer = max(nums['rear_track'] + nums['rear_tyre_width'], nums['front_track'] + nums['front_tyre_width']) / 2
    points = {}
    for key in ('rops_impact_front', 'rops_impact_rear'):
        p = _vector3(a, key, path, pre, optional=key.endswith('rear'))
        if p is None:
            continue
        if p[2] <= min(nums['front_wheel_radius'], nums['rear_wheel_radius']):
            _fail(path, pre + key, f'height {p[2]} m must lie above the wheel centres')
        if not 0.0 < p[1] <= outer:
            _fail(path, pre + key, f'y = {p[1]} m must be the left-side point, 0 < y <= the outer wheel face ({outer} m)')
        points[key] = p
    if 'rops_impact_rear' in points and points['rops_impact_rear'][0] >= points['rops_impact_front'][0]:
        _fail(path, pre + 'rops_impact_rear', 'must lie behind rops_impact_front (smaller x)')
    swing = height = None
    if a.get('front_axle_pivot') is not None:
        piv = a['front_axle_pivot']
        if not isinstance(piv, dict):
            _fail(path, pre + 'front_axle_pivot', 'must be a mapping with swing_angle_deg and pivot_height')
        _unknown(piv, _PIVOT_KEYS, path, pre + 'front_axle_pivot.')
        d0 = _number(piv, 'swing_angle_deg', path, pre + 'front_axle_pivot.', allow_zero=True)
        if d0 > 45.0:
            _fail(path, pre + 'front_axle_pivot.swing_angle_deg', f'must be within [0, 45] deg, got {d0}')
        height = _number(piv, 'pivot_height', path, pre + 'front_axle_pivot.')
        if height >= top:
            _fail(path, pre + 'front_axle_pivot.pivot_height', f'{height} m must lie below the wheel tops ({top} m)')
        swing = math.radians(d0)
    return Axis3DData(wheelbase=wheelbase, cm=cm, inertia_cm=inertia,
                      rops_impact_front=points['rops_impact_front'],
                      rops_impact_rear=points.get('rops_impact_rear'),
                      pivot_swing_angle=swing, pivot_height=height, **nums)


def tractor_from_dict(data, path='<memory>') -> Tractor:
    """Validate a parsed YAML mapping and build a `Tractor`."""
    if not isinstance(data, dict):
        _fail(path, '<top>', 'the file must hold a YAML mapping of tractor fields')
    _unknown(data, _TOP_KEYS, path)
    name = data.get('name', Path(str(path)).stem)
    if not isinstance(name, str) or not name:
        _fail(path, 'name', 'must be a non-empty string')
    mass = _number(data, 'mass', path)
    inertia = _number(data, 'roll_inertia_cm', path)
    gyration = math.sqrt(inertia / mass)
    if not GYRATION_RADIUS_RANGE[0] <= gyration <= GYRATION_RADIUS_RANGE[1]:
        _fail(path, 'roll_inertia_cm', f'{inertia:g} kg m^2 with mass {mass:g} kg is a radius of gyration of '
                                       f'{gyration:.3g} m, outside [{GYRATION_RADIUS_RANGE[0]:g}, '
                                       f'{GYRATION_RADIUS_RANGE[1]:g}] m')
    wheel_radius = _number(data, 'wheel_radius', path)
    track = _number(data, 'track', path)
    wheelbase = _number(data, 'wheelbase', path)
    cm_height = _number(data, 'cm_height', path)
    cm_rear = _number(data, 'cm_to_rear_axle', path, optional=True)
    if cm_rear is not None and not 0.0 < cm_rear < wheelbase:
        _fail(path, 'cm_to_rear_axle', f'cm must lie between the axles (0 < {cm_rear} < wheelbase {wheelbase})')

    planar = _section(data, 'planar', path)
    _unknown(planar, set(_PLANAR_KEYS), path, 'planar.')
    p1, p2, p3, cm = (_point(planar, k, path) for k in _PLANAR_KEYS)
    if p2[1] <= p1[1]:
        _fail(path, 'planar.upper_wheel_edge', 'must lie above the lower wheel edge')
    if abs((p2[1] - p1[1]) - 2.0 * wheel_radius) > 0.05:
        _fail(path, 'planar.upper_wheel_edge',
              f'height above the lower edge ({p2[1] - p1[1]:.3f} m) must equal 2 x wheel_radius '
              f'({2 * wheel_radius:.3f} m) within 0.05 m')
    if p3[1] <= p2[1]:
        _fail(path, 'planar.rops_impact', 'must lie above the upper wheel edge')
    if cm[1] <= p1[1]:
        _fail(path, 'planar.cm', 'must lie above the lower wheel edge')
    if abs(cm[1] - p1[1] - cm_height) > 0.05:
        _fail(path, 'planar.cm', f'height {cm[1] - p1[1]:.3f} m disagrees with cm_height {cm_height:.3f} m')

    rops = _section(data, 'rops', path)
    _unknown(rops, _ROPS_KEYS, path, 'rops.')
    overall_width = _number(rops, 'overall_width', path, 'rops.')
    impact_width = _number(rops, 'impact_width', path, 'rops.')
    if impact_width > overall_width:
        _fail(path, 'rops.impact_width', f'B6 = {impact_width} m cannot exceed the overall width B = {overall_width} m')
    # Support polygon, cross-section: the cm must lie between the two wheel faces, and
    # longitudinally between the axles (checked above).
    if not p1[0] < cm[0] < p1[0] + overall_width:
        _fail(path, 'planar.cm', f'x = {cm[0]} m lies outside the support polygon (0 .. overall_width {overall_width} m)')
    if not p1[0] <= p3[0] < p1[0] + overall_width / 2:
        _fail(path, 'planar.rops_impact', 'x must lie between the wheel face and the tractor centre line')
    reversible = rops.get('reversible_driver_position', False)
    if not isinstance(reversible, bool):
        _fail(path, 'rops.reversible_driver_position', f'must be true or false, got {reversible!r}')
    rops_data = RopsData(
        reference_mass=_number(rops, 'reference_mass', path, 'rops.'),
        overall_width=overall_width, impact_width=impact_width,
        reversible_driver_position=reversible,
        certified_side_energy=_number(rops, 'certified_side_energy', path, 'rops.', optional=True),
        maximum_permissible_mass=_number(rops, 'maximum_permissible_mass', path, 'rops.', optional=True))
    if rops_data.reference_mass < mass:
        _fail(path, 'rops.reference_mass', f'must not be less than the tractor mass {mass} kg')

    impact = _section(data, 'impact', path)
    _unknown(impact, _IMPACT_KEYS, path, 'impact.')
    imp = ImpactCoefficients(
        tyre_elasticity=_number(impact, 'tyre_elasticity', path, 'impact.', allow_zero=True),
        rops_friction=_number(impact, 'rops_friction', path, 'impact.', allow_zero=True),
        ground_absorption=_number(impact, 'ground_absorption', path, 'impact.', allow_zero=True))
    _check_impact(imp, path)

    return Tractor(name=name, mass=mass, roll_inertia_cm=inertia, wheel_radius=wheel_radius, track=track,
                   wheelbase=wheelbase, cm_height=cm_height, cm_to_rear_axle=cm_rear,
                   lower_wheel_edge=p1, upper_wheel_edge=p2, rops_impact=p3, cm=cm,
                   rops=rops_data, impact=imp, source=str(path),
                   axis3d=axis3d_from_dict(data, path, wheelbase=wheelbase, cm_height=cm_height))


def load_tractor(path) -> Tractor:
    """Read and validate a tractor YAML file (bounded, alias-free YAML: ``yaml_file``)."""
    try:
        data = load_yaml_file(path)
    except YamlFileError as exc:
        raise TractorFileError(path, '<file>', exc.problem) from None
    return tractor_from_dict(data, path)
