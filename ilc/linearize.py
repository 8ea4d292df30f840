"""The actuated arm linearized about an operating point: the linear plant the identification sees.

About a rest point q0 held by the command u0 (the gravity torque in volts, zero for the
balanced default arm), the actuator-level arm of :mod:`ilc.actuated_arm`,

    (M(q) + J_r) q'' + C(q, q') q' + (B_m + B_l) q' + G(q) = K_u V,

has the linearization x' = A x + B v, y = C x with x = (q - q0, q') in rad and rad/s,
v = V - u0 in volts and y the joint angles in degrees (the units of the experiment records).
The Jacobians are taken numerically, by central differences of the model's own right-hand
side (:meth:`ActuatedArm.derivative`), so that they follow whatever the model contains; each
is computed with two step sizes and refused if they disagree (a model that is not smooth at
the point). Analytically, at rest the Coriolis terms vanish and A = [[0, I], [-M^-1 dG/dq,
-M^-1 B]], B = [[0], [M^-1 K_u]], with M = M(q0) + J_r; the tests check that.

The default operating point is the middle of the task of sec. 6.2: the joint angles that put
the tool at the centre (0.5, 0) m of the circle the arm tracks (:func:`circle_midpoint`).
"""

from __future__ import annotations

import math

import control
import numpy as np

from ilcbase.errors import ConfigError, ModelError

from ._checks import check_choice
from .actuated_arm import ActuatedArm
from .dynamics import gravity_vector
from .kinematics import ELBOWS, inverse_kinematics

__all__ = ["circle_midpoint", "equilibrium_command", "linearize", "CIRCLE_CENTER"]

CIRCLE_CENTER = (0.5, 0.0)  # m, the circle of sec. 6.2 (ilc.trajectory.circle's default centre)
# Central differences with steps h and 2h must agree to this, relative to the Jacobian's scale;
# for a smooth model their difference is O(h^2) ~ 1e-10.
_JACOBIAN_RTOL = 1e-6


def circle_midpoint(model: ActuatedArm | None = None, *, center=CIRCLE_CENTER, elbow: str = "up") -> np.ndarray:
    """Joint angles (deg) that put the tool at the centre of the circle of sec. 6.2.

    Parameters
    ----------
    model : ActuatedArm, optional
        The arm whose joint distances a1, a2 are used (default arm: (47.16, -113.58) deg).
    center : (float, float)
        The Cartesian point (m).
    elbow : {"up", "down"}
    """
    model = model or ActuatedArm()
    check_choice(elbow, "elbow", ELBOWS)
    return inverse_kinematics(center[0], center[1], model.arm.a1, model.arm.a2, elbow=elbow)[0]


def equilibrium_command(model: ActuatedArm, q) -> np.ndarray:
    """The command (V) that holds the arm at rest at the angles ``q`` (deg): K_u^-1 G(q)."""
    q = _angles(q)
    return gravity_vector(np.radians(q), model.arm) / model.gains


def linearize(model: ActuatedArm | None = None, q=None, *, elbow: str = "up") -> control.StateSpace:
    """The arm linearized about rest at the joint angles ``q``: volts in, joint angles (deg) out.

    Parameters
    ----------
    model : ActuatedArm, optional
        Default: :class:`ActuatedArm` with its documented defaults.
    q : array_like, shape (2,), optional
        Operating point (deg); default :func:`circle_midpoint` of ``model`` with ``elbow``.
    elbow : {"up", "down"}
        Elbow of the default operating point.

    Returns
    -------
    StateSpace
        Continuous, 4 states (q1 - q01, q2 - q02 in rad, q1', q2' in rad/s), inputs V1 - u01,
        V2 - u02 (V), outputs q1, q2 (deg, deviations from q0).
    """
    model = model or ActuatedArm()
    if not isinstance(model, ActuatedArm):
        raise ConfigError(f"'model': {type(model).__name__}; expected an ActuatedArm")
    q0 = circle_midpoint(model, elbow=elbow) if q is None else _angles(q)
    x0 = np.r_[np.radians(q0), 0.0, 0.0]
    u0 = equilibrium_command(model, q0)
    A = _jacobian(lambda x: model.derivative(0.0, x, u0), x0, "state")
    B = _jacobian(lambda u: model.derivative(0.0, x0, u), u0, "command")
    C = np.hstack([np.eye(2) * (180.0 / math.pi), np.zeros((2, 2))])
    return control.ss(A, B, C, np.zeros((2, 2)), inputs=["V1", "V2"], outputs=["q1", "q2"],
                      states=["q1", "q2", "q1_dot", "q2_dot"], name="arm linearization")


def _jacobian(f, z0: np.ndarray, what: str) -> np.ndarray:
    """d f / d z at z0 by central differences, checked against the same with twice the step."""
    f0 = np.asarray(f(z0), float)
    J = np.empty((f0.size, z0.size))
    J2 = np.empty_like(J)
    for j in range(z0.size):
        h = np.finfo(float).eps ** (1.0 / 3.0) * max(1.0, abs(z0[j]))
        for out, step in ((J, h), (J2, 2.0 * h)):
            e = np.zeros(z0.size)
            e[j] = step
            out[:, j] = (np.asarray(f(z0 + e), float) - np.asarray(f(z0 - e), float)) / (2.0 * step)
    scale = max(float(np.max(np.abs(J))), 1e-300)
    change = float(np.max(np.abs(J - J2))) / scale
    if change > _JACOBIAN_RTOL:
        raise ModelError(f"linearize: the {what} Jacobian changes with the difference step by {change:.1e} "
                         "relative; the model is not smooth at the operating point")
    return J


def _angles(q) -> np.ndarray:
    q = np.asarray(q, dtype=float).ravel()
    if q.size != 2 or not np.all(np.isfinite(q)):
        raise ConfigError(f"'q': {q.tolist()!r}; expected two finite joint angles in degrees")
    return q
