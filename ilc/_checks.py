"""Validators shared by the simulators: one per kind of input, each raising a toolkit error
that names the parameter, what arrived and what was expected."""

from __future__ import annotations

import numbers

import control
import numpy as np

from ilcbase.errors import ConfigError, DataError, ModelError
from ilcbase.lti import as_lti, check_siso
from robust import check_weight

__all__ = [
    "check_dt",
    "check_reference",
    "check_iterations",
    "check_continuous_siso",
    "check_learning_filter",
    "check_positive_definite",
    "check_choice",
]


def check_dt(dt, name: str = "dt") -> float:
    """A finite sample time > 0, in seconds."""
    if not isinstance(dt, numbers.Real) or isinstance(dt, bool) or not np.isfinite(dt) or dt <= 0:
        raise ConfigError(f"'{name}' = {dt!r}: expected a finite sample time > 0 s")
    return float(dt)


def check_reference(reference, name: str = "reference") -> np.ndarray:
    """A 1-D array of at least two finite samples."""
    try:
        array = np.asarray(reference, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"'{name}': expected an array of numbers ({exc})") from exc
    if array.ndim != 1 or array.size < 2:
        raise DataError(
            f"'{name}': expected a 1-D signal of at least two samples, got shape {array.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise DataError(f"'{name}': sample {bad[0]} is {array[bad[0]]}; expected finite samples")
    return array


def check_iterations(iterations, name: str = "iterations") -> int:
    """A whole number of trials >= 1."""
    if not isinstance(iterations, numbers.Integral) or isinstance(iterations, bool) or iterations < 1:
        raise ConfigError(f"'{name}' = {iterations!r}: expected a whole number of trials >= 1")
    return int(iterations)


def check_continuous_siso(sys, name: str) -> control.LTI:
    """A continuous-time SISO python-control system (scalars become static gains)."""
    sys = check_siso(as_lti(sys, name), name)
    if control.isdtime(sys, strict=True):  # dt None (static gains) fits either time base
        raise ModelError(f"'{name}': expected a continuous-time system (dt = 0), got dt = {sys.dt}")
    return sys


def check_learning_filter(W1, name: str = "W1") -> control.LTI:
    """The learning filter W1 of V_{k+1} = W1 (V_k + U_k): a weight (``robust.check_weight``:
    SISO, proper, stable, nonzero) in continuous time.

    An improper W1 has no hold equivalent (it would differentiate the stored signal), and an
    unstable one makes V grow within one trial whatever the loop does.
    """
    return check_weight(check_continuous_siso(W1, name), name)


def check_positive_definite(matrix, name: str, size: int | None = None) -> np.ndarray:
    """A symmetric positive definite matrix (a positive vector is taken as its diagonal)."""
    try:
        array = np.asarray(matrix, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"'{name}': expected a matrix of numbers ({exc})") from exc
    if array.ndim == 1:
        array = np.diag(array)
    if array.ndim != 2 or array.shape[0] != array.shape[1] or (size and array.shape[0] != size):
        want = f"{size} x {size}" if size else "square"
        raise ConfigError(f"'{name}': expected a {want} matrix, got shape {array.shape}")
    if not np.all(np.isfinite(array)) or not np.allclose(array, array.T, rtol=1e-12, atol=0.0):
        raise ConfigError(f"'{name}': expected a finite symmetric matrix, got {array.tolist()}")
    eigenvalues = np.linalg.eigvalsh(array)
    if eigenvalues[0] <= 0:
        raise ConfigError(
            f"'{name}' is not positive definite (smallest eigenvalue {eigenvalues[0]:.6g}); "
            "the convergence proof needs symmetric positive definite gains"
        )
    return array


def check_choice(value, name: str, choices: tuple[str, ...]) -> str:
    """One of a fixed set of option strings."""
    if value not in choices:
        raise ConfigError(f"'{name}' = {value!r}: expected one of {', '.join(map(repr, choices))}")
    return value
