"""Goodness of fit (thesis eq. 4.3) and MATLAB-style ``compare``: simulation, not prediction.

``compare`` drives the model with the record's input alone and compares the simulated output
with the measured one (MATLAB ``compare`` with prediction horizon Inf). As MATLAB's default
(``compareOptions('InitialCondition', 'e')``) the initial state is estimated: the output is
linear in it, y = y_0 + Gamma x0 with y_0 the response from rest and Gamma_k = C A^k, so x0 is
the least-squares solution over the first ``window`` samples (all by default). A record that
starts at rest gives x0 close to 0; ``initial="zero"`` starts from rest
(``'InitialCondition', 'z'``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import control
import numpy as np
import scipy.linalg
import scipy.signal

from ilcbase.errors import DataError, ModelError
from ilcbase.lti import check_siso, is_continuous, sample_time

from .record import Record

__all__ = ["fit_percent", "compare", "Comparison", "simulate", "INITIAL_STATES"]

INITIAL_STATES = ("estimate", "zero")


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
    state-space systems are computed in their own coordinates, which keeps the accuracy of
    realizations whose polynomial form would be ill-conditioned: the impulse response
    C A^(k-1) B comes from the Krylov sequence built by doubling ([B, AB] -> [B .. A^3 B] ...,
    A^m by squaring), and the output is its convolution with u (by FFT), exactly the response
    that stepping x(k+1) = A x(k) + B u(k) from rest gives, in a few matrix products.
    """
    sys = check_siso(sys, "model")
    if is_continuous(sys):
        raise ModelError("'model': continuous; expected a discrete system (sample it with c2d first)")
    u = np.asarray(u, dtype=float)
    if isinstance(sys, control.TransferFunction):
        num, den = _coefficients(sys)
        return scipy.signal.lfilter(num, den, u)
    return _step_ss(*_matrices(sys), u)


def _coefficients(sys) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of a SISO transfer function, padded to one length."""
    num, den = np.asarray(sys.num[0][0], float), np.asarray(sys.den[0][0], float)
    width = max(num.size, den.size)
    return np.pad(num, (width - num.size, 0)), np.pad(den, (width - den.size, 0))


def _matrices(sys):
    """(A, B, C, D) of a discrete SISO system as float arrays.

    A transfer function gets its observable canonical realization straight from its
    coefficients (what python-control's conversion gives, without its minimal-realization
    pass, which costs milliseconds per model in a sweep of dozens of candidates).
    """
    if isinstance(sys, control.StateSpace):
        return tuple(np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    num, den = _coefficients(sys)
    lead = np.flatnonzero(den)[0]
    num, den = num[lead:] / den[lead], den[lead:] / den[lead]
    n = den.size - 1
    d = num[0]
    A = np.zeros((n, n))
    if n:
        A[:, 0] = -den[1:]
        A[:-1, 1:] = np.eye(n - 1)
    B = (num[1:] - d * den[1:]).reshape(n, 1)
    C = np.zeros((1, n))
    if n:
        C[0, 0] = 1.0
    return A, B, C, np.array([[d]])


def _step_ss(A, B, C, D, u):
    n = u.size
    if n == 0:
        return np.zeros(0)
    markov = C[0] @ _krylov(A, B[:, 0], n - 1) if A.shape[0] else np.zeros(n - 1)
    h = np.concatenate([[float(D[0, 0])], markov])
    if not np.all(np.isfinite(h)):
        return np.full(n, np.inf)   # an unstable model's response overflows
    return scipy.signal.fftconvolve(h, u)[:n]


def _krylov(A, b, count):
    """The columns b, A b, ..., A^(count-1) b, built by doubling (module of :func:`simulate`)."""
    columns = b[:, None]
    power = A
    with np.errstate(over="ignore", invalid="ignore"):
        while columns.shape[1] < count:
            columns = np.hstack([columns, power @ columns])
            power = power @ power
    return columns[:, :count]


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
    initial : {"estimate", "zero"}
        How the initial state was chosen.
    x0 : ndarray
        The initial state used, in the coordinates of the model's realization (a state-space
        model's own; a transfer function's observable canonical form); zeros for "zero".
    """

    fit: float
    yhat: np.ndarray
    input: str
    record: str
    initial: str = "zero"
    x0: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, Any]:
        return {"fit": self.fit, "yhat": self.yhat.tolist(), "input": self.input, "record": self.record,
                "initial": self.initial, "x0": np.asarray(self.x0, float).tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Comparison":
        return cls(data["fit"], np.asarray(data["yhat"], float), data["input"], data["record"],
                   data.get("initial", "zero"), np.asarray(data.get("x0", []), float))

    def plot(self, record: Record, *, ax=None):
        """The measured output of ``record`` against the simulated one (MATLAB ``compare``), and their difference.

        Parameters
        ----------
        record : Record
            The record compared (the result keeps only the simulated output): the same name and
            number of samples.
        ax : array of 2 x 1 matplotlib Axes, optional
            Axes to draw into; default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (2 x 1: outputs, residual), ``.lines`` (the Line2D drawn, per axes), ``.figure``.
        """
        from ilcbase._plotting import fit_panels

        if not isinstance(record, Record):
            raise DataError(f"'record': {type(record).__name__}; expected the sysid.Record compared ('{self.record}')")
        if record.name != self.record or record.n != self.yhat.size:
            raise DataError(f"'record': '{record.name}' with {record.n} samples; expected the record compared, "
                            f"'{self.record}' with {self.yhat.size} samples")
        return fit_panels(ax, record.t, record.y, self.yhat, setpoint=record.r if self.input == "r" else None,
                          model_label=f"simulated from {self.input}, fit {self.fit:.2f} %", ylabel="y",
                          title=f"compare on '{self.record}'")


def compare(model, record: Record, *, input: str = "r", initial: str = "estimate",
            window: int | None = None) -> Comparison:
    """Simulate ``model`` on ``record``'s input column and score it with (4.3) (MATLAB ``compare``).

    Parameters
    ----------
    model : TransferFunction or StateSpace
        Discrete, with the record's sample time.
    record : Record
    input : {"r", "u"}
        "r" compares a closed loop T (set-point to position), "u" a plant.
    initial : {"estimate", "zero"}
        Estimate the initial state by least squares (MATLAB's default) or start from rest.
    window : int, optional
        Number of first samples the initial state is fitted on; default all.
    """
    model = check_siso(model, "model")
    if input not in ("r", "u"):
        raise DataError(f"compare: input {input!r}; expected 'r' (closed loop) or 'u' (plant)")
    if initial not in INITIAL_STATES:
        raise DataError(f"compare: initial {initial!r}; expected 'estimate' or 'zero'")
    if is_continuous(model) or not np.isclose(sample_time(model), record.dt, rtol=1e-9):
        raise ModelError(f"'model': sample time {sample_time(model)} s; expected the record's dt = {record.dt} s")
    window = record.n if window is None else window
    if not (isinstance(window, (int, np.integer)) and 1 <= window <= record.n):
        raise DataError(f"compare: window {window!r}; expected a number of samples in 1..{record.n}")
    yhat = simulate(model, getattr(record, input))
    x0 = np.zeros(0)
    if initial == "estimate":
        yhat, x0 = _with_initial_state(model, record.y, yhat, int(window))
    return Comparison(fit_percent(record.y, yhat), yhat, input, record.name, initial, x0)


def _compare_signal(model, y, x, initial: str = "estimate") -> float | None:
    """(4.3) of ``model`` driven by ``x`` against ``y`` (the kernel of :func:`compare`); None if it diverges."""
    yhat = simulate(model, x)
    if initial == "estimate":
        yhat, _ = _with_initial_state(model, y, yhat, y.size)
    if not np.all(np.isfinite(yhat)):
        return None
    try:
        return fit_percent(y, yhat)
    except DataError:
        return None


def _with_initial_state(model, y, y_rest, window):
    """y_rest + Gamma x0 with x0 the least-squares fit of y - y_rest over the first ``window`` samples."""
    A, _, C, _ = _matrices(model)
    C = C[0]
    n = A.shape[0]
    if n == 0:
        return y_rest, np.zeros(0)
    gamma = _krylov(A.T, C, y.size).T   # rows C A^k
    if not np.all(np.isfinite(gamma)):
        return y_rest, np.zeros(n)  # an unstable model's free response overflows: keep rest
    x0 = scipy.linalg.lstsq(gamma[:window], (y - y_rest)[:window], lapack_driver="gelsy")[0]
    return y_rest + gamma @ x0, x0
