"""Lower bound of mu by power iteration (Packard & Doyle 1993, sec. 9.2; Young & Doyle 1990).

For complex block structures mu(M) = max over structured Delta with sigma_max(Delta) <= 1 of
rho(M Delta). The power iteration looks for vectors a, z (rows of M) and b, w (columns)
satisfying the stationarity conditions of that maximization,

    M b = beta a,   M^H z = beta w,
    full block i:      b_i = (|a_i| / |w_i|) w_i,      z_i = (|w_i| / |a_i|) a_i,
    repeated block i:  b_i = delta_i a_i,              z_i = conj(delta_i) w_i,
                       delta_i = (a_i^H w_i) / |a_i^H w_i|,

and builds the structured Delta (full: w_i a_i^H / (|w_i| |a_i|); repeated: delta_i I) that
they define. The bound returned is rho(M Delta) of the best Delta met along the iterations
and over several starts, so it is a true lower bound whether or not the iteration converges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .blocks import BlockStructure

__all__ = ["LowerBound", "mu_lower"]

_CHECKPOINTS = (2, 8, 20, 40, 80)   # iterations after which rho(M Delta) is evaluated
_MATCH = 1e-12                      # relative distance to the upper bound counted as reached
_TINY = 1e-300


@dataclass(frozen=True)
class LowerBound:
    """Kernel result (internal)."""

    value: np.ndarray   # rho(M Delta), shape (n,)
    delta: np.ndarray   # (n, q, p) structured Delta with sigma_max <= 1 achieving it


def mu_lower(M: np.ndarray, structure: BlockStructure, starts: list[tuple[np.ndarray, np.ndarray]],
             target: np.ndarray | None = None) -> LowerBound:
    """Best power-iteration lower bound over the starting pairs (b, w), each of shape (n, q).

    Frequencies where the bound reaches ``target`` (the upper bound) to rounding stop early.
    """
    n, p, q = M.shape
    best = np.full(n, -1.0)
    best_delta = np.zeros((n, q, p), dtype=complex)
    goal = np.full(n, np.inf) if target is None else target * (1.0 - _MATCH)
    for b0, w0 in starts:
        idx = np.nonzero(best < goal)[0]
        b, w, Mi = _normalize(b0[idx]), _normalize(w0[idx]), M[idx]
        for k in range(1, _CHECKPOINTS[-1] + 1):
            a, b, w = _iterate(Mi, structure, b, w)
            if k not in _CHECKPOINTS:
                continue
            delta = _perturbation(structure, a, w, q, p)
            value = _spectral_radius(Mi, delta)
            better = value > best[idx]
            best[idx[better]], best_delta[idx[better]] = value[better], delta[better]
            keep = best[idx] < goal[idx]
            idx, b, w, Mi = idx[keep], b[keep], w[keep], Mi[keep]
            if idx.size == 0:
                break
    return LowerBound(value=np.maximum(best, 0.0), delta=best_delta)


def _normalize(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(_norm(x), _TINY)[:, None]


def _iterate(M, structure: BlockStructure, b, w):
    a = _normalize(np.einsum("nij,nj->ni", M, b))
    z = np.zeros_like(a)
    for block, rs, cs in zip(structure.blocks, structure.row_slices, structure.col_slices):
        if block.repeated:
            z[:, rs] = np.conj(_phase(a[:, rs], w[:, cs]))[:, None] * w[:, cs]
        else:
            z[:, rs] = (_norm(w[:, cs]) / np.maximum(_norm(a[:, rs]), _TINY))[:, None] * a[:, rs]
    w = _normalize(np.einsum("nji,nj->ni", np.conj(M), z))
    b = np.zeros_like(w)
    for block, rs, cs in zip(structure.blocks, structure.row_slices, structure.col_slices):
        if block.repeated:
            b[:, cs] = _phase(a[:, rs], w[:, cs])[:, None] * a[:, rs]
        else:
            b[:, cs] = (_norm(a[:, rs]) / np.maximum(_norm(w[:, cs]), _TINY))[:, None] * w[:, cs]
    return a, b, w


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ni,ni->n", x.real, x.real) + np.einsum("ni,ni->n", x.imag, x.imag))


def _phase(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """delta = (a^H w) / |a^H w| per frequency (1 where a^H w vanishes)."""
    inner = np.einsum("ni,ni->n", np.conj(a), w)
    size = np.abs(inner)
    return np.where(size > _TINY, inner / np.where(size > _TINY, size, 1.0), 1.0)


def _perturbation(structure: BlockStructure, a, w, q: int, p: int) -> np.ndarray:
    delta = np.zeros((a.shape[0], q, p), dtype=complex)
    for block, rs, cs in zip(structure.blocks, structure.row_slices, structure.col_slices):
        if block.repeated:
            delta[:, cs, rs] = _phase(a[:, rs], w[:, cs])[:, None, None] * np.eye(block.rows)
        else:
            scale = _norm(w[:, cs]) * _norm(a[:, rs])
            outer = w[:, cs, None] * np.conj(a[:, None, rs])
            delta[:, cs, rs] = np.where(scale[:, None, None] > _TINY,
                                        outer / np.maximum(scale, _TINY)[:, None, None], 0.0)
    return delta


def _spectral_radius(M: np.ndarray, delta: np.ndarray) -> np.ndarray:
    loop = M @ delta if M.shape[1] <= M.shape[2] else delta @ M
    return np.abs(np.linalg.eigvals(loop)).max(axis=1)
