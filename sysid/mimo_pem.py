"""Output-error models of a plant with several inputs and outputs, fitted from the measured command.

Structure. A plant with p outputs and m inputs is fitted one output at a time, each row with a
common denominator (a multi-input OE model, Ljung, *System Identification*, 2nd ed., sec. 4.2)::

    y_i(t) = sum_j B_ij(q) / (F_i(q) (1 - q^-1)^K_ij) u_j(t) + v_i(t)

The transfer functions of one row of a mechanical system share its poles, so each row carries
one copy of them (F_i); the rows share no parameter, so fitting them apart is the joint fit.
``K_ij`` counts the known integrators of element (i, j): the angle of a joint is the integral of
its rate (K_ii = 1), while a joint driven only through the inertia coupling of another has no
integrator of its own (K_ij = 0 for i != j on an arm without joint springs or gravity: the
off-diagonal of (M s + D)^-1 is -M_ij s / det, so the 1/s of the angle cancels). Fixing the
integrators puts those poles at z = 1 exactly instead of wherever a short record puts them,
and keeps the off-diagonal gain finite at low frequency.

Criterion. With k_i = max_j K_ij the fit minimizes the prediction error of the differenced
output, eps_i = (1 - q^-1)^k_i y_i - sum_j B_ij / F_i (1 - q^-1)^(k_i - K_ij) u_j, the
prediction-error criterion (Ljung eq. 7.12) with the integrated output disturbance
v_i = e_i / (1 - q^-1)^k_i (the drift a joint integrates). It is the right criterion for an
integrating plant in closed loop: the plain simulation error of a pole at z = 1 accumulates
every small error of the low-frequency gain into a ramp, so its cost surface is dominated by
drift and has local minima far from the truth (measured on the bundled arm records: 1e3 times
the noise floor), while the differenced error stays at the sensor's noise floor.

Direct route in closed loop. The measured command u and output y of a closed-loop record are
fitted directly (Ljung sec. 13.4): no division by the sensitivity S, so the low-frequency
accuracy that the indirect route (4.1) loses where |S| << 1 is kept. The direct route is
consistent when the noise model is right; the bias it carries otherwise is proportional to the
noise-to-signal ratio, which for encoder quantization (0.01 deg against swings of a degree)
is small.

Method: Steiglitz-McBride iterations over all experiments at once, then Levenberg-Marquardt on
the exact Jacobian (:mod:`sysid.pem`), with F_i kept stable.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Mapping

import control
import numpy as np
import scipy.linalg
import scipy.signal

from ilcbase.errors import ConfigError

from .arx import _check_mimo_signals, _mfd_statespace
from .pem import (_MAX_ITERATIONS, _check_length, _check_orders, _delayed, _levenberg_marquardt, _stable,
                  _steiglitz_mcbride_experiments)

__all__ = ["MisoModel", "MimoOEModel", "oe_miso", "oe_mimo"]


@dataclass(frozen=True, eq=False)
class MisoModel:
    """One output of a multi-input OE model, y = sum_j B_j / (F (1 - q^-1)^K_j) u_j + v (module notes).

    Attributes
    ----------
    nk : int
        Input delay in samples (all inputs).
    dt : float
        Sample time (s).
    b : ndarray, shape (m, nb)
        B_j without the delay, one row per input.
    f : ndarray
        F with its leading 1 (the poles other than the integrators).
    integrators : tuple of int
        K_j per input, poles at z = 1 fixed in the structure.
    loss, noise_variance : float
        Mean squared prediction error (of the differenced output) over all samples; residual
        sum of squares / (N - parameters).
    covariance : ndarray
        noise_variance * (J^T J)^-1, parameters ordered (b row by row, f1..).
    rows, iterations : int
        Samples used (all experiments) and Levenberg-Marquardt iterations.
    converged : bool
    """

    nk: int
    dt: float
    b: np.ndarray
    f: np.ndarray
    integrators: tuple
    loss: float
    noise_variance: float
    covariance: np.ndarray
    rows: int
    iterations: int
    converged: bool

    @property
    def inputs(self) -> int:
        return int(self.b.shape[0])

    @property
    def order(self) -> tuple[int, int, int]:
        """(nb, nf, nk); the integrators come on top of nf."""
        return (int(self.b.shape[1]), int(self.f.size - 1), self.nk)

    @property
    def n_parameters(self) -> int:
        return int(self.b.size + self.f.size - 1)

    @property
    def denominator(self) -> np.ndarray:
        """F (1 - q^-1)^max(K), the row's common denominator in powers of q^-1."""
        return np.convolve(self.f, _difference(max(self.integrators)))

    @functools.cached_property
    def model(self) -> control.StateSpace:
        """The row as a discrete StateSpace (1 output, m inputs), observer form of the common denominator."""
        top = max(self.integrators)
        # over the common denominator an element with fewer integrators carries the missing (1 - q^-1)
        b = np.zeros((self.inputs, self.b.shape[1] + top))
        for j, k in enumerate(self.integrators):
            column = np.convolve(self.b[j], _difference(top - k))
            b[j, : column.size] = column
        return _mfd_statespace(self.denominator[:, None, None], b.T[:, None, :], self.nk, self.dt)

    def element(self, j: int) -> control.TransferFunction:
        """q^-nk B_j / (F (1 - q^-1)^K_j) as a discrete TransferFunction (minimal by construction)."""
        num = np.concatenate([np.zeros(self.nk), self.b[j]])
        den = np.convolve(self.f, _difference(self.integrators[j]))
        size = max(num.size, den.size)
        return control.tf(np.pad(num, (0, size - num.size)), np.pad(den, (0, size - den.size)), self.dt)

    def to_dict(self) -> dict[str, Any]:
        return {"nk": self.nk, "dt": self.dt, "b": self.b.tolist(), "f": self.f.tolist(),
                "integrators": list(self.integrators), "loss": self.loss, "noise_variance": self.noise_variance,
                "covariance": self.covariance.tolist(), "rows": self.rows, "iterations": self.iterations,
                "converged": self.converged}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MisoModel":
        arrays = {k: np.asarray(data[k], float) for k in ("b", "f", "covariance")}
        arrays["b"] = arrays["b"].reshape(len(data["b"]), -1)
        return cls(**{**dict(data), **arrays, "integrators": tuple(int(k) for k in data["integrators"])})


@dataclass(frozen=True, eq=False)
class MimoOEModel:
    """A multi-output OE model: one :class:`MisoModel` per output (module notes)."""

    rows: tuple

    @property
    def outputs(self) -> int:
        return len(self.rows)

    @property
    def inputs(self) -> int:
        return self.rows[0].inputs

    @property
    def dt(self) -> float:
        return self.rows[0].dt

    @property
    def loss(self) -> np.ndarray:
        return np.array([row.loss for row in self.rows])

    @property
    def converged(self) -> bool:
        return all(row.converged for row in self.rows)

    def element(self, i: int, j: int) -> control.TransferFunction:
        """G_ij(z) as a discrete SISO TransferFunction (a sub-block of :attr:`model` is not minimal)."""
        return self.rows[i].element(j)

    @functools.cached_property
    def model(self) -> control.StateSpace:
        """The plant as a discrete StateSpace (p x m): the rows' realizations stacked (block-diagonal A)."""
        parts = [row.model for row in self.rows]
        A = scipy.linalg.block_diag(*[np.asarray(s.A, float) for s in parts])
        B = np.vstack([np.asarray(s.B, float) for s in parts])
        C = scipy.linalg.block_diag(*[np.asarray(s.C, float) for s in parts])
        D = np.vstack([np.asarray(s.D, float) for s in parts])
        return control.ss(A, B, C, D, self.dt)

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [row.to_dict() for row in self.rows]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MimoOEModel":
        return cls(tuple(MisoModel.from_dict(row) for row in data["rows"]))


def oe_miso(y, u, nb: int, nf: int, nk: int = 1, *, integrators=0, dt: float = 1.0, name: str = "data",
            labels: tuple[str, str] = ("y", "u"), max_iterations: int = _MAX_ITERATIONS) -> MisoModel:
    """Multi-input output-error model of one output (MATLAB ``oe`` with an order row per input).

    Parameters
    ----------
    y : array_like, shape (N,), or a list of them (one per experiment)
        The output, from rest.
    u : array_like, shape (N, m), or a list matching ``y``
        The inputs.
    nb, nf, nk : int
        ``nb >= 1``, ``nf >= 0``, ``nk >= 0``, common to every input.
    integrators : int or sequence of int
        K_j, poles at z = 1 fixed in the structure (module notes): one count for every input
        or one per input.
    dt, name, labels, max_iterations
        As for :func:`sysid.oe`.

    Returns
    -------
    MisoModel
    """
    ys = list(y) if isinstance(y, (list, tuple)) else [y]
    experiments = _check_mimo_signals([np.asarray(v, float).reshape(-1, 1) for v in ys],
                                      list(u) if isinstance(u, (list, tuple)) else [u], name, labels, dt)
    m = experiments[0][1].shape[1]
    counts = _integrator_matrix(integrators, 1, m)[0]
    return _fit_row([(ye[:, 0], ue) for ye, ue in experiments], nb, nf, nk, counts, dt, name, max_iterations)


def oe_mimo(y, u, nb: int, nf: int, nk: int = 1, *, integrators=0, dt: float = 1.0, name: str = "data",
            labels: tuple[str, str] = ("y", "u"), max_iterations: int = _MAX_ITERATIONS) -> MimoOEModel:
    """Multi-output OE model, one multi-input row per output (module notes).

    Parameters
    ----------
    y, u : array_like, shape (N, p) and (N, m), or lists of them (one pair per experiment)
        From rest (deviations from the operating point).
    nb, nf, nk : int
        Orders of every row (see :func:`oe_miso`).
    integrators : int, sequence of p ints, or (p, m) array_like of int
        K_ij: one count for every element, one per output, or one per element (e.g.
        ``[[1, 0], [0, 1]]`` for the arm, module notes).
    dt, name, labels, max_iterations
        As for :func:`sysid.oe`.

    Returns
    -------
    MimoOEModel
    """
    experiments = _check_mimo_signals(y, u, name, labels, dt)
    p, m = experiments[0][0].shape[1], experiments[0][1].shape[1]
    counts = _integrator_matrix(integrators, p, m)
    rows = tuple(_fit_row([(ye[:, i], ue) for ye, ue in experiments], nb, nf, nk, counts[i], dt,
                          f"{name}, output {labels[0]}{i + 1}", max_iterations) for i in range(p))
    return MimoOEModel(rows)


def _integrator_matrix(integrators, p, m) -> list[tuple[int, ...]]:
    """K as p rows of m non-negative ints, from a scalar, one per output, or the matrix itself."""
    K = np.asarray(integrators)
    if K.ndim == 0:
        K = np.full((p, m), K)
    elif K.ndim == 1 and K.size == p:
        K = np.repeat(K[:, None], m, axis=1)
    if K.shape != (p, m) or not np.issubdtype(K.dtype, np.integer) or np.any(K < 0):
        raise ConfigError(f"'integrators': {np.asarray(integrators).tolist()!r}; expected a non-negative integer, "
                          f"{p} of them (one per output) or a {p} x {m} matrix of them")
    return [tuple(int(k) for k in row) for row in K]


def _fit_row(experiments, nb, nf, nk, integrators, dt, name, max_iterations) -> MisoModel:
    _check_orders(nb=(nb, 1), nf=(nf, 0), nk=(nk, 0))
    m = experiments[0][1].shape[1]
    _check_length(sum(y.size for y, _ in experiments), m * nb + nf, name)
    top = max(integrators)
    data = [(_differenced(y, top), np.column_stack([_differenced(u[:, j], top - k) for j, k in enumerate(integrators)]))
            for y, u in experiments]
    starts = _starts(data, nb, nf, nk)

    def unpack(theta):
        return theta[: m * nb].reshape(m, nb), np.concatenate([np.ones(1), theta[m * nb:]])

    def evaluate(theta):
        b, f = unpack(theta)
        yhats = [_miso_output(x, nk, b, f) for _, x in data]
        return (b, f, yhats), np.concatenate([y - yhat for (y, _), yhat in zip(data, yhats)])

    def jacobian(state):
        _, f, yhats = state
        return np.vstack([_miso_jacobian(x, yhat, nk, nb, f) for (_, x), yhat in zip(data, yhats)])

    runs = [_levenberg_marquardt(np.concatenate([b.ravel(), f[1:]]), evaluate, jacobian, lambda t: t,
                                 lambda t: _stable(unpack(t)[1]), max_iterations) for b, f in starts]
    theta, state, cost, iterations, converged = min(runs, key=lambda run: run[2])
    n = sum(y.size for y, _ in data)
    J = jacobian(state)
    variance = cost / max(n - theta.size, 1)
    b, f, _ = state
    return MisoModel(nk=int(nk), dt=float(dt), b=b.copy(), f=f, integrators=tuple(integrators), loss=cost / n,
                     noise_variance=variance, covariance=variance * np.linalg.pinv(J.T @ J), rows=int(n),
                     iterations=iterations, converged=converged)


def _starts(data, nb, nf, nk) -> list:
    """Starting points (B, F) for Levenberg-Marquardt; the lowest final cost wins.

    Steiglitz-McBride first. With poles crowded at z = 1 against the record's length (time
    constants of seconds at 4 ms) its start can fall in a basin where a pole near z = -1 all but
    cancels a zero (measured on the bundled arm records: a cost 25 % above the minimum and an
    off-diagonal element 50 dB off at 0.1 rad/s). A ZOH model of a mechanical plant has its
    poles on the positive real axis, so the second start mirrors the start's negative real
    poles there, and the third puts the poles at 1 - 10^-k (k = 1 .. nf, a decade apart, from
    slow to fast); B is refitted by least squares for each F.
    """
    b, f = _steiglitz_mcbride_experiments(data, nb, nf, nk)
    starts = [(b, f)]
    if nf:
        roots = np.roots(f)
        mirrored = np.where(np.isreal(roots) & (roots.real < 0), -roots.real, roots)
        spread = 1.0 - 10.0 ** -np.arange(1.0, nf + 1.0)
        for candidate in (mirrored, spread):
            g = np.real(np.poly(np.minimum(np.abs(candidate), 0.999) * np.exp(1j * np.angle(candidate))))
            starts.append((_numerator_for(data, nb, nk, g), g))
    return starts


def _numerator_for(data, nb, nk, f) -> np.ndarray:
    """B (m, nb) minimizing the output error for a fixed F (linear least squares)."""
    phi = np.vstack([np.hstack([_delayed(scipy.signal.lfilter([1.0], f, x[:, j]), range(nk, nk + nb))
                                for j in range(x.shape[1])]) for _, x in data])
    target = np.concatenate([y for y, _ in data])
    return scipy.linalg.lstsq(phi, target, lapack_driver="gelsy")[0].reshape(-1, nb)


def _difference(times: int) -> np.ndarray:
    """(1 - q^-1)^times in powers of q^-1."""
    poly = np.ones(1)
    for _ in range(times):
        poly = np.convolve(poly, [1.0, -1.0])
    return poly


def _differenced(x: np.ndarray, times: int) -> np.ndarray:
    """(1 - q^-1)^times x from rest (x(-1) = 0: the signals are deviations from a rest point)."""
    return scipy.signal.lfilter(_difference(times), [1.0], x) if times else x


def _miso_output(x, nk, b, f) -> np.ndarray:
    """sum_j q^-nk B_j / F x_j."""
    yhat = np.zeros(x.shape[0])
    for j in range(b.shape[0]):
        yhat += scipy.signal.lfilter(np.concatenate([np.zeros(nk), b[j]]), f, x[:, j])
    return yhat


def _miso_jacobian(x, yhat, nk, nb, f) -> np.ndarray:
    """d eps / d theta for theta = (b_1, .., b_m, f1..): delayed copies of x_j / F and yhat / F."""
    columns = [-_delayed(scipy.signal.lfilter([1.0], f, x[:, j]), range(nk, nk + nb)) for j in range(x.shape[1])]
    if f.size > 1:
        columns.append(_delayed(scipy.signal.lfilter([1.0], f, yhat), range(1, f.size)))
    return np.hstack(columns)
