"""Plant recovery from closed-loop experiments: the indirect method (4.1) and the direct method.

Indirect (thesis eq. 4.1): from the identified closed loop T and the known controller C,
G = T / (1 - T) / C. It is computed on state-space realizations (positive unity feedback
around T, then the inverse of the biproper C in series), followed by a minimal realization by
balanced truncation at a relative Hankel tolerance (:mod:`sysid._minimal`: the same order on
every machine), never by multiplying polynomials: the thesis's link-1 plant
(4.4) has coefficients up to 8e17, where polynomial products lose every digit of the small
ones. The result stores the check that proves it: the closed loop rebuilt from G and C,
G C / (1 + G C), against T over frequency.

Direct: an ARX model from the controller output u to the position y. Under feedback the
measurement noise reaches u, so the direct estimate is biased unless the noise model is right
(Ljung, *System Identification*, sec. 13.4); it is offered for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ModelError
from ilcbase.lti import check_siso, freqresp, is_continuous, sample_time

from ._minimal import balanced_minimal
from .arx import ArxModel, arx
from .fit import _matrices
from .record import Record

__all__ = ["IndirectResult", "indirect", "direct"]


@dataclass(frozen=True, eq=False)
class IndirectResult:
    """The plant recovered by (4.1).

    Attributes
    ----------
    system : StateSpace
        G, minimal, in the domain of T (discrete T gives the discrete plant).
    order : int
        States of the minimal G.
    order_before : int
        States of T/(1-T) C^-1 before the minimal realization.
    residual : float
        max |G C/(1 + G C) - T| / max |T| over ``omega``: the recovery reproduces T.
    omega : ndarray
        Frequencies (rad/s) of the check.
    hsv : ndarray
        Hankel singular values of T/(1-T) C^-1 relative to the largest; the states truncated
        are those below :data:`sysid._minimal.HANKEL_RTOL`.
    bound : float
        2 sum of the truncated relative HSVs, the a-priori relative error of the truncation.
    """

    system: control.StateSpace
    order: int
    order_before: int
    residual: float
    omega: np.ndarray
    hsv: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bound: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"system": encode_system(self.system), "order": self.order, "order_before": self.order_before,
                "residual": self.residual, "omega": self.omega.tolist(), "hsv": self.hsv.tolist(),
                "bound": self.bound}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "IndirectResult":
        return cls(decode_system(data["system"], "indirect 'system'"), data["order"], data["order_before"],
                   data["residual"], np.asarray(data["omega"], float), np.asarray(data.get("hsv", []), float),
                   float(data.get("bound", 0.0)))


def indirect(T, C) -> IndirectResult:
    """Plant from closed loop and controller, G = T / ((1 - T) C), thesis eq. (4.1).

    Parameters
    ----------
    T : TransferFunction or StateSpace
        Closed loop from set-point to output; its feedthrough must differ from 1.
    C : TransferFunction or StateSpace
        Controller in the same domain as T (a discrete T needs the digital controller the rig
        ran, e.g. :meth:`PDController.discrete`), biproper so that C^-1 is proper.

    Returns
    -------
    IndirectResult
    """
    T, C = check_siso(T, "T"), check_siso(C, "C")
    if is_continuous(T) != is_continuous(C) or not math.isclose(sample_time(T), sample_time(C), rel_tol=1e-9):
        raise ModelError(f"'C': sample time {sample_time(C)} s but 'T' has {sample_time(T)} s; expected the same "
                         "domain (for a discrete T use the digital controller the experiment ran)")
    Ts, Cs = _realization(T), _realization(C)
    d_t, d_c = float(Ts.D[0, 0]), float(Cs.D[0, 0])
    if math.isclose(d_t, 1.0, abs_tol=1e-12):
        raise ModelError("'T': feedthrough 1 makes 1 - T strictly proper, so T/(1-T) is improper; "
                         "expected T(inf) != 1")
    if d_c == 0.0:
        raise ModelError("'C': strictly proper, so 1/C is improper; (4.1) needs a biproper controller such as (4.2)")
    loop = _positive_unity_feedback(Ts, d_t)
    full = _inverse(Cs, d_c) * loop
    G, hsv, bound = balanced_minimal(full)
    omega = _check_grid(Ts)
    residual = _closed_loop_residual(G, C, T, omega)
    return IndirectResult(G, int(G.nstates), int(full.nstates), residual, omega, hsv, bound)


def direct(record: Record, order: int, *, nk: int = 1) -> ArxModel:
    """ARX plant model from the record's controller output u to its position y (na = nb = order).

    Returns the :class:`ArxModel`; its ``model`` is the discrete plant. Biased under feedback
    with measurement noise (module docstring).
    """
    return arx(record.y, record.u, order, order, nk, dt=record.dt, name=record.name, labels=("y", "u"))


def _realization(sys) -> control.StateSpace:
    """A state-space form; a transfer function by its observable canonical realization (fast)."""
    if isinstance(sys, control.StateSpace):
        return sys
    return control.ss(*_matrices(sys), sys.dt)


def _positive_unity_feedback(T: control.StateSpace, d: float) -> control.StateSpace:
    """T (1 - T)^-1 as a state-space system of the same order."""
    A, B, C = (np.asarray(M, dtype=float) for M in (T.A, T.B, T.C))
    g = 1.0 / (1.0 - d)
    return control.ss(A + g * B @ C, g * B, g * C, d * g, T.dt)


def _inverse(C: control.StateSpace, d: float) -> control.StateSpace:
    A, B, Cc = (np.asarray(M, dtype=float) for M in (C.A, C.B, C.C))
    return control.ss(A - B @ Cc / d, B / d, -Cc / d, 1.0 / d, C.dt)


def _check_grid(T: control.StateSpace, *, decades: float = 3.0, points: int = 200) -> np.ndarray:
    """Where a recovered plant is checked against its closed loop: ``decades`` below Nyquist up
    to it for a discrete T, two decades below to one above its poles for a continuous one."""
    dt = sample_time(T)
    if dt:
        return np.logspace(math.log10(10.0 ** -decades * math.pi / dt), math.log10(0.999 * math.pi / dt), points)
    p = np.abs(np.asarray(T.poles()))
    p = p[p > 0]
    low, high = (p.min(), p.max()) if p.size else (1.0, 1.0)
    return np.logspace(math.log10(low) - 2, math.log10(high) + 1, points)


def _closed_loop_residual(G, C, T, omega) -> float:
    g, c, t = (freqresp(s, omega)[:, 0, 0] for s in (G, C, T))
    rebuilt = g * c / (1.0 + g * c)
    return float(np.max(np.abs(rebuilt - t)) / np.max(np.abs(t)))
