"""Roll/pitch/rate estimator for lateral-rollover warning: an extended Kalman filter (filterpy).

Why an EKF
----------
The accelerometer model is nonlinear in roll and pitch (``g·sinφ·cosθ``, ``g·cosφ·cosθ``)
and bilinear in speed and rates (``v·r``, ``v·q``); the Euler kinematics are nonlinear too.
A linear ``KalmanFilter`` cannot hold those models, and a hand-linearised linear filter with
a per-step H *is* an EKF, so ``filterpy.kalman.ExtendedKalmanFilter`` is used directly: it
stores x and P, runs the covariance prediction ``F P Fᵀ + Q`` (the nonlinear state
propagation is supplied through ``predict_x``) and the Joseph-form update.  The UKF was
not chosen: its sigma-point cost is ~7x the linear filter's (facts.md: p50 124 µs / p99
228 µs for only 6 states), the nonlinearity over one 5 ms step is mild (angles change by
milli-radians), and the EKF's analytic Jacobians are cheap and deterministic.  Gating is done
here *before* filterpy's update (filterpy applies every measurement it is given): the
normalised innovation squared (NIS) ``yᵀ S⁻¹ y`` is compared with the chi-square quantile
``gate_probability`` for the measurement dimension.  The matrix algebra of predict, gate and
update (filterpy's equations) runs in the compiled kernel ``estimation/kernel.py``;
``reference_update = True`` runs filterpy's own predict and update instead (the reference the
kernel is tested against).  Cost per update: ``bench/bench_monitor.py``.

State (base frame, REP-103; index constants ``I_*``)
----------------------------------------------------
``x = [φ, θ, p, q, r, v, a, b_x, b_y, b_z, s]``: Euler roll and pitch (ZYX, rad), body rates
(rad/s), forward ground speed v (m/s, signed), forward acceleration a = v̇ (m/s²), gyro biases
(rad/s), wheel slip s (m/s: wheel-based speed minus ground speed).  Sign conventions are derived in ``rollover_monitor.estimation.frames``: positive
roll = right side down, positive pitch = nose down, r > 0 = turning left.

Process model (continuous time; discretised per step of at most ``max_predict_step_s``)::

    φ̇ = p + tanθ·(q·sinφ + r·cosφ)        θ̇ = q·cosφ - r·sinφ        (ZYX Euler kinematics)
    ṗ, q̇, ṙ = white noise (PSDs roll/pitch/yaw_accel_psd + the motion's share)   (rate random walks)
    v̇ = a,  ȧ = -a/τ + white noise (PSD 2σ²/τ: σ = long_accel_std, τ = long_accel_tau_s)
    ḃ = white noise (gyro_bias_psd)                                   (bias random walks)
    ṡ = -s/τ_s + white noise (PSD 2σ_s²/τ_s: wheel_slip_std, wheel_slip_tau_s)

The (φ, p), (θ, q) and (v, a) pairs get the standard white-noise-acceleration Q blocks
``S·[[dt³/3, dt²/2], [dt²/2, dt]]``.
The motion's share of the rate PSDs is covariance matching on the gyro: the running
variance of the gyro innovation (``rate_adaptive_tau_s``) less what R and the fixed PSDs
explain, per step; it is zero in calm driving and follows bumps, mud and a tip.

Measurement models
------------------
* Gyro (mount-rotated to base): ``ω_meas = (p + b_x, q + b_y, r + b_z)``.
* Accelerometer (specific force, REP-145, mount-rotated)::

      f_x = a - g·sinθ
      f_y = g·sinφ·cosθ + v·r        (centripetal: left turn at v > 0 pushes +y)
      f_z = g·cosφ·cosθ - v·q

  i.e. ``f = R^T (0,0,g) + ω × (v,0,0) + (v̇,0,0)``.  With ``model_centripetal=False`` the
  ``ω × v`` terms are dropped (kept only to show what they buy: on flat ground a 5 m/s,
  0.3 rad/s left turn then reads as ~8.7° of positive roll).  Not modelled: sideslip and
  vertical velocity, and the IMU lever arm (tangential ``ṗ×l`` and ``ω×(ω×l)`` terms);
  ``accel_model_noise_std`` is always added to the sensor covariance to cover them and the
  engine/ground vibration.
* CAN slope sensor (``can_slope_compensated=False``, the default): an accelerometer-based
  inclinometer reads the tilt of the specific force, ``z_roll = atan2(f_y, f_z)``,
  ``z_pitch = atan2(-f_x, hypot(f_y, f_z))`` with f from the accelerometer model above (so a
  turn's push and a forward acceleration are part of what it reads, as they are on the
  machine); with ``can_slope_compensated=True``: ``z = φ`` or ``z = θ``.  Either reading lags
  by ``can_slope_lag_s`` (the sensor's low-pass plus latency): ``z = h(x) - lag·φ̇`` (or θ̇),
  the Euler rate of the state, to first order.
* CAN speed: a wheel-based speed (``quantity='wheel_speed'``) is ``z = v + s``, with extra
  noise where slip is expected (1-sigma ``wheel_slip_turn_gain·|v·r| +
  wheel_slip_slope_gain·|v|·sin(|φ|+|θ|)``); a ground (radar) speed or a plain ``'speed'``
  is ``z = v``.
* Adaptive accelerometer noise: the running variance of each axis' innovation (time constant
  ``accel_adaptive_tau_s``), less what P and R explain, is added to R: zero-mean vibration
  widens R, a lasting bias (a wrong tilt) does not.

Observability notes: b_x and b_y are learned from the accelerometer/slope sensor through the
integrated rates; b_z is only observable while moving (through ``v·r``), at standstill the
yaw rate equals ``gyro_z - b_z`` with b_z frozen.  ``f_x = v̇ - g·sinθ`` cannot tell
forward acceleration from pitch: with a CAN speed (also 0 at standstill) v̇ is observed and
pitch is good to a few tenths of a degree; IMU-only, only the v̇ prior (``long_accel_*``)
separates them and pitch is looser (1-sigma about 1.7° with the defaults).  Roll is not
affected by this.

Timing, gating, validation
--------------------------
* Only stamps are used, never the wall clock.  The IMU drives the filter clock: each sample
  predicts by ``stamp - filter_stamp``.  An IMU stamp not newer than the previous IMU stamp
  (``dt <= 0``) resets the filter (``counters['time_reset']`` and ``['time_reset_backwards']``);
  so does a step longer than ``max_gap_s`` (``['time_reset_gap']``).  The sample that caused the
  reset re-initialises the filter; the result says ``reason='time_reset'``, ``detail`` which.
* CAN values never reset the filter (a late or early CAN stamp is a CAN problem, not a time
  jump): one up to ``can_max_lead_s`` ahead of the filter clock is predicted to, one up to
  ``can_max_lag_s`` behind is applied at the current filter time, others (and values not
  newer than the previous one of the same quantity) are rejected as ``'out_of_window'``.
* Validation before the filter: non-finite values, wrong shapes, |gyro| >= ``gyro_saturation``
  or |accel| >= ``accel_saturation`` on any axis, |CAN angle| > ``max_can_angle``,
  |CAN speed| > ``max_can_speed``, bad variances or stamps: ``reason='invalid'``,
  ``counters['<input>_invalid']``; update methods never raise on data.
* Gate: NIS > chi2.ppf(``gate_probability``, dim) rejects the measurement
  (``['<input>_rejected']``).  To avoid a lock-out (a real sudden roll rejected forever), after
  ``<input>_gate_recovery`` consecutive rejections (0 = never) the next one is fused
  (``['<input>_gate_recovered']``): for a scalar (CAN) input the covariance of the states it
  observes is scaled just enough that it passes the gate (covariance matching; a wheel speed
  opens the slip state, not the ground speed; an inclinometer roll opens roll and speed, its
  pitch pitch and forward acceleration: the turn push and v̇ are part of what it reads), for the gyro and the accelerometer those states
  are re-inflated.  Defaults: gyro 1 (one glitch is dropped, a real roll-rate step costs one
  sample), accelerometer 200 (a rollover's own tipping accelerations must not pull the tilt
  for a second), CAN speed 10, CAN roll 40, CAN pitch 20 (4 s and 2 s at 10 Hz).
* Streaks and consistency (stable names): ``counters['<input>_streak']`` (consecutive
  rejections now), ``['<input>_max_streak']`` (longest), ``['wheel_slip_samples']`` (wheel
  speeds fused with |s| > ``slip_report_m_s``); ``nis_means()`` (time-averaged NIS per gated
  input) and ``consistency()`` (all of these plus ``wheel_slip_m_s`` and ``inconsistent``, the
  disagreements now by name) for diagnostics.
* Covariances (sensor_msgs/Imu, REP-145): element 0 = -1 (or NaN) means "not provided": that
  reading is disregarded (not fused; ``counters['gyro_disregarded']`` / ``['accel_disregarded']``);
  all zeros means "unknown": the configured default noise is used.
* Gyro and accelerometer parts of an IMU sample are gated separately, each by its own
  marginal NIS, then fused in one 6-dim update when both pass (a bump may spoil the
  accelerometer while the gyro stays good); ``imu_accepted`` counts samples with both parts
  fused, ``imu_rejected`` samples with at least one part gated.
* The first valid IMU sample initialises roll/pitch from the accelerometer (corrected by
  the centripetal term when a recent CAN speed is known), the rates from the gyro; if
  | |f| - g | > ``init_accel_tolerance``·g the initialisation is deferred.
"""
from __future__ import annotations

import math
from numbers import Integral
from types import MappingProxyType
from typing import Any, Mapping, NamedTuple, Optional

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.optimize import brentq
from scipy.stats import chi2

from rollover_monitor.estimation import imu_step, kernel
from rollover_monitor.estimation.config import FilterConfig
from rollover_monitor.estimation.samples import NOT_PROVIDED, QUANTITIES, ImuSample, ScalarMeasurement

# state indices
I_ROLL, I_PITCH, I_P, I_Q, I_R, I_V, I_A, I_BX, I_BY, I_BZ, I_S = range(11)
N_STATES = 11
STATE_NAMES = ('roll', 'pitch', 'roll_rate', 'pitch_rate', 'yaw_rate', 'speed',
               'long_accel', 'gyro_bias_x', 'gyro_bias_y', 'gyro_bias_z', 'wheel_slip')

#: fused inputs; each has counters '<input>_accepted', '<input>_rejected' (gated), ...
INPUTS = ('imu', 'gyro', 'accel', 'can_roll', 'can_pitch', 'can_speed')
#: inputs behind a gate (each has '<input>_streak', '<input>_max_streak', '<input>_gate_recovered')
GATED_INPUTS = ('gyro', 'accel', 'can_roll', 'can_pitch', 'can_speed')
#: speed kinds ``update_scalar`` takes besides QUANTITIES: a wheel-based speed carries the slip
SPEED_KINDS = ('speed', 'wheel_speed', 'ground_speed')

#: 1-sigma a state is re-inflated to when a gate lock-out is broken (see module docstring)
_RECOVERY_STD = np.array([math.radians(30.0), math.radians(30.0), 5.0, 5.0, 5.0,
                          10.0, 5.0, 0.0, 0.0, 0.0, 0.0])
#: 1-sigma caps: the covariance is scaled down (congruence, stays PSD) when a state runs away
_STD_CAP = np.array([1.0, 1.0, 10.0, 10.0, 10.0, 30.0, 20.0, 0.5, 0.5, 0.5, 10.0])
_VAR_CAP = _STD_CAP ** 2
#: states each input observes (re-inflated on gate recovery)
_RECOVERY_STATES = {
    'gyro': (I_P, I_Q, I_R),
    'accel': (I_ROLL, I_PITCH, I_A),
    'can_roll': (I_ROLL, I_V),
    'can_pitch': (I_PITCH, I_A),
    'can_speed': (I_V, I_S),
}
_MIN_COS_PITCH = 1e-3
_SCALAR_KIND = {'roll': imu_step.ROLL, 'pitch': imu_step.PITCH, 'wheel_speed': imu_step.WHEEL_SPEED,
                'speed': imu_step.SPEED, 'ground_speed': imu_step.SPEED}


def _scalar_input(quantity: str) -> tuple:
    """The fused input of a CAN quantity and its counters' names: (input, '<input>_streak', '<input>_accepted')."""
    name = 'can_speed' if quantity in SPEED_KINDS else 'can_' + quantity
    return name, f'{name}_streak', f'{name}_accepted'


_SCALAR_INPUT = {q: _scalar_input(q) for q in (*QUANTITIES, *SPEED_KINDS)}


_NO_PARTS = MappingProxyType({})


#: a named tuple from all its fields at once, without its Python-level constructor (the records
#: of the usual steps, built once per sample)
_new = tuple.__new__


class UpdateResult(NamedTuple):
    """What one ``update_*`` call did (immutable; one per sample, so built cheaply).

    ``reason``: 'ok', 'initialised', 'gated', 'invalid', 'time_reset', 'not_initialised',
    'out_of_window', 'numerical_reset'.  ``accepted`` is True when the sample was fused
    completely ('ok', also after a gate recovery) or initialised the filter.  ``nis``: the
    normalised innovation squared (sum over the gyro and accelerometer parts of an IMU
    sample, each in ``nis_parts``); ``gated``: names of the parts the gate rejected.
    """

    accepted: bool
    reason: str
    nis: Optional[float] = None
    detail: str = ''
    gated: tuple = ()
    nis_parts: Mapping = _NO_PARTS


def _fused(nis_g, nis_a) -> UpdateResult:
    """The result of an IMU sample whose gyro and accel were both fused."""
    return _new(UpdateResult, (True, 'ok', nis_g + nis_a, '', (), {'gyro': nis_g, 'accel': nis_a}))


class Estimate(NamedTuple):
    """The filter's state in plain values (base frame, REP-103; NaN while not initialised).

    ``roll_rate``/``pitch_rate``/``yaw_rate`` are body rates p, q, r (what a bias-free gyro
    reads); ``roll_angle_rate`` is the Euler rate φ̇.  ``lateral_accel`` = v·r (centripetal,
    +y = left); ``lateral_specific_force`` is the last measured base-y specific force.
    Immutable (a named tuple: built at every step, so built cheaply).
    """

    stamp_ns: Optional[int]
    initialised: bool
    roll: float
    pitch: float
    roll_rate: float
    pitch_rate: float
    yaw_rate: float
    roll_angle_rate: float
    speed: float
    long_accel: float
    lateral_accel: float
    lateral_specific_force: float
    gyro_bias: tuple           # (x, y, z) rad/s
    roll_std: float
    roll_rate_std: float
    pitch_std: float
    speed_std: float
    wheel_slip: float = math.nan


class _RollEKF(ExtendedKalmanFilter):
    """filterpy EKF whose state propagation is computed by ``RollFilter`` (``next_x``)."""

    def __init__(self) -> None:
        super().__init__(dim_x=N_STATES, dim_z=3)
        self.next_x = self.x

    def predict_x(self, u=0):  # noqa: D102 - filterpy hook
        self.x = self.next_x


def _new_counters() -> dict:
    names = []
    for inp in INPUTS:
        names += [f'{inp}_accepted', f'{inp}_rejected']
    for inp in ('imu', 'can_roll', 'can_pitch', 'can_speed', 'can_unknown'):
        names.append(f'{inp}_invalid')
    for inp in ('can_roll', 'can_pitch', 'can_speed'):
        names += [f'{inp}_not_initialised', f'{inp}_out_of_window']
    for inp in GATED_INPUTS:
        names += [f'{inp}_gate_recovered', f'{inp}_streak', f'{inp}_max_streak']
    names += ['wheel_slip_samples']
    names += ['gyro_disregarded', 'accel_disregarded']
    names += ['imu_init_deferred', 'initialised', 'time_reset', 'time_reset_backwards',
              'time_reset_gap', 'numerical_reset', 'reset']
    return dict.fromkeys(names, 0)


def _is_stamp(stamp: Any) -> bool:
    if type(stamp) is int:                 # the usual case, without the ABC check
        return stamp >= 0
    return isinstance(stamp, Integral) and not isinstance(stamp, bool) and stamp >= 0


def _vec3(value: Any) -> Optional[np.ndarray]:
    if type(value) is list and len(value) == 3:      # the shells' form: three floats
        try:
            a, b, c = float(value[0]), float(value[1]), float(value[2])
        except (TypeError, ValueError):
            return None
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
            return None
        return np.array((a, b, c))
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if arr.size != 3 or arr.ndim > 2:
        return None
    arr = arr.reshape(3)
    if not np.all(np.isfinite(arr)):
        return None
    return arr


def _unchanging(cov: Any) -> bool:
    """True for a covariance that cannot change after it is given (see ``_imu_noise``)."""
    return cov is None or cov is NOT_PROVIDED or (type(cov) is np.ndarray and not cov.flags.writeable)


def _cov3(value: Any) -> tuple[bool, Any]:
    """(valid, covariance, None for 'unknown: default noise', or NOT_PROVIDED: disregard)."""
    if value is None:
        return True, None
    if isinstance(value, str):
        return (True, NOT_PROVIDED) if value == NOT_PROVIDED else (False, None)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False, None
    if arr.size != 9:
        return False, None
    arr = arr.reshape(3, 3)
    first = arr[0, 0]
    if first == -1.0 or math.isnan(first):
        return True, NOT_PROVIDED        # sensor_msgs: element 0 = -1 (REP-145: or NaN) = not provided
    if not np.any(arr):
        return True, None                 # all zeros = covariance unknown
    if not np.all(np.isfinite(arr)) or np.any(np.diag(arr) < 0.0):
        return False, None
    return True, 0.5 * (arr + arr.T)


class RollFilter:
    """Extended Kalman filter of roll, pitch, rates, speed and gyro bias (see module docstring).

    Pure and deterministic: plain samples in, ``UpdateResult`` and ``Estimate`` out; no ROS,
    no clock, no randomness.  ``counters`` (a dict of ints, keys fixed at construction)
    accumulate over the object's life; ``reset()`` does not clear them.
    """

    def __init__(self, config: Optional[FilterConfig] = None) -> None:
        self._cfg = config if config is not None else FilterConfig()
        cfg = self._cfg
        self._rot = cfg.rotation()
        self._rot_identity = bool(np.array_equal(self._rot, np.eye(3)))
        self._g = float(cfg.gravity)
        p = cfg.gate_probability
        self._gate_nis = {dim: (math.inf if p >= 1.0 else float(chi2.ppf(p, dim)))
                          for dim in (1, 3)}
        self._r_gyro_default = np.eye(3) * cfg.gyro_noise_std ** 2
        self._accel_model_var = np.eye(3) * cfg.accel_model_noise_std ** 2
        self._r_accel_default = np.eye(3) * cfg.accel_noise_std ** 2 + self._accel_model_var
        self._recovery = {
            'gyro': cfg.gyro_gate_recovery, 'accel': cfg.accel_gate_recovery,
            'can_roll': cfg.can_roll_gate_recovery, 'can_pitch': cfg.can_pitch_gate_recovery,
            'can_speed': cfg.can_speed_gate_recovery,
        }
        self._scalar_var = {'roll': cfg.can_angle_std ** 2, 'pitch': cfg.can_pitch_std ** 2,
                            'speed': cfg.can_speed_std ** 2, 'wheel_speed': cfg.can_speed_std ** 2,
                            'ground_speed': cfg.can_speed_std ** 2}
        self._nis_sum = dict.fromkeys(GATED_INPUTS, 0.0)
        self._nis_count = dict.fromkeys(GATED_INPUTS, 0)
        self._max_gap_ns = int(round(cfg.max_gap_s * 1e9))
        self._lead_ns = int(round(cfg.can_max_lead_s * 1e9))
        self._lag_ns = int(round(cfg.can_max_lag_s * 1e9))
        self._speed_age_ns = int(round(cfg.speed_init_max_age_s * 1e9))
        self.counters = _new_counters()
        self._noise_memo = None           # (gyro_cov, accel_cov, noise) of the last IMU sample
        self._innov: dict = {}
        #: True: every predict and update through filterpy's ExtendedKalmanFilter with numpy (the
        #: reference formulation); False: the same equations in the compiled kernel (kernel.py)
        self.reference_update = False
        #: True: an IMU sample with both gyro and accelerometer that passes both gates, and a CAN
        #: value that passes its gate, take the compiled model step (imu_step.py); False: the
        #: Python model around the kernel always
        self.compiled_step = True
        self.compiled_steps = 0            # IMU samples that took it (the others: the Python model)
        self.compiled_can_steps = 0        # CAN values that took it
        self._step_psd = np.array([cfg.roll_accel_psd, cfg.pitch_accel_psd,
                                   2.0 * cfg.long_accel_std ** 2 / cfg.long_accel_tau_s, cfg.yaw_accel_psd,
                                   cfg.gyro_bias_psd, 2.0 * cfg.wheel_slip_std ** 2 / cfg.wheel_slip_tau_s])
        self._no_stats = np.zeros(3)
        # the compiled steps' constants as plain floats and bools (an int from a YAML file would
        # make numba compile another specialisation on the first sample)
        f = float
        self._predict_consts = (f(cfg.max_predict_step_s), f(cfg.long_accel_tau_s), f(cfg.wheel_slip_tau_s),
                                f(_MIN_COS_PITCH), self._step_psd)
        self._imu_consts = (f(cfg.gravity), bool(cfg.model_centripetal), f(cfg.rate_adaptive_tau_s),
                            f(cfg.rate_adaptive_clip))
        self._accel_consts = (f(cfg.accel_adaptive_tau_s), f(cfg.accel_adaptive_clip))
        self._can_consts = (f(cfg.gravity), bool(cfg.model_centripetal), bool(cfg.can_slope_compensated),
                            f(cfg.can_slope_lag_s), f(cfg.wheel_slip_turn_gain), f(cfg.wheel_slip_slope_gain))
        self._imu_pack = imu_step.pack_imu_consts(*self._predict_consts[:4], self._step_psd, _VAR_CAP,
                                                  *self._imu_consts, *self._accel_consts, float(self._gate_nis[3]))
        self._saturation = (float(cfg.gyro_saturation), float(cfg.accel_saturation))
        imu_step.warm_up()                 # load or compile the kernels now, not on the first sample
        self._ekf = _RollEKF()
        self._last_speed: Optional[tuple[int, float, float]] = None
        self._clear()

    # ------------------------------------------------------------------ public API
    @property
    def config(self) -> FilterConfig:
        """The configuration this filter was built with."""
        return self._cfg

    @property
    def initialised(self) -> bool:
        """True once an IMU sample initialised the filter (and no reset since)."""
        return self._initialised

    def reset(self) -> None:
        """Forget the state (next valid IMU sample re-initialises); counters are kept."""
        self.counters['reset'] += 1
        self._clear()
        self._last_speed = None

    def state(self) -> Estimate:
        """The current estimate (values NaN and ``initialised`` False before initialisation)."""
        if not self._initialised:
            nan = math.nan
            return Estimate(
                stamp_ns=self._stamp, initialised=False, roll=nan, pitch=nan, roll_rate=nan,
                pitch_rate=nan, yaw_rate=nan, roll_angle_rate=nan, speed=nan, long_accel=nan,
                lateral_accel=nan, lateral_specific_force=self._last_fy,
                gyro_bias=(nan, nan, nan), roll_std=nan, roll_rate_std=nan, pitch_std=nan,
                speed_std=nan)
        (roll, pitch, p, q, r, roll_dot, v, a, lat, roll_std, rate_std, pitch_std, speed_std,
         slip, bias) = imu_step.estimate_values(self._ekf.x, self._ekf.P, _MIN_COS_PITCH)
        return _new(Estimate, (self._stamp, True, roll, pitch, p, q, r, roll_dot, v, a, lat, self._last_fy,
                               bias, roll_std, rate_std, pitch_std, speed_std, slip))

    def nis_means(self) -> dict:
        """Time-averaged NIS of every gated input over the object's life (NaN before a sample).

        Every validated sample that reached its gate counts, fused or not; a consistent filter
        has a mean near the measurement dimension (3 for gyro and accel, 1 for the CAN inputs)."""
        return {k: (self._nis_sum[k] / self._nis_count[k] if self._nis_count[k] else math.nan)
                for k in GATED_INPUTS}

    def consistency(self) -> dict:
        """How far the inputs agree, as plain values (stable names, see the module docstring).

        ``<input>_streak``: consecutive gate rejections now; ``<input>_max_streak``: the longest
        so far; ``<input>_nis_mean``: the time-averaged NIS; ``wheel_slip_m_s``: estimated wheel
        speed minus ground speed; ``inconsistent``: the disagreements now, by name: 'wheel slip'
        (|slip| > ``slip_report_m_s``), 'vibration or unmodelled acceleration' (accelerometer
        gated), 'inclinometer' (CAN roll or pitch gated), 'gyro', 'speed'."""
        c = self.counters
        out = {}
        for k in GATED_INPUTS:
            out[f'{k}_streak'] = c[f'{k}_streak']
            out[f'{k}_max_streak'] = c[f'{k}_max_streak']
            mean = self.nis_means()[k]
            out[f'{k}_nis_mean'] = round(mean, 3) if math.isfinite(mean) else math.nan
        slip = float(self._ekf.x[I_S, 0]) if self._initialised else math.nan
        out['wheel_slip_m_s'] = round(slip, 3) if math.isfinite(slip) else math.nan
        now = []
        if math.isfinite(slip) and abs(slip) > self._cfg.slip_report_m_s:
            now.append('wheel slip')
        if c['accel_streak']:
            now.append('vibration or unmodelled acceleration')
        if c['can_roll_streak'] or c['can_pitch_streak']:
            now.append('inclinometer')
        if c['gyro_streak']:
            now.append('gyro')
        if c['can_speed_streak']:
            now.append('speed')
        out['inconsistent'] = ', '.join(now)
        return out

    def covariance(self) -> np.ndarray:
        """A copy of the 10x10 state covariance (order ``STATE_NAMES``)."""
        return self._ekf.P.copy()

    def update_imu(self, sample: ImuSample) -> UpdateResult:
        """Validate, (re)initialise or predict to ``sample.stamp_ns``, fuse gyro and accel."""
        nis = self._values_step(sample)
        if nis is not None:
            return _fused(*nis)
        parsed = self._parse_imu(sample)
        if isinstance(parsed, str):
            self.counters['imu_invalid'] += 1
            return UpdateResult(False, 'invalid', detail=parsed)
        stamp, gyro, accel, r_gyro, r_accel = parsed
        use_g, use_a = r_gyro is not None, r_accel is not None
        for name, used in (('gyro', use_g), ('accel', use_a)):
            if not used:
                self.counters[f'{name}_disregarded'] += 1      # covariance[0] = -1: not provided
        if not use_g:
            gyro, r_gyro = np.zeros(3), self._r_gyro_default
        if use_a:
            self._last_fy = float(accel[1])

        if not self._initialised:
            if not use_a:
                self.counters['imu_init_deferred'] += 1
                return UpdateResult(False, 'not_initialised',
                                    detail='no linear acceleration provided to initialise from')
            return self._initialise(stamp, gyro, accel, r_gyro)
        if self._last_imu is not None and stamp <= self._last_imu:
            return self._time_reset('backwards', stamp, gyro, accel, r_gyro,
                                    f'IMU stamp {stamp} ns not after previous {self._last_imu} ns')
        dt_ns = stamp - self._stamp
        if dt_ns > self._max_gap_ns:
            return self._time_reset('gap', stamp, gyro, accel, r_gyro,
                                    f'IMU step {dt_ns * 1e-9:.3f} s > max_gap_s')
        if use_g and use_a and self.compiled_step and not self.reference_update:
            done = self._compiled_step(stamp, gyro, accel, r_gyro, r_accel, dt_ns)
            if done is not None:
                return done
        try:
            if dt_ns > 0:
                self._predict(dt_ns * 1e-9)
                self._stamp = stamp
            self._last_imu = stamp
            z_g, z_a = gyro.reshape(3, 1), accel.reshape(3, 1)
            hx_g, H_g = self._gyro_model()
            if use_g:
                self._adapt_rate_noise(z_g - hx_g, H_g, r_gyro, dt_ns * 1e-9)
            g_ok, g_nis, g_note = (self._gate('gyro', z_g - hx_g, H_g, r_gyro) if use_g
                                   else (False, 0.0, ''))
            hx_a, H_a = self._accel_model()
            r_accel = self._adapt_accel_noise(z_a - hx_a, H_a, r_accel, dt_ns * 1e-9) if use_a else r_accel
            a_ok, a_nis, a_note = (self._gate('accel', z_a - hx_a, H_a, r_accel) if use_a
                                   else (False, 0.0, ''))
            if g_ok and a_ok and not self.reference_update:     # one joint update (kernel)
                ekf = self._ekf
                ekf.x, ekf.P = kernel.stacked_update(ekf.x, ekf.P, H_g, r_gyro, z_g - hx_g,
                                                     H_a, r_accel, z_a - hx_a)
            elif g_ok and a_ok:            # one joint update == the two sequential ones
                R6 = np.zeros((6, 6))
                R6[:3, :3] = r_gyro
                R6[3:, 3:] = r_accel
                innov = None
                if 'gyro' in self._innov and 'accel' in self._innov:     # both on the same P
                    (pht_g, s_g, _), (pht_a, s_a, _) = self._innov['gyro'], self._innov['accel']
                    S6 = np.empty((6, 6))                                       # the gates' blocks
                    S6[:3, :3], S6[3:, 3:] = s_g, s_a
                    S6[:3, 3:] = H_g @ pht_a
                    S6[3:, :3] = S6[:3, 3:].T
                    innov = (np.hstack((pht_g, pht_a)), S6, np.linalg.inv(S6))
                self._apply(np.vstack((z_g, z_a)), np.vstack((hx_g, hx_a)), np.vstack((H_g, H_a)), R6, innov)
            elif g_ok:
                self._apply(z_g, hx_g, H_g, r_gyro, self._innov['gyro'])
            elif a_ok:
                self._apply(z_a, hx_a, H_a, r_accel, self._innov['accel'])
            for name, ok in (('gyro', g_ok), ('accel', a_ok)):
                if ok:
                    self.counters[f'{name}_accepted'] += 1
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError,
                OverflowError) as exc:
            return self._numerical_reset(str(exc))
        if not self._healthy():
            return self._numerical_reset('state or covariance not finite')
        parts = {n: v for n, v, used in (('gyro', g_nis, use_g), ('accel', a_nis, use_a)) if used}
        gated = tuple(n for n, ok, used in (('gyro', g_ok, use_g), ('accel', a_ok, use_a)) if used and not ok)
        nis = g_nis + a_nis
        detail = '; '.join(n for n in (g_note, a_note) if n)
        if gated:
            self.counters['imu_rejected'] += 1
            return UpdateResult(False, 'gated', nis, detail, gated, parts)
        self.counters['imu_accepted'] += 1
        return UpdateResult(True, 'ok', nis, detail, (), parts)

    def _compiled_step(self, stamp, gyro, accel, r_gyro, r_accel, dt_ns) -> Optional[UpdateResult]:
        """The usual sample in one compiled call (imu_step.py): both inputs fused, nothing to
        count but acceptances. None when the sample needs the Python path (a gate, a fault,
        noise statistics not yet started); then nothing has changed."""
        stats = self._step_stats()
        if stats is None:
            return None
        if not (gyro.flags.c_contiguous and accel.flags.c_contiguous):
            return None                    # a strided view would need another compiled version
        rm1, rm2, am1, am2 = stats
        ekf = self._ekf
        status, nis_g, nis_a = imu_step.imu_step_into(ekf.x, ekf.P, self._rate_psd_extra, rm1, rm2, am1, am2, gyro,
                                                      accel, r_gyro, r_accel, dt_ns * 1e-9, self._imu_pack)
        if status != imu_step.OK:
            return None                    # nothing written: the Python path takes the sample
        self._compiled_done(stamp, dt_ns, nis_g, nis_a)
        return _fused(nis_g, nis_a)

    def usual_imu(self, sample) -> bool:
        """``update_imu`` for the usual sample, without its record: True when an initialised
        filter fused `sample` in one compiled call (``_values_step``: checked, fused, counted,
        as ``update_imu`` would with the result 'ok', both inputs fused, none gated); False, with
        nothing changed, for any other sample (then ``update_imu`` takes it)."""
        return self._values_step(sample) is not None

    def _values_step(self, sample: ImuSample) -> Optional[tuple]:
        """The usual sample of an initialised filter in one compiled call, from the shells' form
        (an int stamp, gyro and accel as lists of three floats, covariances the filter has seen
        on the previous sample): ``_parse_imu``'s checks of the readings run in the compiled call
        (``imu_step.imu_values_step``), the rest here. None for anything else, or for what the
        compiled call declines (an invalid reading, a gate, a fault); then nothing has changed
        and the full path takes the sample: it validates, counts and explains as before.
        Returns the (gyro, accel) NIS of a fused sample."""
        if not self._initialised or not self.compiled_step or self.reference_update or type(sample) is not ImuSample:
            return None
        stamp, gyro, accel = sample.stamp_ns, sample.gyro, sample.accel
        if type(stamp) is not int or type(gyro) is not list or type(accel) is not list:
            return None
        memo = self._noise_memo
        if memo is None or sample.gyro_cov is not memo[0] or sample.accel_cov is not memo[1] or not self._rot_identity:
            return None
        r_gyro, r_accel = memo[2]
        if r_gyro is None or r_accel is None or len(gyro) != 3 or len(accel) != 3:
            return None
        gx, gy, gz = gyro
        ax, ay, az = accel
        if not (type(gx) is float and type(gy) is float and type(gz) is float and type(ax) is float
                and type(ay) is float and type(az) is float):
            return None
        last = self._last_imu
        if stamp < 0 or (last is not None and stamp <= last):
            return None
        dt_ns = stamp - self._stamp
        stats = self._stats_ready or self._step_stats()
        if dt_ns > self._max_gap_ns or stats is None:
            return None
        rm1, rm2, am1, am2 = stats
        ekf = self._ekf
        status, nis_g, nis_a = imu_step.imu_values_step(
            ekf.x, ekf.P, self._rate_psd_extra, rm1, rm2, am1, am2, gx, gy, gz, ax, ay, az, r_gyro, r_accel,
            dt_ns * 1e-9, self._imu_pack, *self._saturation)
        if status != imu_step.OK:
            return None
        self._last_fy = ay
        self._compiled_done(stamp, dt_ns, nis_g, nis_a)
        return nis_g, nis_a

    def _step_stats(self) -> Optional[tuple]:
        """(rate mean, rate mean square, accel mean, accel mean square) the compiled IMU step
        updates (a shared array of zeros for a statistic switched off), or None while a statistic
        it adapts has not started (the Python path starts it). Kept once complete: the arrays are
        updated in place until ``_clear`` starts them again."""
        stats = self._stats_ready
        if stats is None:
            stats = self._stats_ready = self._find_step_stats()
        return stats

    def _find_step_stats(self) -> Optional[tuple]:
        cfg, adaptive = self._cfg, self._adaptive
        rate_on, accel_on = cfg.rate_adaptive_tau_s > 0.0, cfg.accel_adaptive_tau_s > 0.0
        if (rate_on and 'rate' not in adaptive) or (accel_on and 'accel' not in adaptive):
            return None
        rm1, rm2 = adaptive['rate'] if rate_on else (self._no_stats, self._no_stats)
        am1, am2 = adaptive['accel'] if accel_on else (self._no_stats, self._no_stats)
        return rm1, rm2, am1, am2

    def _compiled_done(self, stamp, dt_ns, nis_g, nis_a) -> None:
        """What a compiled IMU step that fused both inputs leaves to count."""
        if dt_ns > 0:
            self._stamp = stamp
        self._last_imu = stamp
        self.compiled_steps += 1
        c, nis_sum, nis_count, consecutive = self.counters, self._nis_sum, self._nis_count, self._consecutive
        nis_sum['gyro'] += nis_g
        nis_sum['accel'] += nis_a
        nis_count['gyro'] += 1
        nis_count['accel'] += 1
        if consecutive['gyro'] or consecutive['accel']:      # a run of gated samples ends here
            consecutive['gyro'] = consecutive['accel'] = 0
            c['gyro_streak'] = c['accel_streak'] = 0
        c['gyro_accepted'] += 1
        c['accel_accepted'] += 1
        c['imu_accepted'] += 1

    def _compiled_scalar(self, quantity, name, stamp, value, var, lead) -> Optional[UpdateResult]:
        """The usual CAN value in one compiled call (imu_step.scalar_step_into: the state written in
        place, as the IMU step does); None when it needs the Python path (gated, not finite), and
        then nothing has changed."""
        cfg, ekf = self._cfg, self._ekf
        x = ekf.x
        status, nis = imu_step.scalar_step_into(
            x, ekf.P, _SCALAR_KIND[quantity], float(value), float(var), lead * 1e-9 if lead > 0 else 0.0,
            *self._predict_consts, self._rate_psd_extra, _VAR_CAP, *self._can_consts, float(self._gate_nis[1]))
        if status != imu_step.OK:
            return None
        if lead > 0:
            self._stamp = stamp
        self._last_scalar[quantity] = stamp
        self.compiled_can_steps += 1
        self._nis_sum[name] += nis
        self._nis_count[name] += 1
        self._consecutive[name] = 0
        c = self.counters
        _, streak, accepted = _SCALAR_INPUT[quantity]
        c[streak] = 0
        c[accepted] += 1
        if quantity == 'wheel_speed' and abs(float(x[I_S, 0])) > cfg.slip_report_m_s:
            c['wheel_slip_samples'] += 1
        return _new(UpdateResult, (True, 'ok', nis, '', (), {name: nis}))

    def update_scalar(self, meas: ScalarMeasurement) -> UpdateResult:
        """Validate and fuse one CAN roll, pitch or speed value (see module docstring)."""
        quantity = getattr(meas, 'quantity', None)
        keys = _SCALAR_INPUT.get(quantity) if isinstance(quantity, str) else None
        if keys is None:
            self.counters['can_unknown_invalid'] += 1
            return UpdateResult(False, 'invalid', detail=f'unknown quantity {quantity!r}')
        is_speed = quantity in SPEED_KINDS
        name = keys[0]
        parsed = self._parse_scalar(meas, quantity)
        if isinstance(parsed, str):
            self.counters[f'{name}_invalid'] += 1
            return UpdateResult(False, 'invalid', detail=parsed)
        stamp, value, var = parsed
        if is_speed:
            self._last_speed = (stamp, value, var)
        if not self._initialised:
            self.counters[f'{name}_not_initialised'] += 1
            return UpdateResult(False, 'not_initialised', detail='waiting for a first IMU sample')
        last = self._last_scalar.get(quantity)
        if last is not None and stamp <= last:
            self.counters[f'{name}_out_of_window'] += 1
            return UpdateResult(False, 'out_of_window',
                                detail=f'{quantity} stamp not after previous {last} ns')
        lead = stamp - self._stamp
        if lead > self._lead_ns or -lead > self._lag_ns:
            self.counters[f'{name}_out_of_window'] += 1
            side = 'ahead of' if lead > 0 else 'behind'
            return UpdateResult(False, 'out_of_window',
                                detail=f'{abs(lead) * 1e-9:.3f} s {side} the filter clock')
        if self.compiled_step and not self.reference_update:
            done = self._compiled_scalar(quantity, name, stamp, value, var, lead)
            if done is not None:
                return done
        try:
            if lead > 0:
                self._predict(lead * 1e-9)
                self._stamp = stamp
            self._last_scalar[quantity] = stamp
            hx, h, r = self._scalar_model(quantity, var)
            z = np.array([[value]])
            # a wheel speed that disagrees for long is slip: re-admitting it opens the slip state
            states = (I_S,) if quantity == 'wheel_speed' else None
            ok, nis, note = self._gate(name, z - hx, h, r, states)
            if ok:
                self._apply(z, hx, h, r, self._innov[name])
                self.counters[f'{name}_accepted'] += 1
                if quantity == 'wheel_speed' and abs(float(self._ekf.x[I_S, 0])) > self._cfg.slip_report_m_s:
                    self.counters['wheel_slip_samples'] += 1
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError,
                OverflowError) as exc:
            return self._numerical_reset(str(exc))
        if not self._healthy():
            return self._numerical_reset('state or covariance not finite')
        if not ok:
            return UpdateResult(False, 'gated', nis, note, (name,), {name: nis})
        return UpdateResult(True, 'ok', nis, note, (), {name: nis})

    # ------------------------------------------------------------------ validation
    def _parse_imu(self, sample: Any):
        cfg = self._cfg
        stamp = getattr(sample, 'stamp_ns', None)
        if not _is_stamp(stamp):
            return f'bad stamp_ns {stamp!r}'
        gyro = _vec3(getattr(sample, 'gyro', None))
        if gyro is None:
            return 'gyro is not 3 finite numbers'
        accel = _vec3(getattr(sample, 'accel', None))
        if accel is None:
            return 'accel is not 3 finite numbers'
        gx, gy, gz = gyro.tolist()
        if max(abs(gx), abs(gy), abs(gz)) >= cfg.gyro_saturation:
            return f'gyro saturated (|w| >= {cfg.gyro_saturation} rad/s)'
        ax, ay, az = accel.tolist()
        if max(abs(ax), abs(ay), abs(az)) >= cfg.accel_saturation:
            return f'accel saturated (|f| >= {cfg.accel_saturation} m/s^2)'
        noise = self._imu_noise(getattr(sample, 'gyro_cov', None), getattr(sample, 'accel_cov', None))
        if isinstance(noise, str):
            return noise
        r_gyro, r_accel = noise
        if self._rot_identity:             # the usual mount: no rotation to apply
            return int(stamp), gyro, accel, r_gyro, r_accel
        rot = self._rot
        return int(stamp), rot @ gyro, rot @ accel, r_gyro, r_accel

    def _imu_noise(self, gyro_cov, accel_cov):
        """(R of the gyro, R of the accelerometer) in the base frame (None: not provided), or why
        the covariances are refused. Remembered for covariances that cannot change (read-only
        arrays, as ``covariance_or_none`` gives, None, NOT_PROVIDED): a sensor sends the same with
        every sample."""
        memo = self._noise_memo
        if memo is not None and gyro_cov is memo[0] and accel_cov is memo[1]:
            return memo[2]
        ok_g, cov_g = _cov3(gyro_cov)
        ok_a, cov_a = _cov3(accel_cov)
        if not ok_g:
            return 'gyro_cov is not a valid 3x3 covariance'
        if not ok_a:
            return 'accel_cov is not a valid 3x3 covariance'
        if cov_g is NOT_PROVIDED and cov_a is NOT_PROVIDED:
            return 'neither angular velocity nor linear acceleration provided (covariance[0] = -1)'
        rot = self._rot
        if cov_g is NOT_PROVIDED:
            r_gyro = None
        elif cov_g is None:
            r_gyro = self._r_gyro_default
        else:
            r_gyro = cov_g if self._rot_identity else rot @ cov_g @ rot.T
        if cov_a is NOT_PROVIDED:
            r_accel = None
        elif cov_a is None:
            r_accel = self._r_accel_default
        else:
            r_accel = (cov_a if self._rot_identity else rot @ cov_a @ rot.T) + self._accel_model_var
        noise = (r_gyro, r_accel)
        if _unchanging(gyro_cov) and _unchanging(accel_cov):
            self._noise_memo = (gyro_cov, accel_cov, noise)
        return noise

    def _parse_scalar(self, meas: Any, quantity: str):
        cfg = self._cfg
        stamp = getattr(meas, 'stamp_ns', None)
        if not _is_stamp(stamp):
            return f'bad stamp_ns {stamp!r}'
        try:
            value = float(getattr(meas, 'value', None))
        except (TypeError, ValueError):
            return 'value is not a number'
        if not math.isfinite(value):
            return 'value is not finite'
        limit = cfg.max_can_speed if quantity in SPEED_KINDS else cfg.max_can_angle
        if abs(value) > limit:
            return f'|{quantity}| {abs(value):.4g} beyond physical range {limit:.4g}'
        var = getattr(meas, 'variance', None)
        if var is None:
            var = self._scalar_var[quantity]
        else:
            try:
                var = float(var)
            except (TypeError, ValueError):
                return 'variance is not a number'
            if not math.isfinite(var) or var <= 0.0:
                return 'variance must be finite and > 0'
        return int(stamp), value, var

    # ------------------------------------------------------------------ filter internals
    def _clear(self) -> None:
        self._initialised = False
        self._stamp: Optional[int] = None
        self._last_imu: Optional[int] = None
        self._last_scalar: dict = {}
        self._consecutive = dict.fromkeys(_RECOVERY_STATES, 0)
        for k in GATED_INPUTS:
            self.counters[f'{k}_streak'] = 0
        self._adaptive: dict = {}           # running innovation mean/mean square per input
        self._stats_ready: Optional[tuple] = None     # _step_stats, once every statistic has started
        self._rate_psd_extra = np.zeros(3)  # angular-acceleration PSD from the motion (p, q, r)
        self._last_fy = math.nan
        self._ekf.x = np.zeros((N_STATES, 1))
        self._ekf.P = np.eye(N_STATES)

    def _initialise(self, stamp: int, gyro: np.ndarray, accel: np.ndarray,
                    r_gyro: np.ndarray) -> UpdateResult:
        cfg, g = self._cfg, self._g
        norm = float(np.linalg.norm(accel))
        if abs(norm - g) > cfg.init_accel_tolerance * g:
            self.counters['imu_init_deferred'] += 1
            return UpdateResult(False, 'not_initialised',
                                detail=f'|accel| {norm:.2f} m/s^2 too far from g to initialise')
        speed, speed_var = 0.0, cfg.initial_speed_std ** 2
        if self._last_speed is not None and abs(stamp - self._last_speed[0]) <= self._speed_age_ns:
            speed, speed_var = self._last_speed[1], self._last_speed[2]
        fx, fy, fz = (float(v) for v in accel)
        if cfg.model_centripetal:          # remove ω × v with the bias-free gyro
            fy -= speed * float(gyro[2])
            fz += speed * float(gyro[1])
        roll = math.atan2(fy, fz)
        pitch = math.atan2(-fx, math.hypot(fy, fz))
        x = np.zeros((N_STATES, 1))
        x[I_ROLL, 0], x[I_PITCH, 0] = roll, pitch
        x[I_P:I_R + 1, 0] = gyro           # biases start at 0: rate = reading
        x[I_V, 0] = speed
        bias_var = cfg.initial_gyro_bias_std ** 2
        P = np.zeros((N_STATES, N_STATES))
        P[I_ROLL, I_ROLL] = P[I_PITCH, I_PITCH] = cfg.initial_tilt_std ** 2
        for k in range(3):                 # p + b = reading: rate and bias anti-correlated
            i, j = I_P + k, I_BX + k
            P[i, i] = bias_var + r_gyro[k, k]
            P[j, j] = bias_var
            P[i, j] = P[j, i] = -bias_var
        P[I_V, I_V] = speed_var
        P[I_A, I_A] = cfg.long_accel_std ** 2
        P[I_S, I_S] = cfg.wheel_slip_std ** 2
        self._ekf.x = x
        self._ekf.P = P
        self._stamp = stamp
        self._last_imu = stamp
        self._last_scalar = {}
        self._consecutive = dict.fromkeys(_RECOVERY_STATES, 0)
        for k in GATED_INPUTS:
            self.counters[f'{k}_streak'] = 0
        self._initialised = True
        self.counters['initialised'] += 1
        return UpdateResult(True, 'initialised',
                            detail=f'roll {math.degrees(roll):.2f} deg, pitch '
                                   f'{math.degrees(pitch):.2f} deg from the accelerometer')

    def _time_reset(self, kind: str, stamp: int, gyro: np.ndarray, accel: np.ndarray,
                    r_gyro: np.ndarray, why: str) -> UpdateResult:
        self.counters['time_reset'] += 1
        self.counters[f'time_reset_{kind}'] += 1
        self._clear()
        if kind == 'backwards':
            self._last_speed = None        # from the old time line
        init = self._initialise(stamp, gyro, accel, r_gyro)
        self._last_fy = float(accel[1])
        note = 're-initialised from this sample' if init.accepted else init.detail
        return UpdateResult(False, 'time_reset', detail=f'{kind}: {why}; {note}')

    def _numerical_reset(self, why: str) -> UpdateResult:
        self.counters['numerical_reset'] += 1
        self._clear()
        return UpdateResult(False, 'numerical_reset', detail=why)

    def _healthy(self) -> bool:
        # one sum each: finite exactly when every element is (an inf or NaN carries through)
        if not self.reference_update:
            return kernel.all_finite(self._ekf.x, self._ekf.P)
        return math.isfinite(float(self._ekf.x.sum()) + float(self._ekf.P.sum()))

    def _predict(self, dt_total: float) -> None:
        steps = max(1, math.ceil(dt_total / self._cfg.max_predict_step_s - 1e-9))
        dt = dt_total / steps
        for _ in range(steps):
            self._predict_step(dt)

    def _predict_step(self, dt: float) -> None:
        # the model's transition and process noise are imu_step's (one definition of the model)
        ekf = self._ekf
        xn, F = imu_step.transition(ekf.x, dt, *self._predict_consts[1:4])
        Q = imu_step.process_noise(dt, self._step_psd, self._rate_psd_extra)
        if not self.reference_update:
            ekf.x = xn
            ekf.P = kernel.predict_covariance(ekf.P, F, Q, _VAR_CAP)
            return
        ekf.next_x = xn
        ekf.F = F
        ekf.Q = Q
        ekf.predict()
        P = ekf.P
        diag = np.diag(P)
        if np.any(diag > _VAR_CAP):
            s = np.sqrt(np.minimum(1.0, _VAR_CAP / np.maximum(diag, 1e-300)))
            P = P * s[:, None] * s[None, :]
        ekf.P = 0.5 * (P + P.T)

    def _gyro_model(self) -> tuple[np.ndarray, np.ndarray]:
        x = self._ekf.x
        hx = x[I_P:I_R + 1] + x[I_BX:I_BZ + 1]
        H = np.zeros((3, N_STATES))
        H[0, I_P] = H[1, I_Q] = H[2, I_R] = 1.0
        H[0, I_BX] = H[1, I_BY] = H[2, I_BZ] = 1.0
        return hx, H

    def _accel_model(self) -> tuple[np.ndarray, np.ndarray]:
        hx, H = imu_step.accel_model(self._ekf.x, *self._imu_consts[:2])
        return hx.reshape(3, 1), H

    def _adapt_accel_noise(self, y: np.ndarray, H: np.ndarray, R: np.ndarray,
                           dt: float) -> np.ndarray:
        """R of the accelerometer plus the vibration seen now (module docstring, adaptive noise).

        The exponential variance (time constant ``accel_adaptive_tau_s``) of the innovation per
        axis, each sample clipped at ``accel_adaptive_clip`` m/s^2, minus what the state
        uncertainty and R already explain, is added to R's diagonal. A variance, not a mean
        square: vibration is zero-mean and inflates R; a lasting disagreement (a wrong tilt, a
        sensor fault) is a mean and stays for the gate."""
        cfg = self._cfg
        return self._adapt_noise('accel', y, H, R, dt, cfg.accel_adaptive_tau_s, cfg.accel_adaptive_clip)

    def _adapt_rate_noise(self, y: np.ndarray, H: np.ndarray, R: np.ndarray, dt: float) -> None:
        """Angular-acceleration PSD from the motion (covariance matching on the gyro): the
        exponential variance (``rate_adaptive_tau_s``) of the gyro innovation per axis, each
        sample clipped at ``rate_adaptive_clip`` rad/s, less what R and the fixed process noise
        explain, divided by the step, is added to the rate PSDs of the next predictions. Calm
        driving keeps the small fixed PSDs (the filter smooths the gyro); a bump, a mud patch, a
        tip raise them for as long as the rates change that fast (the filter follows the gyro)."""
        tau = self._cfg.rate_adaptive_tau_s
        if tau <= 0.0 or dt <= 0.0:
            return
        clip = self._cfg.rate_adaptive_clip
        y1 = np.clip(y[:, 0], -clip, clip)
        alpha = min(1.0, dt / tau)
        stats = self._adaptive.get('rate')
        if stats is None:
            stats = self._adaptive['rate'] = [np.zeros(3), np.diag(R).copy()]
        m1, m2 = stats
        m1 += alpha * (y1 - m1)
        m2 += alpha * (y1 * y1 - m2)
        var = m2 - m1 ** 2
        explained = self._projected_variance(H) + np.diag(R) - self._rate_psd_extra * dt
        self._rate_psd_extra = np.maximum(var - explained, 0.0) / dt

    def _projected_variance(self, H: np.ndarray) -> np.ndarray:
        """diag(H P Hᵀ): the state's uncertainty seen by a measurement."""
        P = self._ekf.P
        return np.diag(H @ P @ H.T) if self.reference_update else kernel.projected_variance(P, H)

    def _adapt_noise(self, name: str, y: np.ndarray, H: np.ndarray, R: np.ndarray, dt: float,
                     tau: float, clip: float) -> np.ndarray:
        if tau <= 0.0:
            return R
        y1 = np.clip(y[:, 0], -clip, clip)
        alpha = min(1.0, max(dt, 0.0) / tau)
        stats = self._adaptive.get(name)
        if stats is None:
            stats = self._adaptive[name] = [np.zeros(3), np.diag(R).copy()]
        m1, m2 = stats
        m1 += alpha * (y1 - m1)
        m2 += alpha * (y1 * y1 - m2)
        var = m2 - m1 ** 2
        explained = self._projected_variance(H) + R.diagonal()
        extra = np.maximum(var - explained, 0.0)
        return R + np.diag(extra)

    def _scalar_model(self, quantity: str, var: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(h(x), H, R) of one CAN value (see the module docstring, CAN measurement models)."""
        value, h, r = imu_step.scalar_model(self._ekf.x, _SCALAR_KIND[quantity], float(var), *self._can_consts[:4],
                                            _MIN_COS_PITCH, *self._can_consts[4:])
        return np.array([[value]]), h, r

    def _gate(self, name: str, y: np.ndarray, H: np.ndarray,
              R: np.ndarray, states: Optional[tuple] = None) -> tuple[bool, float, str]:
        """NIS gate of innovation ``y``; returns (fuse it, nis, note).  Counts rejections.
        P·Hᵀ, S and S⁻¹ are kept (``self._innov[name]``) for the update that follows."""
        if self.reference_update:
            PHT = self._ekf.P @ H.T
            S = H @ PHT + R
            S_inv = np.linalg.inv(S)
            nis = float((y.T @ S_inv @ y)[0, 0])
        else:
            PHT, S, S_inv, nis = kernel.innovation(self._ekf.P, H, R, y)
        self._innov[name] = (PHT, S, S_inv)
        if not math.isfinite(nis):
            raise FloatingPointError(f'{name}: NIS not finite')
        self._nis_sum[name] += nis
        self._nis_count[name] += 1
        threshold = self._gate_nis[y.shape[0]]
        c = self.counters
        if nis <= threshold:
            self._consecutive[name] = 0
            c[f'{name}_streak'] = 0
            return True, nis, ''
        limit = self._recovery[name]
        if limit == 0 or self._consecutive[name] < limit:
            self._consecutive[name] += 1
            c[f'{name}_streak'] = self._consecutive[name]
            c[f'{name}_max_streak'] = max(c[f'{name}_max_streak'], self._consecutive[name])
            c[f'{name}_rejected'] += 1
            return False, nis, f'{name} gated (NIS {nis:.1f} > {threshold:.1f})'
        if y.shape[0] == 1:
            self._inflate_to_admit(states or _RECOVERY_STATES[name], y, H, R, threshold, S)
        elif name == 'gyro':
            self._scale_to_admit(_RECOVERY_STATES[name], y, H, R, threshold)
        else:
            self._inflate(_RECOVERY_STATES[name])
        self._innov.clear()                # P changed: the update needs the new S
        PHT = self._ekf.P @ H.T
        S = H @ PHT + R
        self._innov[name] = (PHT, S, np.linalg.inv(S))
        self._consecutive[name] = 0
        c[f'{name}_streak'] = 0
        c[f'{name}_gate_recovered'] += 1
        return True, nis, f'{name} gate recovery after {limit} rejections'

    def _apply(self, z: np.ndarray, hx: np.ndarray, H: np.ndarray, R: np.ndarray,
               innov: Optional[tuple] = None) -> None:
        """filterpy's EKF update (Joseph form) with a precomputed linearisation. With ``innov``
        = (P·Hᵀ, S, S⁻¹) of the gate, the same equations (K = P·Hᵀ·S⁻¹, x += K·y,
        P = (I−KH)·P·(I−KH)ᵀ + K·R·Kᵀ) without computing S again; ``reference_update`` runs
        filterpy's own (test/test_filter_update.py: equal within 1e-9)."""
        ekf = self._ekf
        if innov is None or self.reference_update:
            ekf.update(z, HJacobian=lambda _x: H, Hx=lambda _x: hx, R=R)
            return
        PHT, _S, S_inv = innov
        ekf.x, ekf.P = kernel.joseph_update(ekf.x, ekf.P, PHT, S_inv, H, R, z - hx)

    def _inflate_to_admit(self, states: tuple, y: np.ndarray, H: np.ndarray, R: np.ndarray,
                          threshold: float, S: np.ndarray) -> None:
        """Grow the variance of ``states`` just enough that this scalar innovation passes the
        gate (covariance matching: ``S' = y^2 / threshold``): one state is decorrelated and given
        that variance; several are scaled together (congruence, correlations kept)."""
        target = float(y[0, 0] ** 2) / threshold
        if target <= float(S[0, 0]):
            return
        P = self._ekf.P
        mask = np.zeros(N_STATES)
        mask[list(states)] = 1.0
        u = H[0] * mask                             # part of H on the inflated states
        w = H[0] - u
        a, b = float(u @ P @ u), 2.0 * float(u @ P @ w)
        c = float(w @ P @ w) + float(R[0, 0]) - target
        if a <= 1e-300:
            self._inflate(states)
            return
        if len(states) == 1:
            # one state: decorrelate it and give it the variance that makes S = target, so the
            # update moves that state alone (a re-admitted wheel speed opens the slip, not v)
            i = states[0]
            var = (target - float(w @ P @ w) - float(R[0, 0])) / float(H[0, i]) ** 2
            P = P.copy()
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = max(var, float(self._ekf.P[i, i]))
            self._ekf.P = P
            return
        # S(k) = a k^2 + b k + (c + target) with P -> D P D, D = k on ``states``: solve S = target
        k = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
        k = max(k, 1.0)
        s = np.ones(N_STATES)
        for i in states:
            s[i] = k
        self._ekf.P = P * s[:, None] * s[None, :]

    def _scale_to_admit(self, states: tuple, y: np.ndarray, H: np.ndarray, R: np.ndarray,
                        threshold: float) -> None:
        """Scale the covariance of ``states`` by the least k >= 1 (congruence, correlations
        kept) with which this vector innovation passes the gate (covariance matching): a rate
        step larger than the motion's noise so far is taken as it is, without re-initialising
        the rates. Re-initialises them (``_inflate``) only if no k up to 1e6 is enough."""
        P = self._ekf.P
        s = np.ones(N_STATES)

        def excess(log_k: float) -> float:
            s[list(states)] = math.exp(log_k)
            S = H @ (P * s[:, None] * s[None, :]) @ H.T + R
            return float((y.T @ np.linalg.solve(S, y))[0, 0]) - threshold

        top = math.log(1e3)                 # k up to 1e3: the variance up to 1e6 times
        if excess(top) > 0.0:
            self._inflate(states)
            return
        log_k = brentq(excess, 0.0, top, xtol=1e-3)
        s[:] = 1.0
        s[list(states)] = math.exp(log_k) * 1.001   # just inside the gate
        self._ekf.P = P * s[:, None] * s[None, :]

    def _inflate(self, states: tuple) -> None:
        """Re-initialise the uncertainty of ``states`` (decorrelated; P stays PSD)."""
        self._innov.clear()                # computed with the old P
        P = self._ekf.P.copy()
        for i in states:
            var = max(P[i, i], _RECOVERY_STD[i] ** 2)
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = var
        self._ekf.P = P
