"""Configuration of the roll estimator: every tunable with its unit and default, validated."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from numbers import Integral
from typing import Any, Optional

import numpy as np

from rollover_monitor.estimation.errors import ConfigError
from rollover_monitor.estimation.frames import mount_matrix


@dataclass(frozen=True)
class FilterConfig:
    """All tunables of ``RollFilter``, SI units; defaults suit a tractor IMU at 100-400 Hz.

    Process noise (continuous white-noise power spectral densities):
      ``roll_accel_psd`` / ``pitch_accel_psd`` (rad²/s³, driving p and q; 0.02 is the calm
      field motion's, measured from the gyro at 0.1 s scales),
      ``yaw_accel_psd`` (r); on top of them the motion's own share, ``rate_adaptive_tau_s``
      (s, time constant of the gyro innovation variance that raises the rate PSDs while the
      rates change fast: bumps, mud, a tip; 0 disables) and ``rate_adaptive_clip`` (rad/s, one
      sample's innovation counts at most this much), ``long_accel_std`` (m/s², stationary 1-sigma of v̇, also its
      initial 1-sigma) and ``long_accel_tau_s`` (s, its Gauss-Markov time constant): without
      a CAN speed, v̇ and pitch are told apart only by this prior (f_x = v̇ - g·sinθ), so a
      short τ lets the average f_x pin the pitch; ``gyro_bias_psd``
      (rad²/s³; 1e-7 lets the bias wander ~0.003 rad/s in 100 s, a MEMS gyro's bias
      instability; 1e-6 let a weakly observed z bias run off on long slopes).
    Measurement noise (1-sigma):
      ``gyro_noise_std`` (rad/s) and ``accel_noise_std`` (m/s²) are used when a sample has no
      covariance; ``accel_model_noise_std`` (m/s²) is always added (vibration, lever arm,
      sideslip); ``can_angle_std`` (rad: the inclinometer's roll, the turn push it reads is
      mis-modelled by sideslip and lever arm) and ``can_pitch_std`` (rad, its pitch),
      ``can_speed_std`` (m/s) when a CAN value has no variance.
    Initial 1-sigma: ``initial_tilt_std`` (rad), ``initial_gyro_bias_std`` (rad/s),
      ``initial_speed_std`` (m/s, when no recent CAN speed).
    Gate: ``gate_probability`` (chi-square quantile, 1.0 disables), ``*_gate_recovery``
      (consecutive rejections before a lock-out is broken; 0 = never; every input has one by
      default, the inclinometer 20 samples = 2 s at 10 Hz).
    CAN models: ``can_slope_compensated`` (False: the inclinometer is accelerometer-based and
      reads the tilt of the specific force, turn and acceleration included; True: it reads the
      Euler roll/pitch itself); wheel slip (a wheel-based speed = ground speed + slip):
      ``can_slope_lag_s`` (s, the inclinometer's low-pass time constant plus its latency: it
      reads the tilt that long ago; 0.2 s filter + 40 ms latency by default, set it from the
      sensor's datasheet; 0 = an instantaneous sensor);
      ``wheel_slip_std`` (m/s, stationary 1-sigma of the slip, also its initial one) and
      ``wheel_slip_tau_s`` (s, its Gauss-Markov time constant), ``wheel_slip_turn_gain``
      (1-sigma of extra wheel-speed noise per m/s² of |v·r|, s) and ``wheel_slip_slope_gain``
      (per m/s of speed times sin of the tilt), ``slip_report_m_s`` (|slip| reported as an
      inconsistency above this).
    Adaptive accelerometer noise (vibration): ``accel_adaptive_tau_s`` (s, time constant of the
      mean squared innovation added to R; 0 disables), ``accel_adaptive_clip`` (m/s², one
      sample's innovation counts at most this much).
    Validation: ``gyro_saturation`` (rad/s, per axis), ``accel_saturation`` (m/s², per axis,
      default 16 g), ``max_can_angle`` (rad), ``max_can_speed`` (m/s),
      ``init_accel_tolerance`` (fraction of g).
    Timing (s): ``max_gap_s`` (longer IMU step resets), ``max_predict_step_s`` (sub-step
      length of a long prediction), ``can_max_lead_s`` / ``can_max_lag_s`` (window of a CAN
      stamp around the filter clock), ``speed_init_max_age_s`` (CAN speed usable at init).
    Model: ``gravity`` (m/s²), ``model_centripetal`` (the ``ω × v`` accelerometer terms).
    Mount: ``mount_rpy`` (rad, URDF fixed-axis roll, pitch, yaw of the IMU in the base
      frame) or ``mount_matrix`` (3x3 ``R_base_imu``; when given, ``mount_rpy`` must stay 0).
    """

    roll_accel_psd: float = 0.02
    pitch_accel_psd: float = 0.02
    yaw_accel_psd: float = 0.01
    long_accel_std: float = 0.5
    long_accel_tau_s: float = 1.0
    gyro_bias_psd: float = 1e-7

    gyro_noise_std: float = 0.005
    accel_noise_std: float = 0.05
    accel_model_noise_std: float = 0.5
    can_angle_std: float = math.radians(1.2)
    can_pitch_std: float = math.radians(0.8)
    can_speed_std: float = 0.02

    initial_tilt_std: float = math.radians(3.0)
    initial_gyro_bias_std: float = 0.03
    initial_speed_std: float = 3.0

    gate_probability: float = 0.999
    gyro_gate_recovery: int = 1
    accel_gate_recovery: int = 200
    can_roll_gate_recovery: int = 40
    can_pitch_gate_recovery: int = 20
    can_speed_gate_recovery: int = 10

    can_slope_compensated: bool = False
    wheel_slip_std: float = 0.2
    wheel_slip_tau_s: float = 1.0
    wheel_slip_turn_gain: float = 0.02
    wheel_slip_slope_gain: float = 0.015
    slip_report_m_s: float = 0.3
    accel_adaptive_tau_s: float = 2.0
    accel_adaptive_clip: float = 10.0
    rate_adaptive_tau_s: float = 0.2
    rate_adaptive_clip: float = 1.0
    can_slope_lag_s: float = 0.24

    gyro_saturation: float = 35.0
    accel_saturation: float = 16.0 * 9.80665
    max_can_angle: float = math.pi / 2.0
    max_can_speed: float = 30.0
    init_accel_tolerance: float = 0.3

    max_gap_s: float = 0.5
    max_predict_step_s: float = 0.02
    can_max_lead_s: float = 0.05
    can_max_lag_s: float = 0.2
    speed_init_max_age_s: float = 0.5

    gravity: float = 9.80665
    model_centripetal: bool = True
    mount_rpy: tuple = (0.0, 0.0, 0.0)
    mount_matrix: Optional[Any] = None

    def __post_init__(self) -> None:
        """Check every field; raise ``ConfigError`` naming the first bad one."""
        positive = ('gyro_noise_std', 'accel_model_noise_std', 'can_angle_std', 'can_pitch_std', 'can_speed_std',
                    'initial_tilt_std', 'initial_gyro_bias_std', 'initial_speed_std',
                    'gyro_saturation', 'accel_saturation',
                    'max_can_angle', 'max_can_speed', 'init_accel_tolerance', 'max_gap_s',
                    'max_predict_step_s', 'gravity', 'roll_accel_psd', 'pitch_accel_psd',
                    'yaw_accel_psd', 'long_accel_std', 'long_accel_tau_s', 'gyro_bias_psd',
                    'wheel_slip_std', 'wheel_slip_tau_s', 'slip_report_m_s')
        non_negative = ('accel_noise_std', 'can_max_lead_s', 'wheel_slip_turn_gain', 'wheel_slip_slope_gain',
                        'accel_adaptive_tau_s', 'accel_adaptive_clip',
                        'rate_adaptive_tau_s', 'rate_adaptive_clip', 'can_slope_lag_s',
                        'can_max_lag_s', 'speed_init_max_age_s')
        for name in positive + non_negative:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f'must be a number, got {value!r}', field=name)
            if not math.isfinite(value):
                raise ConfigError('must be finite', field=name)
            if name in positive and value <= 0.0:
                raise ConfigError(f'must be > 0, got {value}', field=name)
            if value < 0.0:
                raise ConfigError(f'must be >= 0, got {value}', field=name)
        for name in ('gyro_gate_recovery', 'accel_gate_recovery', 'can_roll_gate_recovery',
                     'can_pitch_gate_recovery', 'can_speed_gate_recovery'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Integral) or value < 0:
                raise ConfigError(f'must be an integer >= 0, got {value!r}', field=name)
        p = self.gate_probability
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 < p <= 1.0:
            raise ConfigError(f'must be in (0, 1], got {p!r}', field='gate_probability')
        if self.max_can_angle > math.pi / 2.0:
            raise ConfigError('must be <= pi/2 (Euler roll/pitch range)', field='max_can_angle')
        for name in ('model_centripetal', 'can_slope_compensated'):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError('must be a bool', field=name)
        if self.mount_matrix is not None and any(float(a) != 0.0 for a in self.mount_rpy):
            raise ConfigError('give either mount_rpy or mount_matrix, not both', field='mount_rpy')
        rot = mount_matrix(self.mount_rpy, self.mount_matrix)  # raises ConfigError if unusable
        # store plain tuples: the config stays hashable and comparable
        object.__setattr__(self, 'mount_rpy', tuple(float(a) for a in self.mount_rpy))
        if self.mount_matrix is not None:
            object.__setattr__(self, 'mount_matrix', tuple(tuple(float(v) for v in row)
                                                           for row in rot))

    def rotation(self) -> np.ndarray:
        """``R_base_imu`` (3x3) of this configuration."""
        return mount_matrix(self.mount_rpy, self.mount_matrix)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of all fields (for parameter declaration in a shell)."""
        return tuple(f.name for f in fields(cls))
