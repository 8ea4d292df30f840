"""Adaptive ILC of robot manipulators (thesis sec. 6.1, after Tayebi's scheme, ref. [28]).

Trial k applies the control law (6.2) and the update (6.3),

    tau_k = K_P e_k + K_D e_k' + eta(e_k') theta_k,   theta_k = theta_{k-1} + Gamma eta(e_k')^T e_k',

with e = q_d - q (degrees), theta_{-1} = 0 and eta(x) = [x, sgn(x)] (n x 2): two learned
signals whatever the number of joints. Here tau is the DAC command in volts: the gains of
sec. 6.2 were tuned on the rig in volts per degree, so the plant is the actuator-level arm of
:mod:`ilc.actuated_arm`. The controller runs every ``dt`` (4 ms) with a zero-order hold; the
arm is integrated by RK4 with ``substeps`` steps per period.

Options of the thesis's experiment: velocities by numeric differentiation through
first-order low-pass filters (6 and 4 rad/s), sat(x / x_hat) instead of sgn(x) (sec. 6.3,
written continuously: the printed sat jumps at x_hat unless x_hat = 1), encoder
quantization and measurement noise.

Each trial runs in a compiled kernel (:func:`ilc._kernels.adaptive_trial`, every option
included); the Python loop :func:`_trial` is the reference it is tested against
(``kernel="python"``), and the only loop that can drive scipy's ``solve_ivp``.

The composite energy (6.4), W_k = V_k(T) + 1/2 int_0^T theta~_k^T Gamma^-1 theta~_k dt with
V_k = 1/2 e'^T M e' + 1/2 e^T K_P e and theta~ = theta - theta_k, is evaluated with the bound
theta = (alpha, delta) of (6.5)-(6.6) computed from the arm's own M, C, G and damping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.fft

from ilcbase.errors import ConfigError
from ilcbase.progress import progress

from ._checks import check_choice, check_dt, check_iterations, check_positive_definite
from .actuated_arm import ActuatedArm
from .dynamics import ArmParameters, _lumped, inertia_matrix
from .kinematics import end_effector
from .motor import MotorParameters
from .norms import rms, sup
from .trajectory import JointReference, circle, joint_reference

__all__ = ["AdaptiveGains", "AdaptiveILCResult", "adaptive_ilc", "parameter_bound", "composite_energy", "model_from_dict",
           "VELOCITIES", "INTEGRATORS", "KERNELS"]

VELOCITIES = ("exact", "filtered")
INTEGRATORS = ("rk4", "solve_ivp")
KERNELS = ("auto", "compiled", "python")
_R2D = 180.0 / math.pi


@dataclass(frozen=True)
class AdaptiveGains:
    """K_P (V/deg), K_D (V s/deg) and Gamma of (6.2)-(6.3); symmetric positive definite.

    Defaults: the thesis's K_P = diag(0.02, 0.005), K_D = diag(0.0002, 0.0001),
    Gamma = diag(0.0025, 0.0025) (sec. 6.2).
    """

    kp: np.ndarray = field(default_factory=lambda: np.diag([0.02, 0.005]))
    kd: np.ndarray = field(default_factory=lambda: np.diag([0.0002, 0.0001]))
    gamma: np.ndarray = field(default_factory=lambda: np.diag([0.0025, 0.0025]))

    def __post_init__(self):
        object.__setattr__(self, "kp", check_positive_definite(self.kp, "KP", 2))
        object.__setattr__(self, "kd", check_positive_definite(self.kd, "KD", 2))
        object.__setattr__(self, "gamma", check_positive_definite(self.gamma, "Gamma", 2))

    def to_dict(self) -> dict:
        return {"kp": self.kp.tolist(), "kd": self.kd.tolist(), "gamma": self.gamma.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "AdaptiveGains":
        return cls(np.asarray(d["kp"]), np.asarray(d["kd"]), np.asarray(d["gamma"]))


@dataclass(frozen=True)
class AdaptiveILCResult:
    """Trials of the adaptive ILC and the quantities of its convergence proof.

    Attributes
    ----------
    dt : float
        Control period, s.
    reference : JointReference
        q_d, q_d', q_d'' in degrees.
    joints : ndarray, shape (K, N, 2)
        Joint angles, degrees.
    end_effector : ndarray, shape (K, N, 2)
        End-effector position, m.
    errors : ndarray, shape (K, N, 2)
        e_k = q_d - q_k, degrees (true, not measured).
    torques : ndarray, shape (K, N, 2)
        Commands tau_k of (6.2), V.
    theta : ndarray, shape (K, N, 2)
        theta_k(t) after trial k.
    rms, sup : ndarray, shape (K, 2)
        Error norms of sec. 5.5 per joint and trial (samples 1..N), degrees.
    energy : ndarray, shape (K,)
        Composite energy (6.4) at t = T of each trial.
    theta_bound : ndarray, shape (2,)
        (alpha, delta) of (6.6) used in ``energy``.
    hf_torque_energy : ndarray, shape (K,)
        int tau_hf^T tau_hf dt of the command content above ``config["hf_cutoff"]`` rad/s, V^2 s.
    config : dict
        Options of the run (velocity, cutoffs, sat, noise, quantization, seed, ...).
    gains : AdaptiveGains
    model : dict
        The arm and motor parameters.
    """

    dt: float
    reference: JointReference
    joints: np.ndarray
    end_effector: np.ndarray
    errors: np.ndarray
    torques: np.ndarray
    theta: np.ndarray
    rms: np.ndarray
    sup: np.ndarray
    energy: np.ndarray
    theta_bound: np.ndarray
    hf_torque_energy: np.ndarray
    config: dict
    gains: AdaptiveGains
    model: dict

    @property
    def energy_non_increasing(self) -> bool:
        return bool(np.all(np.diff(self.energy) <= 0.0))

    def to_dict(self) -> dict:
        ref = self.reference
        return {
            "dt": self.dt, "reference": {"t": ref.t, "q": ref.q, "qd": ref.qd, "qdd": ref.qdd},
            "joints": self.joints, "end_effector": self.end_effector, "errors": self.errors,
            "torques": self.torques, "theta": self.theta, "rms": self.rms.tolist(), "sup": self.sup.tolist(),
            "energy": self.energy.tolist(), "theta_bound": self.theta_bound.tolist(),
            "hf_torque_energy": self.hf_torque_energy.tolist(), "config": dict(self.config),
            "gains": self.gains.to_dict(), "model": self.model,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "AdaptiveILCResult":
        r = d["reference"]
        arrays = {k: np.asarray(d[k], float) for k in ("joints", "end_effector", "errors", "torques", "theta", "rms",
                                                         "sup", "energy", "theta_bound", "hf_torque_energy")}
        return cls(dt=float(d["dt"]), reference=JointReference(*(np.asarray(r[k]) for k in ("t", "q", "qd", "qdd"))),
                   config=dict(d["config"]), gains=AdaptiveGains.from_dict(d["gains"]), model=d["model"], **arrays)

    def plot(self, plot_type: str = "convergence", *, trials=None, ax=None):
        """Joint error norms per trial, or the joint errors of chosen trials (cf. thesis ch. 6 figures).

        Parameters
        ----------
        plot_type : {"convergence", "error"}
            "convergence" (axes 1 x 1): RMS and sup of each joint's error per trial, log scale.
            "error" (axes 2 x 1, joint 1 above joint 2): e_k(t) of the chosen ``trials``.
        trials : int or sequence of int, optional
            "error": trial numbers from 1 to K; default the first and the last.
        ax : matplotlib Axes or array of Axes, optional
            Axes to draw into (the shape above); default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (2-D array of Axes), ``.lines`` (the Line2D drawn, per axes), ``.figure``.
        """
        from ilcbase._plotting import check_choice, check_trials, per_trial, time_panels

        kind = check_choice(plot_type, "plot_type", ("convergence", "error"))
        K = self.errors.shape[0]
        title = f"adaptive ILC, {K} trials"
        if kind == "convergence":
            series = {}
            for j in range(2):
                series.update({f"RMS joint {j + 1}": self.rms[:, j], f"sup joint {j + 1}": self.sup[:, j]})
            return per_trial(ax, series, ylabel="joint error norm (deg)", title=title)
        chosen = check_trials(trials, K, (1, K))
        panels = [(f"e joint {j + 1} (deg)", {f"trial {k}": self.errors[k - 1, :, j] for k in chosen}) for j in range(2)]
        return time_panels(ax, self.reference.t, panels, title=title)


def adaptive_ilc(iterations: int = 30, *, model: ActuatedArm | None = None, gains: AdaptiveGains | None = None,
                 reference: JointReference | None = None, dt: float = 0.004, substeps: int = 4,
                 velocity: str = "exact", cutoffs=(6.0, 4.0), sat: float | None = None,
                 noise: float = 0.0, quantization: float | None = None, seed: int = 0, elbow: str = "up",
                 voltage_limit: float | None = None, hf_cutoff: float = 10.0,
                 integrator: str = "rk4", kernel: str = "auto") -> AdaptiveILCResult:
    """Run K trials of the adaptive ILC (6.2)-(6.3) on the actuator-level arm.

    Parameters
    ----------
    iterations : int
        Number of trials K.
    model : ActuatedArm, optional
        The arm (default: :class:`ActuatedArm` with its documented defaults).
    gains : AdaptiveGains, optional
        Default: the thesis's K_P, K_D, Gamma.
    reference : JointReference, optional
        Default: the circle of sec. 6.2 (centre (0.5, 0), radius 0.3 m, T = 20 s) through
        inverse kinematics with ``elbow``, sampled at ``dt``.
    dt : float
        Control period (zero-order hold), s.
    substeps : int
        RK4 steps per control period (>= 4: at least 4x finer than the control).
    velocity : {"exact", "filtered"}
        e' from the simulated state, or from backward differences of the measured angles
        through first-order low-pass filters with ``cutoffs`` (rad/s, per joint).
    sat : float, optional
        Use sat(x / sat) instead of sgn(x) in eta, with the limit in deg/s.
    noise : float
        Standard deviation of the angle measurement noise, degrees (seeded by ``seed``).
    quantization : float, optional
        Encoder resolution, degrees.
    voltage_limit : float, optional
        Clip the command to +- this many volts (the DAC: 10).
    hf_cutoff : float
        Frequency above which command content counts as high-frequency torque energy, rad/s.
    integrator : {"rk4", "solve_ivp"}
        The fast fixed-step kernel, or scipy's adaptive RK45 per control period (reference).
    kernel : {"auto", "compiled", "python"}
        Where the trial loop runs: compiled (numba), or the Python reference loop (same
        results to rounding, ~100x slower). "auto": compiled for "rk4", Python for
        "solve_ivp" (scipy cannot be called from compiled code). The one used is recorded in
        ``config["kernel"]``.
    """
    K, dt = check_iterations(iterations), check_dt(dt)
    check_choice(velocity, "velocity", VELOCITIES)
    check_choice(integrator, "integrator", INTEGRATORS)
    kernel = _check_kernel(kernel, integrator)
    if not (isinstance(substeps, int) and substeps >= 4):
        raise ConfigError(f"'substeps' = {substeps!r}: expected a whole number >= 4 (4x finer than the control)")
    for name, value in (("sat", sat), ("quantization", quantization), ("voltage_limit", voltage_limit)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ConfigError(f"'{name}' = {value!r}: expected a positive number or None")
    if not (np.isfinite(noise) and noise >= 0):
        raise ConfigError(f"'noise' = {noise!r}: expected a standard deviation >= 0 degrees")
    cutoffs = tuple(float(c) for c in cutoffs)
    if len(cutoffs) != 2 or min(cutoffs) <= 0:
        raise ConfigError(f"'cutoffs' = {cutoffs!r}: expected two positive low-pass frequencies in rad/s")
    model = model or ActuatedArm()
    gains = gains or AdaptiveGains()
    reference = reference or joint_reference(circle(dt=dt), model.arm.a1, model.arm.a2, elbow=elbow)
    config = {"velocity": velocity, "cutoffs": list(cutoffs), "sat": sat, "noise": noise, "quantization": quantization,
              "seed": seed, "elbow": elbow, "substeps": substeps, "voltage_limit": voltage_limit,
              "hf_cutoff": hf_cutoff, "integrator": integrator, "kernel": kernel}
    if kernel == "compiled":
        trial = _compiled_trial(model, reference, gains, dt, config)
    else:
        step = model.stepper(dt, substeps) if integrator == "rk4" else _solve_ivp_stepper(model, dt)
        trial = _python_trial(step, reference, gains, dt, config)
    runs = _run(trial, reference, K, config)
    return _result(model, gains, reference, dt, config, runs)


def _check_kernel(kernel: str, integrator: str) -> str:
    """The kernel to use: "compiled" or "python"."""
    check_choice(kernel, "kernel", KERNELS)
    if integrator == "solve_ivp":
        if kernel == "compiled":
            raise ConfigError("'kernel' = 'compiled' with 'integrator' = 'solve_ivp': scipy's integrator runs only "
                              "in the Python loop; use kernel='python' (or 'auto')")
        return "python"
    return "python" if kernel == "python" else "compiled"


def parameter_bound(model: ActuatedArm, reference: JointReference) -> np.ndarray:
    """theta = (alpha, delta) of (6.6) for the actuator-level arm, volts per (deg/s) and volts.

    With M', C', B', G' the arm's terms in command volts and degrees: ||C'(q, x)|| <= k_c ||x||
    with k_c = sqrt(3) m2 l1 lc2 (from the Frobenius norm of (2.33)), beta = sup ||M' q_d'' +
    B' q_d'|| <= sup_q lambda_max(M') ||q_d''|| + ||B' q_d'||, k_g = sup ||G'||; then
    alpha = k_c sup ||q_d'||, delta = beta + k_g + k_c sup ||q_d'||^2 (sec. 6.1.1).
    """
    k = _common_gain(model)
    deg = math.pi / 180.0
    q2 = np.linspace(-math.pi, math.pi, 721)
    M = inertia_matrix(np.stack([np.zeros_like(q2), q2], axis=1), model.arm) + np.diag(model.reflected_inertia)
    lam = float(np.linalg.eigvalsh(M).max()) * deg / k
    kc = math.sqrt(3.0) * _lumped(model.arm)[1] * deg**2 / k
    speed = np.linalg.norm(reference.qd, axis=1)
    beta = float(np.max(lam * np.linalg.norm(reference.qdd, axis=1)
                        + np.linalg.norm(reference.qd * model.damping * deg / k, axis=1)))
    a = model.arm
    kg = a.gravity * math.hypot((a.m1 * a.lc1 + a.m2 * a.a1) + a.m2 * a.lc2, a.m2 * a.lc2) / k
    return np.array([kc * speed.max(), beta + kg + kc * speed.max() ** 2])


def composite_energy(model: ActuatedArm, gains: AdaptiveGains, theta_bound, q_deg, e, e_dot, theta, dt) -> float:
    """W_k(T) of (6.4) for one trial: final V_k plus 1/2 sum theta~^T Gamma^-1 theta~ dt."""
    k = _common_gain(model)
    M = model.inertia(np.radians(q_deg[-1])) * (math.pi / 180.0) / k
    V = 0.5 * e_dot[-1] @ M @ e_dot[-1] + 0.5 * e[-1] @ gains.kp @ e[-1]
    tilde = np.asarray(theta_bound)[None, :] - theta
    return float(V + 0.5 * dt * np.einsum("ni,ij,nj->", tilde, np.linalg.inv(gains.gamma), tilde))


def _common_gain(model: ActuatedArm) -> float:
    """The drives' common volts-to-torque gain; (6.4) needs a symmetric M', i.e. equal drives
    (the rig's two GM9434); for unequal drives the geometric mean is used."""
    return float(np.sqrt(np.prod(model.gains)))


def _run(trial, ref: JointReference, K: int, config: dict):
    """K trials of ``trial(theta, noise) -> (q, e_dot_true, tau)``, which updates theta in place."""
    n = ref.t.size
    rng = np.random.default_rng(config["seed"])
    theta = np.zeros((n, 2))
    out = {name: np.empty((K, n, 2)) for name in ("joints", "errors", "rates", "torques", "theta")}
    for k in progress(range(K), desc="adaptive ILC", unit="trial"):
        noise = rng.normal(0.0, config["noise"], (n, 2)) if config["noise"] > 0 else None
        q, e_dot_true, tau = trial(theta, noise)
        out["joints"][k], out["rates"][k], out["torques"][k] = q, e_dot_true, tau
        out["errors"][k] = ref.q - q
        out["theta"][k] = theta
    return out


def _compiled_trial(model: ActuatedArm, ref: JointReference, gains: AdaptiveGains, dt: float, config: dict):
    """The trial of :func:`ilc._kernels.adaptive_trial`, its arguments laid out once per run."""
    from . import _kernels   # numba loads (~0.5 s) only when a compiled run is asked for

    def as_c(a):   # one memory layout and dtype: a single compiled specialization serves all runs
        return np.ascontiguousarray(a, dtype=float)

    qd, wd = as_c(ref.q), as_c(ref.qd)
    kp, kd, G = as_c(gains.kp), as_c(gains.kd), as_c(gains.gamma)
    a1, a2 = (math.exp(-c * dt) for c in config["cutoffs"])
    options = (config["velocity"] == "filtered", a1, a2, config["sat"] or 0.0, config["quantization"] or 0.0,
               config["voltage_limit"] or math.inf)
    arm = (model.parameter_vector(), dt / config["substeps"], config["substeps"])
    zeros = np.zeros_like(qd)

    def trial(theta, noise):
        out = tuple(np.empty_like(qd) for _ in range(3))
        _kernels.adaptive_trial(qd, wd, theta, zeros if noise is None else as_c(noise), kp, kd, G, dt, *options,
                                *arm, *out)
        return out

    return trial


def _python_trial(step, ref, gains, dt, config):
    """The reference loop :func:`_trial` as ``trial(theta, noise)``."""
    def trial(theta, noise):
        return _trial(step, ref, gains, dt, theta, config, noise)

    return trial


def _trial(step, ref, gains, dt, theta, config, noise):
    """One trial in plain floats; updates ``theta`` in place (theta_k(t) = theta_{k-1}(t) + ...).

    Measurement, velocity estimate, (6.3), (6.2) and the arm step are one flat loop on
    purpose: helper calls per sample would cost as much as the integration itself.
    """
    n = ref.t.size
    qd, wd = ref.q.tolist(), ref.qd.tolist()
    th = theta.tolist()
    kp, kd, G = gains.kp.tolist(), gains.kd.tolist(), gains.gamma.tolist()
    filtered = config["velocity"] == "filtered"
    a1, a2 = (math.exp(-c * dt) for c in config["cutoffs"])
    sat, res, limit = config["sat"], config["quantization"], config["voltage_limit"]
    noise = noise.tolist() if noise is not None else None
    x = (math.radians(qd[0][0]), math.radians(qd[0][1]), math.radians(wd[0][0]), math.radians(wd[0][1]))
    joints, rates, torques = [], [], []
    prev1 = prev2 = v1 = v2 = 0.0
    for i in range(n):
        t1, t2 = x[0] * _R2D, x[1] * _R2D
        m1, m2 = (t1, t2) if noise is None else (t1 + noise[i][0], t2 + noise[i][1])
        if res is not None:
            m1, m2 = res * round(m1 / res), res * round(m2 / res)
        e1, e2 = qd[i][0] - m1, qd[i][1] - m2
        true_d1, true_d2 = wd[i][0] - x[2] * _R2D, wd[i][1] - x[3] * _R2D
        if filtered:
            d1, d2 = ((e1 - prev1) / dt, (e2 - prev2) / dt) if i else (0.0, 0.0)
            v1, v2 = a1 * v1 + (1 - a1) * d1, a2 * v2 + (1 - a2) * d2
            prev1, prev2 = e1, e2
            de1, de2 = v1, v2
        else:
            de1, de2 = true_d1, true_d2
        s1, s2 = _sign(de1, sat), _sign(de2, sat)
        r1, r2 = de1 * de1 + de2 * de2, s1 * de1 + s2 * de2  # eta^T e'
        th1 = th[i][0] + G[0][0] * r1 + G[0][1] * r2
        th2 = th[i][1] + G[1][0] * r1 + G[1][1] * r2
        th[i][0], th[i][1] = th1, th2
        u1 = kp[0][0] * e1 + kp[0][1] * e2 + kd[0][0] * de1 + kd[0][1] * de2 + de1 * th1 + s1 * th2
        u2 = kp[1][0] * e1 + kp[1][1] * e2 + kd[1][0] * de1 + kd[1][1] * de2 + de2 * th1 + s2 * th2
        if limit is not None:
            u1, u2 = max(-limit, min(limit, u1)), max(-limit, min(limit, u2))
        joints.append((t1, t2))
        rates.append((true_d1, true_d2))
        torques.append((u1, u2))
        if i < n - 1:
            x = step(*x, u1, u2)
    theta[:] = th
    return np.array(joints), np.array(rates), np.array(torques)


def _sign(x: float, sat: float | None) -> float:
    if sat is not None:
        return max(-1.0, min(1.0, x / sat))
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def _solve_ivp_stepper(model: ActuatedArm, period: float):
    """Reference integrator: scipy's RK45 over each held period, tight tolerances."""
    from scipy.integrate import solve_ivp

    def step(q1, q2, w1, w2, V1, V2):
        sol = solve_ivp(model.derivative, (0.0, period), (q1, q2, w1, w2), args=(np.array([V1, V2]),),
                        rtol=1e-10, atol=1e-12)
        return tuple(float(v) for v in sol.y[:, -1])

    return step


def _result(model, gains, ref, dt, config, out):
    bound = parameter_bound(model, ref)
    energy = np.array([composite_energy(model, gains, bound, q, e, r, th, dt) for q, e, r, th in
                       zip(out["joints"], out["errors"], out["rates"], out["theta"])])
    a = model.arm
    return AdaptiveILCResult(
        dt=dt, reference=ref, joints=out["joints"], end_effector=end_effector(out["joints"], a.a1, a.a2),
        errors=out["errors"], torques=out["torques"], theta=out["theta"],
        rms=rms(np.swapaxes(out["errors"], 1, 2)), sup=sup(np.swapaxes(out["errors"], 1, 2)),
        energy=energy, theta_bound=bound, hf_torque_energy=_hf_energy(out["torques"], dt, config["hf_cutoff"]),
        config=config, gains=gains,
        model={"arm": a.to_dict(), "motors": [m.to_dict() for m in model.motors],
               "joint_damping": list(model.joint_damping)},
    )


def _hf_energy(torques: np.ndarray, dt: float, cutoff: float) -> np.ndarray:
    """Energy of the command above ``cutoff`` rad/s per trial (Parseval on the trial's FFT)."""
    n = torques.shape[1]
    power = np.abs(scipy.fft.rfft(torques, axis=1)) ** 2
    omega = 2 * np.pi * scipy.fft.rfftfreq(n, dt)
    # sum_t x_hf(t)^2 = (1/n) sum_k c_k |X_k|^2 over the bins above the cutoff, c_k = 2 for the
    # bins that stand for a conjugate pair, 1 for DC and (n even) the Nyquist bin
    weight = np.where(omega > cutoff, 2.0, 0.0)
    weight[0] = min(weight[0], 1.0)
    if n % 2 == 0:
        weight[-1] = min(weight[-1], 1.0)
    return np.einsum("knj,n->k", power, weight) * dt / n


def model_from_dict(d: dict) -> ActuatedArm:
    """Rebuild the :class:`ActuatedArm` recorded in a result's ``model``."""
    return ActuatedArm(arm=ArmParameters.from_dict(d["arm"]),
                       motors=tuple(MotorParameters.from_dict(m) for m in d["motors"]),
                       joint_damping=tuple(d["joint_damping"]))
