"""Internal stability of the SISO feedback loop u = -C F y around a plant G (thesis fig. 5.2)."""

from __future__ import annotations

import numpy as np

from ilcbase.errors import ModelError
from ilcbase.lti import as_statespace, check_siso, sample_time

from ._timebase import common_dt

__all__ = ["closed_loop_poles", "check_stabilizing"]

_MARGIN = 1e-9


def closed_loop_poles(C, G, filter=None) -> np.ndarray:
    """Poles of the loop with unity negative feedback around L = C F G (F = 1 when omitted).

    The loop is realized from state-space realizations of each part, so a pole-zero
    cancellation between them (a hidden mode) stays among the poles: the loop is internally
    stable exactly when all of them are stable.
    """
    parts = {"C": check_siso(C, "C"), "G": check_siso(G, "G")}
    if filter is not None:
        parts["filter"] = check_siso(filter, "filter")
    common_dt(**parts)
    loop = None
    for name, part in parts.items():
        sys = as_statespace(part, name)
        loop = sys if loop is None else sys * loop
    A, B, Cm, D = loop.A, loop.B, loop.C, loop.D
    if abs(1.0 + D[0, 0]) < 1e-12:
        raise ModelError("the loop is not well posed: 1 + L(inf) = 0 (C F G has feedthrough -1)")
    return np.linalg.eigvals(A - B @ Cm / (1.0 + D[0, 0])) if A.size else np.array([])


def check_stabilizing(C, G, filter=None, *, name: str = "controller") -> np.ndarray:
    """Closed-loop poles, after checking they are all stable; else raise naming the unstable ones."""
    p = closed_loop_poles(C, G, filter)
    dt = sample_time(G) or sample_time(C)
    bad = p[np.abs(p) >= 1.0 - _MARGIN] if dt else p[p.real >= -_MARGIN]
    if bad.size:
        where = "outside the unit circle" if dt else "in the closed right half plane"
        loop = "C F G" if filter is not None else "C G"
        raise ModelError(
            f"{name} does not stabilize the plant: the loop {loop} has closed-loop poles "
            f"{np.round(np.sort_complex(bad), 6).tolist()} {where}"
        )
    return p
