"""Prediction-error models: output error (OE) and Box-Jenkins (BJ), MATLAB's ``oe`` and ``bj``.

The structures (Ljung, *System Identification*, 2nd ed., sec. 4.2)::

    OE:  y(t) = B(q)/F(q) u(t) + e(t)
    BJ:  y(t) = B(q)/F(q) u(t) + C(q)/D(q) e(t)

with B(q) = q^-nk (b1 + ... + b_nb q^-(nb-1)), F = 1 + f1 q^-1 + ..., C = 1 + c1 q^-1 + ...,
D = 1 + d1 q^-1 + .... The parameters minimize the sum of squared prediction errors
eps = (D/C)(y - (B/F) u) (for OE, C = D = 1: the simulation error), Ljung eq. (7.12), over
every sample t = 0 .. N-1 with the filters started from rest: the records of a rig start at
rest, so zero initial conditions are the truth, not an approximation.

Why these and not only ARX: ARX minimizes the equation error A y - B u, which weights the fit
by |A(e^jw)|^2; when the poles crowd at z = 1 (a loop slow against its sample rate) or the
output noise is white (a measurement), that weight is large at high frequency and the fit is
biased where it matters (Ljung sec. 8.5). OE minimizes the simulation error itself.

Method: Steiglitz-McBride iterations (ARX fits on data prefiltered by 1/F of the previous
iteration) give a starting point that already minimizes the OE cost for noise-free data; a
Levenberg-Marquardt iteration on the exact gradient (each column of the Jacobian is a delayed
copy of one of four filtered signals) then converges to the minimum. Steps that would make F
(or C) unstable are refused, so the predictor stays stable; a starting F with roots outside
the unit circle has them reflected inside (MATLAB does the same).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Mapping

import control
import numpy as np
import scipy.linalg
import scipy.signal

from ilcbase.errors import ConfigError, DataError

from .arx import _check_signals

__all__ = ["PolynomialModel", "oe", "bj", "oe_input_parameter", "pem_residuals"]

_MAX_ITERATIONS = 60
# Converged when a step lowers the cost by less than this fraction (MATLAB's default tolerance
# is 0.01 % of expected improvement); the fit is then settled far below the noise level.
_COST_RTOL = 1e-6
_SM_ITERATIONS = 5         # Steiglitz-McBride passes before Levenberg-Marquardt
_STABLE_RADIUS = 1.0 - 1e-9  # roots of F and C must stay inside this radius


@dataclass(frozen=True, eq=False)
class PolynomialModel:
    """An OE or BJ model fitted by prediction-error minimization.

    Attributes
    ----------
    structure : {"oe", "bj"}
    nk : int
        Input delay in samples.
    dt : float
        Sample time (s).
    b, f, c, d : ndarray
        B without its delay (length nb); F, C, D with their leading 1 (C = D = [1] for OE).
    loss : float
        Mean squared prediction error over the N samples (for OE, the simulation error).
    noise_variance : float
        Residual sum of squares / (N - parameters).
    covariance : ndarray
        noise_variance * (J^T J)^-1 at the optimum, parameters ordered (b, f1.., c1.., d1..).
    rows : int
        Samples used (N).
    iterations : int
        Levenberg-Marquardt iterations taken.
    converged : bool
        False when the iteration stopped at its limit before the cost settled.
    """

    structure: str
    nk: int
    dt: float
    b: np.ndarray
    f: np.ndarray
    c: np.ndarray
    d: np.ndarray
    loss: float
    noise_variance: float
    covariance: np.ndarray
    rows: int
    iterations: int
    converged: bool

    @property
    def order(self) -> tuple[int, ...]:
        """(nb, nf, nk) for OE, (nb, nc, nd, nf, nk) for BJ, MATLAB's order vectors."""
        nb, nf = self.b.size, self.f.size - 1
        if self.structure == "oe":
            return (nb, nf, self.nk)
        return (nb, self.c.size - 1, self.d.size - 1, nf, self.nk)

    @property
    def n_parameters(self) -> int:
        return int(self.b.size + self.f.size + self.c.size + self.d.size - 3)

    @property
    def parameters(self) -> np.ndarray:
        return np.concatenate([self.b, self.f[1:], self.c[1:], self.d[1:]])

    @functools.cached_property
    def model(self) -> control.TransferFunction:
        """B(z)/F(z), the input-output part, as a discrete transfer function in powers of z."""
        return _tf(np.r_[np.zeros(self.nk), self.b], self.f, self.dt)

    @functools.cached_property
    def noise_model(self) -> control.TransferFunction:
        """C(z)/D(z) (1 for OE)."""
        return _tf(self.c, self.d, self.dt)

    def to_dict(self) -> dict[str, Any]:
        return {"structure": self.structure, "nk": self.nk, "dt": self.dt,
                **{k: getattr(self, k).tolist() for k in ("b", "f", "c", "d", "covariance")},
                "loss": self.loss, "noise_variance": self.noise_variance, "rows": self.rows,
                "iterations": self.iterations, "converged": self.converged}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PolynomialModel":
        arrays = {k: np.asarray(data[k], float) for k in ("b", "f", "c", "d", "covariance")}
        return cls(**{**dict(data), **arrays})


def _tf(num, den, dt) -> control.TransferFunction:
    length = max(num.size, den.size)
    return control.tf(np.pad(num, (0, length - num.size)), np.pad(den, (0, length - den.size)), dt)


def _check_orders(**orders) -> None:
    for label, (value, low) in orders.items():
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < low:
            raise ConfigError(f"'{label}': {value!r}; expected an integer >= {low}")


def oe(y, u, nb: int, nf: int, nk: int = 1, *, dt: float = 1.0, name: str = "data",
       labels: tuple[str, str] = ("y", "u"), max_iterations: int = _MAX_ITERATIONS,
       initial: PolynomialModel | None = None) -> PolynomialModel:
    """Output-error model y = B/F u + e by prediction-error minimization (MATLAB ``oe``).

    Parameters
    ----------
    y, u : array_like, shape (N,)
        Output and input, from rest (zero initial conditions).
    nb, nf, nk : int
        ``nb >= 1``, ``nf >= 0``, ``nk >= 0`` (MATLAB's ``[nb nf nk]``).
    dt : float
        Sample time of the model.
    name, labels : str
        Experiment and column names for error messages.
    max_iterations : int
        Cap on the Levenberg-Marquardt iterations.
    initial : PolynomialModel, optional
        An OE model of the same orders to start from instead of Steiglitz-McBride (a warm
        start, e.g. the fit of similar data).

    Returns
    -------
    PolynomialModel
    """
    y, u = _check_signals(y, u, name, labels, dt)
    _check_orders(nb=(nb, 1), nf=(nf, 0), nk=(nk, 0))
    _check_length(y.size, nb + nf, name)
    if initial is not None:
        if initial.order != (nb, nf, nk) or initial.structure != "oe":
            raise ConfigError(f"'initial': an {initial.structure} model of orders {initial.order}; expected an OE "
                              f"model of orders {(nb, nf, nk)}")
        b, f = initial.b.copy(), _reflect(initial.f.copy())
    else:
        b, f = _steiglitz_mcbride(y, u, nb, nf, nk)
    return _refine(y, u, nb, nf, nk, b, f, np.ones(1), np.ones(1), dt, max_iterations, "oe")[0]


def bj(y, u, nb: int, nc: int, nd: int, nf: int, nk: int = 1, *, dt: float = 1.0, name: str = "data",
       labels: tuple[str, str] = ("y", "u"), max_iterations: int = _MAX_ITERATIONS) -> PolynomialModel:
    """Box-Jenkins model y = B/F u + C/D e by prediction-error minimization (MATLAB ``bj``).

    The input-output part starts from the OE fit, the noise model from an ARMA fit of its
    residual (Hannan-Rissanen: a long AR model gives the innovations, then one least-squares
    fit of D w = C e); all parameters are then refined together.

    Parameters
    ----------
    nb, nc, nd, nf, nk : int
        MATLAB's ``[nb nc nd nf nk]``; ``nb >= 1``, the others ``>= 0`` (``nk >= 0``).
    Other parameters as for :func:`oe`.
    """
    y, u = _check_signals(y, u, name, labels, dt)
    _check_orders(nb=(nb, 1), nc=(nc, 0), nd=(nd, 0), nf=(nf, 0), nk=(nk, 0))
    _check_length(y.size, nb + nc + nd + nf, name)
    b, f = _steiglitz_mcbride(y, u, nb, nf, nk)
    first = _refine(y, u, nb, nf, nk, b, f, np.ones(1), np.ones(1), dt, max_iterations, "oe")[0]
    w = y - scipy.signal.lfilter(np.r_[np.zeros(nk), first.b], first.f, u)
    c, d = _hannan_rissanen(w, nc, nd)
    return _refine(y, u, nb, nf, nk, first.b, first.f, c, d, dt, max_iterations, "bj")[0]


def pem_residuals(model: PolynomialModel, y, u) -> np.ndarray:
    """Prediction errors eps = (D/C)(y - (B/F) u) of ``model`` on the data, from rest."""
    y, u = np.asarray(y, float), np.asarray(u, float)
    return _residual(y, u, model.nk, model.b, model.f, model.c, model.d)[0]


def _check_length(n: int, n_params: int, name: str) -> None:
    if n <= 2 * n_params:
        raise DataError(f"experiment '{name}': {n} samples for {n_params} parameters; expected more than "
                          f"{2 * n_params} samples")


def _delayed(x: np.ndarray, lags) -> np.ndarray:
    """Matrix whose column j is x delayed by lags[j] samples (zeros before the start)."""
    lags = list(lags)
    out = np.zeros((x.size, len(lags)))
    for j, lag in enumerate(lags):
        out[lag:, j] = x[: x.size - lag]
    return out


def _stable(poly: np.ndarray) -> bool:
    """Whether every root of the monic polynomial lies inside the unit circle (Schur-Cohn test).

    The step-down recursion a_(i-1)[j] = (a_i[j] - k a_i[i-j]) / (1 - k^2), k = a_i[i], keeps the
    roots inside iff every reflection coefficient has |k| < 1 (Jury 1964): O(n^2) operations
    on floats instead of the companion matrix's eigenvalues, called for every trial step.
    """
    a = [float(v) / float(poly[0]) for v in poly]
    limit = _STABLE_RADIUS
    for i in range(len(a) - 1, 0, -1):
        k = a[i]
        if not abs(k) < limit:
            return False
        scale = 1.0 - k * k
        a = [(a[j] - k * a[i - j]) / scale for j in range(i)]
    return True


def _reflect(poly: np.ndarray) -> np.ndarray:
    """The polynomial with its roots outside the unit circle reflected inside (1/conj(r))."""
    if _stable(poly):
        return poly
    roots = np.roots(poly)
    outside = np.abs(roots) >= _STABLE_RADIUS
    mirrored = 1.0 / np.conj(roots[outside])
    # a root on the unit circle is its own mirror image: pull it just inside
    roots[outside] = mirrored * np.minimum(1.0, 0.999 / np.abs(mirrored))
    return np.real(np.poly(roots))


def _steiglitz_mcbride(y, u, nb, nf, nk):
    """B, F from ARX fits on data prefiltered by 1/F of the previous pass (Steiglitz & McBride 1965)."""
    b, f = _steiglitz_mcbride_experiments([(y, u[:, None])], nb, nf, nk)
    return b[0], f


def _steiglitz_mcbride_experiments(experiments, nb, nf, nk):
    """Steiglitz-McBride for one output and m inputs over several experiments (each from rest):
    B (m, nb) and the common F; the rows of every experiment enter one least-squares problem."""
    m = experiments[0][1].shape[1]
    f = np.ones(1 + nf)
    f[1:] = 0.0
    b = np.zeros((m, nb))
    t0 = max(nf, nb + nk - 1)
    for _ in range(_SM_ITERATIONS + 1):
        rows, targets = [], []
        for y, u in experiments:
            yf = scipy.signal.lfilter([1.0], f, y)
            columns = [-_delayed(yf, range(1, nf + 1))]
            columns += [_delayed(scipy.signal.lfilter([1.0], f, u[:, j]), range(nk, nk + nb)) for j in range(m)]
            rows.append(np.hstack(columns)[t0:])
            targets.append(yf[t0:])
        phi, target = (rows[0], targets[0]) if len(rows) == 1 else (np.vstack(rows), np.concatenate(targets))
        scale = np.linalg.norm(phi, axis=0)
        scale[scale == 0] = 1.0
        theta = scipy.linalg.lstsq(phi / scale, target, lapack_driver="gelsy")[0] / scale
        if not np.all(np.isfinite(theta)):
            break
        f, b = _reflect(np.r_[1.0, theta[:nf]]), theta[nf:].reshape(m, nb)
    return b, f


def _hannan_rissanen(w, nc, nd):
    """C, D of an ARMA model D w = C e of the sequence w (Hannan & Rissanen 1982)."""
    if nc == 0 and nd == 0:
        return np.ones(1), np.ones(1)
    long = min(max(4 * (nc + nd), 20), w.size // 4)
    t0 = long
    phi = -_delayed(w, range(1, long + 1))[t0:]
    a = scipy.linalg.lstsq(phi, w[t0:], lapack_driver="gelsy")[0]
    e = w - _delayed(w, range(1, long + 1)) @ (-a)
    t0 = max(nc, nd, long)
    phi = np.hstack([-_delayed(w, range(1, nd + 1)), _delayed(e, range(1, nc + 1))])[t0:]
    theta = scipy.linalg.lstsq(phi, w[t0:], lapack_driver="gelsy")[0]
    return _reflect(np.r_[1.0, theta[nd:]]), np.r_[1.0, theta[:nd]]


def _residual(y, u, nk, b, f, c, d):
    """Prediction error eps, simulated output yhat and output error w = y - yhat."""
    yhat = scipy.signal.lfilter(np.concatenate([np.zeros(nk), b]), f, u)
    w = y - yhat
    eps = w if c.size == 1 and d.size == 1 else scipy.signal.lfilter(d, c, w)
    return eps, yhat, w


def _jacobian(u, nk, b, f, c, d, eps, yhat, w):
    """d eps / d theta for theta = (b, f1.., c1.., d1..), every column a delayed filtered signal."""
    nb, nf, nc, nd = b.size, f.size - 1, c.size - 1, d.size - 1
    cf = np.convolve(c, f)
    columns = [-_delayed(scipy.signal.lfilter(d, cf, u), range(nk, nk + nb))]
    if nf:
        columns.append(_delayed(scipy.signal.lfilter(d, cf, yhat), range(1, nf + 1)))
    if nc:
        columns.append(-_delayed(scipy.signal.lfilter([1.0], c, eps), range(1, nc + 1)))
    if nd:
        columns.append(_delayed(scipy.signal.lfilter([1.0], c, w), range(1, nd + 1)))
    return np.hstack(columns)


def _unpack(theta, nb, nf, nc):
    one = np.ones(1)
    b = theta[:nb]
    f = np.concatenate([one, theta[nb:nb + nf]])
    c = np.concatenate([one, theta[nb + nf:nb + nf + nc]])
    d = np.concatenate([one, theta[nb + nf + nc:]])
    return b, f, c, d


def _refine(y, u, nb, nf, nk, b, f, c, d, dt, max_iterations, structure, input_map=None, p=0.0):
    """Levenberg-Marquardt on the prediction error; steps that destabilize F or C are refused.

    With ``input_map`` the input is ``x(p), dx/dp = input_map(p)`` and the scalar p (e.g. a
    friction level, kept >= 0) is estimated with the polynomials; returns (model, p).
    """
    nc = c.size - 1
    mapped = input_map is not None
    theta = np.concatenate([b, f[1:], c[1:], d[1:]] + ([np.array([p])] if mapped else []))

    def unpack(theta):
        return _unpack(theta[:-1] if mapped else theta, nb, nf, nc)

    def evaluate(theta):
        x, dx = input_map(float(theta[-1])) if mapped else (u, None)
        parts = unpack(theta)
        eps, yhat, w = _residual(y, x, nk, *parts)
        return (parts, x, dx, eps, yhat, w), eps

    def jacobian(state):
        parts, x, dx, eps, yhat, w = state
        return _full_jacobian(x, dx, nk, parts, eps, yhat, w)

    def project(trial):
        if mapped:
            trial[-1] = max(trial[-1], 0.0)
        return trial

    def admissible(trial):
        parts = unpack(trial)
        return _stable(parts[1]) and _stable(parts[2])

    theta, state, cost, iterations, converged = _levenberg_marquardt(theta, evaluate, jacobian, project,
                                                                     admissible, max_iterations)
    (b, f, c, d), x, dx, eps, yhat, w = state
    n = y.size
    J = jacobian(state)
    variance = cost / max(n - theta.size, 1)
    covariance = variance * np.linalg.pinv(J.T @ J)
    if mapped:
        covariance = covariance[:-1, :-1]
    model = PolynomialModel(structure=structure, nk=int(nk), dt=float(dt), b=b.copy(), f=f, c=c, d=d,
                            loss=cost / n, noise_variance=variance, covariance=covariance, rows=int(n),
                            iterations=iterations, converged=converged)
    return model, (float(theta[-1]) if mapped else 0.0)


def _levenberg_marquardt(theta, evaluate, jacobian, project, admissible, max_iterations):
    """Minimize eps(theta)^T eps(theta) by Levenberg-Marquardt on column-scaled Jacobians.

    ``evaluate(theta) -> (state, eps)``, ``jacobian(state) -> d eps / d theta``,
    ``project(trial)`` maps a step onto the parameter set (in place), ``admissible(trial)``
    refuses a step before it is evaluated (an unstable predictor). Returns (theta, state, cost,
    iterations, converged): converged when a step lowers the cost by less than _COST_RTOL or
    no descent step is left.
    """
    state, eps = evaluate(theta)
    cost = float(eps @ eps)
    lam, iterations, converged = 1e-4, 0, False
    for iterations in range(1, max_iterations + 1):
        J = jacobian(state)
        scale = np.linalg.norm(J, axis=0)
        scale[scale == 0] = 1.0
        Js = J / scale
        gram, grad = Js.T @ Js, Js.T @ eps
        accepted = False
        while lam < 1e12:
            trial = project(theta - np.linalg.solve(gram + lam * np.eye(theta.size), grad) / scale)
            if admissible(trial):
                t_state, t_eps = evaluate(trial)
                t_cost = float(t_eps @ t_eps)
                if np.isfinite(t_cost) and t_cost <= cost:
                    accepted = True
                    break
            lam *= 10.0
        if not accepted:
            converged = True  # no descent direction left: a (local) minimum
            break
        decrease = (cost - t_cost) / max(cost, 1e-300)
        theta, state, eps, cost = trial, t_state, t_eps, t_cost
        lam = max(lam / 10.0, 1e-12)
        if decrease < _COST_RTOL:
            converged = True
            break
    return theta, state, cost, iterations, converged


def _full_jacobian(x, dx, nk, parts, eps, yhat, w):
    J = _jacobian(x, nk, *parts, eps, yhat, w)
    if dx is None:
        return J
    b, f, c, d = parts
    column = -scipy.signal.lfilter(np.convolve(d, np.concatenate([np.zeros(nk), b])), np.convolve(c, f), dx)
    return np.hstack([J, column[:, None]])


def oe_input_parameter(y, input_map, p0: float, nb: int, nf: int, nk: int = 1, *, dt: float = 1.0,
                       initial: PolynomialModel | None = None,
                       max_iterations: int = _MAX_ITERATIONS) -> tuple[PolynomialModel, float]:
    """OE fit y = B/F x(p) + e with a scalar parameter p >= 0 of the input estimated jointly.

    ``input_map(p)`` returns the input x(p) and its derivative dx/dp (e.g. the drive u - p s of a
    Coulomb friction of level p). Starts from ``initial`` or from Steiglitz-McBride on x(p0).
    Returns the model and p.
    """
    y = np.asarray(y, dtype=float)
    x0, _ = input_map(float(p0))
    if initial is None:
        b, f = _steiglitz_mcbride(y, x0, nb, nf, nk)
    else:
        b, f = initial.b.copy(), _reflect(initial.f.copy())
    return _refine(y, None, nb, nf, nk, b, f, np.ones(1), np.ones(1), dt, max_iterations, "oe", input_map, p0)
