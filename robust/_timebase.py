"""Shared check that systems live on one time base (static gains fit any)."""

from __future__ import annotations

import control

from ilcbase.errors import ModelError

__all__ = ["common_dt"]


def common_dt(**systems):
    """The common sample time of named systems (python-control convention), or raise naming them.

    A static system (no states, ``dt`` None) is compatible with every time base.
    """
    dt, first = None, None
    for name, sys in systems.items():
        if sys is None or (isinstance(sys, control.StateSpace) and sys.nstates == 0):
            continue
        try:
            dt = control.common_timebase(dt, sys.dt)
        except ValueError:
            raise ModelError(
                f"'{name}' has sample time {sys.dt!r} but '{first}' has {dt!r}; the systems must share "
                "one time base (continuous, or the same sample time)"
            ) from None
        first = first or name
    return dt
