"""Shared helpers: a frequency grid that covers a set of systems, and a verified minimal realization."""

from __future__ import annotations

import control
import numpy as np

from ilcbase.lti import as_lti, as_statespace, freqresp, poles, sample_time

__all__ = ["covering_grid", "minimal_realization", "relative_mismatch"]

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
