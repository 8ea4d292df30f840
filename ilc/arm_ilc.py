"""Robust ILC on the nonlinear 2-DOF arm: the learning law of ch. 5 with digital controllers in
the loop of the actuated arm of ch. 2, tracking the circle of sec. 6.2 in joint space.

The loop of every joint is the rig's: the encoder angle y (quantized), the robust controller
C_i(z) of :func:`robust.design_rilc` on the error, U_i = C_i (r_i - y_i), and the learned input
V_i added to its output; their sum is the set-point of the joint's digital PD loop (the inner
position loop the identification ran, :data:`ilc.arm_rig.ARM_PD`), whose command is held by
the DAC for one period (ZOH, 4 ms) while the arm is integrated by RK4 at 1 ms
(:func:`ilc._kernels.arm_loop_trial`). The design is made for the plant with its inner loop
closed, as :func:`robust.design_rilc` asks of a plant with an integrator: the robust design sees
T_i = G_ii C_pd,i / (1 + G_ii C_pd,i). Coordinates are deviations from the first reference
posture q_d(0) (the PD set-point is q_d(0) + U + V).

Between trials, the learning law of thesis sec. 5.2, V_{k+1} = W1 (V_k + U_k), V_1 = 0, with W1
by Tustin at the loop's sample time from rest (:func:`robust.learning_law`, the exported one).
Each trial starts at the reference's initial state (assumption A-2 of ch. 6, as the adaptive
ILC), so the two are compared on the same arm and task.

Per trial: RMS and sup of the joint errors (deg) and of the tool point's Cartesian error
(m, forward kinematics of the true angles against the circle).
"""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import control
import numpy as np
import scipy.signal

from ilcbase.artifacts import decode_array, encode_array, encode_system
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, is_continuous, sample_time
from ilcbase.progress import progress
from robust.export import learning_law
from sysid.mimo import controller_system

from ._checks import check_dt, check_iterations
from .actuated_arm import ActuatedArm
from .arm_rig import ARM_PD
from .dynamics import ArmParameters
from .kinematics import end_effector
from .motor import MotorParameters
from .norms import rms, sup
from .trajectory import JointReference, circle, joint_reference

__all__ = ["ArmILCResult", "arm_loop", "robust_ilc_arm", "random_arm", "ArmStudy", "arm_study"]


@dataclass(frozen=True, eq=False)
class ArmILCResult:
    """Trials of :func:`robust_ilc_arm`.

    Attributes
    ----------
    t : ndarray (N,)
    reference : ndarray (N, 2)
        q_d (deg, absolute).
    errors, learned, corrections, volts : ndarray (K, N, 2)
        e_k = q_d - q (deg), V_k, U_k (deg) and the held command (V) per trial.
    rms, sup : ndarray (K, 2)
        Joint error norms of sec. 5.5 per trial (deg; samples 1..N, as :func:`ilc.rms`).
    cartesian_rms, cartesian_sup : ndarray (K,)
        The same norms of the tool-point error |p_d - p(q)| per trial (m).
    config : dict
        dt, substeps, quantization, voltage_limit, W1, controller, inner loop.
    """

    t: np.ndarray
    reference: np.ndarray
    errors: np.ndarray
    learned: np.ndarray
    corrections: np.ndarray
    volts: np.ndarray
    rms: np.ndarray
    sup: np.ndarray
    cartesian_rms: np.ndarray
    cartesian_sup: np.ndarray
    config: dict = field(default_factory=dict)

    @property
    def ratio(self) -> np.ndarray:
        """RMS of the last trial over the first, per joint (issue 14: <= 0.05 at trial 30)."""
        return self.rms[-1] / self.rms[0]

    def to_dict(self) -> dict[str, Any]:
        arrays = ("t", "reference", "errors", "learned", "corrections", "volts", "rms", "sup", "cartesian_rms",
                  "cartesian_sup")
        return {**{k: encode_array(getattr(self, k)) for k in arrays}, "config": self.config}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ArmILCResult":
        return cls(**{k: decode_array(v) for k, v in data.items() if k != "config"}, config=dict(data["config"]))

    def summary(self) -> str:
        r = self.ratio
        return (f"robust ILC on the arm, {self.rms.shape[0]} trials: joint RMS {self.rms[0, 0]:.4g} / "
                f"{self.rms[0, 1]:.4g} deg -> {self.rms[-1, 0]:.4g} / {self.rms[-1, 1]:.4g} deg "
                f"({100 * r[0]:.2f} % / {100 * r[1]:.2f} % of trial 1); tool error RMS "
                f"{1e3 * self.cartesian_rms[0]:.3g} -> {1e3 * self.cartesian_rms[-1]:.3g} mm")


def arm_loop(controller, inner=ARM_PD, dt: float = 0.004) -> control.StateSpace:
    """The digital part of the arm's loop as one discrete system (module notes).

    Inputs (r1, r2, y1, y2, v1, v2) (deg, deviations), outputs (V1, V2, U1, U2): U = C (r - y),
    V = C_pd (U + v - y).

    Parameters
    ----------
    controller : StateSpace or TransferFunction (2 x 2), or a sequence of two SISO systems
        C(z) from error to correction at sample time ``dt`` (a sequence: block diagonal, the
        decentralized design).
    inner : sequence of PDController or system
        The inner position loop (default :data:`ilc.arm_rig.ARM_PD`), see
        :func:`sysid.controller_system`.
    dt : float
    """
    dt = check_dt(dt)
    C = _controller(controller, dt)
    P = controller_system(inner, dt)
    if P.ninputs != 2 or P.noutputs != 2:
        raise ModelError(f"'inner': {P.noutputs} x {P.ninputs}; expected 2 x 2 (one loop per joint)")
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (C.A, C.B, C.C, C.D))
    Ap, Bp, Cp, Dp = (np.asarray(M, float) for M in (P.A, P.B, P.C, P.D))
    eye, zero = np.eye(2), np.zeros((2, 2))
    E = np.hstack([eye, -eye, zero])            # r - y
    F = np.hstack([zero, -eye, eye])            # v - y
    nc, npd = Ac.shape[0], Ap.shape[0]
    A = np.block([[Ac, np.zeros((nc, npd))], [Bp @ Cc, Ap]])
    B = np.vstack([Bc @ E, Bp @ (Dc @ E + F)])
    Cout = np.block([[Dp @ Cc, Cp], [Cc, np.zeros((2, npd))]])
    Dout = np.vstack([Dp @ (Dc @ E + F), Dc @ E])
    return control.ss(A, B, Cout, Dout, dt)


def _controller(controller, dt) -> control.StateSpace:
    if isinstance(controller, (list, tuple)):
        if len(controller) != 2:
            raise ModelError(f"'controller': {len(controller)} systems; expected two (one per joint)")
        parts = [_discrete(as_statespace(c, f"controller[{i}]"), dt, f"controller[{i}]") for i, c in enumerate(controller)]
        for i, c in enumerate(parts):
            if c.ninputs != 1 or c.noutputs != 1:
                raise ModelError(f"'controller[{i}]': {c.noutputs} x {c.ninputs}; expected SISO")
        return control.append(*parts)
    C = _discrete(as_statespace(controller, "controller"), dt, "controller")
    if C.ninputs != 2 or C.noutputs != 2:
        raise ModelError(f"'controller': {C.noutputs} x {C.ninputs}; expected 2 x 2 or two SISO controllers")
    return C


def _discrete(C, dt, name) -> control.StateSpace:
    if is_continuous(C) and C.nstates:
        raise ModelError(f"'{name}': continuous; expected the digital controller at dt = {dt} s (design_rilc with dt)")
    if C.nstates and not math.isclose(sample_time(C), dt, rel_tol=1e-9):
        raise ModelError(f"'{name}': dt = {sample_time(C)} s; expected {dt} s")
    return control.ss(C.A, C.B, C.C, C.D, dt)


def robust_ilc_arm(controller, W1, iterations: int = 30, *, model: ActuatedArm | None = None, inner=ARM_PD,
                   reference: JointReference | None = None, dt: float = 0.004, substeps: int = 4,
                   quantization: float | None = None, voltage_limit: float | None = None,
                   elbow: str = "up") -> ArmILCResult:
    """Robust ILC V_{k+1} = W1 (V_k + U_k) per joint on the nonlinear arm (module notes).

    Parameters
    ----------
    controller : see :func:`arm_loop`
        The digital robust controller(s) (e.g. ``[d.controller for d in designs]``).
    W1 : TransferFunction or StateSpace
        Continuous learning filter, run by Tustin at ``dt`` (the same for both joints).
    iterations : int
        Trials K.
    model : ActuatedArm, optional
        The arm (default :class:`ActuatedArm`).
    inner : see :func:`arm_loop`
    reference : JointReference, optional
        Default: the circle of sec. 6.2 through inverse kinematics with ``elbow`` at ``dt``.
    dt, substeps : float, int
        Control period (ZOH) and RK4 steps per period (>= 4).
    quantization : float, optional
        Encoder resolution, deg.
    voltage_limit : float, optional
        DAC saturation, V.

    Returns
    -------
    ArmILCResult
    """
    K, dt = check_iterations(iterations), check_dt(dt)
    if not (isinstance(substeps, int) and substeps >= 4):
        raise ConfigError(f"'substeps' = {substeps!r}: expected a whole number >= 4 (4x finer than the control)")
    for name, value in (("quantization", quantization), ("voltage_limit", voltage_limit)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ConfigError(f"'{name}' = {value!r}: expected a positive number or None")
    model = model or ActuatedArm()
    if not isinstance(model, ActuatedArm):
        raise ConfigError(f"'model': {type(model).__name__}; expected an ActuatedArm")
    reference = reference or joint_reference(circle(dt=dt), model.arm.a1, model.arm.a2, elbow=elbow)
    loop = arm_loop(controller, inner, dt)
    law = learning_law(W1, dt)
    trial = _compiled_trial(loop, model, reference, dt, substeps, quantization, voltage_limit)
    n = reference.t.size
    out = {k: np.empty((K, n, 2)) for k in ("errors", "learned", "corrections", "volts")}
    v = np.zeros((n, 2))
    for k in progress(range(K), desc="robust ILC (arm)", unit="trial"):
        q, volts, U = trial(v)
        out["errors"][k], out["learned"][k], out["corrections"][k], out["volts"][k] = reference.q - q, v, U, volts
        v = scipy.signal.lfilter(law.numerator, law.denominator, v + U, axis=0)
    tool = _tool_error(reference.q, reference.q - out["errors"], model)
    config = {"dt": dt, "substeps": substeps, "quantization": quantization, "voltage_limit": voltage_limit,
              "elbow": elbow, "W1": encode_system(law.continuous), "controller": encode_system(loop)}
    e = out["errors"]
    # the norms of sec. 5.5 (samples 1..N), as the adaptive ILC's, so the two compare
    return ArmILCResult(t=reference.t, reference=reference.q, **out, rms=rms(np.swapaxes(e, 1, 2)),
                        sup=sup(np.swapaxes(e, 1, 2)), cartesian_rms=rms(tool), cartesian_sup=sup(tool), config=config)


def _compiled_trial(loop, model, reference, dt, substeps, quantization, voltage_limit):
    from . import _kernels   # numba loads only when a trial runs

    def as_c(a):
        return np.ascontiguousarray(a, dtype=float)

    q0 = as_c(reference.q[0])
    x0 = np.radians(np.concatenate([reference.q[0], reference.qd[0]]))
    r = as_c(reference.q - q0)
    A, B, C, D = (as_c(M) for M in (loop.A, loop.B, loop.C, loop.D))
    arm = (model.parameter_vector(), dt / substeps, substeps, float(quantization or 0.0),
           float(voltage_limit or math.inf))

    def trial(v):
        joints, volts, U = (np.empty_like(r) for _ in range(3))
        _kernels.arm_loop_trial(x0, r, as_c(v), q0, A, B, C, D, *arm, joints, volts, U)
        return joints + q0, volts, U

    return trial


def _tool_error(qd, q, model) -> np.ndarray:
    """|p(q_d) - p(q)| (m) for every trial and sample."""
    target = end_effector(qd, model.arm.a1, model.arm.a2)
    return np.linalg.norm(end_effector(q, model.arm.a1, model.arm.a2) - target[None], axis=-1)


def random_arm(rng: np.random.Generator, base: ActuatedArm | None = None) -> ActuatedArm:
    """A perturbed arm: bar masses and inertias +-20 %, motor constants +-10 %, joint friction
    up to 0.05 N m s/rad (uniform; issue 14's parameter study)."""
    base = base or ActuatedArm()
    a = base.arm
    f = rng.uniform(0.8, 1.2, 4)
    arm = ArmParameters(a.a1, a.a2, a.m1 * f[0], a.m2 * f[1], a.lc1, a.lc2, a.I1 * f[2], a.I2 * f[3], a.gravity)
    motors = tuple(MotorParameters(**{**_motor_fields(m),
                                      "resistance": m.resistance * rng.uniform(0.9, 1.1),
                                      "torque_constant": m.torque_constant * rng.uniform(0.9, 1.1),
                                      "back_emf_constant": m.back_emf_constant * rng.uniform(0.9, 1.1)})
                   for m in base.motors)
    return ActuatedArm(arm=arm, motors=motors, joint_damping=tuple(rng.uniform(0.0, 0.05, 2)))


def _motor_fields(motor: MotorParameters) -> dict:
    return {f.name: getattr(motor, f.name) for f in fields(motor) if f.init}


@dataclass(frozen=True)
class ArmStudy:
    """:func:`arm_study`: the trial-K / trial-1 RMS ratio of every random arm.

    Attributes
    ----------
    ratios : ndarray (arms, 2)
    threshold : float
    seed, iterations : int
    """

    ratios: np.ndarray
    threshold: float
    seed: int
    iterations: int

    @property
    def converged(self) -> np.ndarray:
        """Arms whose ratio is within the threshold on both joints."""
        return np.all(self.ratios <= self.threshold, axis=1)

    @property
    def fraction(self) -> float:
        return float(np.mean(self.converged))

    def to_dict(self) -> dict[str, Any]:
        return {"ratios": encode_array(self.ratios), "threshold": self.threshold, "seed": self.seed,
                "iterations": self.iterations}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ArmStudy":
        return cls(decode_array(data["ratios"]), float(data["threshold"]), int(data["seed"]), int(data["iterations"]))


def arm_study(controller, W1, arms: int = 200, *, seed: int = 0, iterations: int = 30, threshold: float = 0.05,
              jobs: int = 1, **options) -> ArmStudy:
    """:func:`robust_ilc_arm` on ``arms`` random arms (:func:`random_arm`, seeded): how many
    reach RMS(trial K) <= ``threshold`` x RMS(trial 1) on both joints with the same controller.

    ``jobs``: processes that run the arms (forked, where the platform can fork); the arms are
    drawn here first, so the ratios are the same whatever ``jobs`` is. ``options`` go to
    :func:`robust_ilc_arm` (``quantization``, ``voltage_limit``, ...).
    """
    if not (isinstance(arms, int) and arms >= 1):
        raise ConfigError(f"'arms' = {arms!r}: expected a whole number >= 1")
    if not (np.isfinite(threshold) and 0 < threshold < 1):
        raise ConfigError(f"'threshold' = {threshold!r}: expected a fraction in (0, 1)")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"'jobs' = {jobs!r}: expected a whole number >= 1")
    rng = np.random.default_rng(seed)
    models = [random_arm(rng) for _ in range(arms)]
    _ARMS.update(controller=controller, W1=W1, iterations=iterations, options=options, models=models)
    try:
        jobs = min(jobs, arms)
        if jobs == 1 or "fork" not in multiprocessing.get_all_start_methods():
            done = map(_arm_ratio, range(arms))
            ratios = np.array(list(progress(done, total=arms, desc="random arms", unit="arm")))
        else:   # forked workers inherit the arms and the controllers: nothing is pickled but an index
            with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork")) as pool:
                done = pool.map(_arm_ratio, range(arms), chunksize=max(1, arms // (8 * jobs)))
                ratios = np.array(list(progress(done, total=arms, desc="random arms", unit="arm")))
    finally:
        _ARMS.clear()
    return ArmStudy(ratios, float(threshold), int(seed), int(iterations))


# What the arms of an arm_study share, set before its workers fork (inherited, not pickled).
_ARMS: dict[str, Any] = {}


def _arm_ratio(index: int) -> np.ndarray:
    work = _ARMS
    return robust_ilc_arm(work["controller"], work["W1"], work["iterations"], model=work["models"][index],
                          **work["options"]).ratio
