"""The PARAMS table (rollover_monitor.settings) as ROS 2 parameters of the node.

Every entry is declared with a ``ParameterDescriptor``: its description (plus the range and
"[read-only]" in the text, so that ``ros2 param describe`` shows everything), ``read_only``, and a
``floating_point_range`` / ``integer_range`` when the table gives bounds. Values come from
``--ros-args --params-file config/monitor.yaml`` (nested YAML = dotted names) or ``-p``.

At run time rclpy refuses read-only names, wrong types and out-of-range values from the
descriptors; the on-set callback adds what a descriptor cannot say for rclpy's own
``use_sim_time`` (fixed at start), and the post-set callback applies a change through
``on_change(name, value)``.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)

from rollover_monitor.errors import RolloverMonitorError
from rollover_monitor.risk.assess import SpeedAdvice
from rollover_monitor.settings import PARAM_BY_NAME, PARAMS, Param, SettingsError, check_value

__all__ = ['descriptor', 'declare_all', 'ParameterGuard', 'ConfigurationError', 'RUNTIME_PARAMS']

#: Parameters that may change while the node runs (the others are read-only).
RUNTIME_PARAMS = tuple(p.name for p in PARAMS if not p.read_only)


class ConfigurationError(RolloverMonitorError):
    """A parameter from the command line or params file cannot be used: the node does not start."""


def _ros_type(p: Param) -> int:
    d = p.default
    if isinstance(d, bool):
        return ParameterType.PARAMETER_BOOL
    if isinstance(d, int):
        return ParameterType.PARAMETER_INTEGER
    if isinstance(d, float):
        return ParameterType.PARAMETER_DOUBLE
    if isinstance(d, list):
        if all(isinstance(v, bool) for v in d) and d:
            return ParameterType.PARAMETER_BOOL_ARRAY
        if all(isinstance(v, int) and not isinstance(v, bool) for v in d) and d:
            return ParameterType.PARAMETER_INTEGER_ARRAY
        if all(isinstance(v, str) for v in d) and d:
            return ParameterType.PARAMETER_STRING_ARRAY
        return ParameterType.PARAMETER_DOUBLE_ARRAY
    return ParameterType.PARAMETER_STRING


def _range_text(p: Param) -> str:
    if p.lo is None and p.hi is None:
        return ''
    return f' [{p.lo:g} .. {p.hi:g}]'


def descriptor(p: Param) -> ParameterDescriptor:
    """The ParameterDescriptor of one PARAMS entry."""
    desc = ParameterDescriptor(name=p.name, type=_ros_type(p), read_only=bool(p.read_only))
    desc.description = p.description + _range_text(p) + (' [read-only]' if p.read_only else '')
    if p.lo is not None and p.hi is not None:
        if desc.type == ParameterType.PARAMETER_DOUBLE:
            desc.floating_point_range = [FloatingPointRange(from_value=float(p.lo), to_value=float(p.hi), step=0.0)]
        elif desc.type == ParameterType.PARAMETER_INTEGER:
            desc.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=1)]
    return desc


def _plain(value):
    """rclpy parameter values -> plain python (arrays become lists)."""
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    try:
        return list(value)
    except TypeError:
        return value


def declare_all(node) -> dict:
    """Declare every PARAMS entry on `node`; return the validated values by name.

    Raises ConfigurationError naming the parameter when an override has the wrong type, is out
    of range or fails ``check_value``.
    """
    # rclpy silently ignores overrides of undeclared names: a typo in a params file would run
    # the machine on defaults. The node is made with automatically_declare_parameters_from_overrides
    # (rclpy's public way to see every override): each override is a declared parameter here, ours
    # are re-declared with their descriptors, anything else is refused. qos_overrides.* are refused
    # too: the QoS of every topic is fixed (README), and replay refuses them the same way.
    names = set(node.list_parameters([], 0).names)
    known = {p.name for p in PARAMS} | {'use_sim_time', 'start_type_description_service'}
    unknown = sorted(n for n in names if n not in known)
    if unknown:
        qos = any(n.startswith('qos_overrides.') for n in unknown)
        raise ConfigurationError(f'unknown parameter{"s" if len(unknown) > 1 else ""} '
                                 f'{", ".join(repr(n) for n in unknown)} (see config/monitor.yaml'
                                 + ('; QoS overrides are not supported, the QoS of each topic is fixed' if qos else '')
                                 + ')')
    values = {}
    for p in PARAMS:
        try:
            if node.has_parameter(p.name):
                node.undeclare_parameter(p.name)       # declared from its override, without descriptor
            param = node.declare_parameter(p.name, p.default, descriptor(p))
        except Exception as exc:  # noqa: BLE001 - InvalidParameterTypeException, InvalidParameterValueException
            raise ConfigurationError(f'parameter "{p.name}": {type(exc).__name__}: {exc}') from None
        try:
            values[p.name] = check_value(p.name, _plain(param.value))
        except SettingsError as exc:
            raise ConfigurationError(str(exc)) from None
    return values


class ParameterGuard:
    """Checks what rclpy's descriptors cannot (on-set callback) and applies accepted changes
    (post-set callback). Read-only names, types and ranges are refused by rclpy itself from
    each parameter's descriptor.

    ``values``: the current validated values (updated on every accepted change).
    ``on_change(name, value)``: called after a change was accepted, for the runtime ones.
    """

    def __init__(self, node, values: dict, on_change: Callable[[str, object], None]):
        self.node = node
        self.values = values
        self.on_change = on_change
        self.rejected = 0
        self.applied = 0
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self.apply)

    def _on_set(self, params) -> SetParametersResult:
        for prm in params:
            if prm.name == 'use_sim_time':
                # Switching the clock under a running monitor would stop its watchdog tick (no
                # /clock yet) or jump every timeout: it is chosen at start only.
                if bool(prm.value) != bool(self.node.get_parameter('use_sim_time').value):
                    return self._reject('parameter "use_sim_time" is read-only: set it at start '
                                        '(-p use_sim_time:=true)')
        return SetParametersResult(successful=True, reason='')

    def _reject(self, reason: str) -> SetParametersResult:
        self.rejected += 1
        self.node.get_logger().warning(f'parameter change refused: {reason}')
        return SetParametersResult(successful=False, reason=reason)

    def apply(self, params) -> None:
        for prm in params:
            spec = PARAM_BY_NAME.get(prm.name)
            if spec is None or spec.read_only:
                continue
            value = check_value(prm.name, _plain(prm.value))
            self.values[prm.name] = value
            self.applied += 1
            self.on_change(prm.name, value)


def advice_from(values: dict) -> SpeedAdvice:
    """SpeedAdvice of the advice.* values."""
    kwargs = {k[len('advice.'):]: v for k, v in values.items() if k.startswith('advice.')}
    return SpeedAdvice(**kwargs)


def with_advice(settings, advice: SpeedAdvice):
    """MonitorSettings with new speed advice (the settings are frozen)."""
    return replace(settings, advice=advice)
