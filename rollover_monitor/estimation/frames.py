"""REP-103 frame helpers: mount rotation, gravity in the body frame, Euler-rate kinematics.

Conventions (derived here once; the filter and its docs refer to this module)
----------------------------------------------------------------------------
* Frames: world ENU-like (z up), base/body REP-103 (x forward, y left, z up).
* Attitude: ZYX Euler angles, ``R_world_base = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` with the
  right-handed elementary rotations below.  A vector ``v_b`` in the base frame is
  ``R @ v_b`` in the world.
* Positive roll φ (right hand about +x, forward): +y (left) turns towards +z, so the *left*
  side goes up and the *right side goes down* (REP-103).  Positive pitch θ (right hand about
  +y, left): +z turns towards +x, so +x turns towards -z: the *nose goes down*.
* Specific force (REP-145): ``f = a - g_vec`` with ``g_vec = (0, 0, -g)`` in the world; at rest
  ``f_world = (0, 0, +g)``.  In the body::

      f_b = R^T (0, 0, g) = g * (R[2,0], R[2,1], R[2,2]) = g * (-sinθ, sinφ·cosθ, cosφ·cosθ)

  Worked check: rolled +10° at rest, the body y axis points 10° above the horizon, so the
  "up" reaction of the support has a component +g·sin10° = +1.703 m/s² on y, and
  g·cos10° = 9.658 m/s² on z.  Pitched +5° (nose down), +x points below the horizon, so
  f_x = -g·sin5° = -0.855 m/s².
* Tilt from a specific force at rest: ``roll = atan2(f_y, f_z)``,
  ``pitch = atan2(-f_x, hypot(f_y, f_z))`` (inverse of the line above for |θ| < 90°).
* Moving body, velocity ``(v, 0, 0)`` along body x, body rates ``ω = (p, q, r)``: the body
  acceleration is ``(v̇, 0, 0) + ω × (v, 0, 0) = (v̇, r·v, -q·v)``.  Turning left (r > 0) at
  v > 0 the centripetal acceleration is +y (towards the centre, on the left): it adds
  ``+v·r`` to f_y, i.e. it looks exactly like a *positive* roll if it is not modelled.
* Euler-rate kinematics (ZYX): ``φ̇ = p + tanθ·(q·sinφ + r·cosφ)``, ``θ̇ = q·cosφ - r·sinφ``.

Mount rotation
--------------
``R_base_imu`` maps IMU-frame vectors into the base frame: ``v_base = R_base_imu @ v_imu``,
covariances ``C_base = R C_imu R^T``.  It is given either as a 3x3 matrix or as URDF/tf2
fixed-axis roll, pitch, yaw of the IMU in the base frame (``Rz(yaw) @ Ry(pitch) @ Rx(roll)``,
the same order as ``<origin rpy="...">``).  Examples: IMU x pointing to the base's left:
yaw = +90°; IMU mounted upside down (z down, x still forward): roll = 180°.
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import numpy as np

from rollover_monitor.estimation.errors import ConfigError

#: tolerance of the orthonormality check of a mount matrix
ROTATION_TOLERANCE = 1e-6


def rot_x(angle: float) -> np.ndarray:
    """Right-handed rotation about x by ``angle`` rad (positive: +y towards +z)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Right-handed rotation about y by ``angle`` rad (positive: +z towards +x)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Right-handed rotation about z by ``angle`` rad (positive: +x towards +y)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)``: URDF/tf2 fixed-axis rpy, also ZYX Euler attitude."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def matrix_to_rpy(rot: np.ndarray) -> tuple[float, float, float]:
    """Inverse of ``rpy_to_matrix`` (pitch in [-90°, 90°])."""
    rot = np.asarray(rot, dtype=float)
    pitch = math.asin(max(-1.0, min(1.0, -rot[2, 0])))
    roll = math.atan2(rot[2, 1], rot[2, 2])
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    return roll, pitch, yaw


def check_rotation(matrix: Any, *, field: str = 'mount_matrix') -> np.ndarray:
    """Return ``matrix`` as a 3x3 float array if it is a proper rotation, else ``ConfigError``."""
    try:
        rot = np.array(matrix, dtype=float).reshape(3, 3)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'not a 3x3 numeric matrix ({exc})', field=field) from None
    if not np.all(np.isfinite(rot)):
        raise ConfigError('contains NaN or inf', field=field)
    if not np.allclose(rot @ rot.T, np.eye(3), atol=ROTATION_TOLERANCE):
        raise ConfigError('is not orthonormal (R @ R.T != I)', field=field)
    if np.linalg.det(rot) < 0.0:
        raise ConfigError('is a reflection (det = -1), not a rotation', field=field)
    return rot


def mount_matrix(rpy: Sequence[float] = (0.0, 0.0, 0.0),
                 matrix: Optional[Any] = None) -> np.ndarray:
    """``R_base_imu`` from a 3x3 ``matrix`` (if given) or from ``rpy`` (rad)."""
    if matrix is not None:
        return check_rotation(matrix)
    try:
        roll, pitch, yaw = (float(a) for a in rpy)
    except (TypeError, ValueError):
        raise ConfigError('needs three angles (roll, pitch, yaw) in rad',
                          field='mount_rpy') from None
    if not all(math.isfinite(a) for a in (roll, pitch, yaw)):
        raise ConfigError('contains NaN or inf', field='mount_rpy')
    return rpy_to_matrix(roll, pitch, yaw)


def rotate_covariance(rot: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``rot @ cov @ rot.T``: a covariance expressed in the rotated frame."""
    return rot @ cov @ rot.T


def gravity_specific_force(roll: float, pitch: float, g: float) -> np.ndarray:
    """Specific force at rest in the body frame: ``g·(-sinθ, sinφ·cosθ, cosφ·cosθ)``."""
    cp = math.cos(pitch)
    return np.array([-g * math.sin(pitch), g * math.sin(roll) * cp, g * math.cos(roll) * cp])


def tilt_from_specific_force(force: Sequence[float]) -> tuple[float, float]:
    """(roll, pitch) in rad of a body at rest reading specific force ``force`` (REP-145)."""
    fx, fy, fz = (float(v) for v in force)
    return math.atan2(fy, fz), math.atan2(-fx, math.hypot(fy, fz))


def euler_rates(roll: float, pitch: float, rates: Sequence[float]) -> tuple[float, float]:
    """(φ̇, θ̇) from body rates (p, q, r): ZYX Euler kinematics."""
    p, q, r = (float(v) for v in rates)
    sr, cr = math.sin(roll), math.cos(roll)
    return p + math.tan(pitch) * (q * sr + r * cr), q * cr - r * sr
