"""Multiplicative output uncertainty G = (1 + Delta W2) Gn (thesis sec. 5.1).

The model set is every G of this form with Delta stable and ||Delta||_inf <= 1; a perturbed
plant is one member of it, e.g. the Delta = 0.5 of the thesis's simulations (sec. 5.5).
"""

from __future__ import annotations

import control
import numpy as np

from ilcbase.errors import ModelError
from ilcbase.lti import as_lti, check_siso, is_stable

from ._timebase import common_dt
from .weights import check_weight

__all__ = ["perturbed_plant"]

# Tolerance on ||Delta||_inf <= 1: the norm is computed to about this relative accuracy.
_NORM_RTOL = 1e-9


def perturbed_plant(Gn, W2, delta) -> control.LTI:
    """The plant G = (1 + Delta W2) Gn for one admissible perturbation Delta.

    Parameters
    ----------
    Gn : TransferFunction or StateSpace
        Nominal SISO plant.
    W2 : TransferFunction or StateSpace
        Uncertainty weight, stable and proper (e.g. :func:`robust.uncertainty_weight`).
    delta : float or TransferFunction or StateSpace
        A real scalar with |delta| <= 1, or a stable SISO system with ||delta||_inf <= 1.

    Returns
    -------
    TransferFunction or StateSpace
        A TransferFunction when ``Gn`` is one and ``delta`` is a scalar or TransferFunction,
        else a StateSpace; same sample time as ``Gn``.

    Raises
    ------
    ModelError
        If ``delta`` is outside the unit ball or unstable, or the systems do not fit together.
    """
    Gn = check_siso(Gn, "Gn")
    W2 = check_weight(W2, "W2")
    dynamic = isinstance(delta, control.LTI)
    if dynamic:
        delta = _check_dynamic_delta(delta)
    else:
        delta = _check_scalar_delta(delta)
    common_dt(Gn=Gn, W2=W2, delta=delta if dynamic else None)
    keep_tf = isinstance(Gn, control.TransferFunction) and not isinstance(delta, control.StateSpace)
    if not keep_tf:
        Gn, W2 = control.ss(Gn), control.ss(W2)
    return (1 + delta * W2) * Gn


def _check_scalar_delta(delta) -> float:
    if isinstance(delta, (complex, np.complexfloating)):
        raise ModelError(f"'delta' must be real (the plant is a real system), got {delta!r}; "
                         "use a dynamic Delta for a phase shift")
    if not isinstance(delta, (int, float, np.integer, np.floating)) or not np.isfinite(delta):
        raise ModelError(f"'delta': expected a real number or a stable system, got {delta!r}")
    if abs(delta) > 1.0:
        raise ModelError(f"'delta' = {delta} is outside the uncertainty set |delta| <= 1; scale W2 instead")
    return float(delta)


def _check_dynamic_delta(delta) -> control.LTI:
    delta = check_siso(as_lti(delta, "delta"), "delta")
    if not is_stable(delta):
        raise ModelError("'delta' is unstable; the uncertainty set holds stable perturbations only")
    peak = float(control.norm(delta, "inf"))
    if peak > 1.0 + _NORM_RTOL:
        raise ModelError(f"'delta' has ||delta||_inf = {peak:.6g} > 1, outside the uncertainty set; scale W2 instead")
    return delta
