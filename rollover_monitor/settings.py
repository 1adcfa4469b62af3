"""The monitor's parameters: one table used by the rclpy node (declared with descriptors) and by
replay (read from the same --params-file YAML), so a recording is replayed with the settings
the machine ran with.

Each parameter has a default, a description, a range and whether it is read-only at run time.
Safety thresholds, timeouts and the filter's tuning are read-only: they change only with a
restart, never under a running machine.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import yaml

from rollover_monitor.errors import RolloverMonitorError
from rollover_monitor.estimation.config import FilterConfig
from rollover_monitor.risk.assess import SpeedAdvice
from rollover_monitor.risk.levels import Thresholds
from rollover_monitor.risk.predict import PredictionSettings

NODE_NAME = 'rollover_monitor'


class SettingsError(RolloverMonitorError):
    def __init__(self, name, problem, source='parameters'):
        self.name = name
        super().__init__(f'{source}: parameter "{name}": {problem}')


@dataclass(frozen=True)
class Param:
    name: str
    default: object
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = True


@dataclass(frozen=True)
class InputPolicy:
    """Which inputs are required and how long each may stay silent (s)."""

    imu_timeout_s: float = 0.1
    speed_timeout_s: float = 0.5
    slope_timeout_s: float = 0.5
    require_speed: bool = True
    require_slope: bool = False


_T, _A, _I = Thresholds(), SpeedAdvice(), InputPolicy()
_F = FilterConfig()
_P = PredictionSettings()

PARAMS: list[Param] = [
    Param('tractor_file', '', 'tractor description YAML (empty: the bundled thesis tractor)'),
    Param('dbc_file', '', 'J1939 DBC for CAN decoding (empty: the bundled config/j1939_rollover.dbc)'),
    Param('hardware_id', 'tractor', 'hardware_id of the diagnostics (machine name or serial)'),
    Param('can.enabled', True, 'read J1939 slope and speed from a CAN bus or log'),
    Param('can.interface', 'socketcan', 'python-can interface: socketcan, virtual, ...'),
    Param('can.channel', 'can0', 'python-can channel, e.g. can0 or a virtual bus name'),
    Param('can.log_file', '', 'replay a candump .log / .asc file with its timing instead of a live bus'),
    Param('inputs.imu_timeout_s', _I.imu_timeout_s, 'IMU silent longer than this: SENSOR FAULT (s)', 0.005, 5.0),
    Param('inputs.speed_timeout_s', _I.speed_timeout_s, 'CAN speed silent longer than this: stale (s)', 0.05, 10.0),
    Param('inputs.slope_timeout_s', _I.slope_timeout_s, 'CAN slope silent longer than this: stale (s)', 0.05, 10.0),
    Param('inputs.require_speed', _I.require_speed, 'a stale speed is a SENSOR FAULT (else a warning diagnostic)'),
    Param('inputs.require_slope', _I.require_slope, 'a stale CAN slope is a SENSOR FAULT (else a warning diagnostic)'),
    Param('thresholds.caution_margin_deg', _T.caution_margin_deg, 'static margin at or below which CAUTION (deg)', 0.0, 90.0),
    Param('thresholds.warning_margin_deg', _T.warning_margin_deg, 'static margin at or below which WARNING (deg)', 0.0, 90.0),
    Param('thresholds.danger_margin_deg', _T.danger_margin_deg, 'static margin at or below which DANGER (deg)', 0.0, 90.0),
    Param('thresholds.caution_ttr_s', _T.caution_ttr_s, 'time to rollover at or below which CAUTION (s)', 0.0, 60.0),
    Param('thresholds.warning_ttr_s', _T.warning_ttr_s, 'time to rollover at or below which WARNING (s)', 0.0, 60.0),
    Param('thresholds.danger_ttr_s', _T.danger_ttr_s, 'time to rollover at or below which DANGER (s)', 0.0, 60.0),
    Param('thresholds.caution_rops_ratio', _T.caution_rops_ratio,
          'expected ROPS energy / rating above which CAUTION', 0.0, 100.0),
    Param('thresholds.margin_hysteresis_deg', _T.margin_hysteresis_deg,
          'a level falls only when the margin clears its threshold by this (deg)', 0.0, 30.0),
    Param('thresholds.ttr_hysteresis_s', _T.ttr_hysteresis_s,
          'a level falls only when the time to rollover clears its threshold by this (s)', 0.0, 30.0),
    Param('thresholds.min_hold_s', _T.min_hold_s, 'a level is held at least this long before it falls (s)', 0.0, 60.0),
    Param('advice.max_speed', _A.max_speed, 'speed ceiling advised to an autonomous machine (m/s)', 0.0, 30.0, False),
    Param('advice.caution_factor', _A.caution_factor, 'share of the ceiling advised at CAUTION', 0.0, 1.0, False),
    Param('advice.warning_speed', _A.warning_speed, 'crawl speed advised at WARNING (m/s)', 0.0, 30.0, False),
    Param('advice.turn_reserve_deg', _A.turn_reserve_deg,
          'tilt reserve kept when limiting speed in a turn (deg)', 0.0, 45.0, False),
    Param('advice.stop_on_fault', _A.stop_on_fault, 'request a stop on SENSOR FAULT', read_only=True),
    Param('prediction.enabled', _P.enabled, 'predict the time to the point of no return (risk/predict.py)'),
    Param('prediction.horizon_s', _P.horizon_s, 'look-ahead of the prediction (s)', 0.2, 10.0),
    Param('prediction.brake_decel', _P.brake_decel, 'braking the point of no return assumes (m/s^2)', 0.1, 10.0),
    Param('prediction.axis_margin_deg', _P.axis_margin_deg,
          'tilt kept from the model tipping angle for model error (deg)', 0.0, 30.0),
    Param('filter.mount_rpy', list(_F.mount_rpy), 'IMU mount roll, pitch, yaw in the base frame (rad, URDF order)'),
    Param('filter.gate_probability', _F.gate_probability, 'chi-square quantile of the innovation gate (1 disables)',
          0.5, 1.0),
    Param('filter.gyro_noise_std', _F.gyro_noise_std, 'gyro noise when the IMU gives no covariance (rad/s)', 1e-6, 1.0),
    Param('filter.accel_noise_std', _F.accel_noise_std, 'accelerometer noise when no covariance (m/s^2)', 0.0, 10.0),
    Param('filter.accel_model_noise_std', _F.accel_model_noise_std,
          'accelerometer model noise: vibration, lever arm (m/s^2)', 1e-6, 20.0),
    Param('filter.can_angle_std', _F.can_angle_std, 'CAN slope sensor noise (rad)', 1e-6, 1.0),
    Param('filter.can_speed_std', _F.can_speed_std, 'CAN speed noise (m/s)', 1e-6, 10.0),
    Param('filter.gyro_saturation', _F.gyro_saturation, 'gyro reading at or beyond this is saturated (rad/s)', 0.1, 100.0),
    Param('filter.accel_saturation', _F.accel_saturation,
          'accelerometer reading at or beyond this is saturated (m/s^2)', 1.0, 2000.0),
    Param('filter.max_gap_s', _F.max_gap_s, 'an IMU gap longer than this resets the filter (s)', 0.001, 10.0),
    Param('filter.model_centripetal', _F.model_centripetal, 'model the centripetal acceleration (speed x yaw rate)'),
    Param('diagnostics.period_s', 1.0, 'period of /diagnostics (s); also sent at once on a level change', 0.05, 10.0, False),
    Param('blackbox.enabled', True, 'write a bag around every WARNING or worse', read_only=False),
    Param('blackbox.pre_s', 10.0, 'seconds kept before the event', 0.0, 120.0),
    Param('blackbox.post_s', 5.0, 'seconds written after the event', 0.0, 120.0),
    Param('blackbox.directory', 'blackbox', 'where black-box bags go'),
]
PARAM_BY_NAME = {p.name: p for p in PARAMS}


def defaults() -> dict:
    return {p.name: p.default for p in PARAMS}


def check_value(name, value, source='parameters'):
    """Validate one parameter value against the table; return it (ints promoted to floats)."""
    p = PARAM_BY_NAME.get(name)
    if p is None:
        raise SettingsError(name, 'unknown parameter', source)
    d = p.default
    if isinstance(d, bool):
        if not isinstance(value, bool):
            raise SettingsError(name, f'must be true or false, got {value!r}', source)
        return value
    if isinstance(d, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SettingsError(name, f'must be a number, got {value!r}', source)
        value = float(value)
        if not math.isfinite(value):
            raise SettingsError(name, 'must be finite', source)
        if (p.lo is not None and value < p.lo) or (p.hi is not None and value > p.hi):
            raise SettingsError(name, f'{value} is outside [{p.lo}, {p.hi}]', source)
        return value
    if isinstance(d, list):
        if not isinstance(value, (list, tuple)) or len(value) != len(d) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
            raise SettingsError(name, f'must be a list of {len(d)} finite numbers, got {value!r}', source)
        return [float(v) for v in value]
    if not isinstance(value, str):
        raise SettingsError(name, f'must be a string, got {value!r}', source)
    return value


def _flatten(data, prefix=''):
    out = {}
    for k, v in data.items():
        key = f'{prefix}{k}'
        if isinstance(v, dict):
            out.update(_flatten(v, key + '.'))
        else:
            out[key] = v
    return out


def load_params_file(path, node_name=NODE_NAME) -> dict:
    """Read a ROS 2 --params-file YAML (`<node>: ros__parameters: ...`) and validate it."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SettingsError('<file>', f'cannot read: {exc}'.splitlines()[0], str(path)) from None
    section = None
    if isinstance(data, dict):
        for key in (node_name, '/' + node_name, '/**'):
            if isinstance(data.get(key), dict) and 'ros__parameters' in data[key]:
                section = data[key]['ros__parameters']
                break
    if not isinstance(section, dict):
        raise SettingsError('<file>', f'no "{node_name}: ros__parameters:" section', str(path))
    values = defaults()
    flat = _flatten(section)
    flat.pop('use_sim_time', None)
    for name, value in flat.items():
        values[name] = check_value(name, value, str(path))
    return values


@dataclass(frozen=True)
class MonitorSettings:
    filter: FilterConfig
    thresholds: Thresholds
    advice: SpeedAdvice
    inputs: InputPolicy
    hardware_id: str = 'tractor'
    prediction: PredictionSettings = PredictionSettings()


def _pick(cls, values, prefix):
    kwargs = {}
    for f in fields(cls):
        key = prefix + f.name
        if key in values:
            v = values[key]
            kwargs[f.name] = tuple(v) if isinstance(v, list) else v
    return cls(**kwargs)


def build_settings(values: dict) -> MonitorSettings:
    """Typed settings from flat parameter values; raises SettingsError naming a bad field."""
    try:
        th = _pick(Thresholds, values, 'thresholds.')
        th.validate()
        filt = _pick(FilterConfig, values, 'filter.')
    except ValueError as exc:
        name = getattr(exc, 'field', None)
        raise SettingsError(f'filter.{name}' if name else 'thresholds', str(exc)) from None
    return MonitorSettings(filter=filt, thresholds=th, advice=_pick(SpeedAdvice, values, 'advice.'),
                           inputs=_pick(InputPolicy, values, 'inputs.'),
                           hardware_id=str(values.get('hardware_id', 'tractor')),
                           prediction=_pick(PredictionSettings, values, 'prediction.'))
