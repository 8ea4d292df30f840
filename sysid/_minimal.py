"""Minimal realization by balanced truncation at a relative Hankel tolerance.

Plant recovery (4.1) builds G = C^-1 T (1 - T)^-1 in state space, so the controller's poles and
zeros appear as states that T's realization cancels exactly when T came from G and C. Which
states are "cancelled" must be decided the same way on every machine. A rank decision on a
staircase form (``control.minreal``, SLICOT TB01PD) compares pivots of the realization at hand
against a tolerance in its own units; the states it keeps then depend on the last bits of a
factorization (6 instead of 5 states on one CPU). Here the decision is made on the Hankel
singular values (HSVs), which are invariants of the transfer function: a cancelled mode has an
HSV at rounding level (about 1e-17 of the largest), a physical mode one set by the system
(the thesis's link-2 plant, sampled at 4 ms, has its smallest at 1.4e-12). States whose HSV is
below ``rtol`` times the largest are truncated (square-root balanced truncation, SLICOT
AB09AD); the error bound 2 sum(sigma_dropped) is stored with the result.

Balanced truncation needs a stable system. An unstable one (an integrating plant, a PI
controller's pole at z = 1) is first made stable without changing its controllable and
observable subspaces: A - alpha I in continuous time, A / rho in discrete time (the Krylov
subspaces of A and of a shifted or scaled A are the same), then mapped back.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import slycot

from ilcbase.lti import as_statespace, sample_time

__all__ = ["balanced_minimal", "HANKEL_RTOL"]

# HSVs below this fraction of the largest are rounding-level cancellations (module docstring):
# 1e4 above the cancellations seen (1e-17), 10x below the smallest physical HSV of the thesis plants.
HANKEL_RTOL = 1e-13
_MARGIN = 1e-6   # stability margin the shift or scaling leaves (relative)


def balanced_minimal(sys, rtol: float = HANKEL_RTOL):
    """(minimal system, relative HSVs, error bound) of ``sys`` by balanced truncation at ``rtol``.

    The HSVs are those of the (shifted or scaled) stable system the decision is made on,
    divided by the largest. If SLICOT cannot balance the system the realization is returned
    unchanged (it is correct, only possibly non-minimal).
    """
    ss = as_statespace(sys)
    n = ss.nstates
    if n == 0:
        return ss, np.zeros(0), 0.0
    A, B, C, D = (np.asarray(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
    dt = sample_time(ss)
    dico = "D" if dt else "C"
    As, undo = _stabilized(A, dt)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # SLICOT's note that the requested order exceeds the minimal one
            _, _, _, _, hsv = slycot.ab09ad(dico, "B", "N", n, B.shape[1], C.shape[0], As.copy(), B.copy(),
                                            C.copy(), nr=n)
            hsv = np.asarray(hsv[:n], dtype=float)
            if hsv[0] <= 0 or not np.all(np.isfinite(hsv)):
                return ss, np.zeros(n), 0.0
            keep = int(np.sum(hsv > rtol * hsv[0]))
            if keep == n:
                return ss, hsv / hsv[0], 0.0
            nr, Ar, Br, Cr, _ = slycot.ab09ad(dico, "B", "N", n, B.shape[1], C.shape[0], As.copy(), B.copy(),
                                              C.copy(), nr=keep)
    except slycot.exceptions.SlycotError:
        return ss, np.zeros(n), 0.0
    bound = 2.0 * float(np.sum(hsv[keep:])) / hsv[0]
    out = control.ss(undo(Ar[:nr, :nr]), Br[:nr], Cr[:, :nr], D, ss.dt)
    return out, hsv / hsv[0], bound


def _stabilized(A, dt):
    """A stable matrix with A's invariant subspaces, and the map back from a reduced one."""
    eig = np.linalg.eigvals(A)
    if dt:
        radius = float(np.max(np.abs(eig)))
        if radius < 1.0 - _MARGIN:
            return A, lambda Ar: Ar
        rho = radius * (1.0 + 1e-3) / (1.0 - _MARGIN)
        return A / rho, lambda Ar: Ar * rho
    abscissa = float(np.max(eig.real))
    scale = max(1.0, float(np.max(np.abs(eig))))
    if abscissa < -_MARGIN * scale:
        return A, lambda Ar: Ar
    alpha = abscissa + 1e-3 * scale
    identity = np.eye(A.shape[0])
    return A - alpha * identity, lambda Ar: Ar + alpha * np.eye(Ar.shape[0])
