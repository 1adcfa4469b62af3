"""Motion of the machine from the IMU under the planar assumption (thesis eq. 4.1-4.4).

The thesis obtains the cm displacement, velocity and angular velocity frame by frame from a
video (eq. 4.1-4.3) and the kinetic energy as KE = 1/2 I_cm w^2 + 1/2 m v_cm^2 (eq. 4.4). With
an IMU the roll rate w is measured directly by the gyro, and while the body rotates about a
fixed ground contact P_k (phases B, D, F) the cm moves on a circle, v_cm = w |cm - P_k|, so
eq. 4.4 becomes KE = 1/2 (I_cm + m |cm - P_k|^2) w^2 = 1/2 I_k w^2 (parallel axes, eq. 2.11).
The roll angle is the still tilt from the accelerometer (gravity) plus the integrated rate.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid


def tilt_from_gravity(acc_mean, direction: int) -> float:
    """Planar roll angle phi (rad, towards the downhill side, from upright) of a machine at rest.

    REP-145: at rest the accelerometer reads +g along the body's up axis, so the REP-103 roll
    is atan2(f_y, f_z); a roll onto the left side (direction -1) is a negative REP-103 roll.
    """
    return float(direction * np.arctan2(acc_mean[1], acc_mean[2]))


def roll_angle(t, omega, phi0, i0=0) -> np.ndarray:
    """phi(t) = phi0 at sample i0 plus the integrated roll rate (trapezoidal rule)."""
    phi = cumulative_trapezoid(omega, t, initial=0.0)
    return phi0 + phi - phi[i0]


def kinetic_energy(omega, pivot_inertia) -> np.ndarray:
    """Eq. 4.4 for rotation about a ground contact: 1/2 I_k w^2 with I_k = I_cm + m |cm - P_k|^2."""
    return 0.5 * np.asarray(pivot_inertia) * np.asarray(omega) ** 2
