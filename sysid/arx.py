"""ARX least squares, one model or a whole order sweep from one factorization.

The model is MATLAB's ``arx(data, [na nb nk])``::

    y(t) + a1 y(t-1) + ... + a_na y(t-na) = b1 u(t-nk) + ... + b_nb u(t-nk-nb+1) + e(t)

fitted on the rows t = t0 .. N-1 (0-based) with t0 = max(na, nb + nk - 1), the first row whose
regressors are all measured (MATLAB and sippy-unipi use the same rows). The thesis's
"system order" n of Tables 4.1/4.2 is ``na = nb = n, nk = 1``.

The least-squares problem is solved by Householder QR of the column-equilibrated regressor
augmented with the output, [Phi y] = Q R, never by the normal equations (which square the
condition number). The sweep orders the columns ``-y(t-1), u(t-nk), -y(t-2), u(t-nk-1), ...``
so that order n uses the first 2n columns: one QR of the largest order's common rows serves
every order (the R factor of a column prefix is the leading block of R), and each order's
extra early rows are added to its small triangular factor by a second, tiny QR (Golub & Van
Loan, *Matrix Computations*, sec. 6.5, updating by row appending). Every order therefore uses
exactly the rows a separate fit of that order would use.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Sequence

import control
import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from ilcbase.errors import ConfigError, DataError

__all__ = ["ArxModel", "ArxSweep", "arx", "arx_sweep", "order_range"]

# A column of the equilibrated regressor whose R diagonal falls below this fraction of the
# largest is numerically dependent on the others: the data cannot tell those parameters apart.
_RANK_RTOL = 1e-10


@dataclass(frozen=True, eq=False)
class ArxModel:
    """One ARX fit.

    Attributes
    ----------
    na, nb, nk : int
        Orders and input delay (samples).
    dt : float
        Sample time (s).
    a : ndarray, shape (na + 1,)
        A(q) = 1 + a1 q^-1 + ... (leading 1 included).
    b : ndarray, shape (nb,)
        B(q) = q^-nk (b1 + b2 q^-1 + ...).
    loss : float
        Mean squared residual over the fitted rows (MATLAB's loss function).
    noise_variance : float
        Residual sum of squares / (rows - parameters), the unbiased estimate of var(e).
    covariance : ndarray, shape (na + nb, na + nb)
        noise_variance * (Phi^T Phi)^-1, parameters ordered (a1..a_na, b1..b_nb).
    rows : int
        Number of regression rows used.
    rank_margin : float
        Smallest R diagonal of the equilibrated regressor relative to the largest (> 1e-10).
    """

    na: int
    nb: int
    nk: int
    dt: float
    a: np.ndarray
    b: np.ndarray
    loss: float
    noise_variance: float
    covariance: np.ndarray
    rows: int
    rank_margin: float

    @property
    def order(self) -> tuple[int, int, int]:
        return (self.na, self.nb, self.nk)

    @property
    def parameters(self) -> np.ndarray:
        """theta = (a1 .. a_na, b1 .. b_nb)."""
        return np.concatenate([self.a[1:], self.b])

    @functools.cached_property
    def model(self) -> control.TransferFunction:
        """B(z)/A(z) as a discrete python-control transfer function in powers of z."""
        num = np.concatenate([np.zeros(self.nk), self.b])
        length = max(self.a.size, num.size)
        num = np.pad(num, (0, length - num.size))
        den = np.pad(self.a, (0, length - self.a.size))
        return control.tf(num, den, self.dt)

    def to_dict(self) -> dict[str, Any]:
        return {"na": self.na, "nb": self.nb, "nk": self.nk, "dt": self.dt, "a": self.a.tolist(),
                "b": self.b.tolist(), "loss": self.loss, "noise_variance": self.noise_variance,
                "covariance": self.covariance.tolist(), "rows": self.rows, "rank_margin": self.rank_margin}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ArxModel":
        arrays = {k: np.asarray(data[k], float) for k in ("a", "b", "covariance")}
        return cls(**{**dict(data), **arrays})


class _Sweep:
    """Models of every order of a sweep: indexing by order and the artifact form (SISO and MIMO)."""

    model_type: ClassVar[type]

    def __getitem__(self, order: int):
        if order not in self.orders:
            raise ConfigError(f"order {order} is not in the sweep; it holds {self.orders[0]}..{self.orders[-1]}")
        return self.models[self.orders.index(order)]

    def to_dict(self) -> dict[str, Any]:
        return {"orders": list(self.orders), "models": [m.to_dict() for m in self.models]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]):
        return cls(tuple(data["orders"]), tuple(cls.model_type.from_dict(m) for m in data["models"]))


@dataclass(frozen=True, eq=False)
class ArxSweep(_Sweep):
    """Models of every order of a sweep (``na = nb = n`` for each n, common ``nk``).

    Attributes
    ----------
    orders : tuple of int
    models : tuple of ArxModel
        ``models[i]`` has ``na = nb = orders[i]``.
    """

    orders: tuple
    models: tuple
    model_type: ClassVar[type] = ArxModel


def order_range(spec) -> tuple[int, ...]:
    """Orders of a sweep from ``"3:15"`` (inclusive), an int, or an iterable of ints.

    Raises
    ------
    ConfigError
        For an empty or reversed range such as ``"9:3"``, or orders below 1.
    """
    if isinstance(spec, str):
        parts = spec.split(":")
        try:
            low, high = (int(parts[0]), int(parts[-1])) if len(parts) in (1, 2) else (None, None)
        except ValueError:
            low = high = None
        if low is None:
            raise ConfigError(f"'orders': {spec!r}; expected LOW:HIGH such as 3:15")
        if low > high:
            raise ConfigError(f"'orders': range {spec!r} is empty (LOW {low} > HIGH {high}); "
                              "expected LOW:HIGH with LOW <= HIGH, such as 3:15")
        orders: Sequence[int] = range(low, high + 1)
    elif isinstance(spec, (int, np.integer)):
        orders = [int(spec)]
    else:
        orders = list(spec)
    if not orders or any(not isinstance(n, (int, np.integer)) or n < 1 for n in orders):
        raise ConfigError(f"'orders': {spec!r}; expected positive integer orders")
    return tuple(sorted({int(n) for n in orders}))


def arx(y, u, na: int, nb: int, nk: int = 1, *, dt: float = 1.0, name: str = "data",
        labels: tuple[str, str] = ("y", "u")) -> ArxModel:
    """Fit one ARX model by QR (MATLAB ``arx(data, [na nb nk])``).

    Parameters
    ----------
    y, u : array_like, shape (N,)
        Output and input samples.
    na, nb, nk : int
        ``na >= 0``, ``nb >= 1``, ``nk >= 0``.
    dt : float
        Sample time of the model.
    name, labels : str
        Experiment name and column names used in error messages.

    Returns
    -------
    ArxModel
    """
    y, u = _check_signals(y, u, name, labels, dt)
    for label, value, low in (("na", na, 0), ("nb", nb, 1), ("nk", nk, 0)):
        if not isinstance(value, (int, np.integer)) or value < low:
            raise ConfigError(f"'{label}': {value!r}; expected an integer >= {low}")
    t0 = max(na, nb + nk - 1)
    _check_rows(y.size, t0, na + nb, name, f"na={na}, nb={nb}, nk={nk}")
    columns = [-_lag(y, i, t0) for i in range(1, na + 1)] + [_lag(u, nk + i, t0) for i in range(nb)]
    R, scale = _triangular_factor(columns + [y[t0:]])
    _check_rank(R, [f"order na={na}, nb={nb}, nk={nk}"], name, labels)
    return _model(R, scale, np.arange(na + nb), na, nb, nk, dt, y.size - t0)


def arx_sweep(y, u, orders=range(1, 16), nk: int = 1, *, dt: float = 1.0, name: str = "data",
              labels: tuple[str, str] = ("y", "u")) -> ArxSweep:
    """ARX models with ``na = nb = n`` for every n in ``orders``, from one QR factorization.

    Each model equals :func:`arx` ``(y, u, n, n, nk)`` (same rows, same least-squares problem);
    the sweep factors the rows common to all orders once and appends each order's extra rows
    to its leading triangular block (module docstring).

    Parameters
    ----------
    y, u : array_like
    orders : str, int or iterable of int
        E.g. ``range(1, 16)`` or ``"3:15"``, see :func:`order_range`.
    nk : int
        Input delay, ``>= 1`` for the interleaved column order (thesis: 1).

    Returns
    -------
    ArxSweep
    """
    y, u = _check_signals(y, u, name, labels, dt)
    orders = order_range(orders)
    if not isinstance(nk, (int, np.integer)) or nk < 1:
        raise ConfigError(f"'nk': {nk!r}; expected an integer >= 1 for a sweep")
    top = orders[-1]
    first_row = {n: n + nk - 1 for n in orders}  # t0 = max(n, n + nk - 1)
    _check_rows(y.size, first_row[top], 2 * top, name, f"na=nb={top}, nk={nk}")
    common = first_row[top]
    R, scale = _triangular_factor(_interleaved(y, u, top, nk, common) + [y[common:]])
    factors = {n: _order_factor(R, scale, y, u, n, nk, first_row[n], common) for n in orders}
    _check_rank_sweep(factors, name, labels)
    models = tuple(_model(factors[n][0], factors[n][1], _deinterleave(n), n, n, nk, dt, y.size - first_row[n])
                   for n in orders)
    return ArxSweep(orders, models)


def _check_signals(y, u, name, labels, dt):
    y_label, u_label = labels
    y, u = np.asarray(y, dtype=float), np.asarray(u, dtype=float)
    if y.ndim != 1 or u.ndim != 1:
        raise DataError(f"experiment '{name}': '{y_label}' and '{u_label}' must be 1-D, got shapes {y.shape}, {u.shape}")
    if y.size != u.size:
        raise DataError(f"experiment '{name}': '{y_label}' has {y.size} samples, '{u_label}' {u.size}; "
                        "expected equal lengths")
    for label, values in ((y_label, y), (u_label, u)):
        if not np.all(np.isfinite(values)):
            rows = np.flatnonzero(~np.isfinite(values)) + 1
            raise DataError(f"experiment '{name}': column '{label}' has non-finite samples from row {rows[0]}; "
                            "expected finite samples")
    if y.size and np.ptp(u) == 0:
        raise DataError(f"experiment '{name}': input '{u_label}' is constant ({u[0]:g} at every row), so the "
                        "ARX regressor is rank deficient; expected an input that excites the system")
    if not (isinstance(dt, (int, float)) and dt > 0 and math.isfinite(dt)):
        raise ConfigError(f"'dt': {dt!r}; expected a positive sample time")
    return y, u


def _check_rows(n_samples, t0, n_params, name, orders):
    rows = n_samples - t0
    if rows <= n_params:
        raise DataError(f"experiment '{name}': {n_samples} samples give {max(rows, 0)} regression rows for "
                        f"{orders}, not more than its {n_params} parameters; expected at least "
                        f"{t0 + n_params + 1} samples")


def _lag(x, lag, t0):
    return x[t0 - lag: x.size - lag]


def _interleaved(y, u, n, nk, t0):
    columns = []
    for i in range(1, n + 1):
        columns += [-_lag(y, i, t0), _lag(u, nk + i - 1, t0)]
    return columns


def _deinterleave(n):
    """Positions of (a1..an, b1..bn) among interleaved columns (-y1, u1, -y2, u2, ...)."""
    return np.r_[np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)]


def _triangular_factor(columns):
    """R of the column-equilibrated matrix [columns] by Householder QR, and the column scales.

    The matrix is filled column by column into Fortran order and factored in place by LAPACK
    dgeqrf, which avoids the copies of ``numpy.linalg.qr`` (half the time of a large sweep).
    """
    M = np.empty((columns[0].size, len(columns)), order="F")
    for j, column in enumerate(columns):
        M[:, j] = column
    return _qr_r(M)


def _qr_r(M):
    scale = np.sqrt(np.einsum("ij,ij->j", M, M))
    scale[scale == 0] = 1.0
    M /= scale
    qr, _, _, info = scipy.linalg.lapack.dgeqrf(M, overwrite_a=True)
    if info != 0:
        raise DataError(f"QR factorization failed (LAPACK dgeqrf info {info})")
    width = M.shape[1]
    return np.triu(qr[:width, :width]), scale


def _order_factor(R, scale, y, u, n, nk, t0, common):
    """Triangular factor of order n's own rows: the leading block plus its extra early rows."""
    p = 2 * n
    block = np.zeros((p + 1, p + 1))
    block[:p, :p] = R[:p, :p]
    block[:p, p] = R[:p, -1]
    block[p, p] = np.linalg.norm(R[p:, -1])
    sub_scale = np.r_[scale[:p], scale[-1]]
    if t0 < common:
        extra = np.column_stack(_interleaved(y[:common], u[:common], n, nk, t0) + [y[t0:common]]) / sub_scale
        stacked = np.asfortranarray(np.vstack([block, extra]))
        qr, _, _, _ = scipy.linalg.lapack.dgeqrf(stacked, overwrite_a=True)
        block = np.triu(qr[: p + 1, : p + 1])
    return block, sub_scale


def _rank_margin(R):
    diag = np.abs(np.diag(R)[:-1])
    return float(diag.min() / diag.max()) if diag.size else 1.0


def _check_rank(R, what, name, labels):
    margin = _rank_margin(R)
    if margin <= _RANK_RTOL:
        raise DataError(f"experiment '{name}': the regressor of {what[0]} is rank deficient (smallest relative "
                        f"R diagonal {margin:.1e}); the data are explained exactly by a lower order or "
                        f"'{labels[1]}' does not excite the system; expected a full-rank regressor")


def _check_rank_sweep(factors, name, labels):
    deficient = [n for n, (R, _) in factors.items() if _rank_margin(R) <= _RANK_RTOL]
    if deficient:
        supported = [n for n in factors if n < deficient[0]]
        hint = f"the highest order the data support is {supported[-1]}" if supported else \
            f"'{labels[1]}' does not excite the system"
        raise DataError(f"experiment '{name}': the ARX regressor is rank deficient for orders "
                        f"{', '.join(map(str, deficient))} (noise-free data of a lower order, or too little "
                        f"excitation); {hint}")


def _model(R, scale, perm, na, nb, nk, dt, rows):
    p = na + nb
    Rp = np.asfortranarray(R[:p, :p])
    theta_scaled, _ = scipy.linalg.lapack.dtrtrs(Rp, R[:p, p])
    sse = float(R[p, p] ** 2) * scale[-1] ** 2
    theta = theta_scaled * scale[-1] / scale[:p]
    Rinv, _ = scipy.linalg.lapack.dtrtri(Rp)
    variance = sse / (rows - p)
    cov = variance * (Rinv @ Rinv.T) / np.outer(scale[:p], scale[:p])
    theta, cov = theta[perm], cov[np.ix_(perm, perm)]
    return ArxModel(na=na, nb=nb, nk=nk, dt=float(dt), a=np.r_[1.0, theta[:na]], b=theta[na:].copy(),
                    loss=sse / rows, noise_variance=variance, covariance=cov, rows=rows,
                    rank_margin=_rank_margin(R[: p + 1, : p + 1]))


# --- Multi-output ARX -------------------------------------------------------------------------
#
# The model is MATLAB's arx with matrix orders na = nb = n*ones(ny, .), nk = nk*ones(ny, nu):
#
#     y(t) + A1 y(t-1) + ... + A_na y(t-na) = B1 u(t-nk) + ... + B_nb u(t-nk-nb+1) + e(t)
#
# with y of ny outputs, u of nu inputs, A_i ny x ny and B_j ny x nu full matrices. Every
# output's equation has the same regressor (all past outputs and inputs), so the ny
# least-squares problems share one matrix: one QR of [Phi Y1 .. Yny] solves them all, the
# triangular block of Y holding the residual cross-products. The order sweep orders the columns
# by lag (-y(t-1), u(t-nk), -y(t-2), ...: ny + nu columns per lag) and reuses the SISO sweep's
# prefix argument and row updating. Several experiments are stacked row-wise, each supplying
# the rows whose regressors it measured.

__all__ += ["MimoArxModel", "MimoArxSweep", "arx_mimo", "arx_mimo_sweep"]


@dataclass(frozen=True, eq=False)
class MimoArxModel:
    """One multi-output ARX fit.

    Attributes
    ----------
    na, nb, nk : int
        Orders and input delay (samples), common to all channels.
    dt : float
        Sample time (s).
    a : ndarray, shape (na + 1, ny, ny)
        A(q) = I + A1 q^-1 + ...; ``a[0]`` is the identity.
    b : ndarray, shape (nb, ny, nu)
        B(q) = q^-nk (B1 + B2 q^-1 + ...), ``b[0]`` = B1.
    loss : ndarray, shape (ny,)
        Mean squared residual of each output's equation over the fitted rows.
    noise_covariance : ndarray, shape (ny, ny)
        Residual cross-products / (rows - parameters per output), the unbiased estimate of cov(e).
    covariance : ndarray, shape (ny, p, p)
        Per output i, noise_covariance[i, i] (Phi^T Phi)^-1 with p = na ny + nb nu parameters
        ordered as :attr:`parameters`.
    rows : int
        Regression rows used (all experiments).
    rank_margin : float
        Smallest R diagonal of the equilibrated regressor relative to the largest (> 1e-10).
    """

    na: int
    nb: int
    nk: int
    dt: float
    a: np.ndarray
    b: np.ndarray
    loss: np.ndarray
    noise_covariance: np.ndarray
    covariance: np.ndarray
    rows: int
    rank_margin: float

    @property
    def order(self) -> tuple[int, int, int]:
        return (self.na, self.nb, self.nk)

    @property
    def outputs(self) -> int:
        return int(self.a.shape[1])

    @property
    def inputs(self) -> int:
        return int(self.b.shape[2])

    @property
    def parameters(self) -> np.ndarray:
        """Theta, shape (p, ny): column i holds output i's (A1[i, :], .., A_na[i, :], B1[i, :], .., B_nb[i, :])."""
        rows = [self.a[k] for k in range(1, self.na + 1)] + [self.b[j] for j in range(self.nb)]
        return np.concatenate(rows, axis=1).T

    @functools.cached_property
    def model(self) -> control.StateSpace:
        """A(q)^-1 B(q) as a discrete StateSpace in block observer form, ny * max(na, nb + nk - 1) states."""
        return _mfd_statespace(self.a, self.b, self.nk, self.dt)

    def to_dict(self) -> dict[str, Any]:
        return {"na": self.na, "nb": self.nb, "nk": self.nk, "dt": self.dt, "a": self.a.tolist(),
                "b": self.b.tolist(), "loss": self.loss.tolist(), "noise_covariance": self.noise_covariance.tolist(),
                "covariance": self.covariance.tolist(), "rows": self.rows, "rank_margin": self.rank_margin}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MimoArxModel":
        arrays = {k: np.asarray(data[k], float) for k in ("a", "b", "loss", "noise_covariance", "covariance")}
        return cls(**{**dict(data), **arrays})


@dataclass(frozen=True, eq=False)
class MimoArxSweep(_Sweep):
    """Multi-output models of every order of a sweep (``na = nb = n``, common ``nk``)."""

    orders: tuple
    models: tuple
    model_type: ClassVar[type] = MimoArxModel


def arx_mimo(y, u, na: int, nb: int, nk: int = 1, *, dt: float = 1.0, name: str = "data",
             labels: tuple[str, str] = ("y", "u")) -> MimoArxModel:
    """Fit one multi-output ARX model by one QR (MATLAB ``arx`` with matrix orders).

    Parameters
    ----------
    y : array_like, shape (N, ny), or a list of such arrays (one per experiment)
        Outputs.
    u : array_like, shape (N, nu), or a list matching ``y``
        Inputs.
    na, nb, nk : int
        ``na >= 0``, ``nb >= 1``, ``nk >= 0``, common to every output and input.
    dt : float
        Sample time of the model.
    name, labels : str
        Experiment name and column kinds used in error messages (columns are ``y1``, ``u2``, ...).

    Returns
    -------
    MimoArxModel
    """
    experiments = _check_mimo_signals(y, u, name, labels, dt)
    for label, value, low in (("na", na, 0), ("nb", nb, 1), ("nk", nk, 0)):
        if not isinstance(value, (int, np.integer)) or value < low:
            raise ConfigError(f"'{label}': {value!r}; expected an integer >= {low}")
    ny, nu = experiments[0][0].shape[1], experiments[0][1].shape[1]
    t0 = max(na, nb + nk - 1)
    p = na * ny + nb * nu
    _check_mimo_rows(experiments, t0, p, name, f"na={na}, nb={nb}, nk={nk}")
    columns = [np.concatenate([-_lag(ye[:, i], k, t0) for ye, _ in experiments])
               for k in range(1, na + 1) for i in range(ny)]
    columns += [np.concatenate([_lag(ue[:, i], nk + j, t0) for _, ue in experiments])
                for j in range(nb) for i in range(nu)]
    columns += [np.concatenate([ye[t0:, i] for ye, _ in experiments]) for i in range(ny)]
    R, scale = _triangular_factor(columns)
    _check_rank(R[: p + 1, : p + 1], [f"order na={na}, nb={nb}, nk={nk}"], name, labels)
    rows = sum(ye.shape[0] - t0 for ye, _ in experiments)
    return _mimo_model(R, scale, np.arange(p), na, nb, nk, ny, nu, dt, rows)


def arx_mimo_sweep(y, u, orders=range(1, 9), nk: int = 1, *, dt: float = 1.0, name: str = "data",
                   labels: tuple[str, str] = ("y", "u")) -> MimoArxSweep:
    """Multi-output ARX models with ``na = nb = n`` for every n in ``orders``, from one QR.

    Each model equals :func:`arx_mimo` ``(y, u, n, n, nk)`` (same rows, same least squares);
    the rows common to all orders are factored once, each order's extra early rows appended to
    its leading block as in :func:`arx_sweep`.

    Parameters
    ----------
    y, u : array_like, shape (N, ny) and (N, nu), or lists of them (one per experiment)
    orders : str, int or iterable of int
        See :func:`order_range`.
    nk : int
        Input delay, ``>= 1``.

    Returns
    -------
    MimoArxSweep
    """
    experiments = _check_mimo_signals(y, u, name, labels, dt)
    orders = order_range(orders)
    if not isinstance(nk, (int, np.integer)) or nk < 1:
        raise ConfigError(f"'nk': {nk!r}; expected an integer >= 1 for a sweep")
    ny, nu = experiments[0][0].shape[1], experiments[0][1].shape[1]
    top = orders[-1]
    first_row = {n: n + nk - 1 for n in orders}
    _check_mimo_rows(experiments, first_row[top], top * (ny + nu), name, f"na=nb={top}, nk={nk}")
    common = first_row[top]
    columns = _lagged_blocks(experiments, top, nk, common)
    columns += [np.concatenate([ye[common:, i] for ye, _ in experiments]) for i in range(ny)]
    R, scale = _triangular_factor(columns)
    factors = {n: _mimo_order_factor(R, scale, experiments, n, nk, first_row[n], common, ny, nu) for n in orders}
    _check_rank_sweep({n: (F[: n * (ny + nu) + 1, : n * (ny + nu) + 1], s) for n, (F, s) in factors.items()},
                      name, labels)
    models = []
    for n in orders:
        rows = sum(ye.shape[0] - first_row[n] for ye, _ in experiments)
        models.append(_mimo_model(*factors[n], _mimo_deinterleave(n, ny, nu), n, n, nk, ny, nu, dt, rows))
    return MimoArxSweep(orders, tuple(models))


def _check_mimo_signals(y, u, name, labels, dt):
    """[(y (N, ny), u (N, nu)), ...] per experiment, checked through the SISO validator column by column."""
    ys, us = (list(v) if isinstance(v, (list, tuple)) else [v] for v in (y, u))
    if len(ys) != len(us) or not ys:
        raise DataError(f"experiment '{name}': {len(ys)} output and {len(us)} input experiments; expected "
                        "equal, non-zero counts")
    experiments = []
    for e, (ye, ue) in enumerate(zip(ys, us)):
        where = name if len(ys) == 1 else f"{name}[{e + 1}]"
        ye, ue = (np.asarray(v, dtype=float) for v in (ye, ue))
        ye, ue = (v[:, None] if v.ndim == 1 else v for v in (ye, ue))
        if ye.ndim != 2 or ue.ndim != 2:
            raise DataError(f"experiment '{where}': '{labels[0]}' and '{labels[1]}' must be (samples, channels), "
                            f"got shapes {ye.shape}, {ue.shape}")
        if experiments and (ye.shape[1], ue.shape[1]) != (experiments[0][0].shape[1], experiments[0][1].shape[1]):
            raise DataError(f"experiment '{where}': {ye.shape[1]} outputs and {ue.shape[1]} inputs; expected the "
                            f"first experiment's {experiments[0][0].shape[1]} and {experiments[0][1].shape[1]}")
        for i in range(ye.shape[1]):
            for j in range(ue.shape[1]):
                _check_signals(ye[:, i], ue[:, j], where, (f"{labels[0]}{i + 1}", f"{labels[1]}{j + 1}"), dt)
        experiments.append((ye, ue))
    return experiments


def _check_mimo_rows(experiments, t0, n_params, name, orders):
    rows = sum(max(ye.shape[0] - t0, 0) for ye, _ in experiments)
    if rows <= n_params:
        samples = sum(ye.shape[0] for ye, _ in experiments)
        raise DataError(f"experiment '{name}': {samples} samples give {rows} regression rows for {orders}, not more "
                        f"than its {n_params} parameters per output; expected more samples")
    short = [e + 1 for e, (ye, _) in enumerate(experiments) if ye.shape[0] <= t0]
    if short:
        raise DataError(f"experiment '{name}': experiment(s) {', '.join(map(str, short))} have no more than {t0} "
                        f"samples, fewer than the lags of {orders}; expected longer experiments")


def _lagged_blocks(experiments, n, nk, t0):
    """Columns -y(t-1) (ny), u(t-nk) (nu), -y(t-2), ... for the rows t0 .. N-1 of each experiment."""
    columns = []
    for lag in range(1, n + 1):
        for kind, sign, shift in (("y", -1.0, lag), ("u", 1.0, nk + lag - 1)):
            width = experiments[0][0 if kind == "y" else 1].shape[1]
            for i in range(width):
                parts = []
                for ye, ue in experiments:
                    x = (ye if kind == "y" else ue)[:, i]
                    parts.append(sign * x[t0 - shift: x.size - shift])
                columns.append(np.concatenate(parts))
    return columns


def _mimo_deinterleave(n, ny, nu):
    """Positions of (A1 .. An, B1 .. Bn) columns among the lag-ordered ones (-y1, u1, -y2, u2, ...)."""
    width = ny + nu
    a = [lag * width + i for lag in range(n) for i in range(ny)]
    b = [lag * width + ny + i for lag in range(n) for i in range(nu)]
    return np.asarray(a + b)


def _mimo_order_factor(R, scale, experiments, n, nk, t0, common, ny, nu):
    """Triangular factor of order n's own rows: the leading block, its Y block, and its extra early rows."""
    p, P = n * (ny + nu), R.shape[1] - ny
    block = np.zeros((p + ny, p + ny))
    block[:p, :p] = R[:p, :p]
    block[:p, p:] = R[:p, P:]
    # rows p.. of the Y columns hold the residual of Y on the first p regressors; keep their triangle
    block[p:, p:] = np.linalg.qr(R[p:, P:], mode="r")
    sub_scale = np.r_[scale[:p], scale[P:]]
    if t0 < common:
        extra = _lagged_blocks([(ye[:common], ue[:common]) for ye, ue in experiments], n, nk, t0)
        extra += [np.concatenate([ye[t0:common, i] for ye, _ in experiments]) for i in range(ny)]
        stacked = np.asfortranarray(np.vstack([block, np.column_stack(extra) / sub_scale]))
        qr, _, _, _ = scipy.linalg.lapack.dgeqrf(stacked, overwrite_a=True)
        block = np.triu(qr[: p + ny, : p + ny])
    return block, sub_scale


def _mimo_model(R, scale, perm, na, nb, nk, ny, nu, dt, rows):
    p = na * ny + nb * nu
    Rp = np.asfortranarray(R[:p, :p])
    theta_scaled, _ = scipy.linalg.lapack.dtrtrs(Rp, np.asfortranarray(R[:p, p: p + ny]))
    theta = theta_scaled * scale[p: p + ny][None, :] / scale[:p, None]
    residual = R[p: p + ny, p: p + ny] * scale[p: p + ny][None, :]
    sse = residual.T @ residual
    Rinv, _ = scipy.linalg.lapack.dtrtri(Rp)
    information = (Rinv @ Rinv.T) / np.outer(scale[:p], scale[:p])
    theta, information = theta[perm], information[np.ix_(perm, perm)]
    noise = sse / (rows - p)
    a = np.concatenate([np.eye(ny)[None], theta[: na * ny].T.reshape(ny, na, ny).transpose(1, 0, 2)])
    b = theta[na * ny:].T.reshape(ny, nb, nu).transpose(1, 0, 2).copy()
    return MimoArxModel(na=na, nb=nb, nk=nk, dt=float(dt), a=a, b=b, loss=np.diag(sse) / rows,
                        noise_covariance=noise, covariance=np.diag(noise)[:, None, None] * information[None],
                        rows=rows, rank_margin=_rank_margin(R[: p + 1, : p + 1]))


def _mfd_statespace(a, b, nk, dt) -> control.StateSpace:
    """Block observer form of y = A(q)^-1 q^-nk B(q) u: x_k(t+1) = -A_k y(t) + x_{k+1}(t) + Bbar_k u(t)."""
    na, ny = a.shape[0] - 1, a.shape[1]
    nb, nu = b.shape[0], b.shape[2]
    m = max(na, nb + nk - 1)
    abar = np.zeros((m + 1, ny, ny))
    abar[: na + 1] = a
    bbar = np.zeros((m + 1, ny, nu))
    bbar[nk: nk + nb] = b
    D = bbar[0]
    if m == 0:
        return control.ss(np.zeros((0, 0)), np.zeros((0, nu)), np.zeros((ny, 0)), D, dt)
    A = np.zeros((m * ny, m * ny))
    B = np.zeros((m * ny, nu))
    for k in range(1, m + 1):
        rows = slice((k - 1) * ny, k * ny)
        A[rows, :ny] = -abar[k]
        if k < m:
            A[rows, k * ny: (k + 1) * ny] = np.eye(ny)
        B[rows] = bbar[k] - abar[k] @ D
    C = np.zeros((ny, m * ny))
    C[:, :ny] = np.eye(ny)
    return control.ss(A, B, C, D, dt)
