"""Shared checks and kernels for python-control systems.

One validator per kind of input (like scipy's ``abcd_normalize``): :func:`as_lti` for "any
system", :func:`as_statespace` when a realization is needed, :func:`check_siso` for SISO-only
algorithms. :func:`freqresp` is the one frequency-response kernel of the toolkit.
"""

from __future__ import annotations

import numpy as np
import control
import scipy.linalg

from .errors import ModelError

__all__ = [
    "as_lti",
    "as_statespace",
    "ss_matrices",
    "check_siso",
    "is_continuous",
    "sample_time",
    "freqresp",
    "poles",
    "is_stable",
    "frequency_variable",
]

_CHUNK_BYTES = 32 * 2**20


def as_lti(sys, name: str = "sys") -> control.LTI:
    """Return ``sys`` if it is a python-control TransferFunction or StateSpace with finite
    coefficients, else raise.

    Scalars are accepted as static gains (a continuous ``TransferFunction``).
    """
    if isinstance(sys, (control.TransferFunction, control.StateSpace)):
        _check_finite(sys, name)
        return sys
    if isinstance(sys, (int, float, np.integer, np.floating)) and np.isfinite(sys):
        return control.tf([float(sys)], [1.0])
    raise ModelError(
        f"'{name}': expected a python-control TransferFunction or StateSpace, got {type(sys).__name__}"
    )


def as_statespace(sys, name: str = "sys") -> control.StateSpace:
    """A state-space realization of ``sys`` (unchanged if it already is one)."""
    sys = as_lti(sys, name)
    if isinstance(sys, control.StateSpace):
        return sys
    for i, j in np.ndindex(sys.noutputs, sys.ninputs):
        num, den = np.trim_zeros(np.asarray(sys.num[i][j], float), "f"), np.trim_zeros(np.asarray(sys.den[i][j], float), "f")
        if den.size == 0:
            raise ModelError(f"'{name}': the denominator of entry ({i}, {j}) is zero")
        if num.size > den.size:
            raise ModelError(f"'{name}' is improper: entry ({i}, {j}) has numerator degree {num.size - 1} > "
                             f"denominator degree {den.size - 1}; a state-space realization needs a proper system")
    try:
        realization = control.ss(sys)
    except Exception as exc:  # python-control raises several types
        raise ModelError(f"'{name}': no state-space realization ({exc})") from exc
    _check_finite(realization, name, "its state-space realization")
    return realization


def _check_finite(sys, name: str, what: str = "") -> None:
    """Raise naming the first non-finite coefficient (NaN or inf), with what usually causes it."""
    if isinstance(sys, control.StateSpace):
        arrays = {m: np.asarray(getattr(sys, m), float) for m in "ABCD"}
    else:
        arrays = {f"{part}[{i}][{j}]": np.asarray(getattr(sys, part)[i][j], float)
                  for part in ("num", "den") for i in range(sys.noutputs) for j in range(sys.ninputs)}
    for label, values in arrays.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            where = f"{what} " if what else ""
            raise ModelError(f"'{name}': {where}{label} has non-finite value {values.ravel()[bad[0]]} at index "
                             f"{int(bad[0])}; expected finite coefficients (a model estimated from data with "
                             "NaN or overflowing values, e.g. 1e300, or a damaged file)")


def check_siso(sys, name: str = "sys") -> control.LTI:
    """Return ``sys`` if it has one input and one output, else raise naming its shape."""
    sys = as_lti(sys, name)
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ModelError(
            f"'{name}': expected a SISO system, got {sys.noutputs} outputs x {sys.ninputs} inputs"
        )
    return sys


def is_continuous(sys) -> bool:
    """True for a continuous-time system (dt == 0)."""
    return control.isctime(as_lti(sys), strict=True)


def sample_time(sys) -> float:
    """The sample time of a discrete system (1.0 when unspecified), 0.0 for continuous."""
    sys = as_lti(sys)
    if control.isctime(sys, strict=True):
        return 0.0
    return 1.0 if sys.dt is True or sys.dt is None else float(sys.dt)


def frequency_variable(sys, omega) -> np.ndarray:
    """s = j omega for continuous systems, z = exp(j omega dt) for discrete ones."""
    omega = np.asarray(omega, dtype=float)
    dt = sample_time(sys)
    return 1j * omega if dt == 0.0 else np.exp(1j * omega * dt)


def freqresp(sys, omega) -> np.ndarray:
    """Frequency response of ``sys`` at the frequencies ``omega`` (rad/s).

    Transfer functions are evaluated from their coefficients (Horner), which is what the
    object means; state-space systems are balanced once and solved at all frequencies at
    once by batched LU, which is accurate for stiff realizations where eigen-decomposition
    formulas lose digits.

    Parameters
    ----------
    sys : TransferFunction or StateSpace
    omega : array_like
        Frequencies in rad/s, finite.

    Returns
    -------
    ndarray, shape (len(omega), noutputs, ninputs), complex
    """
    sys = as_lti(sys)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if omega.ndim != 1 or not np.all(np.isfinite(omega)):
        raise ModelError("'omega': expected a 1-D array of finite frequencies")
    x = frequency_variable(sys, omega)
    if isinstance(sys, control.TransferFunction):
        out = np.empty((x.size, sys.noutputs, sys.ninputs), dtype=complex)
        for i in range(sys.noutputs):
            for j in range(sys.ninputs):
                out[:, i, j] = np.polyval(sys.num[i][j], x) / np.polyval(sys.den[i][j], x)
        return out
    return _ss_freqresp(sys.A, sys.B, sys.C, sys.D, x)


def _ss_freqresp(A, B, C, D, x) -> np.ndarray:
    A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
    n = A.shape[0]
    out = np.empty((x.size, D.shape[0], D.shape[1]), dtype=complex)
    out[:] = D
    if n == 0:
        return out
    A, T = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    scale = T[0]
    B = B / scale[:, None]
    C = C * scale[None, :]
    chunk = max(1, _CHUNK_BYTES // (16 * n * n))
    eye = np.eye(n)
    for start in range(0, x.size, chunk):
        xs = x[start : start + chunk]
        pencil = xs[:, None, None] * eye - A
        solved = np.linalg.solve(pencil, np.broadcast_to(B, (xs.size,) + B.shape))
        out[start : start + chunk] += C @ solved
    return out


def ss_matrices(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of a state-space system as float arrays."""
    return tuple(np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))


def poles(sys) -> np.ndarray:
    """Poles of ``sys`` (eigenvalues of A, or roots of the denominators)."""
    return np.asarray(as_lti(sys).poles())


def is_stable(sys, margin: float = 0.0) -> bool:
    """True when every pole is strictly inside the stability region, with a margin.

    Continuous: Re(p) < -margin. Discrete: |p| < 1 - margin.
    """
    sys = as_lti(sys)
    p = poles(sys)
    if p.size == 0:
        return True
    if sample_time(sys) == 0.0:
        return bool(np.all(p.real < -margin))
    return bool(np.all(np.abs(p) < 1.0 - margin))
