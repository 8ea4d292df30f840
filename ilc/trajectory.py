"""Reference trajectories of the thesis's simulations and experiments.

- the robust ILC reference y_d = 100 sin(0.1571 t), t in [0, 20 s] (sec. 5.5);
- the adaptive ILC circle x = 0.5 + 0.3 cos(w t), y = 0.3 sin(w t), w = 2 pi / T, T = 20 s
  (sec. 6.2), with joint references from inverse kinematics and exact derivatives
  (q' = J^-1 p', q'' = J^-1 (p'' - J' q')) instead of numerical ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcbase.errors import ConfigError

from ._checks import check_dt
from .kinematics import inverse_kinematics, jacobian

__all__ = ["CartesianPath", "JointReference", "sine_reference", "circle", "joint_reference"]


@dataclass(frozen=True)
class CartesianPath:
    """End-effector path p(t) with its derivatives, m, m/s, m/s^2; arrays of shape (N, 2)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class JointReference:
    """Joint reference q_d(t) in degrees with derivatives in deg/s, deg/s^2; shape (N, 2)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def sine_reference(amplitude: float = 100.0, omega: float = 0.1571, duration: float = 20.0,
                   dt: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """(t, y_d) with y_d = amplitude sin(omega t), t = 0, dt, .., duration (sec. 5.5)."""
    t = _time(duration, dt)
    return t, amplitude * np.sin(omega * t)


def circle(center=(0.5, 0.0), radius: float = 0.3, period: float = 20.0, dt: float = 0.004) -> CartesianPath:
    """The circle of sec. 6.2, once around in ``period`` seconds starting at angle 0."""
    if not radius > 0 or not period > 0:
        raise ConfigError(f"circle: radius = {radius!r} m and period = {period!r} s must be positive")
    t = _time(period, dt)
    w = 2 * np.pi / period
    c, s = np.cos(w * t), np.sin(w * t)
    return CartesianPath(
        t=t,
        position=np.stack([center[0] + radius * c, center[1] + radius * s], axis=1),
        velocity=radius * w * np.stack([-s, c], axis=1),
        acceleration=-radius * w**2 * np.stack([c, s], axis=1),
    )


def joint_reference(path: CartesianPath, a1: float, a2: float, *, elbow: str = "up") -> JointReference:
    """Joint angles, velocities and accelerations (degrees) that follow ``path``."""
    q = inverse_kinematics(path.position[:, 0], path.position[:, 1], a1, a2, elbow=elbow, degrees=False)
    J = jacobian(q, a1, a2, degrees=False)
    qd = np.linalg.solve(J, path.velocity[..., None])[..., 0]
    w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    jdot_qd = np.stack([-a1 * np.cos(q1) * w1**2 - a2 * np.cos(q12) * w12**2,
                        -a1 * np.sin(q1) * w1**2 - a2 * np.sin(q12) * w12**2], axis=1)
    qdd = np.linalg.solve(J, (path.acceleration - jdot_qd)[..., None])[..., 0]
    return JointReference(path.t, np.degrees(q), np.degrees(qd), np.degrees(qdd))


def _time(duration: float, dt: float) -> np.ndarray:
    dt = check_dt(dt)
    if not duration > 0:
        raise ConfigError(f"'duration' = {duration!r}: expected a positive trial length in s")
    return np.arange(int(round(duration / dt)) + 1) * dt
