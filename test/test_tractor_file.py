"""Bad tractor files: each invalid field is refused with its own named error.

Every case starts from the thesis tractor file loaded as a dict, changes one field, writes
the result into tmp_path and loads it. The error must be a `TractorFileError` whose `.field`
is the dotted name of the offending field and whose message names both the file and the field.
"""
import copy
import math

import numpy as np
import pytest
import yaml

from conftest import THESIS_TRACTOR
from rollover_monitor.errors import TractorFileError
from rollover_monitor.tractor import load_tractor

DELETE = object()


def _thesis_dict():
    return yaml.safe_load(THESIS_TRACTOR.read_text())


def _mutate(data, dotted, value):
    *parents, leaf = dotted.split('.')
    node = data
    for p in parents:
        node = node[p]
    if value is DELETE:
        del node[leaf]
    else:
        node[leaf] = value
    return data


def _rename(data, dotted, new_leaf):
    *parents, leaf = dotted.split('.')
    node = data
    for p in parents:
        node = node[p]
    node[new_leaf] = node.pop(leaf)
    return data


def _write(tmp_path, data, name='tractor.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _assert_named_error(path, expected_field):
    with pytest.raises(TractorFileError) as info:
        load_tractor(path)
    err = info.value
    assert err.field == expected_field, str(err)
    message = str(err)
    assert str(path) in message
    assert expected_field in message
    assert err.path == str(path)
    return err


# (case id, dotted field to change, new value or DELETE, expected .field)
ONE_FIELD_CASES = [
    # missing fields and sections
    ('missing-mass', 'mass', DELETE, 'mass'),
    ('missing-roll-inertia', 'roll_inertia_cm', DELETE, 'roll_inertia_cm'),
    ('missing-planar-cm', 'planar.cm', DELETE, 'planar.cm'),
    ('missing-impact-width', 'rops.impact_width', DELETE, 'rops.impact_width'),
    ('missing-reference-mass', 'rops.reference_mass', DELETE, 'rops.reference_mass'),
    ('missing-tyre-elasticity', 'impact.tyre_elasticity', DELETE, 'impact.tyre_elasticity'),
    ('missing-planar-section', 'planar', DELETE, 'planar'),
    ('null-mass', 'mass', None, 'mass'),
    # non-finite numbers (.nan, .inf in YAML)
    ('nan-mass', 'mass', math.nan, 'mass'),
    ('inf-wheel-radius', 'wheel_radius', math.inf, 'wheel_radius'),
    ('minus-inf-rops-friction', 'impact.rops_friction', -math.inf, 'impact.rops_friction'),
    ('nan-overall-width', 'rops.overall_width', math.nan, 'rops.overall_width'),
    ('nan-cm-x', 'planar.cm', [math.nan, 0.6], 'planar.cm[0]'),
    ('inf-rops-y', 'planar.rops_impact', [0.14, math.inf], 'planar.rops_impact[1]'),
    ('huge-integer-mass', 'mass', 10 ** 400, '<file>'),   # refused by the YAML reader, with its line
    # negative or zero
    ('negative-mass', 'mass', -1478.0, 'mass'),
    ('zero-mass', 'mass', 0.0, 'mass'),
    ('negative-roll-inertia', 'roll_inertia_cm', -223.75, 'roll_inertia_cm'),
    ('negative-wheel-radius', 'wheel_radius', -0.43, 'wheel_radius'),
    ('negative-rops-friction', 'impact.rops_friction', -0.5, 'impact.rops_friction'),
    # wrong type
    ('string-mass', 'mass', '1478 kg', 'mass'),
    ('string-track', 'track', 'narrow', 'track'),
    ('bool-mass', 'mass', True, 'mass'),
    ('string-cm', 'planar.cm', 'middle', 'planar.cm'),
    ('three-component-cm', 'planar.cm', [0.688, 0.6, 0.0], 'planar.cm'),
    ('string-in-point', 'planar.lower_wheel_edge', ['zero', 0.0], 'planar.lower_wheel_edge[0]'),
    ('string-tyre-elasticity', 'impact.tyre_elasticity', 'high', 'impact.tyre_elasticity'),
    ('string-reversible', 'rops.reversible_driver_position', 'no', 'rops.reversible_driver_position'),
    ('list-section', 'impact', [0.9, 0.5, 0.0], 'impact'),
    ('numeric-name', 'name', 42, 'name'),
    # cm outside the support polygon
    ('cm-x-negative', 'planar.cm', [-0.05, 0.6], 'planar.cm'),
    ('cm-x-beyond-overall-width', 'planar.cm', [1.40, 0.6], 'planar.cm'),
    ('cm-behind-rear-axle', 'cm_to_rear_axle', 1.5, 'cm_to_rear_axle'),
    ('cm-on-rear-axle', 'cm_to_rear_axle', 0.0, 'cm_to_rear_axle'),
    ('cm-height-disagrees', 'cm_height', 0.9, 'planar.cm'),
    # impact coefficients out of range
    ('tyre-elasticity-above-1', 'impact.tyre_elasticity', 1.1, 'impact.tyre_elasticity'),
    ('tyre-elasticity-negative', 'impact.tyre_elasticity', -0.1, 'impact.tyre_elasticity'),
    ('ground-absorption-negative', 'impact.ground_absorption', -0.1, 'impact.ground_absorption'),
    ('ground-absorption-above-1', 'impact.ground_absorption', 1.5, 'impact.ground_absorption'),
    # OECD data
    ('b6-wider-than-b', 'rops.impact_width', 1.5, 'rops.impact_width'),
    ('reference-mass-below-mass', 'rops.reference_mass', 1400.0, 'rops.reference_mass'),
    ('negative-certified-energy', 'rops.certified_side_energy', -5.0, 'rops.certified_side_energy'),
    # geometry
    ('wheel-edge-not-2-radii', 'planar.upper_wheel_edge', [0.0, 0.70], 'planar.upper_wheel_edge'),
    ('rops-below-wheel-top', 'planar.rops_impact', [0.14, 0.5], 'planar.rops_impact'),
]


@pytest.mark.parametrize('dotted, value, expected', [c[1:] for c in ONE_FIELD_CASES],
                         ids=[c[0] for c in ONE_FIELD_CASES])
def test_one_bad_field_gives_its_own_named_error(tmp_path, dotted, value, expected):
    path = _write(tmp_path, _mutate(_thesis_dict(), dotted, value if value is DELETE else copy.deepcopy(value)))
    _assert_named_error(path, expected)


TYPO_CASES = [
    ('top-level', 'mass', 'mas', 'mas'),
    ('planar', 'planar.cm', 'centre_of_mass', 'planar.centre_of_mass'),
    ('rops', 'rops.impact_width', 'impact_widht', 'rops.impact_widht'),
    ('impact', 'impact.tyre_elasticity', 'tyre_elastcity', 'impact.tyre_elastcity'),
]


@pytest.mark.parametrize('dotted, typo, expected', [c[1:] for c in TYPO_CASES], ids=[c[0] for c in TYPO_CASES])
def test_misspelt_field_is_named_as_unknown(tmp_path, dotted, typo, expected):
    """A typo is reported as the unknown (misspelt) field, not as the missing one."""
    path = _write(tmp_path, _rename(_thesis_dict(), dotted, typo))
    err = _assert_named_error(path, expected)
    assert 'unknown field' in err.problem


def test_extra_unknown_field(tmp_path):
    data = _thesis_dict()
    data['impact']['rolling_resistance'] = 0.1
    _assert_named_error(_write(tmp_path, data), 'impact.rolling_resistance')


RAW_CASES = [
    ('unclosed-bracket', 'mass: [1478\nwheel_radius: 0.43\n', '<file>'),
    ('tab-indentation', 'planar:\n\tcm: [0.688, 0.6]\n', '<file>'),
    ('binary-png', b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe\x00', '<file>'),
    ('plain-sentence', 'this is not a tractor description\n', '<top>'),
    ('top-level-list', '- 1478\n- 0.43\n', '<top>'),
    ('empty-file', '', '<top>'),
]


@pytest.mark.parametrize('content, expected', [c[1:] for c in RAW_CASES], ids=[c[0] for c in RAW_CASES])
def test_file_that_is_not_a_yaml_mapping(tmp_path, content, expected):
    path = tmp_path / 'not_a_tractor.yaml'
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    _assert_named_error(path, expected)


def test_missing_file(tmp_path):
    _assert_named_error(tmp_path / 'no_such_tractor.yaml', '<file>')


def test_directory_instead_of_file(tmp_path):
    _assert_named_error(tmp_path, '<file>')


def test_unmodified_round_trip_loads(tmp_path, tractor):
    """The harness itself: the thesis dict dumped unchanged loads and equals the thesis tractor."""
    loaded = load_tractor(_write(tmp_path, _thesis_dict()))
    assert loaded.mass == tractor.mass == 1478.0
    np.testing.assert_array_equal(loaded.cm, [0.688, 0.600])
    assert loaded.rops == tractor.rops
    assert loaded.impact == tractor.impact


def test_optional_fields_may_be_omitted(tmp_path):
    data = _thesis_dict()
    for key in ('certified_side_energy', 'maximum_permissible_mass', 'reversible_driver_position'):
        del data['rops'][key]
    del data['cm_to_rear_axle']
    t = load_tractor(_write(tmp_path, data))
    assert t.rops.certified_side_energy is None and t.cm_to_rear_axle is None
    assert t.rops.reversible_driver_position is False


@pytest.mark.parametrize('coefficients, expected', [
    ({'tyre_elasticity': 1.2}, 'impact.tyre_elasticity'),
    ({'ground_absorption': -0.5}, 'impact.ground_absorption'),
    ({'rops_friction': -1.0}, 'impact.rops_friction'),
    ({'rops_friction': math.nan}, 'impact.rops_friction'),
])
def test_with_impact_validates_overrides(tractor, coefficients, expected):
    with pytest.raises(TractorFileError) as info:
        tractor.with_impact(**coefficients)
    assert info.value.field == expected


# ---------------------------------------------------------------- physical ranges
# Finite values that passed the sign checks but crash or hang sweep, simulate and calibrate.
ABSURD_CASES = [
    ('inertia-denormal', 'roll_inertia_cm', 1e-308, 'roll_inertia_cm'),
    ('inertia-huge', 'roll_inertia_cm', 1e300, 'roll_inertia_cm'),
    ('inertia-for-a-toy', 'roll_inertia_cm', 1e-4, 'roll_inertia_cm'),
    ('mass-1e-300', 'mass', 1e-300, 'mass'),
    ('mass-1e308', 'mass', 1e308, 'mass'),
    ('mass-in-grams', 'mass', 1478000.0, 'mass'),
    ('wheel-radius-in-mm', 'wheel_radius', 430.0, 'wheel_radius'),
    ('track-1e-9', 'track', 1e-9, 'track'),
    ('wheelbase-1e300', 'wheelbase', 1e300, 'wheelbase'),
    ('cm-height-tiny', 'cm_height', 1e-12, 'cm_height'),
    ('reference-mass-huge', 'rops.reference_mass', 1e308, 'rops.reference_mass'),
    ('overall-width-huge', 'rops.overall_width', 1e200, 'rops.overall_width'),
    ('certified-energy-huge', 'rops.certified_side_energy', 1e300, 'rops.certified_side_energy'),
    ('permissible-mass-tiny', 'rops.maximum_permissible_mass', 1e-300, 'rops.maximum_permissible_mass'),
    ('rops-friction-1e300', 'impact.rops_friction', 1e300, 'impact.rops_friction'),
    ('point-far-away', 'planar.rops_impact', [0.14, 1e300], 'planar.rops_impact[1]'),
]


@pytest.mark.parametrize('dotted, value, expected', [c[1:] for c in ABSURD_CASES],
                         ids=[c[0] for c in ABSURD_CASES])
def test_absurd_but_finite_value_is_outside_its_physical_range(tmp_path, dotted, value, expected):
    path = _write(tmp_path, _mutate(_thesis_dict(), dotted, value))
    err = _assert_named_error(path, expected)
    assert 'range' in str(err)


def test_every_numeric_field_has_a_physical_range():
    from rollover_monitor.tractor import RANGES

    def numeric(data, prefix=''):
        for key, value in data.items():
            if isinstance(value, dict):
                yield from numeric(value, f'{prefix}{key}.')
            elif key != 'reversible_driver_position' and key != 'name':
                yield f'{prefix}{key}' if not prefix.startswith('planar.') else 'planar.*'

    assert sorted(set(numeric(_thesis_dict())) - set(RANGES)) == []


@pytest.mark.parametrize('command', [['simulate', '--out', '{tmp}/o'], ['sweep', '--out', '{tmp}/o'],
                                     ['calibrate'], ['oecd']])
def test_commands_refuse_an_absurd_tractor_with_one_line(tmp_path, command):
    import subprocess
    import sys
    data = _mutate(_mutate(_thesis_dict(), 'mass', 1e308), 'rops.reference_mass', 1e308)
    path = _write(tmp_path, data)
    argv = [a.replace('{tmp}', str(tmp_path)) for a in command]
    proc = subprocess.run([sys.executable, '-m', 'rollover_monitor.cli', *argv, '--tractor', str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-500:]
    assert 'Traceback' not in proc.stderr
    assert proc.stderr.count('\n') == 1 and 'field "mass"' in proc.stderr
    assert not (tmp_path / 'o').exists()
