"""Rigid-body dynamics of the 2-DOF planar arm (thesis sec. 2.4): M(q) q'' + C(q, q') q' + G(q) = tau.

SI units here (rad, rad/s, N m). M and C are (2.33); the Euler-Lagrange torques are
(2.23)-(2.24) and the Newton-Euler torques come from the free-body balances (2.25)-(2.31),
computed numerically link by link so that the two methods check each other. The thesis
prints x2 = l_c1 cos q1 + ...; the kinetic energy (2.14) and everything after it use
x2 = l1 cos q1 + l_c2 cos(q1 + q2), which is what is implemented.

Gravity acts along -y of the base frame with magnitude ``gravity``. The thesis's own model
(2.23)-(2.24) has no gravity term (its counterweights balance the links), so the default
arm has gravity = 0; set it to study a residual imbalance.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ilcbase.errors import ConfigError

__all__ = ["ArmParameters", "inertia_matrix", "inertia_matrix_derivative", "coriolis_matrix", "gravity_vector",
           "euler_lagrange_torque", "newton_euler_torque", "joint_acceleration"]

ALUMINIUM_DENSITY = 2700.0  # kg/m^3
BAR_LENGTHS = (0.74, 0.475)  # m, thesis sec. 3.1
BAR_WIDTH = 0.05  # m, 5 cm x 5 cm section, thesis sec. 3.1
JOINT_DISTANCES = (0.5, 0.4)  # m: reach the circle with 0.1 m margin on both radii (see default())


@dataclass(frozen=True)
class ArmParameters:
    """Link parameters of sec. 2.4.

    Attributes
    ----------
    a1, a2 : float
        Joint-to-joint distances l1 and l2 (DH lengths), m.
    m1, m2 : float
        Link masses, kg.
    lc1, lc2 : float
        Distances from joint i to the centre of mass of link i, m.
    I1, I2 : float
        Moments of inertia about the centres of mass, kg m^2.
    gravity : float
        Gravitational acceleration along -y, m/s^2 (0: horizontal or balanced arm).
    """

    a1: float
    a2: float
    m1: float
    m2: float
    lc1: float
    lc2: float
    I1: float
    I2: float
    gravity: float = 0.0

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not np.isfinite(value) or (value <= 0 and name not in ("gravity", "lc1", "lc2")):
                raise ConfigError(f"arm parameter '{name}' = {value!r}: expected a positive finite number")

    @classmethod
    def from_bars(cls, joint_distances=JOINT_DISTANCES, bar_lengths=BAR_LENGTHS, width: float = BAR_WIDTH,
                  density: float = ALUMINIUM_DENSITY, gravity: float = 0.0) -> "ArmParameters":
        """Uniform solid bars of square section with the joints placed symmetrically on them,
        so each centre of mass lies halfway between the link's joints: lc_i = a_i / 2,
        m_i = density L_i w^2, I_i = m_i (L_i^2 + w^2) / 12."""
        masses = [density * L * width**2 for L in bar_lengths]
        inertias = [m * (L**2 + width**2) / 12 for m, L in zip(masses, bar_lengths)]
        a1, a2 = joint_distances
        return cls(a1, a2, masses[0], masses[1], a1 / 2, a2 / 2, inertias[0], inertias[1], gravity)

    @classmethod
    def default(cls) -> "ArmParameters":
        """The default arm: the thesis's solid aluminium bars (74 and 47.5 cm, 5 x 5 cm, sec. 3.1),
        joint distances 0.5 m and 0.4 m (|a1 - a2| = 0.1 <= 0.2 and a1 + a2 = 0.9 >= 0.8: the
        circle of sec. 6.2 lies inside the workspace with 0.1 m to spare on both sides), no
        gravity as in (2.23)-(2.24). Counterweights are not modelled (the thesis gives none)."""
        return cls.from_bars()

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ArmParameters":
        return cls(**{k: float(v) for k, v in d.items()})


def inertia_matrix(q, arm: ArmParameters) -> np.ndarray:
    """M(q) of (2.33), shape q.shape[:-1] + (2, 2)."""
    p1, p2, p3 = _lumped(arm)
    c2 = np.cos(np.asarray(q, float)[..., 1])
    M = np.empty(c2.shape + (2, 2))
    M[..., 0, 0] = p1 + 2 * p2 * c2
    M[..., 0, 1] = M[..., 1, 0] = p3 + p2 * c2
    M[..., 1, 1] = p3
    return M


def inertia_matrix_derivative(q, qd, arm: ArmParameters) -> np.ndarray:
    """dM/dt along the motion, for the skew-symmetry property x^T (M' - 2C) x = 0."""
    _, p2, _ = _lumped(arm)
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    rate = -p2 * np.sin(q[..., 1]) * qd[..., 1]
    Md = np.zeros(rate.shape + (2, 2))
    Md[..., 0, 0] = 2 * rate
    Md[..., 0, 1] = Md[..., 1, 0] = rate
    return Md


def coriolis_matrix(q, qd, arm: ArmParameters) -> np.ndarray:
    """C(q, q') of (2.33): c11 = -h q2', c12 = -h (q1' + q2'), c21 = h q1', c22 = 0, h = m2 l1 lc2 sin q2."""
    _, p2, _ = _lumped(arm)
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    h = p2 * np.sin(q[..., 1])
    C = np.zeros(h.shape + (2, 2))
    C[..., 0, 0] = -h * qd[..., 1]
    C[..., 0, 1] = -h * (qd[..., 0] + qd[..., 1])
    C[..., 1, 0] = h * qd[..., 0]
    return C


def gravity_vector(q, arm: ArmParameters) -> np.ndarray:
    """G(q) for gravity along -y: dV/dq of V = g (m1 y_c1 + m2 y_c2)."""
    q = np.asarray(q, float)
    c1, c12 = np.cos(q[..., 0]), np.cos(q[..., 0] + q[..., 1])
    g = arm.gravity
    return np.stack([g * ((arm.m1 * arm.lc1 + arm.m2 * arm.a1) * c1 + arm.m2 * arm.lc2 * c12),
                     g * arm.m2 * arm.lc2 * c12], axis=-1)


def euler_lagrange_torque(q, qd, qdd, arm: ArmParameters) -> np.ndarray:
    """Joint torques of (2.23)-(2.24) (plus G(q) when gravity != 0), written term by term."""
    q, qd, qdd = (np.asarray(v, float) for v in (q, qd, qdd))
    m2, l1, lc2 = arm.m2, arm.a1, arm.lc2
    c2, s2 = np.cos(q[..., 1]), np.sin(q[..., 1])
    a1_, a2_ = qdd[..., 0], qdd[..., 1]
    w1, w2 = qd[..., 0], qd[..., 1]
    tau1 = ((arm.m1 * arm.lc1**2 + m2 * l1**2 + m2 * lc2**2 + arm.I1 + arm.I2) * a1_
            + (m2 * lc2**2 + arm.I2) * a2_
            + m2 * l1 * lc2 * (2 * a1_ + a2_) * c2 - m2 * l1 * lc2 * (2 * w1 + w2) * w2 * s2)
    tau2 = (arm.I2 * (a1_ + a2_) + m2 * lc2**2 * (a1_ + a2_) + m2 * lc2 * l1 * w1**2 * s2
            + m2 * lc2 * l1 * a1_ * c2)
    return np.stack([tau1, tau2], axis=-1) + gravity_vector(q, arm)


def newton_euler_torque(q, qd, qdd, arm: ArmParameters) -> np.ndarray:
    """Joint torques from the force and moment balances of each link (2.25)-(2.31).

    Link 2: f2 = m2 (a_c2 - g), tau2 = I2 (q1'' + q2'') + (r_c2 - r_j2) x f2. Link 1:
    f1 = m1 (a_c1 - g) + f2, tau1 = I1 q1'' + tau2 + (r_c1 - r_j1) x m1 (a_c1 - g) + (r_j2 - r_j1) x f2.
    """
    q, qd, qdd = (np.asarray(v, float) for v in (q, qd, qdd))
    th = [q[..., 0], q[..., 0] + q[..., 1]]
    om = [qd[..., 0], qd[..., 0] + qd[..., 1]]
    al = [qdd[..., 0], qdd[..., 0] + qdd[..., 1]]
    g = np.stack([np.zeros_like(th[0]), -arm.gravity * np.ones_like(th[0])], axis=-1)
    joint2 = _point(th[0], om[0], al[0], arm.a1)
    centre1 = _point(th[0], om[0], al[0], arm.lc1)
    centre2 = [joint2[i] + _point(th[1], om[1], al[1], arm.lc2)[i] for i in range(3)]
    f2 = arm.m2 * (centre2[2] - g)
    tau2 = arm.I2 * al[1] + _cross(centre2[0] - joint2[0], f2)
    f1_own = arm.m1 * (centre1[2] - g)
    tau1 = arm.I1 * al[0] + tau2 + _cross(centre1[0], f1_own) + _cross(joint2[0], f2)
    return np.stack([tau1, tau2], axis=-1)


def joint_acceleration(q, qd, tau, arm: ArmParameters) -> np.ndarray:
    """Forward dynamics q'' = M^-1 (tau - C q' - G) of (2.34)."""
    q, qd, tau = (np.asarray(v, float) for v in (q, qd, tau))
    rhs = tau - (coriolis_matrix(q, qd, arm) @ qd[..., None])[..., 0] - gravity_vector(q, arm)
    return np.linalg.solve(inertia_matrix(q, arm), rhs[..., None])[..., 0]


def _lumped(arm: ArmParameters) -> tuple[float, float, float]:
    """p1 = m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2, p2 = m2 l1 lc2, p3 = m2 lc2^2 + I2."""
    p1 = arm.m1 * arm.lc1**2 + arm.m2 * (arm.a1**2 + arm.lc2**2) + arm.I1 + arm.I2
    return p1, arm.m2 * arm.a1 * arm.lc2, arm.m2 * arm.lc2**2 + arm.I2


def _point(theta, omega, alpha, length):
    """Position, velocity, acceleration of a point at ``length`` along a link at angle theta."""
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    n = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    return (length * u, length * omega[..., None] * n,
            length * (alpha[..., None] * n - (omega**2)[..., None] * u))


def _cross(r, f):
    return r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0]
