"""The actuator-level 2-DOF arm: command volts in, joint angles out (thesis ch. 2 and 3).

Each joint is driven through its motor and gear (:mod:`ilc.motor`), so the arm of (2.34) seen
from the DAC is

    (M(q) + J_r) q'' + C(q, q') q' + (B_m + B_l) q' + G(q) = K_u V,

J_r = diag(eta^2 I_m), B_m = diag(eta^2 (b_m + K_m K_b / R_A)), B_l the joints' own viscous
friction, K_u = diag(eta K_m gain / R_A). This is where the thesis's adaptive-ILC gains, in
volts per degree, mean something. For a single joint with the other fixed it reduces to the
motor model (2.9) with the link's inertia as load.

Integration: classical Runge-Kutta (RK4) with fixed substeps inside each held control
period, with a closed-form 2 x 2 inverse. Two implementations of the same arithmetic: plain
Python floats here (:meth:`ActuatedArm.stepper`, the reference; several times faster per step
than small numpy arrays), and the compiled kernel :func:`ilc._kernels.arm_step` for loops
that run millions of steps. Both read the arm from one flat vector,
:meth:`ActuatedArm.parameter_vector` (layout :data:`PARAMETER_LAYOUT`), so that parameter
sets are data, not code: a compiled kernel serves every arm without recompiling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ilcbase.errors import ConfigError

from .dynamics import ArmParameters, _lumped, coriolis_matrix, gravity_vector, inertia_matrix
from .motor import MotorParameters

__all__ = ["ActuatedArm", "PARAMETER_LAYOUT"]

# Entries of ActuatedArm.parameter_vector(), in order (SI units): M(q) + J_r = [[p1 + 2 p2 cos q2
# + j1, p3 + p2 cos q2], [., p3 + j2]] with p1..p3 of dynamics._lumped and J_r = diag(j1, j2);
# k = K_u (N m/V), b = B_m + B_l (N m s/rad); gravity torques g1 cos q1 + g2 cos(q1 + q2) and
# g2 cos(q1 + q2).
PARAMETER_LAYOUT = ("p1", "p2", "p3", "j1", "j2", "k1", "k2", "b1", "b2", "g1", "g2")


@dataclass(frozen=True)
class ActuatedArm:
    """Arm, motors and joint friction.

    Attributes
    ----------
    arm : ArmParameters
        Link parameters (default :meth:`ArmParameters.default`).
    motors : tuple of two MotorParameters
        Joint 1 and joint 2 drives (default: GM9434, eta = 16.91, gain 2.4).
    joint_damping : tuple of two floats
        Viscous friction of the joints themselves, N m s/rad (default 0: not documented).
    """

    arm: ArmParameters = field(default_factory=ArmParameters.default)
    motors: tuple = field(default_factory=lambda: (MotorParameters(), MotorParameters()))
    joint_damping: tuple = (0.0, 0.0)

    def __post_init__(self):
        if len(self.motors) != 2 or not all(isinstance(m, MotorParameters) for m in self.motors):
            raise ConfigError("'motors': expected two MotorParameters, one per joint")
        if len(self.joint_damping) != 2 or min(self.joint_damping) < 0:
            raise ConfigError(f"'joint_damping' = {self.joint_damping!r}: expected two values >= 0 N m s/rad")

    @property
    def gains(self) -> np.ndarray:
        """K_u, N m per command volt, per joint."""
        return np.array([m.torque_per_volt for m in self.motors])

    @property
    def damping(self) -> np.ndarray:
        """B_m + B_l, N m s/rad, per joint."""
        return np.array([m.damping + b for m, b in zip(self.motors, self.joint_damping)])

    @property
    def reflected_inertia(self) -> np.ndarray:
        return np.array([m.reflected_inertia for m in self.motors])

    def inertia(self, q) -> np.ndarray:
        """M(q) + J_r, kg m^2 (q in rad)."""
        return inertia_matrix(q, self.arm) + np.diag(self.reflected_inertia)

    def acceleration(self, q, qd, volts) -> np.ndarray:
        """q'' (rad/s^2) for angles q (rad), rates qd (rad/s) and command volts."""
        q, qd, volts = (np.asarray(v, float) for v in (q, qd, volts))
        rhs = (self.gains * volts - self.damping * qd - (coriolis_matrix(q, qd, self.arm) @ qd[..., None])[..., 0]
               - gravity_vector(q, self.arm))
        return np.linalg.solve(self.inertia(q), rhs[..., None])[..., 0]

    def derivative(self, t, state, volts) -> np.ndarray:
        """d/dt (q1, q2, q1', q2') for ``scipy.integrate.solve_ivp`` (SI units)."""
        return np.concatenate([state[2:], self.acceleration(state[:2], state[2:], volts)])

    def parameter_vector(self) -> np.ndarray:
        """The arm as the flat float64 vector the integration kernels read (:data:`PARAMETER_LAYOUT`)."""
        a = self.arm
        gravity = (a.gravity * (a.m1 * a.lc1 + a.m2 * a.a1), a.gravity * a.m2 * a.lc2)
        return np.array([*_lumped(a), *self.reflected_inertia, *self.gains, *self.damping, *gravity], dtype=float)

    def stepper(self, period: float, substeps: int):
        """A function (q1, q2, w1, w2, V1, V2) -> (q1, q2, w1, w2) advancing one held control
        period with ``substeps`` RK4 steps (SI units, plain floats)."""
        if not (isinstance(substeps, int) and substeps >= 1) or not period > 0:
            raise ConfigError(f"integration: period {period!r} s and substeps {substeps!r} must be positive")
        return _rk4_stepper(self.parameter_vector(), period / substeps, substeps)


def _rk4_stepper(parameters: np.ndarray, h: float, substeps: int):
    # Python floats throughout: numpy scalars would make every operation several times slower.
    p1, p2, p3, j1, j2, k1, k2, b1, b2, g1, g2 = parameters.tolist()
    cos, sin = math.cos, math.sin
    half, sixth = 0.5 * h, h / 6.0

    def accel(q1, q2, w1, w2, u1, u2):
        c2, hs = cos(q2), p2 * sin(q2)
        m11, m12, m22 = p1 + 2.0 * p2 * c2 + j1, p3 + p2 * c2, p3 + j2
        grav12 = cos(q1 + q2)
        t1 = u1 - b1 * w1 + hs * (2.0 * w1 + w2) * w2 - g1 * cos(q1) - g2 * grav12
        t2 = u2 - b2 * w2 - hs * w1 * w1 - g2 * grav12
        det = m11 * m22 - m12 * m12
        return (m22 * t1 - m12 * t2) / det, (m11 * t2 - m12 * t1) / det

    def step(q1, q2, w1, w2, V1, V2):
        u1, u2 = k1 * V1, k2 * V2
        for _ in range(substeps):
            a1, a2 = accel(q1, q2, w1, w2, u1, u2)
            v1, v2 = w1 + half * a1, w2 + half * a2
            b1_, b2_ = accel(q1 + half * w1, q2 + half * w2, v1, v2, u1, u2)
            x1, x2 = w1 + half * b1_, w2 + half * b2_
            c1, c2_ = accel(q1 + half * v1, q2 + half * v2, x1, x2, u1, u2)
            y1, y2 = w1 + h * c1, w2 + h * c2_
            d1, d2 = accel(q1 + h * x1, q2 + h * x2, y1, y2, u1, u2)
            q1 += sixth * (w1 + 2.0 * v1 + 2.0 * x1 + y1)
            q2 += sixth * (w2 + 2.0 * v2 + 2.0 * x2 + y2)
            w1 += sixth * (a1 + 2.0 * b1_ + 2.0 * c1 + d1)
            w2 += sixth * (a2 + 2.0 * b2_ + 2.0 * c2_ + d2)
        return q1, q2, w1, w2

    return step
