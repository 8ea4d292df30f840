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

# Iterations after which rho(M Delta) is evaluated. The iteration converges linearly, slowly
# where the top singular value of the optimally scaled M is multiple, so the first start (the
# upper bound's top singular vector, usually the best) runs longest.
_CHECKPOINTS_FIRST = (2, 8, 20, 40, 80, 160, 320, 640)
_CHECKPOINTS = (2, 8, 20, 40, 80)
_MATCH = 1e-10                      # relative distance to the upper bound counted as reached
_TINY = 1e-300


@dataclass(frozen=True)
class LowerBound:
    """Kernel result (internal)."""

    value: np.ndarray   # rho(M Delta), shape (n,)
    delta: np.ndarray   # (n, q, p) structured Delta with sigma_max <= 1 achieving it


def mu_lower(M: np.ndarray, structure: BlockStructure, starts: list[tuple[np.ndarray, np.ndarray]],
             target: np.ndarray | None = None) -> LowerBound:
    """Best power-iteration lower bound over the starting pairs (b, w), each of shape (n, q).

    Frequencies where the bound reaches ``target`` (the upper bound) to ``_MATCH`` stop early.
    """
    n, p, q = M.shape
    layout = _Layout(structure)
    best = np.full(n, -1.0)
    best_delta = np.zeros((n, q, p), dtype=complex)
    goal = np.full(n, np.inf) if target is None else target * (1.0 - _MATCH)
    for number, (b0, w0) in enumerate(starts):
        checkpoints = _CHECKPOINTS_FIRST if number == 0 else _CHECKPOINTS
        idx = np.nonzero(best < goal)[0]
        b, w, Mi = _normalize(b0[idx]), _normalize(w0[idx]), M[idx]
        for k in range(1, checkpoints[-1] + 1):
            a, b, w = _iterate(Mi, layout, b, w)
            if k not in checkpoints:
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


class _Layout:
    """Index maps of a structure for block-wise vector operations without Python loops."""

    def __init__(self, structure: BlockStructure):
        p, q = structure.shape
        m = len(structure.blocks)
        self.row_block, self.col_block = np.zeros(p, int), np.zeros(q, int)
        rep_rows, rep_cols, rep_block = [], [], []
        for i, (block, rs, cs) in enumerate(zip(structure.blocks, structure.row_slices, structure.col_slices)):
            self.row_block[rs], self.col_block[cs] = i, i
            if block.repeated:
                rep_rows += list(range(rs.start, rs.stop))
                rep_cols += list(range(cs.start, cs.stop))
                rep_block += [i] * block.rows
        self.rows_of = np.eye(m)[self.row_block]       # (p, m) incidence
        self.cols_of = np.eye(m)[self.col_block]       # (q, m)
        self.rep_rows, self.rep_cols = np.array(rep_rows, int), np.array(rep_cols, int)
        self.rep_block = np.array(rep_block, int)
        self.rep_of = np.eye(m)[self.rep_block] if rep_block else np.zeros((0, m))
        self.full_rows = ~np.isin(np.arange(p), self.rep_rows)
        self.full_cols = ~np.isin(np.arange(q), self.rep_cols)

    def norms(self, x: np.ndarray, of: np.ndarray) -> np.ndarray:
        return np.sqrt((x.real**2 + x.imag**2) @ of)

    def phases(self, a: np.ndarray, w: np.ndarray) -> np.ndarray:
        """delta_i = (a_i^H w_i) / |a_i^H w_i| per repeated block (1 elsewhere or where it vanishes)."""
        inner = (np.conj(a[:, self.rep_rows]) * w[:, self.rep_cols]) @ self.rep_of
        size = np.abs(inner)
        return np.where(size > _TINY, inner / np.where(size > _TINY, size, 1.0), 1.0)


def _normalize(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(_norm(x), _TINY)[:, None]


def _iterate(M, layout: _Layout, b, w):
    """One step of the power iteration (module docstring), all blocks at once."""
    a = _normalize(np.einsum("nij,nj->ni", M, b))
    ratio = layout.norms(w, layout.cols_of) / np.maximum(layout.norms(a, layout.rows_of), _TINY)
    phase = layout.phases(a, w)
    z = np.where(layout.full_rows, ratio[:, layout.row_block] * a, 0.0)
    z[:, layout.rep_rows] = np.conj(phase[:, layout.rep_block]) * w[:, layout.rep_cols]
    w = _normalize(np.einsum("nji,nj->ni", np.conj(M), z))
    ratio = layout.norms(a, layout.rows_of) / np.maximum(layout.norms(w, layout.cols_of), _TINY)
    phase = layout.phases(a, w)
    b = np.where(layout.full_cols, ratio[:, layout.col_block] * w, 0.0)
    b[:, layout.rep_cols] = phase[:, layout.rep_block] * a[:, layout.rep_rows]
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
