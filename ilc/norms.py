"""Error norms of the thesis's trials (sec. 5.5)."""

from __future__ import annotations

import numpy as np

__all__ = ["rms", "sup"]


def rms(e) -> np.ndarray:
    """RMS norm of sec. 5.5, sqrt(1/N sum_{n=1}^{N} e(nT)^2), over the last axis.

    The last axis holds the samples t = 0, T, .., N T of a trial; as in sec. 5.5 the sum runs
    over n = 1..N (at t = 0 the resetting condition makes e = 0 anyway).
    """
    return np.sqrt(np.mean(np.square(np.asarray(e)[..., 1:]), axis=-1))


def sup(e) -> np.ndarray:
    """Sup norm of sec. 5.5, max_{n=1..N} |e(nT)|, over the last axis."""
    return np.max(np.abs(np.asarray(e)[..., 1:]), axis=-1)
