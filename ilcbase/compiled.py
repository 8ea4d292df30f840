"""Compiling the toolkit's kernels with numba: one decorator for every compiled loop.

``cache=True`` keeps the machine code on disk beside the module, so later runs load it instead
of compiling. Where no cache can be written (a read-only installation with a read-only home),
numba refuses ``cache=True`` when the function is decorated; the kernel is then compiled in
memory instead of failing. Only the kernel modules import this (numba takes ~0.5 s to load).
"""

from __future__ import annotations

import numba

__all__ = ["jit"]


def jit(function=None, **options):
    """``numba.njit(cache=True, nogil=True, **options)``, in memory where no cache can be written;
    usable as ``@jit`` or ``@jit(fastmath=False, ...)``."""
    if function is None:
        return lambda f: jit(f, **options)
    try:
        return numba.njit(cache=True, nogil=True, **options)(function)
    except RuntimeError:   # numba: "cannot cache function ...: no locator available"
        return numba.njit(nogil=True, **options)(function)
