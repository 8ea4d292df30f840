"""Shared helpers: a frequency grid that covers a set of systems, a verified minimal realization, and
the TB01ID state scaling."""

from __future__ import annotations

import control
import numpy as np

from ilcbase.lti import as_lti, as_statespace, freqresp, poles, sample_time

__all__ = ["covering_grid", "minimal_realization", "relative_mismatch", "scaled", "tb01id_scaled"]

_MATCH_RTOL = 1e-8
_TOLERANCES = (0.0, 1e-12, 1e-10, 1e-8)


def covering_grid(*systems, points: int = 400, decades_beyond: float = 2.0) -> np.ndarray:
    """Log-spaced frequencies (rad/s) from below the slowest to beyond the fastest pole or zero.

    Discrete systems cap the grid at their Nyquist frequency. Static systems contribute 1 rad/s.
    """
    corners, nyquist = [], np.inf
    for sys in systems:
        sys = as_lti(sys)
        roots = np.concatenate([poles(sys), np.asarray(control.zeros(sys), dtype=complex).ravel()])
        dt = sample_time(sys)
        if dt:
            nyquist = min(nyquist, np.pi / dt)
            roots = np.log(roots[roots != 0]) / dt
        size = np.abs(roots[np.isfinite(roots)])
        corners.extend(size[size > 0].tolist())
    corners = corners or [1.0]
    low = np.log10(min(corners)) - decades_beyond
    high = min(np.log10(max(corners)) + decades_beyond, np.log10(nyquist) if np.isfinite(nyquist) else np.inf)
    if high <= low:
        high = low + 1.0
    return np.logspace(low, high, points)


def relative_mismatch(a, b, omega) -> float:
    """max over omega of sigma_max(a - b) / sigma_max(b), for two systems of equal shape."""
    ra, rb = freqresp(a, omega), freqresp(b, omega)
    error = np.linalg.norm(ra - rb, ord=2, axis=(1, 2))
    scale = np.linalg.norm(rb, ord=2, axis=(1, 2))
    return float(np.max(error / np.maximum(scale, 1e-300)))


def minimal_realization(sys, omega=None) -> control.StateSpace:
    """Remove uncontrollable and unobservable states (SLICOT TB01PD via python-control), verified.

    TB01PD's default rank tolerance misses exact structural cancellations in badly scaled
    realizations, so a few tolerances are tried; the smallest realization whose frequency
    response matches the original to 1e-8 relative on a covering grid is kept. A reduction
    that changes the response (a near-cancellation taken for an exact one) is never kept.
    """
    full = as_statespace(sys)
    if full.nstates == 0:
        return full
    omega = covering_grid(full) if omega is None else omega
    best = full
    for tol in _TOLERANCES:
        candidate = full.minreal(tol)
        if candidate.nstates < best.nstates and relative_mismatch(candidate, full, omega) <= _MATCH_RTOL:
            best = candidate
    return best


def tb01id_scaled(sys):
    """(A, B, C, s): the state space of ``sys`` in SLICOT TB01ID-scaled coordinates, x = diag(s) x_scaled.

    The scaling is by powers of 2, so exact: the transfer function is unchanged. SB10AD's
    controllers and identified realizations can be scaled over many decades, which makes
    cI - A look singular (robust.bilinear) or fails the rank tests of robust.hinf.
    """
    import slycot

    A, B, C = (np.array(M, dtype=float) for M in (sys.A, sys.B, sys.C))
    if A.size == 0:
        return A, B, C, np.ones(0)
    _, A, B, C, s = slycot.tb01id(A.shape[0], B.shape[1], C.shape[0], 0.0, A, B, C, job="A")
    return A, B, C, s


def scaled(sys) -> control.StateSpace:
    """``sys`` (same sample time) in TB01ID-scaled coordinates (:func:`tb01id_scaled`)."""
    if not sys.nstates:
        return sys
    A, B, C, _ = tb01id_scaled(sys)
    return control.ss(A, B, C, sys.D, sys.dt)

