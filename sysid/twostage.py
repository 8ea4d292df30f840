"""Projection and two-stage closed-loop identification: the plant input's part explained by r.

In closed loop u = S_u r + (noise fed back), so the measured u is correlated with the output
noise and a plain fit from u to y is biased unless the noise model is right. Both methods
first estimate the noise-free part of u from the set-point, then fit the plant from it:

- two-stage (Van den Hof & Schrama 1993): a causal FIR model u(t) = sum_{k=0..m} s_k r(t-k);
- projection (Forssell & Ljung 2000): a non-causal FIR, k = -m..m, which makes the residual
  u - u_r uncorrelated with r at every lag, also when the feedback is nonlinear (saturation):
  the plant fitted from u_r to y by output error is then consistent whatever the noise.

The record starts from rest, so the set-point before it is zero: the first rows enter the least
squares with that padding (their transient from rest determines the taps, which a periodic
set-point alone leaves undetermined); the last m rows, which would need r beyond the record,
do not.

The FIR length is chosen by Akaike's criterion among a few lengths (the first stage is
ordinary least squares). What the second stage sees is only the part of u that r explains:
on a record with few periods of its set-point this part is short, and the route says so by its
validation fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from ilcbase.errors import ConfigError, DataError

from .pem import _delayed
from .selection import information_criteria

__all__ = ["Projection", "project_input", "LAG_CANDIDATES"]

LAG_CANDIDATES = (10, 20, 40, 80, 160, 320, 640)


@dataclass(frozen=True, eq=False)
class Projection:
    """The part of the plant input explained by the set-point.

    Attributes
    ----------
    uhat : ndarray
        u_r, the fitted FIR response to r (its last ``lags[0]`` samples lack the future set-point
        they need, so a second stage uses the samples before them).
    lags : (int, int)
        (m_future, m_past): taps r(t + m_future) .. r(t - m_past).
    taps : ndarray
        The FIR coefficients, future first.
    fit : float
        (4.3) of u_r against u over the samples it is defined on, percent.
    method : {"projection", "two-stage"}
    """

    uhat: np.ndarray
    lags: tuple
    taps: np.ndarray
    fit: float
    method: str

    def to_dict(self) -> dict[str, Any]:
        return {"lags": list(self.lags), "taps": self.taps.tolist(), "fit": self.fit, "method": self.method}


def project_input(u, r, *, method: str = "projection", lags: int | str = "auto") -> Projection:
    """Estimate u_r = S r by a non-causal (projection) or causal (two-stage) FIR model.

    Parameters
    ----------
    u, r : array_like, shape (N,)
        Plant input and set-point of one record.
    method : {"projection", "two-stage"}
    lags : int or "auto"
        m, the number of past (and, for projection, future) taps; "auto" chooses among
        :data:`LAG_CANDIDATES` (those below N/10) by AIC.

    Returns
    -------
    Projection
    """
    if method not in ("projection", "two-stage"):
        raise ConfigError(f"'method': {method!r}; expected 'projection' or 'two-stage'")
    u, r = np.asarray(u, dtype=float), np.asarray(r, dtype=float)
    if u.ndim != 1 or u.shape != r.shape:
        raise DataError(f"projection: u has shape {u.shape}, r {r.shape}; expected equal 1-D shapes")
    if lags == "auto":
        candidates = [m for m in LAG_CANDIDATES if (2 if method == "projection" else 1) * m < u.size / 10]
        if not candidates:
            raise DataError(f"projection: {u.size} samples are too few for an FIR of {LAG_CANDIDATES[0]} taps")
    elif isinstance(lags, (int, np.integer)) and lags >= 1:
        candidates = [int(lags)]
    else:
        raise ConfigError(f"'lags': {lags!r}; expected a positive integer or 'auto'")
    best = None
    for m in candidates:
        trial = _fir(u, r, m if method == "projection" else 0, m)
        score = information_criteria(trial[2], trial[1].size, u.size)["aic"]
        if best is None or score < best[0]:
            best = (score, m, trial)
    _, m, (uhat, taps, _) = best
    future = m if method == "projection" else 0
    valid = slice(0, u.size - future)
    spread = np.linalg.norm(u[valid] - u[valid].mean())
    fit = float((1 - np.linalg.norm((u - uhat)[valid]) / spread) * 100) if spread > 0 else 0.0
    return Projection(uhat, (future, m), taps, fit, method)


def _fir(u, r, future, past):
    """Least-squares FIR u(t) ~ sum_{k=-future..past} s_k r(t-k) + mean; returns (u_r, taps, loss)."""
    n = u.size
    if n - future <= future + past + 2:
        raise DataError(f"projection: {n} samples are too few for an FIR with lags ({future}, {past})")
    ahead = np.zeros((n, future))
    for j in range(1, future + 1):
        ahead[: n - j, j - 1] = r[j:]
    behind = _delayed(r, range(past + 1))
    phi = np.hstack([ahead[:, ::-1], behind, np.ones((n, 1))])
    # the record starts from rest, so r = 0 before it is the truth and its first rows count: their
    # transient is what pins the taps down when the set-point is periodic; r after the end is unknown
    rows = slice(0, n - future)
    # a periodic set-point makes its lags nearly dependent: truncated SVD (relative cut 1e-8) keeps
    # the taps the data determine instead of huge cancelling ones that blow up at the record's ends
    theta = scipy.linalg.lstsq(phi[rows], u[rows], cond=1e-8, lapack_driver="gelsd")[0]
    uhat = phi @ theta
    loss = float(np.mean((u[rows] - uhat[rows]) ** 2))
    return uhat, theta[:-1], max(loss, math.ulp(1.0))
