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

from rollover_monitor.errors import RolloverMonitorError
from rollover_monitor.estimation.config import FilterConfig
from rollover_monitor.risk.assess import SpeedAdvice
from rollover_monitor.risk.levels import Thresholds
from rollover_monitor.yaml_file import YamlFileError, load_yaml_file
from rollover_monitor.risk.confirm import WarningSettings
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
    recovery_hold_s: float = 0.5
    stamp_window_s: float = 1.0
    stamp_offset_warn_s: float = 0.1
    imu_rate_hz: float = 100.0
    can_rate_hz: float = 10.0
    min_rate_fraction: float = 0.5
    max_loss_fraction: float = 0.05


_T, _A, _I = Thresholds(), SpeedAdvice(), InputPolicy()
_F = FilterConfig()
_P = PredictionSettings()
_W = WarningSettings()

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
    Param('inputs.recovery_hold_s', _I.recovery_hold_s,
          'a faulted input counts as valid again only after this long of valid, advancing data (s)', 0.0, 10.0),
    Param('inputs.stamp_window_s', _I.stamp_window_s,
          'a header stamp further than this from the node clock (ahead or behind) is rejected (s)', 0.01, 60.0),
    Param('inputs.stamp_offset_warn_s', _I.stamp_offset_warn_s,
          'stamp - arrival offset beyond this turns the input diagnostic WARN (s)', 0.0, 60.0),
    Param('inputs.imu_rate_hz', _I.imu_rate_hz, 'expected IMU rate: rate check and stamp-gap loss count (Hz)',
          1.0, 2000.0),
    Param('inputs.can_rate_hz', _I.can_rate_hz, 'expected rate of each CAN input (Hz)', 0.1, 1000.0),
    Param('inputs.min_rate_fraction', _I.min_rate_fraction,
          'an input arriving below this share of its expected rate is WARN', 0.0, 1.0),
    Param('inputs.max_loss_fraction', _I.max_loss_fraction,
          'share of lost messages (DDS message_lost + stamp gaps) above which the input is WARN', 0.0, 1.0),
    Param('base_frame', 'base_link', 'frame_id of the outputs (the machine body frame, REP-105 base_link)'),
    Param('imu_frame', '', 'expected frame_id of the IMU messages (empty: not checked); others are rejected'),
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
    Param('prediction.trend_hold_s', _P.trend_hold_s,
          'how long the trends of yaw rate and speed are extrapolated ahead (s)', 0.0, 10.0),
    Param('prediction.max_curvature', _P.max_curvature,
          'tightest turn the machine steers, as the largest yaw rate per speed (1/m)', 0.01, 5.0),
    Param('prediction.max_slope_change_deg_m', _P.max_slope_change_deg_m,
          'largest change of the side slope per metre along the path the prediction extrapolates (deg/m)',
          0.0, 90.0),
    Param('warning.trend_window_s', _W.trend_window_s,
          'roll and pitch rates of the energy, time-to-rollover and PNR rules: angle change over this window (s)',
          0.0, 2.0),
    Param('warning.pnr_confirm_s', _W.pnr_confirm_s,
          'a predicted point of no return raises a level once predicted over this whole window (s)', 0.0, 2.0),
    Param('warning.max_roll_std_deg', _W.max_roll_std_deg,
          'roll standard deviation above which the state is uncertain (deg)', 0.0, 90.0),
    Param('warning.uncertain_shrink', _W.uncertain_shrink,
          'an uncertain roll is judged nearer upright by this times its std beyond the bound', 0.0, 10.0),
    Param('filter.mount_rpy', list(_F.mount_rpy), 'IMU mount roll, pitch, yaw in the base frame (rad, URDF order)'),
    Param('filter.gate_probability', _F.gate_probability, 'chi-square quantile of the innovation gate (1 disables)',
          0.5, 1.0),
    Param('filter.gyro_noise_std', _F.gyro_noise_std, 'gyro noise when the IMU gives no covariance (rad/s)', 1e-6, 1.0),
    Param('filter.accel_noise_std', _F.accel_noise_std, 'accelerometer noise when no covariance (m/s^2)', 0.0, 10.0),
    Param('filter.accel_model_noise_std', _F.accel_model_noise_std,
          'accelerometer model noise: vibration, lever arm (m/s^2)', 1e-6, 20.0),
    Param('filter.can_angle_std', _F.can_angle_std, 'CAN slope sensor roll noise (rad)', 1e-6, 1.0),
    Param('filter.can_pitch_std', _F.can_pitch_std, 'CAN slope sensor pitch noise (rad)', 1e-6, 1.0),
    Param('filter.can_speed_std', _F.can_speed_std, 'CAN speed noise (m/s)', 1e-6, 10.0),
    Param('filter.gyro_saturation', _F.gyro_saturation, 'gyro reading at or beyond this is saturated (rad/s)', 0.1, 100.0),
    Param('filter.accel_saturation', _F.accel_saturation,
          'accelerometer reading at or beyond this is saturated (m/s^2)', 1.0, 2000.0),
    Param('filter.max_gap_s', _F.max_gap_s, 'an IMU gap longer than this resets the filter (s)', 0.001, 10.0),
    Param('filter.model_centripetal', _F.model_centripetal, 'model the centripetal acceleration (speed x yaw rate)'),
    Param('filter.can_slope_compensated', _F.can_slope_compensated,
          'the CAN slope sensor reports roll/pitch itself (false: it reads the tilt of the specific force, turns included)'),
    Param('filter.can_slope_lag_s', _F.can_slope_lag_s,
          "the CAN slope sensor's low-pass time constant plus latency: it reads the tilt this long ago (s; 0: instantaneous)",
          0.0, 5.0),
    Param('filter.wheel_slip_std', _F.wheel_slip_std, 'wheel slip (wheel minus ground speed) 1-sigma (m/s)', 1e-3, 10.0),
    Param('filter.wheel_slip_tau_s', _F.wheel_slip_tau_s, 'time constant of the wheel slip (s)', 0.01, 60.0),
    Param('filter.accel_adaptive_tau_s', _F.accel_adaptive_tau_s,
          'time constant of the vibration added to the accelerometer noise (s; 0 disables)', 0.0, 60.0),
    Param('filter.gyro_gate_recovery', _F.gyro_gate_recovery, 'gyro rejections in a row before it is re-admitted (0: never)'),
    Param('filter.accel_gate_recovery', _F.accel_gate_recovery,
          'accelerometer rejections in a row before it is re-admitted (0: never)'),
    Param('filter.can_roll_gate_recovery', _F.can_roll_gate_recovery,
          'CAN roll rejections in a row before it is re-admitted (0: never)'),
    Param('filter.can_pitch_gate_recovery', _F.can_pitch_gate_recovery,
          'CAN pitch rejections in a row before it is re-admitted (0: never)'),
    Param('filter.can_speed_gate_recovery', _F.can_speed_gate_recovery,
          'CAN speed rejections in a row before it is re-admitted (0: never)'),
    Param('output_rate_hz', 50.0, 'rate of /rollover/state (Hz); also sent at once on a level change', 1.0, 1000.0),
    Param('output_deadline_s', 0.1, 'deadline QoS of /rollover/state: a consumer sees a longer silence as a missed '
          'deadline (s, at least one output period)', 0.001, 10.0),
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
    if isinstance(d, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SettingsError(name, f'must be an integer, got {value!r}', source)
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
        data = load_yaml_file(path)
    except YamlFileError as exc:
        raise SettingsError('<file>', exc.problem, str(path)) from None
    # rcl's rule: every section whose name matches the node ('/**', '/*', 'rollover_monitor',
    # '/rollover_monitor', ...) applies, in file order, a later one overriding an earlier one.
    flat, matched = {}, False
    if isinstance(data, dict):
        for key, body in data.items():
            if isinstance(key, str) and node_matches(key, '/' + node_name.lstrip('/')) \
                    and isinstance(body, dict) and 'ros__parameters' in body:
                if not isinstance(body['ros__parameters'], dict):
                    raise SettingsError('<file>', f'section "{key}": ros__parameters must be a mapping', str(path))
                matched = True
                flat.update(_flatten(body['ros__parameters']))
    if not matched:
        raise SettingsError('<file>', f'no "{node_name}: ros__parameters:" section', str(path))
    values = defaults()
    flat.pop('use_sim_time', None)
    for name, value in flat.items():
        if name.startswith('qos_overrides.'):
            raise SettingsError(name, 'QoS overrides are not supported: the QoS of each topic is fixed', str(path))
        values[name] = check_value(name, value, str(path))
    return values


def node_matches(pattern: str, fqn: str) -> bool:
    """rcl's node-name match of a params-file section: ``*`` one name token, ``**`` any number."""
    import re
    pattern = pattern if pattern.startswith('/') else '/' + pattern
    regex = ''
    for token in pattern.strip('/').split('/'):
        if token == '**':
            regex += '(/[^/]+)*'
        else:
            regex += '/' + re.escape(token).replace(r'\*', '[^/]*')
    return re.fullmatch(regex or '/', fqn) is not None


def params_files_in(argv) -> list:
    """The ``--params-file`` paths of a ROS command line (after ``--ros-args``)."""
    out, in_ros, args = [], False, list(argv or ())
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--':
            in_ros = False
        elif in_ros and arg == '--params-file' and i + 1 < len(args):
            out.append(args[i + 1])
    return out


def check_params_files(argv) -> None:
    """Read every ``--params-file`` of ``argv`` with the bounded YAML loader before rcl parses it.

    rcl's own parser has no size, depth or alias limits; a file refused here raises
    :class:`SettingsError` naming it, so that the node stops with one line instead of hanging.
    """
    for path in params_files_in(argv):
        try:
            load_yaml_file(path)
        except YamlFileError as exc:
            raise SettingsError('<file>', exc.problem, str(path)) from None


@dataclass(frozen=True)
class MonitorSettings:
    filter: FilterConfig
    thresholds: Thresholds
    advice: SpeedAdvice
    inputs: InputPolicy
    hardware_id: str = 'tractor'
    base_frame: str = 'base_link'
    imu_frame: str = ''
    prediction: PredictionSettings = PredictionSettings()
    warning: WarningSettings = WarningSettings()
    output_rate_hz: float = 50.0
    output_deadline_s: float = 0.1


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
    rate = float(values.get('output_rate_hz', 50.0))
    deadline = float(values.get('output_deadline_s', 0.1))
    if deadline * rate < 1.0:
        raise SettingsError('output_deadline_s', f'{deadline:g} s is shorter than one output period '
                            f'(1 / output_rate_hz = {1.0 / rate:g} s)')
    return MonitorSettings(filter=filt, thresholds=th, advice=_pick(SpeedAdvice, values, 'advice.'),
                           inputs=_pick(InputPolicy, values, 'inputs.'),
                           hardware_id=str(values.get('hardware_id', 'tractor')),
                           base_frame=str(values.get('base_frame', 'base_link')),
                           imu_frame=str(values.get('imu_frame', '')),
                           prediction=_pick(PredictionSettings, values, 'prediction.'),
                           warning=_pick(WarningSettings, values, 'warning.'),
                           output_rate_hz=rate, output_deadline_s=deadline)
