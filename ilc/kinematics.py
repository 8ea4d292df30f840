"""Kinematics of the 2-DOF planar manipulator (thesis sec. 2.2-2.3, app. B).

Joint angles are in degrees (the toolkit's convention) unless ``degrees=False``; lengths in
metres. a1, a2 are the DH link lengths, i.e. the joint-to-joint distances, which on the rig
differ from the bar lengths (0.74 m, 0.475 m): with a1, a2 equal to the bars the inner
workspace radius |a1 - a2| = 0.265 m exceeds the 0.2 m by which the thesis's circle
(centre (0.5, 0), radius 0.3) approaches the base.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcbase.errors import ConfigError, DataError

from ._checks import check_choice

__all__ = ["ELBOWS", "Workspace", "dh_transform", "forward_kinematics", "end_effector", "inverse_kinematics",
           "jacobian"]

ELBOWS = ("up", "down")


@dataclass(frozen=True)
class Workspace:
    """The annulus an arm with joint distances a1, a2 reaches: inner <= r <= outer."""

    a1: float
    a2: float

    @property
    def inner(self) -> float:
        return abs(self.a1 - self.a2)

    @property
    def outer(self) -> float:
        return self.a1 + self.a2


def dh_transform(theta, d: float, a: float, alpha: float) -> np.ndarray:
    """A_i = Rot_{z,theta} Trans_{z,d} Trans_{x,a} Rot_{x,alpha}, thesis (B.1); angles in rad.

    ``theta`` may be an array; the result then has shape theta.shape + (4, 4).
    """
    theta = np.asarray(theta, float)
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    A = np.zeros(theta.shape + (4, 4))
    A[..., 0, :] = np.stack([c, -s * ca, s * sa, a * c], axis=-1)
    A[..., 1, :] = np.stack([s, c * ca, -c * sa, a * s], axis=-1)
    A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, d
    A[..., 3, 3] = 1.0
    return A


def forward_kinematics(q, a1: float, a2: float, *, degrees: bool = True) -> np.ndarray:
    """T_0^2 = A_1 A_2 of the link table of sec. 2.2 (d = alpha = 0), shape q.shape[:-1] + (4, 4)."""
    q = _angles(q, degrees)
    return dh_transform(q[..., 0], 0.0, a1, 0.0) @ dh_transform(q[..., 1], 0.0, a2, 0.0)


def end_effector(q, a1: float, a2: float, *, degrees: bool = True) -> np.ndarray:
    """(x, y) of the end effector, the first two entries of T_0^2's last column, shape q.shape[:-1] + (2,).

    In closed form, x = a1 cos q1 + a2 cos(q1 + q2), y = a1 sin q1 + a2 sin(q1 + q2) (thesis
    sec. 2.2): the product of the 4x4 DH matrices gives the same numbers to rounding, but
    building them per sample was 30 % of a compiled adaptive ILC run.
    """
    q = _angles(q, degrees)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    xy = np.empty(q.shape)
    xy[..., 0] = a1 * np.cos(q1) + a2 * np.cos(q12)
    xy[..., 1] = a1 * np.sin(q1) + a2 * np.sin(q12)
    return xy


def inverse_kinematics(x, y, a1: float, a2: float, *, elbow: str = "up", degrees: bool = True) -> np.ndarray:
    """Joint angles (q1, q2) that put the end effector at (x, y), shape (N, 2).

    cos q2 = (x^2 + y^2 - a1^2 - a2^2) / (2 a1 a2); elbow "up" takes q2 < 0, "down" q2 > 0
    (Spong & Vidyasagar's convention); q1 = atan2(y, x) - atan2(a2 sin q2, a1 + a2 cos q2).
    Angles are unwrapped along the path, so a continuous path gives continuous joints.

    Raises
    ------
    DataError
        Naming the first sample outside the workspace annulus, its point and the radii.
    """
    check_choice(elbow, "elbow", ELBOWS)
    if not (a1 > 0 and a2 > 0):
        raise ConfigError(f"joint distances a1 = {a1!r}, a2 = {a2!r}: expected positive lengths in m")
    x, y = np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float))
    r = np.hypot(x, y)
    ws = Workspace(a1, a2)
    outside = np.flatnonzero((r < ws.inner * (1 - 1e-12)) | (r > ws.outer * (1 + 1e-12)))
    if outside.size:
        i = outside[0]
        raise DataError(
            f"inverse kinematics: sample {i}, point ({x[i]:.6g}, {y[i]:.6g}) m at distance {r[i]:.6g} m from the "
            f"base, is outside the workspace {ws.inner:.6g} m <= r <= {ws.outer:.6g} m of joint distances "
            f"a1 = {a1:g} m, a2 = {a2:g} m ({outside.size} of {r.size} samples unreachable)"
        )
    c2 = np.clip((r**2 - a1**2 - a2**2) / (2 * a1 * a2), -1.0, 1.0)
    q2 = np.arctan2((-1.0 if elbow == "up" else 1.0) * np.sqrt(1.0 - c2**2), c2)
    q1 = np.arctan2(y, x) - np.arctan2(a2 * np.sin(q2), a1 + a2 * np.cos(q2))
    q = np.unwrap(np.stack([q1, q2], axis=-1), axis=0)
    return np.degrees(q) if degrees else q


def jacobian(q, a1: float, a2: float, *, degrees: bool = True) -> np.ndarray:
    """d(x, y)/d(q1, q2) in m/rad, shape q.shape[:-1] + (2, 2)."""
    q = _angles(q, degrees)
    s1, c1 = np.sin(q[..., 0]), np.cos(q[..., 0])
    s12, c12 = np.sin(q[..., 0] + q[..., 1]), np.cos(q[..., 0] + q[..., 1])
    J = np.empty(q.shape[:-1] + (2, 2))
    J[..., 0, 0], J[..., 0, 1] = -a1 * s1 - a2 * s12, -a2 * s12
    J[..., 1, 0], J[..., 1, 1] = a1 * c1 + a2 * c12, a2 * c12
    return J


def _angles(q, degrees: bool) -> np.ndarray:
    q = np.asarray(q, float)
    if q.shape[-1:] != (2,):
        raise DataError(f"'q': expected joint angles with a last axis of 2 (q1, q2), got shape {q.shape}")
    return np.radians(q) if degrees else q
