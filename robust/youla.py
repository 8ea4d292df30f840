"""Youla parameterization of the stabilizing controllers and the ILC design interconnection.

Thesis sec. 5.3, with Gn = N1 / N2 and N1 X + N2 Y = 1 (:func:`robust.coprime_factors`):

    C = (X + N2 Q) / (Y - N1 Q)                      (5.3), Q stable
    Q = (C Y - X) / (N2 + N1 C)                      (its inverse, C stabilizing)
    S = N2 (Y - N1 Q),  T = N1 (X + N2 Q)
    M_Q = [[-W2 N1 X, W2 N1 X,  W2 N2],
           [-W1 N2 Y, W1 N2 Y, -W1 N2],
           [-N1,      N1,       0    ]]              (5.8), inputs (w1, w2, u), outputs (z1, z2, y)
    M1 = F_l(M_Q, Q) = [[-W2 T, W2 T], [-W1 S, W1 S]] (5.5)
"""

from __future__ import annotations

import control
import numpy as np

from ilcbase.errors import DesignError, ModelError
from ilcbase.lti import as_statespace, check_siso, freqresp, is_stable

from ._realization import minimal_realization
from ._timebase import common_dt
from .coprime import CoprimeFactors
from .lft import lft_lower
from .stability import check_stabilizing
from .weights import check_weight

__all__ = ["youla_controller", "youla_parameter", "generalized_plant", "m1_interconnection"]

_CHECK_RTOL = 1e-6
_SCALE_FLOOR = 1e-4


def youla_controller(factors: CoprimeFactors, Q) -> control.StateSpace:
    """The controller C = (X + N2 Q) / (Y - N1 Q) of a stable Youla parameter Q, eq. (5.3).

    Realized as C = -F_l(J, -Q) with the observer-based J of Zhou, Doyle & Glover (1996),
    Theorem 12.8, J = [[A + BF + HC + HDF, -H, B + HD], [F, 0, 1], [-(C + DF), 1, -D]] (the
    signs turn its positive-feedback K into the thesis's C): order n + n_Q, no cancellations.
    The result is checked against (5.3) evaluated from the factors on their grid.

    Raises
    ------
    ModelError
        If Q is not a stable SISO system on the plant's time base, or 1 - D_G D_Q = 0
        (the controller would be improper).
    """
    Q = _check_parameter(Q, factors)
    A, B, Cg, D, F, H = _matrices(factors)
    if abs(1.0 - float(D[0, 0] * Q.D[0, 0])) < 1e-12:
        raise ModelError("this Q gives an improper controller: 1 - D_G D_Q = 0 (Y - N1 Q vanishes at infinity)")
    J = control.ss(A + B @ F + H @ Cg + H @ D @ F, np.hstack([-H, B + H @ D]), np.vstack([F, -(Cg + D @ F)]),
                   np.block([[np.zeros((1, 1)), np.eye(1)], [np.eye(1), -D]]), factors.plant.dt)
    controller = minimal_realization(-lft_lower(J, -Q), factors.omega)
    _verify(controller, lambda r: _quotient(r["X"], r["N2"] * r["Q"], r["Y"] - r["N1"] * r["Q"]), factors, Q, "C(Q)")
    return controller


def youla_parameter(factors: CoprimeFactors, C) -> control.StateSpace:
    """The Youla parameter Q = (C Y - X) / (N2 + N1 C) of a stabilizing controller C.

    Realized as Q = -F_l(J_inv, -C), J_inv = [[A, -H, B], [-F, 0, 1], [C, 1, D]], the inverse
    of the map in :func:`youla_controller`; order n + n_C. For a stable plant (F = H = 0)
    this is Q = C / (1 + Gn C).

    Raises
    ------
    ModelError
        If C does not stabilize the plant of ``factors`` (its closed-loop poles are named).
    """
    C = check_siso(C, "C")
    check_stabilizing(C, factors.plant, name="C")
    C = as_statespace(C, "C")
    A, B, Cg, D, F, H = _matrices(factors)
    J_inv = control.ss(A, np.hstack([-H, B]), np.vstack([-F, Cg]),
                       np.block([[np.zeros((1, 1)), np.eye(1)], [np.eye(1), D]]), factors.plant.dt)
    Q = minimal_realization(-lft_lower(J_inv, -C), factors.omega)
    if not is_stable(Q):
        raise DesignError("youla_parameter: Q came out unstable although C stabilizes Gn; "
                          "the realization is too ill-conditioned")
    _verify(Q, lambda r: _quotient(r["C"] * r["Y"], -r["X"], r["N2"] + r["N1"] * r["C"]), factors, C, "Q(C)", key="C")
    return Q


def generalized_plant(factors: CoprimeFactors, W1, W2) -> control.StateSpace:
    """M_Q of eq. (5.8): inputs (w1, w2, u), outputs (z1, z2, y); M1 = F_l(M_Q, Q).

    A minimal realization (order n(W1) + n(W2) + n(Gn) for a stable plant), checked against
    (5.8) on the factors' grid.
    """
    W1, W2 = check_weight(W1, "W1"), check_weight(W2, "W2")
    common_dt(plant=factors.plant, W1=W1, W2=W2)
    f = factors
    W1, W2 = as_statespace(W1, "W1"), as_statespace(W2, "W2")
    # Entries used once each, e = w2 - w1: z1 = W2 (N1 X e + N2 u), z2 = W1 N2 (Y e - u), y = N1 e.
    parts = [W2 * f.N1 * f.X, W2 * f.N2, W1 * f.N2 * f.Y, W1 * f.N2, f.N1]
    into = np.array([[-1, 1, 0], [0, 0, 1], [-1, 1, 0], [0, 0, 1], [-1, 1, 0]], dtype=float)
    out = np.array([[1, 1, 0, 0, 0], [0, 0, 1, -1, 0], [0, 0, 0, 0, 1]], dtype=float)
    stacked = _append(parts)
    plant = control.ss(stacked.A, stacked.B @ into, out @ stacked.C, out @ stacked.D @ into, factors.plant.dt)
    plant = minimal_realization(plant, f.omega)
    _verify_mq(plant, f, W1, W2)
    return plant


def m1_interconnection(factors: CoprimeFactors, Q, W1, W2) -> control.StateSpace:
    """M1 = F_l(M_Q, Q) of eq. (5.5): 2x2, closed by Delta (upper) for robust performance."""
    Q = _check_parameter(Q, factors)
    return minimal_realization(lft_lower(generalized_plant(factors, W1, W2), Q), factors.omega)


def _check_parameter(Q, factors: CoprimeFactors) -> control.StateSpace:
    Q = check_siso(Q, "Q")
    common_dt(plant=factors.plant, Q=Q)
    if not is_stable(Q):
        raise ModelError("'Q' is unstable; the Youla parameter must be stable (eq. 5.3)")
    return as_statespace(Q, "Q")


def _matrices(factors: CoprimeFactors):
    p = factors.plant
    return p.A, p.B, p.C, p.D, factors.F, factors.H


def _responses(factors: CoprimeFactors, **extra) -> dict:
    names = ("N1", "N2", "X", "Y")
    r = {name: freqresp(getattr(factors, name), factors.omega)[:, 0, 0] for name in names}
    r.update({name: freqresp(sys, factors.omega)[:, 0, 0] for name, sys in extra.items()})
    return r


def _quotient(a, b, den):
    """(a + b) / den and the size of its terms, |a| + |b| over |den|, as the error scale."""
    return (a + b) / den, (np.abs(a) + np.abs(b)) / np.abs(den)


def _verify(result, formula, factors, given, label, key="Q") -> None:
    """Compare a realization with its formula, relative to the size of the formula's terms.

    Where every term nearly vanishes (a discrete controller's zero at z = -1, at the Nyquist
    frequency) rounding dominates any relative comparison, so the scale has a floor of
    ``_SCALE_FLOOR`` times its largest value on the grid.
    """
    r = _responses(factors, **{key: given})
    expected, scale = formula(r)
    got = freqresp(result, factors.omega)[:, 0, 0]
    floor = max(_SCALE_FLOOR * float(np.max(scale)), np.finfo(float).tiny)
    error = np.max(np.abs(got - expected) / (scale + floor))
    if error > _CHECK_RTOL:
        raise DesignError(f"{label}: the realization differs from its formula by {error:.1e} (relative)")


def _verify_mq(plant, factors, W1, W2) -> None:
    r = _responses(factors, W1=W1, W2=W2)
    top = np.stack([-r["W2"] * r["N1"] * r["X"], r["W2"] * r["N1"] * r["X"], r["W2"] * r["N2"]], -1)
    mid = np.stack([-r["W1"] * r["N2"] * r["Y"], r["W1"] * r["N2"] * r["Y"], -r["W1"] * r["N2"]], -1)
    low = np.stack([-r["N1"], r["N1"], np.zeros_like(r["N1"])], -1)
    expected = np.stack([top, mid, low], 1)
    error = np.max(np.abs(freqresp(plant, factors.omega) - expected)) / max(np.abs(expected).max(), 1e-300)
    if error > _CHECK_RTOL:
        raise DesignError(f"M_Q: the realization differs from (5.8) by {error:.1e} (relative)")


def _append(parts: list[control.StateSpace]) -> control.StateSpace:
    """Block-diagonal stacking of SISO systems (inputs and outputs in order)."""
    return control.append(*[as_statespace(p) for p in parts])
