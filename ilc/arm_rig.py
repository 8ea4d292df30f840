"""The nonlinear actuated 2-DOF arm as a virtual rig for closed-loop identification.

:func:`arm_rig` puts the arm of :mod:`ilc.actuated_arm` (motors, gears, rigid-body dynamics
(2.34), viscous friction) into :class:`sysid.NonlinearRig`: both joints under their own
digital PD loops (4.2) at 4 ms, the DACs holding the commands, RK4 at 1 ms between samples,
and the rig's options for encoder quantization, measurement noise and +-10 V saturation.
Records have the columns ``t,r1,r2,u1,u2,y1,y2`` (s, deg, V, deg).

Operating point. The experiments run about rest at the middle of the task of sec. 6.2 (the
joint angles of the circle's centre, :func:`ilc.linearize.circle_midpoint`), where the
linearization of :func:`ilc.linearize.linearize` is taken. The default arm is balanced (no
gravity, as (2.23)-(2.24)), so it rests there with zero command; with gravity the DACs add
the constant command that holds it (gravity compensation at the operating point only, so the
experiment is about that operating point, and the linearization includes gravity's stiffness).

PD gains (:data:`ARM_PD`). The thesis's gains of sec. 4.2 were tuned for its links' own
plants; on this arm model they give lightly damped loops (closed-loop poles -1.3 +- 3.4j
rad/s on joint 1, -7.5 +- 20.6j on joint 2: damping 0.36 and 0.34). The default keeps (4.2)
and its filter cut-offs and retunes Kp and Kd so that the loops at the operating point have
the thesis loops' dominant speeds, better damped: joint 1 (Kp 1.0 V/deg, Kd 0.25 V s/deg,
fc 20 rad/s): poles -4.2 +- 4.7j and -12.6; joint 2 (0.6, 0.08, 30): -8.9 and -9.9 +- 13.6j
(damping 0.67 and 0.59; thesis loops: -3.6 +- 2.2j, -4, -20 and -8.9 +- 1.8j, -30, -46).

The stepper is the arm's plain-float RK4 (:meth:`ActuatedArm.stepper`); a faster compiled
one can be passed as ``stepper``, with the same signature.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ilcbase.errors import ConfigError
from sysid.controller import PDController
from sysid.nonlinear_rig import NonlinearPlant, NonlinearRig

from .actuated_arm import ActuatedArm
from .linearize import circle_midpoint, equilibrium_command

__all__ = ["ARM_PD", "arm_plant", "arm_rig"]

ARM_PD = (PDController(1.0, 0.25, 20.0), PDController(0.6, 0.08, 30.0))
_R2D = 180.0 / math.pi


def arm_plant(model: ActuatedArm | None = None, *, q=None, elbow: str = "up",
              stepper: Callable | None = None) -> NonlinearPlant:
    """The actuated arm as a :class:`sysid.NonlinearPlant` at rest at the joint angles ``q``.

    Parameters
    ----------
    model : ActuatedArm, optional
        Default: the documented default arm.
    q : array_like, shape (2,), optional
        Operating point (deg); default :func:`~ilc.linearize.circle_midpoint`.
    elbow : {"up", "down"}
        Elbow of the default operating point.
    stepper : callable, optional
        ``stepper(period, substeps)`` returning ``step(q1, q2, w1, w2, V1, V2) -> (q1, q2, w1, w2)``
        (SI units); default :meth:`ActuatedArm.stepper`.

    Returns
    -------
    NonlinearPlant
        States (q1, q2, q1', q2') in rad and rad/s, inputs in V, outputs the joint angles in deg.
    """
    model = model or ActuatedArm()
    if not isinstance(model, ActuatedArm):
        raise ConfigError(f"'model': {type(model).__name__}; expected an ActuatedArm")
    q0 = circle_midpoint(model, elbow=elbow) if q is None else np.asarray(q, float).ravel()
    u0 = equilibrium_command(model, q0)
    factory = stepper or model.stepper

    def arm_stepper(period: float, substeps: int):
        step = factory(period, substeps)
        return lambda x, u: step(x[0], x[1], x[2], x[3], u[0], u[1])

    description = {"model": "ilc.ActuatedArm", "arm": model.arm.to_dict(),
                   "motors": [m.to_dict() for m in model.motors], "joint_damping": list(model.joint_damping),
                   "operating_point_deg": [float(v) for v in q0], "equation": "thesis (2.34) with motors (2.9)"}
    return NonlinearPlant(dynamics=lambda x, u: model.derivative(0.0, x, u), output=_angles_deg, nstates=4,
                          ninputs=2, noutputs=2, x0=np.r_[np.radians(q0), 0.0, 0.0], u0=u0, stepper=arm_stepper,
                          description=description)


def arm_rig(model: ActuatedArm | None = None, *, q=None, elbow: str = "up", controllers=ARM_PD, dt: float = 0.004,
            substeps: int = 4, noise_std: float = 0.0, quantum: float = 0.0, saturation: float = math.inf,
            seed: int = 0, stepper: Callable | None = None) -> NonlinearRig:
    """The nonlinear actuated arm under digital PD control as a virtual rig (module docstring).

    Parameters
    ----------
    model, q, elbow, stepper
        As :func:`arm_plant`.
    controllers : sequence of two PDController, or a 2 x 2 python-control system
        Default :data:`ARM_PD`.
    dt, substeps : float, int
        Control period (s) and RK4 steps per period.
    noise_std, quantum, saturation, seed
        The rig's non-idealities (deg, deg, V) and noise seed, off by default.

    Returns
    -------
    NonlinearRig
    """
    plant = arm_plant(model, q=q, elbow=elbow, stepper=stepper)
    return NonlinearRig(plant, controllers, dt=dt, substeps=substeps, noise_std=noise_std, quantum=quantum,
                        saturation=saturation, seed=seed)


def _angles_deg(x):
    return (x[0] * _R2D, x[1] * _R2D)
