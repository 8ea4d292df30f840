"""Robust ILC trials (thesis fig. 5.2, sec. 5.1 and 5.5).

Trial k applies u_k = F C e_k + V_k to the true plant G, starting from rest, and the learning
rule V_{k+1} = W1 (V_k + U_k), V_1 = 0, with U_k = F C e_k, prepares the next trial. The
fixed point is the limit error (5.2),
e_inf = L^-1{(1 - W1) / (1 - W1 + F C G) Y_d}, and the map V_k -> V_{k+1} contracts at
frequency w by |W1 S_G(jw)|, S_G = 1 / (1 + F C G) the sensitivity of the *true* loop:
where that factor exceeds 1, error content grows from trial to trial.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ModelError
from ilcbase.lti import as_statespace, freqresp
from ilcbase.progress import progress

from ._checks import (
    check_choice,
    check_continuous_siso,
    check_dt,
    check_iterations,
    check_learning_filter,
    check_reference,
)
from .norms import rms, sup
from .sampled import HOLDS, _balanced, finite_response, hold_equivalent, sampled_loop

__all__ = ["Contraction", "RobustILCResult", "robust_ilc", "limit_error", "frequency_contraction"]


@dataclass(frozen=True)
class Contraction:
    """Per-frequency contraction factor |W1 S_G| of the learning map on the true loop.

    Attributes
    ----------
    omega : ndarray
        Frequencies, rad/s (up to the Nyquist frequency pi/dt).
    continuous : ndarray
        |W1(jw) S_G(jw)| of the continuous loop.
    sampled : ndarray
        |W1_d S_d(e^{jw dt})| of the sampled loop the simulator runs (hold of V, W1 and S).
    peak, peak_omega : float
        Maximum of ``sampled`` and where it occurs.
    growing : list of [float, float]
        Frequency bands where ``sampled`` exceeds 1: error content there grows per trial.
    """

    omega: np.ndarray
    continuous: np.ndarray
    sampled: np.ndarray
    peak: float
    peak_omega: float
    growing: list

    def to_dict(self) -> dict:
        return {"omega": self.omega, "continuous": self.continuous, "sampled": self.sampled,
                "peak": self.peak, "peak_omega": self.peak_omega, "growing": [list(b) for b in self.growing]}

    @classmethod
    def from_dict(cls, d: dict) -> "Contraction":
        return cls(np.asarray(d["omega"]), np.asarray(d["continuous"]), np.asarray(d["sampled"]),
                   float(d["peak"]), float(d["peak_omega"]), [list(map(float, b)) for b in d["growing"]])


@dataclass(frozen=True)
class RobustILCResult:
    """Trials of the robust ILC scheme and the checks that explain them.

    Attributes
    ----------
    dt : float
        Sample time, s.
    hold : str
        Hold of the learned input V and of W1: "zoh" (DAC) or "foh".
    reference : ndarray, shape (N,)
        y_d at t = n dt.
    errors, inputs, learned : ndarray, shape (K, N)
        e_k, total plant input u_k = F C e_k + V_k, and V_k, for trials k = 1..K.
    rms, sup : ndarray, shape (K,)
        Norms of sec. 5.5 of each trial's error.
    limit_error : ndarray (N,) or None
        e_inf of (5.2), simulated in continuous time independently of the trials; None when
        (1 - W1 + F C G) has zeros in the closed right half-plane, where (5.2) has no
        stable meaning.
    limit_rms, limit_sup : float or None
        Norms of ``limit_error``.
    contraction : Contraction
        |W1 S_G| per frequency of the true loop.
    stability_margin : float
        -max Re(pole) of the true closed loop, 1/s (> 0: the loop is stable).
    monotone : bool
        Whether the RMS sequence never increases (to 1e-12 relative).
    final_change : float or None
        RMS(e_K - e_{K-1}) / RMS(e_1): how far the last trial still moved (None for K = 1).
    diagnosis : str
        What the contraction and the limit mean for this run, in words.
    systems : dict of str to LTI
        The plant, controller, W1 and filter (or None) that were simulated.
    """

    dt: float
    hold: str
    reference: np.ndarray
    errors: np.ndarray
    inputs: np.ndarray
    learned: np.ndarray
    rms: np.ndarray
    sup: np.ndarray
    limit_error: np.ndarray | None
    limit_rms: float | None
    limit_sup: float | None
    contraction: Contraction
    stability_margin: float
    monotone: bool
    final_change: float | None
    diagnosis: str
    systems: dict

    @property
    def iterations(self) -> int:
        return int(self.errors.shape[0])

    def to_dict(self) -> dict:
        """Lossless dict; long signals stay numpy arrays (see :func:`ilc.records.split_arrays`)."""
        return {
            "dt": self.dt, "hold": self.hold, "iterations": self.iterations,
            "reference": self.reference, "errors": self.errors, "inputs": self.inputs,
            "learned": self.learned, "rms": self.rms.tolist(), "sup": self.sup.tolist(),
            "limit_error": self.limit_error, "limit_rms": self.limit_rms, "limit_sup": self.limit_sup,
            "contraction": self.contraction.to_dict(), "stability_margin": self.stability_margin,
            "monotone": self.monotone, "final_change": self.final_change, "diagnosis": self.diagnosis,
            "systems": {k: (None if v is None else encode_system(v)) for k, v in self.systems.items()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> "RobustILCResult":
        limit = d["limit_error"]
        return cls(
            dt=float(d["dt"]), hold=d["hold"], reference=np.asarray(d["reference"]),
            errors=np.asarray(d["errors"]), inputs=np.asarray(d["inputs"]), learned=np.asarray(d["learned"]),
            rms=np.asarray(d["rms"], float), sup=np.asarray(d["sup"], float),
            limit_error=None if limit is None else np.asarray(limit),
            limit_rms=d["limit_rms"], limit_sup=d["limit_sup"],
            contraction=Contraction.from_dict(d["contraction"]), stability_margin=float(d["stability_margin"]),
            monotone=bool(d["monotone"]), final_change=d["final_change"], diagnosis=d["diagnosis"],
            systems={k: (None if v is None else decode_system(v, f"systems.{k}")) for k, v in d["systems"].items()},
        )


def robust_ilc(plant, controller, W1, reference, dt: float, iterations: int = 30, *, filter=None,
               hold: str = "zoh", omega=None) -> RobustILCResult:
    """Simulate K trials of the robust ILC scheme of fig. 5.2 exactly.

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        The true plant G: Gn, a perturbed (1 + Delta W2) Gn (``robust.perturbed_plant``), or
        a higher-order "truth" such as (4.5). Continuous time.
    controller : TransferFunction or StateSpace
        Feedback controller C, continuous time.
    W1 : TransferFunction, StateSpace or float
        Learning filter: proper, stable (W1 = 1 is the boundary case of sec. 5.5).
    reference : array_like, shape (N,)
        y_d(n dt), n = 0..N-1 (the thesis: 100 sin(0.1571 t), y_d(0) = 0).
    dt : float
        Sample time, s (the rig: 0.004).
    iterations : int
        Number of trials K.
    filter : TransferFunction or StateSpace, optional
        Implementation low-pass F of sec. 5.6, in series with C.
    hold : {"zoh", "foh"}
        Hold of V and W1 (see :mod:`ilc.sampled`); y_d is always interpolated linearly.
    omega : array_like, optional
        Frequencies for the contraction factor; default 2000 points from 1e-3 rad/s to pi/dt.

    Returns
    -------
    RobustILCResult
    """
    reference = check_reference(reference)
    dt, K = check_dt(dt), check_iterations(iterations)
    check_choice(hold, "hold", HOLDS)
    W1 = check_learning_filter(W1)
    G, C = check_continuous_siso(plant, "plant"), check_continuous_siso(controller, "controller")
    F = None if filter is None else check_continuous_siso(filter, "filter")
    loop = sampled_loop(G, C, dt, reference.size, filter=F, hold=hold)
    learn = finite_response(W1, dt, reference.size, hold)
    errors, inputs, learned = _trials(loop, learn, reference, K)
    omega = _default_omega(dt) if omega is None else np.asarray(omega, float)
    contraction = frequency_contraction(G, C, W1, omega, filter=F, dt=dt, hold=hold, loop=loop)
    limit = _limit_or_none(G, C, W1, reference, dt, F)
    return _result(dt, hold, reference, errors, inputs, learned, limit, contraction, loop,
                   {"plant": G, "controller": C, "W1": W1, "filter": F})


def limit_error(plant, controller, W1, reference, dt: float, *, filter=None) -> np.ndarray:
    """Limit error (5.2), e_inf = L^-1{(1 - W1)/(1 - W1 + F C G) Y_d}, in continuous time.

    Simulated with python-control's ``forced_response`` (y_d linear between samples), which
    shares nothing with the trial simulator. Raises ModelError when the transfer function is
    unstable, i.e. (1 - W1 + F C G) has closed right half-plane zeros.
    """
    reference, dt = check_reference(reference), check_dt(dt)
    W1 = check_learning_filter(W1)
    G, C = check_continuous_siso(plant, "plant"), check_continuous_siso(controller, "controller")
    F = None if filter is None else check_continuous_siso(filter, "filter")
    return _limit_kernel(G, C, W1, reference, dt, F)


def frequency_contraction(plant, controller, W1, omega, *, filter=None, dt: float, hold: str = "zoh",
                          loop=None) -> Contraction:
    """|W1 S_G| per frequency, continuous and as sampled by the simulator (sec. 5.1).

    ``loop`` (a :class:`ilc.sampled.SampledLoop` of the same systems) avoids re-sampling.
    """
    omega, dt = np.asarray(omega, float), check_dt(dt)
    G, C = check_continuous_siso(plant, "plant"), check_continuous_siso(controller, "controller")
    W1 = check_learning_filter(W1)
    filter = None if filter is None else check_continuous_siso(filter, "filter")
    L = freqresp(G, omega)[:, 0, 0] * freqresp(C, omega)[:, 0, 0]
    if filter is not None:
        L = L * freqresp(filter, omega)[:, 0, 0]
    continuous = np.abs(freqresp(W1, omega)[:, 0, 0] / (1.0 + L))
    loop = loop or sampled_loop(G, C, dt, 2, filter=filter, hold=hold)
    s_d = freqresp(loop.discrete, omega)[:, 1, 0]
    sampled = np.abs(freqresp(hold_equivalent(W1, dt, hold), omega)[:, 0, 0] * s_d)
    i = int(np.argmax(sampled))
    return Contraction(omega, continuous, sampled, float(sampled[i]), float(omega[i]), _bands(omega, sampled > 1.0))


def _trials(loop, learn, reference: np.ndarray, K: int, show: bool = True):
    n = reference.size
    from_reference = loop.reference(reference)
    errors, inputs, learned = (np.empty((K, n)) for _ in range(3))
    V = np.zeros(n)
    for k in progress(range(K), desc="ILC trials", unit="trial") if show else range(K):
        out = from_reference + loop.learned(V)
        errors[k], inputs[k], learned[k] = out[:, 0], out[:, 1], V
        V = learn(out[:, 1])[:, 0]
    return errors, inputs, learned


def _limit_kernel(G, C, W1, reference, dt, F) -> np.ndarray:
    t = np.arange(reference.size) * dt
    one = control.ss([], [], [], [[1.0]])
    W = _balanced(as_statespace(W1))
    loop_gain = _balanced(as_statespace(C)) * _balanced(as_statespace(G))
    if F is not None:
        loop_gain = _balanced(as_statespace(F)) * loop_gain
    if np.allclose(freqresp(one - W, [0.0, 1.0, 1e3])[:, 0, 0], 0.0, atol=1e-14):
        return np.zeros_like(reference)  # W1 = 1: (5.2) is identically zero
    H = control.feedback(one, loop_gain - W) * (one - W)
    p = np.linalg.eigvals(H.A) if H.nstates else np.zeros(0)
    if p.size and p.real.max() >= 0:
        raise ModelError(
            f"(5.2) is unstable: 1 - W1 + F C G has a zero at {p[np.argmax(p.real)]:.6g}; "
            "the iteration has no bounded limit"
        )
    return np.asarray(control.forced_response(H, t, reference).outputs, float).reshape(-1)


def _limit_or_none(G, C, W1, reference, dt, F):
    try:
        return _limit_kernel(G, C, W1, reference, dt, F)
    except ModelError:
        return None


def _default_omega(dt: float) -> np.ndarray:
    return np.logspace(-3, np.log10(np.pi / dt), 2000)


def _bands(omega: np.ndarray, mask: np.ndarray) -> list:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [[float(omega[a]), float(omega[b - 1])] for a, b in zip(edges[::2], edges[1::2])]


def _result(dt, hold, reference, errors, inputs, learned, limit, contraction, loop, systems):
    norms_rms, norms_sup = rms(errors), sup(errors)
    K = errors.shape[0]
    change = None if K == 1 else float(rms(errors[-1] - errors[-2]) / max(norms_rms[0], 1e-300))
    monotone = bool(np.all(np.diff(norms_rms) <= 1e-12 * norms_rms[0]))
    limit_rms = None if limit is None else float(rms(limit))
    limit_sup = None if limit is None else float(sup(limit))
    return RobustILCResult(
        dt=dt, hold=hold, reference=reference, errors=errors, inputs=inputs, learned=learned,
        rms=norms_rms, sup=norms_sup, limit_error=limit, limit_rms=limit_rms, limit_sup=limit_sup,
        contraction=contraction, stability_margin=float(-loop.poles.real.max()) if loop.poles.size else np.inf,
        monotone=monotone, final_change=change,
        diagnosis=_diagnosis(norms_rms, limit_rms, contraction), systems=systems,
    )


def _diagnosis(norms_rms, limit_rms, c: Contraction) -> str:
    best = int(np.argmin(norms_rms))
    text = [f"RMS error {norms_rms[0]:.4g} at trial 1, {norms_rms[-1]:.4g} at trial {norms_rms.size}"
            f" (lowest {norms_rms[best]:.4g} at trial {best + 1})."]
    if limit_rms is not None:
        text.append(f"The limit (5.2) has RMS {limit_rms:.4g}.")
    if c.peak < 1.0:
        text.append(f"The contraction |W1 S_G| of the true loop stays below 1 (peak {c.peak:.4g} at "
                    f"{c.peak_omega:.4g} rad/s), so the learned input converges to its fixed point.")
        return " ".join(text)
    bands = ", ".join(f"{lo:.4g}-{hi:.4g} rad/s" for lo, hi in c.growing)
    text.append(
        f"The contraction |W1 S_G| of the true loop exceeds 1 in {bands} (peak {c.peak:.4g} at "
        f"{c.peak_omega:.4g} rad/s): error content there grows by up to {100 * (c.peak - 1):.3g} % per trial. "
        "Low frequencies learn quickly, so the error first falls; the growing band takes over later and the "
        "error rises again. With W1 = 1 this is the boundary of the robust performance condition (5.1): "
        "|W1 S| -> 1 at high frequency, so any loop with max |S_G| > 1 there diverges eventually. "
        "Remedies: a W1 that rolls off below that band (a Q-filter), or a controller with |S_G| < 1/|W1| in it; "
        "in practice stop learning at the trial with the lowest error."
    )
    return " ".join(text)
