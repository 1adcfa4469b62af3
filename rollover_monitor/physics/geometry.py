"""Planar geometry of a lateral rollover on a constant slope (thesis chapter 5, Fig. 5.1).

World frame of the cross-section: X horizontal, Y up; the slope surface rises towards +X,
so "downhill" points to -X. Body frame: Table 6.1 (origin at the lower outer wheel edge
P1, x inward, y up). The body orientation phi is the angle (rad, counter-clockwise) from
the body frame to the world frame, i.e. the roll angle towards the downhill side measured
from upright on flat ground: upright on the slope is phi = slope, and rolling downhill
increases phi.

All functions broadcast over numpy arrays of slopes and angles. Vectors are (x, y) pairs of
arrays, so a sweep over thousands of scenarios is one call.
"""
from __future__ import annotations

import numpy as np


def rotate(vec, phi):
    """Rotate the body vector `vec` = (x, y) by phi (counter-clockwise)."""
    c, s = np.cos(phi), np.sin(phi)
    return c * vec[0] - s * vec[1], s * vec[0] + c * vec[1]


def cross(a, b):
    """z component of the planar cross product a x b."""
    return a[0] * b[1] - a[1] * b[0]


def ground_normal(slope):
    """Unit normal of the slope surface, pointing out of the ground."""
    return -np.sin(slope), np.cos(slope)


def downhill(slope):
    """Unit vector along the slope surface, pointing downhill."""
    return -np.cos(slope), -np.sin(slope)


def contact_angle(slope, pivot, nxt):
    """Orientation phi at which body point `nxt` reaches the ground while rotating about `pivot`.

    The segment pivot -> nxt then lies along the slope, pointing downhill
    (its world angle equals pi + slope).
    """
    d = np.asarray(nxt, float) - np.asarray(pivot, float)
    return np.pi + slope - np.arctan2(d[1], d[0])


def top_angle(pivot, cm):
    """Orientation phi at which the cm stands vertically above `pivot` (unstable equilibrium)."""
    c = np.asarray(cm, float) - np.asarray(pivot, float)
    return np.pi / 2 - np.arctan2(c[1], c[0])


class ContactChain:
    """World positions of the successive pivots P1, P2, P3 on a slope.

    P1 is the world origin (on the slope surface). Each next pivot is where the segment
    from the previous pivot lies on the ground at its contact angle.
    """

    def __init__(self, points, cm, slope):
        self.points = [np.asarray(p, float) for p in points]
        self.cm = np.asarray(cm, float)
        self.slope = np.asarray(slope, float)
        self.contact = []   # phi at which pivot k+1 touches: len = n - 1
        self.pivot_world = [(np.zeros_like(self.slope), np.zeros_like(self.slope))]
        for k in range(len(self.points) - 1):
            phi_c = contact_angle(self.slope, self.points[k], self.points[k + 1])
            self.contact.append(phi_c)
            d = rotate(self.points[k + 1] - self.points[k], phi_c)
            pw = self.pivot_world[k]
            self.pivot_world.append((pw[0] + d[0], pw[1] + d[1]))

    def cm_arm(self, k, phi):
        """World vector from pivot k to the cm at orientation phi."""
        return rotate(self.cm - self.points[k], phi)

    def cm_height(self, k, phi):
        """World height Y of the cm while rotating about pivot k."""
        return self.pivot_world[k][1] + self.cm_arm(k, phi)[1]

    def top(self, k):
        """Orientation at which the cm is above pivot k."""
        return top_angle(self.points[k], self.cm) + np.zeros_like(self.slope)
