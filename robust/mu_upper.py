"""Upper bound of mu: the optimal D-scaling  min_D sigma_max(D_l M D_r^-1)  at every frequency.

Algorithm (vectorized over frequency):

1. The objective is the largest eigenvalue of G = B B^H, B = D_l M D_r^-1. At the optimum it
   is usually multiple, so it is replaced by the smooth spectral function
   f_t = (1/t) log sum_i exp(t lambda_i / g0), which exceeds lambda_max / g0 by at most
   log(p) / t (Nesterov 2007, "Smoothing technique and its applications in semidefinite
   optimization"). t = 0 means the mean eigenvalue, i.e. the Frobenius norm: Osborne's
   balancing, which is the starting point.
2. Each Newton step works in a local chart D -> exp(E) D, with E block-diagonal Hermitian in
   the D-structure (a real scalar per full block, a Hermitian matrix per repeated block; the
   last block's scalar is fixed, as D and cD give the same bound). Gradient and Hessian of
   f_t come from the Daleckii-Krein formula for spectral functions (Lewis & Sendov 2001),
   with exact second derivatives of exp(E_l) B exp(-2 E_r) B^H exp(E_l). For scalar blocks
   the chart is the global log-parameterization, where the problem is convex (Sezginer &
   Overton 1990). Indefinite Hessians (possible for repeated blocks) use |eigenvalues|.
3. t grows tenfold whenever the Newton decrement is below the smoothing accuracy, so the
   iterates follow the path of smoothed minimizers towards the nonsmooth optimum.
4. Stopping rule and certificate: for any PSD V, the LMI form of the bound
   (M^H X_l M <= beta^2 X_r, X = D^H D) gives beta_opt^2 >= min_i <X-block i of B V B^H> /
   <X-block i of V> (theorem of alternatives; see :func:`_dual_bound`). With V from the
   smoothing weights this "dual" bound converges to the optimum from below, so
   1 - dual/upper bounds the suboptimality of the returned D. Iteration stops once it is
   below ``rtol``, or once t has passed 10 log(p) / rtol with the stage solved. The second
   rule matters for repeated scalar blocks whose optimal dual is rank deficient: there the
   certificate can stay loose although the bound is optimal (the D-scaling problem is then
   only quasi-convex in the chart).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .blocks import BlockStructure

__all__ = ["UpperBound", "mu_upper"]

_T_GROWTH = 10.0
_ARMIJO = 1e-4
_MAX_BACKTRACK = 40
_MAX_STEP = 2.0          # largest change of a log-scale per Newton step
_HESS_FLOOR = 1e-13      # relative floor of modified Hessian eigenvalues
_HESS_FLOOR_ABS = 1e-9   # absolute floor (f_t is normalized to about 1): flat directions stay put


@dataclass(frozen=True)
class UpperBound:
    """Kernel result (internal): bound, certificate and scalings per frequency."""

    value: np.ndarray        # sigma_max(D_l M D_r^-1) at the returned D, shape (n,)
    dual: np.ndarray         # certified lower bound on min_D sigma_max(...), shape (n,)
    Dl: np.ndarray           # (n, p, p) block-diagonal left scaling
    Dr: np.ndarray           # (n, q, q) block-diagonal right scaling
    right_vectors: np.ndarray  # (n, q, k) top right singular vectors of D_l M D_r^-1
    iterations: np.ndarray   # Newton iterations per frequency


def mu_upper(M: np.ndarray, structure: BlockStructure, rtol: float = 1e-9, max_iter: int = 300, *,
             rank_one_start: bool = False) -> UpperBound:
    """Optimal D-scaled upper bound of mu for frequency data M of shape (n, p, q); see the module
    docstring. ``rank_one_start``: start where M is rank one at the closed-form optimum
    (:func:`_start`) instead of the identity."""
    n, p, q = M.shape
    L, R = _directions(structure, p, q)
    Dl, Dr, Drinv = _start(M, structure, rank_one_start)
    iterations = np.zeros(n, dtype=int)
    dual = np.zeros(n)
    g0 = np.linalg.norm(Dl @ M @ Drinv, ord=2, axis=(1, 2)) ** 2
    t = np.zeros(n)
    # Smoothing error log(p)/t well below rtol: past this, the path of smoothed minimizers is
    # followed to the requested accuracy even where the dual certificate is not tight.
    t_final = 10.0 * np.log(max(p, 2)) / rtol
    active = np.nonzero((g0 > 0) & (L.shape[0] > 0))[0]
    while active.size:
        state = _State(M[active], Dl[active], Dr[active], Drinv[active], g0[active], t[active])
        done_stage = _newton_step(state, L, R)
        Dl[active], Dr[active], Drinv[active] = state.Dl, state.Dr, state.Drinv
        iterations[active] += 1
        upper, dual_now, top = _certificate(state, structure)
        dual[active] = np.maximum(dual[active], dual_now)
        converged = dual[active] >= (1.0 - rtol) * upper
        grow = done_stage & ~converged
        t[active[grow]] = np.where(t[active[grow]] == 0, 1.0, t[active[grow]] * _T_GROWTH)
        g0[active[grow]] = top[grow]
        stop = converged | (t[active] > t_final) | (iterations[active] >= max_iter)
        active = active[~stop]
    return _finish(M, Dl, Dr, Drinv, dual, iterations, structure)


# M counts as rank one where its second singular value is below this fraction of its first.
_RANK_ONE = 1e-12


def _start(M: np.ndarray, structure: BlockStructure, rank_one: bool):
    """Starting scalings (D_l, D_r, D_r^-1): the identity, or (``rank_one``) where M is
    numerically rank one and every block is full, the optimum, known in closed form.

    For M = u v^H and D = d_i I on block i, sigma_max(D_l M D_r^-1) = ||D_l u|| ||D_r^-1 v||
    >= sum_i ||u_i|| ||v_i|| (Cauchy-Schwarz), with equality at d_i^2 = ||v_i|| / ||u_i||
    (u_i: the rows of block i, v_i: its columns); that bound is mu itself, as for any rank-one
    M. (5.5)'s M1 is rank one at every frequency: started there, the iteration only has to
    certify it (one Newton step instead of up to 13 on a 3,000-point grid). Not the default:
    the D-K iteration's N is rank one too, and there the other start, giving the same bound to
    ``rtol``, moved the thesis link 1 design's mu by 9e-4 relative (a nonconvex iteration).
    """
    n, p, q = M.shape
    Dl = np.broadcast_to(np.eye(p, dtype=complex), (n, p, p)).copy()
    Dr = np.broadcast_to(np.eye(q, dtype=complex), (n, q, q)).copy()
    if not rank_one or any(block.repeated for block in structure.blocks) or len(structure.blocks) < 2:
        return Dl, Dr, Dr.copy()
    U, sv, Vh = np.linalg.svd(M)
    u, v = U[:, :, 0], np.conj(Vh[:, 0, :])
    row = np.stack([np.linalg.norm(u[:, rs], axis=1) for rs in structure.row_slices], axis=1)
    col = np.stack([np.linalg.norm(v[:, cs], axis=1) for cs in structure.col_slices], axis=1)
    ok = (sv[:, 1] <= _RANK_ONE * sv[:, 0]) & np.all(row > 0, axis=1) & np.all(col > 0, axis=1)
    d = np.sqrt(np.where(ok[:, None], col, 1.0) / np.where(ok[:, None], row, 1.0))
    d = d / d[:, -1:]   # the last block's scaling is the fixed one
    for k, (rs, cs) in enumerate(zip(structure.row_slices, structure.col_slices)):
        Dl[:, rs, rs] *= d[:, k, None, None]
        Dr[:, cs, cs] *= d[:, k, None, None]
    Drinv = np.linalg.inv(Dr)
    return Dl, Dr, Drinv


@dataclass
class _State:
    M: np.ndarray
    Dl: np.ndarray
    Dr: np.ndarray
    Drinv: np.ndarray
    g0: np.ndarray
    t: np.ndarray


def _h(X: np.ndarray) -> np.ndarray:
    return np.conj(np.swapaxes(X, -1, -2))


def _directions(structure: BlockStructure, p: int, q: int) -> tuple[np.ndarray, np.ndarray]:
    """Basis (L_a, R_a) of the chart: the Hermitian directions of the D-structure."""
    L, R = [], []
    last = len(structure.blocks) - 1
    for i, (block, rs, cs) in enumerate(zip(structure.blocks, structure.row_slices, structure.col_slices)):
        local = [] if i == last else [np.eye(block.rows)]
        if block.repeated:
            local += _traceless_hermitian_basis(block.rows)
        for H in local:
            Lh, Rh = np.zeros((p, p), complex), np.zeros((q, q), complex)
            Lh[rs, rs] = H if block.repeated else np.eye(block.cols)
            Rh[cs, cs] = H if block.repeated else np.eye(block.rows)
            L.append(Lh)
            R.append(Rh)
    return np.array(L).reshape(-1, p, p), np.array(R).reshape(-1, q, q)


def _traceless_hermitian_basis(r: int) -> list[np.ndarray]:
    basis = []
    for j in range(r):
        for k in range(j + 1, r):
            sym, anti = np.zeros((r, r), complex), np.zeros((r, r), complex)
            sym[j, k] = sym[k, j] = 1.0
            anti[j, k], anti[k, j] = 1j, -1j
            basis += [sym, anti]
    for j in range(r - 1):
        diag = np.zeros((r, r), complex)
        diag[j, j], diag[j + 1, j + 1] = 1.0, -1.0
        basis.append(diag)
    return basis


def _smoothed(lam: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f_t and its weights (softmax of t lambda); the mean for t == 0."""
    top = lam[:, -1:]
    z = np.exp(t[:, None] * (lam - top))
    total = z.sum(axis=1)
    smooth = t > 0
    f = np.where(smooth, top[:, 0] + np.log(total) / np.where(smooth, t, 1.0), lam.mean(axis=1))
    w = np.where(smooth[:, None], z / total[:, None], 1.0 / lam.shape[1])
    return f, w


def _divided_differences(lam: np.ndarray, w: np.ndarray, t: np.ndarray) -> np.ndarray:
    """K_ij = (w_i - w_j) / (lam_i - lam_j), with the limit t w_i for equal eigenvalues."""
    dl = lam[:, :, None] - lam[:, None, :]
    dw = w[:, :, None] - w[:, None, :]
    close = np.abs(t[:, None, None] * dl) < 1e-6
    limit = 0.5 * t[:, None, None] * (w[:, :, None] + w[:, None, :])
    return np.where(close, limit, dw / np.where(close, 1.0, dl))


def _pair_sum(C: np.ndarray, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """S_ab = sum_ij C_ij X_a,ij Y_b,ji for batches: C (n,p,p), X, Y (n,P,p,p) -> (n,P,P)."""
    n, P, p, _ = X.shape
    left = (C[:, None] * X).reshape(n, P, p * p)
    right = np.swapaxes(Y, 2, 3).reshape(n, P, p * p)
    return left @ np.swapaxes(right, 1, 2)


def _derivatives(B: np.ndarray, t: np.ndarray, L: np.ndarray, R: np.ndarray):
    """f_t, gradient and Hessian in the chart at E = 0, plus the eigen-data used for the dual."""
    lam, U = np.linalg.eigh(B @ _h(B))
    lam = np.maximum(lam, 0.0)
    f, w = _smoothed(lam, t)
    Bh = _h(U) @ B
    Lh = _h(U)[:, None] @ (L[None] @ U[:, None])             # U^H L_a U
    Ph = (Bh[:, None] @ R[None]) @ _h(Bh)[:, None]           # Bh R_a Bh^H
    lam_sum = lam[:, :, None] + lam[:, None, :]
    H = Lh * lam_sum[:, None] - 2.0 * Ph                     # U^H (dG/de_a) U
    grad = np.einsum("ni,naii->na", w, H).real
    w_sum = w[:, :, None] + w[:, None, :]
    Vw = (_h(Bh) * w[:, None, :]) @ Bh
    RR = np.einsum("aij,bjk->abik", R, R)
    hess = (
        _pair_sum(w_sum * lam_sum, Lh, Lh)
        - 2.0 * _pair_sum(w_sum, Lh, Ph)
        - 2.0 * np.swapaxes(_pair_sum(w_sum, Lh, Ph), 1, 2)
        + 2.0 * np.einsum("abik,nki->nab", RR + np.swapaxes(RR, 0, 1), Vw)
        + _pair_sum(_divided_differences(lam, w, t), H, H)
    ).real - t[:, None, None] * grad[:, :, None] * grad[:, None, :]
    return f, grad, 0.5 * (hess + np.swapaxes(hess, 1, 2)), (lam, U, w)


def _newton_step(s: _State, L, R) -> np.ndarray:
    """One safeguarded Newton step on every active frequency; True where the stage is solved."""
    B = s.Dl @ s.M @ s.Drinv / np.sqrt(s.g0)[:, None, None]
    f, grad, hess, (lam, U, w) = _derivatives(B, s.t, L, R)
    ev, Q = np.linalg.eigh(hess)
    ev = np.maximum(np.abs(ev), np.maximum(_HESS_FLOOR * np.abs(ev).max(axis=1, keepdims=True), _HESS_FLOOR_ABS))
    step = -np.einsum("nab,nb,ncb,nc->na", Q, 1.0 / ev, Q, grad)
    step *= np.minimum(1.0, _MAX_STEP / np.maximum(np.abs(step).max(axis=1), 1e-300))[:, None]
    slope = np.einsum("na,na->n", grad, step)
    alpha = _line_search(B, step, L, R, s.t, f, slope)
    El, Er = np.einsum("na,aij->nij", alpha[:, None] * step, L), np.einsum("na,aij->nij", alpha[:, None] * step, R)
    expl, expr_inv = _expm_herm(El, 1.0), _expm_herm(Er, -1.0)
    s.Dl, s.Drinv = expl @ s.Dl, s.Drinv @ expr_inv
    s.Dr = _expm_herm(Er, 1.0) @ s.Dr
    decrement = -slope
    tol_stage = np.where(s.t > 0, 0.01 / np.maximum(s.t, 1e-300), 1e-6)
    return (decrement <= tol_stage) | (alpha == 0.0)


def _line_search(B, step, L, R, t, f0, slope) -> np.ndarray:
    """Armijo backtracking, per frequency; 0 where no decrease is found (rounding level)."""
    alpha = np.ones(B.shape[0])
    pending = np.ones(B.shape[0], dtype=bool)
    slack = 8 * np.finfo(float).eps * np.abs(f0)
    for _ in range(_MAX_BACKTRACK):
        idx = np.nonzero(pending)[0]
        if idx.size == 0:
            break
        a = alpha[idx, None] * step[idx]
        El, Er = np.einsum("na,aij->nij", a, L), np.einsum("na,aij->nij", a, R)
        Bt = _expm_herm(El, 1.0) @ B[idx] @ _expm_herm(Er, -1.0)
        ft, _ = _smoothed(np.maximum(np.linalg.eigvalsh(Bt @ _h(Bt)), 0.0), t[idx])
        ok = ft <= f0[idx] + _ARMIJO * alpha[idx] * slope[idx] + slack[idx]
        pending[idx[ok]] = False
        alpha[idx[~ok]] *= 0.5
    alpha[pending] = 0.0
    return alpha


def _expm_herm(E: np.ndarray, sign: float) -> np.ndarray:
    """exp(sign * E) for Hermitian E, batched (directly for diagonal E: scalar blocks only)."""
    diagonal = np.einsum("nii->ni", E)
    if not np.any(E - diagonal[:, :, None] * np.eye(E.shape[1])):
        return np.exp(sign * diagonal.real)[:, :, None] * np.eye(E.shape[1])
    mu, V = np.linalg.eigh(E)
    return (V * np.exp(sign * mu)[:, None, :]) @ _h(V)


def _certificate(s: _State, structure: BlockStructure):
    """Upper bound at the current D, the dual bound from the smoothing weights, and lambda_max."""
    B = s.Dl @ s.M @ s.Drinv
    lam, U = np.linalg.eigh(B @ _h(B))
    lam = np.maximum(lam, 0.0)
    _, w = _smoothed(lam / s.g0[:, None], np.maximum(s.t, 1.0))
    dual2 = _dual_bound(B, lam, U, w, structure)
    return np.sqrt(lam[:, -1]), np.sqrt(np.maximum(dual2, 0.0)), lam[:, -1]


def _dual_bound(B, lam, U, w, structure: BlockStructure) -> np.ndarray:
    """beta^2 lower bound from the PSD dual V = B^H U diag(w / lam) U^H B (module docstring, step 4).

    For every feasible (beta^2, Y) of the LMI in scaled coordinates (B^H Y_l B <= beta^2 Y_r),
    sum_i <Y_i, A_ii> <= beta^2 sum_i <Y_i, V_ii> with A = B V B^H = U diag(w lam) U^H, hence
    beta_opt^2 >= min_i inf_Y <Y, A_ii> / <Y, V_ii>. For a scalar-times-identity block the
    infimum is tr A_ii / tr V_ii; for a repeated block it is the smallest eigenvalue of the
    pencil (A_ii, V_ii) on the range of V_ii after eliminating its null space (Schur
    complement), which is what keeps the bound tight when the optimal dual is rank deficient.
    """
    w = np.where(w > 1e-13 * w.max(axis=1, keepdims=True), w, 0.0)
    inv = np.where(lam > lam[:, -1:] * 1e-14, w / np.where(lam > 0, lam, 1.0), 0.0)
    Bu = _h(B) @ U
    V = (Bu * inv[:, None, :]) @ _h(Bu)
    A = (U * (w * lam)[:, None, :]) @ _h(U)
    ratios = []
    for block, rs, cs in zip(structure.blocks, structure.row_slices, structure.col_slices):
        Ai, Vi = A[:, rs, rs], V[:, cs, cs]
        if block.repeated:
            ratios.append(_pencil_min_on_range(Ai, Vi))
        else:
            den = np.real(np.trace(Vi, axis1=1, axis2=2))
            ratio = np.real(np.trace(Ai, axis1=1, axis2=2)) / np.where(den > 0, den, 1.0)
            ratios.append(np.where(den > 0, ratio, np.inf))
    return np.min(ratios, axis=0)


def _pencil_min_on_range(A: np.ndarray, V: np.ndarray, threshold: float = 1e-9) -> np.ndarray:
    """inf over y with V y != 0 of (y^H A y) / (y^H V y), for PSD A and V, batched."""
    s, W = np.linalg.eigh(0.5 * (V + _h(V)))
    keep = s > threshold * np.maximum(s[:, -1:], np.finfo(float).tiny)
    null = (W * (~keep)[:, None, :]) @ _h(W)
    A_null = null @ A @ null
    schur = A - A @ null @ np.linalg.pinv(A_null, rcond=1e-12, hermitian=True) @ null @ A
    half = (W * np.where(keep, 1.0 / np.sqrt(np.where(keep, s, 1.0)), 0.0)[:, None, :]) @ _h(W)
    C = half @ schur @ half
    C = 0.5 * (C + _h(C))
    big = np.abs(np.linalg.eigvalsh(C)).max(axis=1) + 1.0
    return np.linalg.eigvalsh(C + big[:, None, None] * null)[:, 0]


def _finish(M, Dl, Dr, Drinv, dual, iterations, structure) -> UpperBound:
    B = Dl @ M @ Drinv
    _, sv, Vh = np.linalg.svd(B)
    value = sv[:, 0]
    # The certificate holds for any weights: also try the sharpest ones at the final D
    # (this is the only certificate for structures without free scalings).
    lam, U = np.linalg.eigh(B @ _h(B))
    lam = np.maximum(lam, 0.0)
    _, w = _smoothed(lam / np.maximum(lam[:, -1:], np.finfo(float).tiny), np.full(len(lam), 1e12))
    dual = np.maximum(dual, np.sqrt(np.maximum(_dual_bound(B, lam, U, w, structure), 0.0)))
    return UpperBound(value=value, dual=np.minimum(dual, value), Dl=Dl, Dr=Dr,
                      right_vectors=_h(Vh)[:, :, : min(3, Vh.shape[1])], iterations=iterations)
