"""Linear fractional transformations, for systems and for frequency-response data (MIMO).

Thesis sec. 5.1 (Zhou, Doyle & Glover sec. 10.1)::

    F_l(M, K) = M11 + M12 K (I - M22 K)^-1 M21      (K closes the lower channels)
    F_u(M, D) = M22 + M21 D (I - M11 D)^-1 M12      (D closes the upper channels)

The shape of the closing matrix fixes the partition: K with ``nu`` outputs and ``ny``
inputs closes the last ``ny`` outputs and last ``nu`` inputs of M; D with ``a`` outputs
and ``b`` inputs closes the first ``b`` outputs and first ``a`` inputs. The LFT is well
posed when I - M22 K (resp. I - M11 D) is invertible; an ill-posed one raises, naming the
frequency (data) or the feedthrough (systems).
"""

from __future__ import annotations

import control
import numpy as np

from ilcbase.errors import ModelError
from ilcbase.lti import as_statespace, freqresp

from ._timebase import common_dt

__all__ = ["lft_lower", "lft_upper"]

# Reciprocal condition number below which I - M22 K counts as singular (ill-posed LFT).
_RCOND_MIN = 1e3 * np.finfo(float).eps


def lft_lower(M, K, omega=None):
    """Lower LFT F_l(M, K) = M11 + M12 K (I - M22 K)^-1 M21.

    Parameters
    ----------
    M : StateSpace, TransferFunction or array_like
        The partitioned system, or its frequency response of shape (n_freq, p, q) or (p, q).
    K : StateSpace, TransferFunction, scalar or array_like
        The closing system (``nu`` outputs x ``ny`` inputs), or its frequency response of
        shape (n_freq, nu, ny) or (nu, ny) (a constant matrix).
    omega : array_like, optional
        Frequencies (rad/s) at which systems are evaluated; give it to mix systems with data.

    Returns
    -------
    StateSpace or ndarray
        A StateSpace when both arguments are systems and ``omega`` is None, else the
        frequency response, shape (n_freq, p - ny, q - nu).
    """
    if _is_system_case(M, K, omega):
        return _ss_lft_lower(as_statespace(M, "M"), _as_system(K, "K"))
    M, K = _as_data(M, "M", omega), _as_data(K, "K", omega)
    return _data_lft_lower(*_align(M, K))


def lft_upper(M, Delta, omega=None):
    """Upper LFT F_u(M, Delta) = M22 + M21 Delta (I - M11 Delta)^-1 M12.

    Parameters and return as for :func:`lft_lower`, with ``Delta`` closing the first
    outputs and inputs of ``M``. The thesis's (5.6) is ``lft_upper(M1, Delta)``.
    """
    if _is_system_case(M, Delta, omega):
        M, Delta = as_statespace(M, "M"), _as_system(Delta, "Delta")
        _check_partition(M.noutputs, M.ninputs, Delta.noutputs, Delta.ninputs, "Delta")
        out_perm = _rotate(M.noutputs, Delta.ninputs)
        in_perm = _rotate(M.ninputs, Delta.noutputs)
        flipped = control.ss(M.A, M.B[:, in_perm], M.C[out_perm, :], M.D[np.ix_(out_perm, in_perm)], M.dt)
        return _ss_lft_lower(flipped, Delta)
    M, Delta = _align(_as_data(M, "M", omega), _as_data(Delta, "Delta", omega))
    _check_partition(M.shape[1], M.shape[2], Delta.shape[1], Delta.shape[2], "Delta")
    out_perm = _rotate(M.shape[1], Delta.shape[2])
    in_perm = _rotate(M.shape[2], Delta.shape[1])
    return _data_lft_lower(M[:, out_perm][:, :, in_perm], Delta)


# ----- validation ------------------------------------------------------------------------------

def _is_system_case(M, K, omega) -> bool:
    systems = all(isinstance(x, control.LTI) or np.isscalar(x) for x in (M, K))
    return systems and omega is None and isinstance(M, control.LTI)


def _as_system(K, name: str) -> control.StateSpace:
    if np.isscalar(K):
        if not np.isfinite(K) or np.iscomplexobj(K):
            raise ModelError(f"'{name}': a static gain must be a finite real number, got {K!r}")
        return control.ss([], [], [], [[float(K)]])
    return as_statespace(K, name)


def _as_data(X, name: str, omega) -> np.ndarray:
    if isinstance(X, control.LTI):
        if omega is None:
            raise ModelError(f"'{name}' is a system but the other argument is frequency data; pass 'omega'")
        return freqresp(X, omega)
    data = np.asarray(X, dtype=complex)
    if data.ndim < 2:
        data = data.reshape(1, 1)
    if data.ndim == 2:
        data = data[None]
    if data.ndim != 3:
        raise ModelError(f"'{name}': expected frequency data of shape (n_freq, p, q) or (p, q), got {data.shape}")
    if not np.all(np.isfinite(data)):
        bad = np.unique(np.nonzero(~np.isfinite(data))[0])
        raise ModelError(f"'{name}': non-finite values at frequency indices {bad[:10].tolist()}; expected finite data")
    return data


def _align(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if M.shape[0] == K.shape[0]:
        return M, K
    if K.shape[0] == 1:
        return M, np.broadcast_to(K, (M.shape[0],) + K.shape[1:])
    if M.shape[0] == 1:
        return np.broadcast_to(M, (K.shape[0],) + M.shape[1:]), K
    raise ModelError(f"frequency data have {M.shape[0]} and {K.shape[0]} frequencies; they must match")


def _check_partition(p: int, q: int, nout: int, nin: int, name: str) -> None:
    if nin > p or nout > q or (nin == p and nout == q):
        raise ModelError(
            f"'{name}' is {nout}x{nin} but M is {p}x{q}: the closed channels must leave at least one "
            "open input or output"
        )


def _rotate(n: int, k: int) -> np.ndarray:
    """Index order that moves the first k of n channels to the end."""
    return np.r_[np.arange(k, n), np.arange(k)]


# ----- kernels ---------------------------------------------------------------------------------

def _data_lft_lower(M: np.ndarray, K: np.ndarray) -> np.ndarray:
    nu, ny = K.shape[1], K.shape[2]
    _check_partition(M.shape[1], M.shape[2], nu, ny, "K")
    p, q = M.shape[1] - ny, M.shape[2] - nu
    M11, M12, M21, M22 = M[:, :p, :q], M[:, :p, q:], M[:, p:, :q], M[:, p:, q:]
    R = np.eye(ny) - M22 @ K
    _check_posed(R, "I - M22 K")
    return M11 + M12 @ (K @ np.linalg.solve(R, M21))


def _check_posed(R: np.ndarray, what: str, where=None) -> None:
    smin = np.linalg.svd(R, compute_uv=False)
    rcond = smin[..., -1] / np.maximum(smin[..., 0], np.finfo(float).tiny)
    bad = np.nonzero(np.atleast_1d(rcond) < _RCOND_MIN)[0]
    if bad.size:
        at = f"at frequency indices {bad[:10].tolist()}" if where is None else where
        raise ModelError(f"the LFT is not well posed: {what} is singular {at}")


def _ss_lft_lower(M: control.StateSpace, K: control.StateSpace) -> control.StateSpace:
    dt = common_dt(M=M, K=K)
    nu, ny = K.noutputs, K.ninputs
    _check_partition(M.noutputs, M.ninputs, nu, ny, "K")
    p, q = M.noutputs - ny, M.ninputs - nu
    A, B1, B2 = M.A, M.B[:, :q], M.B[:, q:]
    C1, C2 = M.C[:p], M.C[p:]
    D11, D12, D21, D22 = M.D[:p, :q], M.D[:p, q:], M.D[p:, :q], M.D[p:, q:]
    n, nk = A.shape[0], K.A.shape[0]
    R = np.eye(ny) - D22 @ K.D
    _check_posed(R, "I - D22 Dk", "(algebraic loop through the feedthrough terms)")
    Yx = np.linalg.solve(R, np.hstack([C2, D22 @ K.C]))      # y = Yx [x; xk] + Yw w
    Yw = np.linalg.solve(R, D21)
    Ux = np.hstack([np.zeros((nu, n)), K.C]) + K.D @ Yx      # u = Ux [x; xk] + Uw w
    Uw = K.D @ Yw
    Bu = np.vstack([B2, np.zeros((nk, nu))])
    By = np.vstack([np.zeros((n, ny)), K.B])
    A_cl = np.block([[A, np.zeros((n, nk))], [np.zeros((nk, n)), K.A]]) + Bu @ Ux + By @ Yx
    B_cl = np.vstack([B1, np.zeros((nk, q))]) + Bu @ Uw + By @ Yw
    C_cl = np.hstack([C1, np.zeros((p, nk))]) + D12 @ Ux
    D_cl = D11 + D12 @ Uw
    return control.ss(A_cl, B_cl, C_cl, D_cl, dt)
