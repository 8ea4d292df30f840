"""Goodness of fit (thesis eq. 4.3) and MATLAB-style ``compare``: simulation, not prediction.

``compare`` drives the model with the record's input alone and compares the simulated output
with the measured one (MATLAB ``compare`` with prediction horizon Inf). The records of the
virtual rig start at rest, so the simulation starts from zero initial conditions
(``compareOptions('InitialCondition', 'z')``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import control
import numpy as np
import scipy.signal

from ilcbase.errors import DataError, ModelError
from ilcbase.lti import check_siso, is_continuous, sample_time

from .record import Record

__all__ = ["fit_percent", "compare", "Comparison", "simulate"]


def fit_percent(y, yhat) -> float:
    """Fit = (1 - ||y - yhat||_2 / ||y - mean(y)||_2) x 100, thesis eq. (4.3).

    100 is a perfect fit; the value is negative when the model is worse than the mean.
    """
    y, yhat = np.asarray(y, dtype=float), np.asarray(yhat, dtype=float)
    if y.shape != yhat.shape or y.ndim != 1:
        raise DataError(f"fit: 'y' has shape {y.shape}, 'yhat' {yhat.shape}; expected equal 1-D shapes")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(yhat))):
        raise DataError("fit: 'y' or 'yhat' has non-finite samples; expected finite samples "
                        "(an unstable model diverges in simulation)")
    spread = np.linalg.norm(y - y.mean())
    if spread == 0:
        raise DataError("fit: the measured output is constant, so (4.3) divides by zero; expected a varying output")
    return float((1.0 - np.linalg.norm(y - yhat) / spread) * 100.0)


def simulate(sys, u) -> np.ndarray:
    """Output of a discrete SISO system from rest for the input samples ``u``.

    Transfer functions are filtered from their coefficients (they *are* the model for ARX);
    state-space systems are stepped in their own coordinates, which keeps the accuracy of
    realizations whose polynomial form would be ill-conditioned.
    """
    sys = check_siso(sys, "model")
    if is_continuous(sys):
        raise ModelError("'model': continuous; expected a discrete system (sample it with c2d first)")
    u = np.asarray(u, dtype=float)
    if isinstance(sys, control.TransferFunction):
        num, den = np.asarray(sys.num[0][0], float), np.asarray(sys.den[0][0], float)
        width = max(num.size, den.size)
        return scipy.signal.lfilter(np.pad(num, (width - num.size, 0)), np.pad(den, (width - den.size, 0)), u)
    return _step_ss(*(np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D)), u)


def _step_ss(A, B, C, D, u):
    x = np.zeros(A.shape[0])
    b, c, d = B[:, 0], C[0], float(D[0, 0])
    y = np.empty(u.size)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, uk in enumerate(u):
            y[k] = c @ x + d * uk
            x = A @ x + b * uk
    return y


@dataclass(frozen=True, eq=False)
class Comparison:
    """Simulated output of a model against a record.

    Attributes
    ----------
    fit : float
        (4.3) in percent.
    yhat : ndarray
        Simulated output.
    input : str
        Record column that drove the model ("r" for a closed loop T, "u" for a plant).
    record : str
        Record name.
    """

    fit: float
    yhat: np.ndarray
    input: str
    record: str

    def to_dict(self) -> dict[str, Any]:
        return {"fit": self.fit, "yhat": self.yhat.tolist(), "input": self.input, "record": self.record}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Comparison":
        return cls(data["fit"], np.asarray(data["yhat"], float), data["input"], data["record"])


def compare(model, record: Record, *, input: str = "r") -> Comparison:
    """Simulate ``model`` on ``record``'s input column and score it with (4.3).

    Parameters
    ----------
    model : TransferFunction or StateSpace
        Discrete, with the record's sample time.
    record : Record
    input : {"r", "u"}
        "r" compares a closed loop T (set-point to position), "u" a plant.
    """
    model = check_siso(model, "model")
    if input not in ("r", "u"):
        raise DataError(f"compare: input {input!r}; expected 'r' (closed loop) or 'u' (plant)")
    if is_continuous(model) or not np.isclose(sample_time(model), record.dt, rtol=1e-9):
        raise ModelError(f"'model': sample time {sample_time(model)} s; expected the record's dt = {record.dt} s")
    yhat = simulate(model, getattr(record, input))
    return Comparison(fit_percent(record.y, yhat), yhat, input, record.name)
