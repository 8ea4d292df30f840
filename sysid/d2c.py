"""Discrete to continuous conversion: inverse zero-order hold and inverse Tustin.

ZOH: the continuous system whose ZOH discretization is the given one. With the augmented matrix
M = [[Ad, Bd], [0, I]] = expm([[Ac, Bc], [0, 0]] T) (Franklin, Powell & Workman, *Digital Control
of Dynamic Systems*, sec. 6.3), Ac and Bc come from the principal matrix logarithm of M; Cc = Cd,
Dc = Dd. A real logarithm exists only if Ad has no eigenvalue on the closed negative real axis:

- a pole at z = 0 (a pure delay) has no logarithm at all;
- a real negative pole z = -a has no real logarithm of the same order. Its continuous
  preimages are the pair ln(a)/T +- j pi/T at the Nyquist frequency, so an exact real
  conversion needs one more state per such pole. ``negative_real="pair"`` builds it the way
  MATLAB's ``d2c`` does (the negative-real part N of Ad is doubled to blkdiag(N, N), which has
  the real logarithm [[log(-N), -pi I], [pi I, log(-N)]]); the default raises instead.

Tustin: s = (2/T) (z - 1)/(z + 1), or with prewarping at w0, s = (w0 / tan(w0 T / 2)) (z - 1)/(z + 1),
the exact inverse of python-control's ``c2d(..., "tustin", prewarp_frequency=w0)``.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
import scipy.linalg

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_lti, as_statespace, is_continuous, sample_time

__all__ = ["d2c", "discrete_to_continuous"]

# expm(log(M)) must reproduce M to this relative accuracy, else the conversion is refused.
_CHECK_RTOL = 1e-8


def discrete_to_continuous(sys, method: str = "zoh", *, prewarp: float | None = None,
                           negative_real: str = "error"):
    """Convert a discrete python-control system to continuous time.

    Parameters
    ----------
    sys : TransferFunction or StateSpace
        Discrete (``dt > 0``).
    method : {"zoh", "tustin"}
    prewarp : float, optional
        Tustin only: frequency (rad/s, below the Nyquist frequency) where the conversion is exact.
    negative_real : {"error", "pair"}
        ZOH only: what to do with real negative poles (module docstring).

    Returns
    -------
    TransferFunction or StateSpace
        Same form as ``sys``; ``c2d(d2c(sys), T, method)`` reproduces ``sys``.

    Raises
    ------
    ModelError
        For ZOH with a pole at z = 0, or on the negative real axis with ``negative_real="error"``
        (the message says to use Tustin); for Tustin with a pole at z = -1.
    """
    sys = as_lti(sys, "sys")
    if is_continuous(sys):
        raise ModelError("'sys': already continuous (dt = 0); expected a discrete system")
    if method not in ("zoh", "tustin"):
        raise ConfigError(f"'method': {method!r}; expected 'zoh' or 'tustin'")
    if negative_real not in ("error", "pair"):
        raise ConfigError(f"'negative_real': {negative_real!r}; expected 'error' or 'pair'")
    T = sample_time(sys)
    ss = as_statespace(sys, "sys")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
    if method == "zoh":
        if prewarp is not None:
            raise ConfigError("'prewarp': only the Tustin method prewarps; got method='zoh'")
        A, B, C, D = _zoh_inverse(A, B, C, D, T, negative_real)
    else:
        A, B, C, D = _tustin_inverse(A, B, C, D, _tustin_step(T, prewarp))
    out = control.ss(A, B, C, D)
    return control.tf(out) if isinstance(sys, control.TransferFunction) else out


d2c = discrete_to_continuous


def _tustin_step(T: float, prewarp: float | None) -> float:
    if prewarp is None:
        return T
    if not (isinstance(prewarp, (int, float)) and 0 < prewarp < math.pi / T):
        raise ConfigError(f"'prewarp': {prewarp!r} rad/s; expected 0 < w0 < pi/T = {math.pi / T:.6g} rad/s")
    return 2.0 * math.tan(prewarp * T / 2.0) / prewarp


def _tustin_inverse(A, B, C, D, step):
    n = A.shape[0]
    plus = np.eye(n) + A
    eig = np.linalg.eigvals(A) if n else np.array([])
    if np.any(np.abs(eig + 1.0) < 1e-12):
        raise ModelError("'sys': Tustin d2c: a pole at z = -1 maps to s = infinity; no continuous system exists")
    solve = np.linalg.solve
    Ac = (2.0 / step) * solve(plus, A - np.eye(n))
    Bc = (2.0 / step) * solve(plus, B)
    Cc = 2.0 * solve(plus.T, C.T).T
    Dc = D - C @ solve(plus, B)
    return Ac, Bc, Cc, Dc


def _zoh_inverse(A, B, C, D, T, negative_real):
    n, m = B.shape
    if n == 0:
        return A, B, C, D
    eig = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(eig))))
    if np.any(np.abs(eig) < 1e-10 * scale):
        raise ModelError("'sys': ZOH d2c: a pole at z = 0 (a pure delay) has no continuous ZOH counterpart; "
                         "use method='tustin'")
    negative = eig[(eig.imag == 0) & (eig.real < 0)].real
    if negative.size and negative_real == "error":
        raise ModelError(
            f"'sys': ZOH d2c: pole(s) z = {', '.join(f'{z:.6g}' for z in np.sort(negative))} on the negative "
            "real axis have no real continuous counterpart of the same order; use method='tustin', or "
            "negative_real='pair' to map each to a complex pair at the Nyquist frequency (one more state each)")
    if negative.size == 0:
        Ac, Bc = _log_block(A, B, T)
        return Ac, Bc, C, D
    return _zoh_inverse_with_pairs(A, B, C, D, T)


def _logm(M):
    # scipy warns when its own error estimate exceeds ~1e-14; the callers verify expm(log) = M
    # to _CHECK_RTOL themselves, which is the check that matters here.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="logm result may be inaccurate")
        return scipy.linalg.logm(M)


def _log_block(A, B, T):
    """Ac, Bc from the principal logarithm of [[A, B], [0, I]] (no negative real eigenvalues)."""
    n, m = B.shape
    M = np.block([[A, B], [np.zeros((m, n)), np.eye(m)]])
    L = _logm(M)
    if np.iscomplexobj(L):
        if np.max(np.abs(L.imag)) > _CHECK_RTOL * max(1.0, np.max(np.abs(L.real))):
            raise ModelError("'sys': ZOH d2c: the matrix logarithm is complex; a pole lies too close to the "
                             "negative real axis; use method='tustin'")
        L = L.real
    error = np.max(np.abs(scipy.linalg.expm(L) - M)) / max(1.0, np.max(np.abs(M)))
    if error > _CHECK_RTOL:
        raise ModelError(f"'sys': ZOH d2c: expm(log) reproduces the system only to {error:.1e}; "
                         "the poles are too ill-conditioned for an accurate logarithm; use method='tustin'")
    return L[:n, :n] / T, L[:n, n:] / T


def _zoh_inverse_with_pairs(A, B, C, D, T):
    """ZOH inverse where Ad has real negative eigenvalues: double that part (MATLAB's order increase)."""
    S, Z, k = scipy.linalg.schur(A, output="real", sort=lambda re, im: (im == 0) & (re < 0))
    S11, S12, S22 = S[:k, :k], S[:k, k:], S[k:, k:]
    X = scipy.linalg.solve_sylvester(S11, -S22, -S12)
    V = np.eye(A.shape[0])
    V[:k, k:] = X
    Binv = np.linalg.solve(V, Z.T @ B)
    Cw = C @ Z @ V
    N, Bn, Cn = S11, Binv[:k], Cw[:, :k]
    logN = np.real_if_close(_logm(-N), tol=1e6)
    if np.iscomplexobj(logN) or np.max(np.abs(scipy.linalg.expm(logN) + N)) > _CHECK_RTOL * max(1.0, np.max(np.abs(N))):
        raise ModelError("'sys': ZOH d2c: no accurate real logarithm for the negative-real poles; use method='tustin'")
    I = np.eye(k)
    Aneg = np.block([[logN, -math.pi * I], [math.pi * I, logN]]) / T
    Dneg = np.block([[N, np.zeros((k, k))], [np.zeros((k, k)), N]])
    Bneg_d = np.vstack([Bn, np.zeros_like(Bn)])
    # Bd = Ac^-1 (Ad - I) Bc for a block without eigenvalue 1, so Bc = (Ad - I)^-1 Ac Bd.
    Bneg = np.linalg.solve(Dneg - np.eye(2 * k), Aneg @ Bneg_d)
    blocks_A, blocks_B = [Aneg], [Bneg]
    if k < A.shape[0]:
        Arest, Brest = _log_block(S22, Binv[k:], T)
        blocks_A.append(Arest)
        blocks_B.append(Brest)
    Ac = scipy.linalg.block_diag(*blocks_A)
    Cc = np.hstack([Cn, np.zeros_like(Cn), Cw[:, k:]])
    return Ac, np.vstack(blocks_B), Cc, D
