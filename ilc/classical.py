"""Classical ILC update laws for MIMO LTI systems (thesis sec. 1.3-1.4).

For x' = A x + B u, y = C x (1.5), trial after trial:

- D-type (1.3): u_{k+1} = u_k + Gamma e_k',
- PD-type (1.4): u_{k+1} = u_k + Gamma (e_k' - R e_k),
- PID-type (1.7): u_{k+1} = u_k + Gamma (e_k' + Q0 e_k + Q1 int_0^t e_k),

all of them u_{k+1} = u_k + Gamma (e_k' + P e_k + I int e_k) with (P, I) = (0, 0), (-R, 0),
(Q0, Q1). They converge when ||I - Gamma C B|| < 1 (1.6, 1.11), and with a fixed initial state
x_k(0) = x0 the error converges to the solution of e' + P e + I int e = 0 from e(0) = C(x_d(0) -
x0): for the D-type law lim y_k = y_d + C x0 (sec. 1.4; the printed (1.10) lost the
derivative of delta y, which its condition (1.11) and its limit require), for the PD-type
y_d + e^{Rt} C x0, for the PID-type (1.8) y_d + C_R e^{A_R t} xi_0.

Implementation on the samples t_n = n dt, inputs held (ZOH, simulated exactly):
e'[n] = (e[n+1] - e[n]) / dt and int e[n] = dt sum_{j<n} e[j], the differences a real-time
implementation uses. The sampled fixed point is then the forward-Euler solution of the same
equation, which tends to the continuous limit as dt -> 0 (first order in dt).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from ilcbase.errors import ConfigError, DataError, ModelError
from ilcbase.lti import as_statespace
from ilcbase.progress import progress

from ._checks import check_dt, check_iterations
from .norms import rms, sup
from .sampled import _hold_matrices, _powers_times, finite_response

__all__ = ["UpdateLaw", "d_type", "pd_type", "pid_type", "contraction_factor", "initial_error_limit",
           "ClassicalILCResult", "classical_ilc"]


@dataclass(frozen=True)
class UpdateLaw:
    """u_{k+1} = u_k + Gamma (e_k' + P e_k + I int_0^t e_k).

    Attributes
    ----------
    kind : str
        "D" (1.3), "PD" (1.4) or "PID" (1.7).
    gamma : ndarray, shape (r, m)
        Learning gain Gamma.
    proportional, integral : ndarray, shape (m, m)
        P (= -R for PD, Q0 for PID) and I (= Q1 for PID).
    """

    kind: str
    gamma: np.ndarray
    proportional: np.ndarray
    integral: np.ndarray

    def to_dict(self) -> dict:
        return {"kind": self.kind, "gamma": self.gamma.tolist(), "proportional": self.proportional.tolist(),
                "integral": self.integral.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "UpdateLaw":
        return cls(d["kind"], *(np.asarray(d[k], float) for k in ("gamma", "proportional", "integral")))


def d_type(gamma) -> UpdateLaw:
    """D-type law (1.3): u_{k+1} = u_k + Gamma e_k'."""
    g = _matrix(gamma, "gamma")
    return UpdateLaw("D", g, np.zeros((g.shape[1],) * 2), np.zeros((g.shape[1],) * 2))


def pd_type(gamma, R) -> UpdateLaw:
    """PD-type law (1.4): u_{k+1} = u_k + Gamma (e_k' - R e_k)."""
    g = _matrix(gamma, "gamma")
    return UpdateLaw("PD", g, -_square(R, "R", g.shape[1]), np.zeros((g.shape[1],) * 2))


def pid_type(gamma, Q0, Q1) -> UpdateLaw:
    """PID-type law (1.7): u_{k+1} = u_k + Gamma (e_k' + Q0 e_k + Q1 int_0^t e_k)."""
    g = _matrix(gamma, "gamma")
    return UpdateLaw("PID", g, _square(Q0, "Q0", g.shape[1]), _square(Q1, "Q1", g.shape[1]))


def contraction_factor(system, gamma, dt: float | None = None) -> float:
    """||I - Gamma C B||_2 of (1.6)/(1.11); < 1 means the learning contracts.

    With ``dt``, the factor of the sampled law instead: ||I - Gamma C Gamma_d / dt|| with
    Gamma_d = int_0^dt e^{A s} ds B, the diagonal block of the lifted iteration matrix, which
    tends to the continuous one as dt -> 0.
    """
    sys = _check_system(system)
    g = _matrix(gamma, "gamma", (sys.ninputs, sys.noutputs))
    if dt is None:
        markov = np.asarray(sys.C) @ np.asarray(sys.B)
    else:
        _, Bd, _, _ = _hold_matrices(sys, check_dt(dt), "zoh")
        markov = np.asarray(sys.C) @ Bd / dt
    return float(np.linalg.norm(np.eye(sys.ninputs) - g @ markov, 2))


def initial_error_limit(law: UpdateLaw, e0, t) -> np.ndarray:
    """The continuous limit error of sec. 1.3-1.4 for an initial error e0 = C (x_d(0) - x0).

    Solves e' + P e + I int e = 0, e(0) = e0: with z = int e, (z, e)' = [[0, I], [-I_, -P]] (z, e),
    i.e. (1.8) with A_R = [[0, I], [-Q1, -Q0]]; the D-type law gives e = e0, the PD-type
    e = e^{R t} e0. Returns shape (len(t), m); lim y_k = y_d - e.
    """
    e0 = np.atleast_1d(np.asarray(e0, float))
    m = e0.size
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-law.integral, -law.proportional]])
    start = np.concatenate([np.zeros(m), e0])
    return np.array([(scipy.linalg.expm(A * ti) @ start)[m:] for ti in np.asarray(t, float)])


@dataclass(frozen=True)
class ClassicalILCResult:
    """Trials of a classical update law.

    Attributes
    ----------
    dt : float
        Sample time, s.
    law : UpdateLaw
    x0 : ndarray, shape (n,)
        Initial state of every trial.
    errors : ndarray, shape (K, N, m)
        e_k = y_d - y_k at the samples.
    inputs : ndarray, shape (K, N, r)
        u_k (held between samples).
    rms, sup : ndarray, shape (K, m)
        Norms of each output's error per trial.
    contraction : float
        Sampled ||I - Gamma C Gamma_d/dt||.
    """

    dt: float
    law: UpdateLaw
    x0: np.ndarray
    errors: np.ndarray
    inputs: np.ndarray
    rms: np.ndarray
    sup: np.ndarray
    contraction: float

    def to_dict(self) -> dict:
        return {"dt": self.dt, "law": self.law.to_dict(), "x0": self.x0, "errors": self.errors,
                "inputs": self.inputs, "rms": self.rms, "sup": self.sup, "contraction": self.contraction}

    @classmethod
    def from_dict(cls, d: dict) -> "ClassicalILCResult":
        return cls(float(d["dt"]), UpdateLaw.from_dict(d["law"]), *(np.asarray(d[k], float) for k in
                   ("x0", "errors", "inputs", "rms", "sup")), float(d["contraction"]))

    def plot(self, plot_type: str = "convergence", *, trials=None, ax=None):
        """Error norms per trial, or the error of chosen trials, for each output.

        Parameters
        ----------
        plot_type : {"convergence", "error"}
            "convergence" (axes 1 x 1): RMS and sup of each output's error per trial k, log
            scale. "error" (axes m x 1, one per output): e_k(t) of the chosen ``trials``.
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
        K, N, m = self.errors.shape
        names = [""] if m == 1 else [f" y{i + 1}" for i in range(m)]
        title = f"{self.law.kind}-type ILC (contraction {self.contraction:.4g})"
        if kind == "convergence":
            series = {}
            for i, name in enumerate(names):
                series.update({f"RMS{name}": self.rms[:, i], f"sup{name}": self.sup[:, i]})
            return per_trial(ax, series, ylabel="error norm", title=title)
        chosen = check_trials(trials, K, (1, K))
        t = self.dt * np.arange(N)
        panels = [(f"error{name}", {f"trial {k}": self.errors[k - 1, :, i] for k in chosen})
                  for i, name in enumerate(names)]
        return time_panels(ax, t, panels, title=title)


def classical_ilc(system, law: UpdateLaw, reference, dt: float, iterations: int = 30, *, x0=None,
                  u1=None) -> ClassicalILCResult:
    """Simulate K trials of a classical update law on x' = A x + B u, y = C x.

    Parameters
    ----------
    system : StateSpace or TransferFunction
        Continuous-time, D = 0 (the laws differentiate y = C x).
    law : UpdateLaw
        From :func:`d_type`, :func:`pd_type` or :func:`pid_type`.
    reference : array_like, shape (N, m) or (N,)
        y_d at t = n dt.
    dt : float
        Sample time, s.
    iterations : int
        Number of trials.
    x0 : array_like, shape (n,), optional
        The same initial state in every trial (default zero).
    u1 : array_like, shape (N, r), optional
        Input of the first trial (default zero).
    """
    sys = _check_system(system)
    dt, K = check_dt(dt), check_iterations(iterations)
    yd = _reference(reference, sys.noutputs)
    if law.gamma.shape != (sys.ninputs, sys.noutputs):
        raise ConfigError(f"law gamma: expected shape {(sys.ninputs, sys.noutputs)}, got {law.gamma.shape}")
    x0 = np.zeros(sys.nstates) if x0 is None else _vector(x0, "x0", sys.nstates)
    u = np.zeros((yd.shape[0], sys.ninputs)) if u1 is None else np.asarray(u1, float).reshape(yd.shape[0], -1)
    errors, inputs = _trials(sys, law, yd, dt, K, x0, u)
    by_output = np.swapaxes(errors, 1, 2)
    return ClassicalILCResult(dt, law, x0, errors, inputs, rms(by_output), sup(by_output),
                              contraction_factor(sys, law.gamma, dt))


def _trials(sys, law, yd, dt, K, x0, u):
    n = yd.shape[0]
    response = finite_response(sys, dt, n, "zoh")
    Phi, _, _, _ = _hold_matrices(sys, dt, "zoh")
    free = (np.asarray(sys.C) @ _powers_times(Phi, x0[:, None], n))[:, :, 0]
    errors, inputs = np.empty((K,) + yd.shape), np.empty((K,) + u.shape)
    for k in progress(range(K), desc="ILC trials", unit="trial"):
        e = yd - free - response(u)
        errors[k], inputs[k] = e, u
        u = u + _increment(law, e, dt)
    return errors, inputs


def _increment(law: UpdateLaw, e: np.ndarray, dt: float) -> np.ndarray:
    """Gamma (e'[n] + P e[n] + I dt sum_{j<n} e[j]); zero at the last sample, whose input
    reaches no output sample of the trial."""
    derivative = np.zeros_like(e)
    derivative[:-1] = (e[1:] - e[:-1]) / dt
    integral = dt * np.vstack([np.zeros((1, e.shape[1])), np.cumsum(e[:-1], axis=0)])
    signal = derivative + e @ law.proportional.T + integral @ law.integral.T
    signal[-1] = 0.0
    return signal @ law.gamma.T


def _check_system(system) -> control.StateSpace:
    sys = as_statespace(system, "system")
    if control.isdtime(sys, strict=True):
        raise ModelError(f"'system': expected a continuous-time system, got dt = {sys.dt}")
    if np.any(np.asarray(sys.D) != 0):
        raise ModelError("'system': D must be zero; the laws of sec. 1.3 need y = C x (relative degree one)")
    return sys


def _reference(reference, m: int) -> np.ndarray:
    yd = np.asarray(reference, float)
    yd = yd[:, None] if yd.ndim == 1 else yd
    if yd.ndim != 2 or yd.shape[1] != m or yd.shape[0] < 2 or not np.all(np.isfinite(yd)):
        raise DataError(f"'reference': expected shape (N >= 2, {m}) of finite samples, got {np.shape(reference)}")
    return yd


def _matrix(value, name: str, shape=None) -> np.ndarray:
    array = np.atleast_2d(np.asarray(value, float))
    if array.ndim != 2 or not np.all(np.isfinite(array)) or (shape and array.shape != shape):
        raise ConfigError(f"'{name}': expected a finite matrix{f' of shape {shape}' if shape else ''}, "
                          f"got shape {np.shape(value)}")
    return array


def _square(value, name: str, m: int) -> np.ndarray:
    return _matrix(value, name, (m, m))


def _vector(value, name: str, n: int) -> np.ndarray:
    array = np.asarray(value, float).reshape(-1)
    if array.size != n:
        raise ConfigError(f"'{name}': expected {n} values, got {array.size}")
    return array
