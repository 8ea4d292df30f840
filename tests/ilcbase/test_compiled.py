"""ilcbase.compiled: one numba decorator, with the on-disk cache where it can be written."""

import numba

from ilcbase.compiled import jit


def test_kernels_compile_where_no_cache_can_be_written(monkeypatch):
    # A read-only installation with a read-only home: numba refuses cache=True at decoration
    # ("no locator available"); the kernels must then compile in memory instead of failing.
    real = numba.njit

    def njit(*args, cache=False, **kwargs):
        if cache:
            raise RuntimeError("cannot cache function 'f': no locator available for file 'ilc/_kernels.py'")
        return real(*args, **kwargs)

    monkeypatch.setattr(numba, "njit", njit)
    double = jit(lambda x: 2.0 * x)
    assert double(1.25) == 2.5 and double._cache.__class__.__name__ == "NullCache"
    triple = jit(inline="always")(lambda x: 3.0 * x)   # with options, as a decorator factory
    assert triple(2.0) == 6.0
