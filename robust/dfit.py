"""Stable, minimum-phase rational fits of a magnitude curve (the D-fit of D-K iteration).

A D-scaling is known only by its magnitude at the grid frequencies; the K-step needs a
stable rational ``d(s)`` with a stable inverse whose magnitude follows it (Skogestad &
Postlethwaite 2005, sec. 8.12.1, step 3; Doyle 1985). The phase is free, so the fit is done
on the log magnitude alone: a weighted nonlinear least-squares problem over

    d(s) = k * prod_i (s^2 + 2 z_i w_i s + w_i^2) / (s^2 + 2 x_i v_i s + v_i^2)
             * [(s + a) / (s + b)]          (one first-order factor when the order is odd),

with every ``w, z, v, x, a, b > 0``, so the fit is stable, minimum phase and biproper by
construction (a quadratic with positive coefficients is Hurwitz). Orders are built up one at
a time: order n starts from the order n - 1 fit with one pole-zero pair added where the
residual is worst, one candidate being the cancelling pair that reproduces the order n - 1
fit, so the least-squares cost never grows with the order (greedy continuation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize

from ilcbase.artifacts import decode_array, encode_array
from ilcbase.errors import ConfigError, DataError

__all__ = ["MagnitudeFit", "fit_magnitude", "fitmagfrd"]

_ZETA_MIN, _ZETA_MAX = 0.02, 1e3
_SPAN = 100.0  # corner frequencies may lie up to this factor outside the data's range
_MAX_AUTO_ORDER = 8


@dataclass(frozen=True)
class MagnitudeFit:
    """A stable, minimum-phase, biproper rational fit of a magnitude curve.

    Attributes
    ----------
    order : int
        Number of poles (= number of zeros).
    gain : float
        ``k`` of the factored form; ``|d(j inf)| = k``.
    zeros, poles : ndarray, complex
        In the open left half-plane, conjugate pairs adjacent.
    omega, magnitude, weight : ndarray
        The data fitted (rad/s, > 0) and the least-squares weight of each point.
    fitted : ndarray
        ``|d(j omega)|`` of the fit on the same grid.
    max_log_error : float
        ``max |ln fitted - ln magnitude|`` over the points with nonzero weight (0.1 = 10 %).
    rms_log_error : float
        Weighted root-mean-square of the same log error.
    """

    order: int
    gain: float
    zeros: np.ndarray
    poles: np.ndarray
    omega: np.ndarray
    magnitude: np.ndarray
    weight: np.ndarray
    fitted: np.ndarray
    max_log_error: float
    rms_log_error: float

    @property
    def system(self) -> control.StateSpace:
        """``d(s)`` as a state-space cascade of first- and second-order sections."""
        return _cascade(self.gain, self.zeros, self.poles)

    @property
    def inverse(self) -> control.StateSpace:
        """``1 / d(s)``, stable because ``d`` is minimum phase."""
        return _cascade(1.0 / self.gain, self.poles, self.zeros)

    def response(self, omega) -> np.ndarray:
        """Complex ``d(j omega)`` evaluated from the factors."""
        s = 1j * np.asarray(omega, dtype=float)
        out = np.full(s.shape, self.gain, dtype=complex)
        for z, p in zip(self.zeros, self.poles):
            out *= (s - z) / (s - p)
        return out

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        record = {"order": self.order, "gain": self.gain,
                  "max_log_error": self.max_log_error, "rms_log_error": self.rms_log_error}
        for name in ("zeros", "poles", "omega", "magnitude", "weight", "fitted"):
            record[name] = encode_array(getattr(self, name))
        return record

    @classmethod
    def from_dict(cls, record: dict) -> "MagnitudeFit":
        fields = dict(record)
        for name in ("zeros", "poles", "omega", "magnitude", "weight", "fitted"):
            fields[name] = decode_array(record[name])
        return cls(**fields)


def fit_magnitude(
    omega,
    magnitude,
    order: int | str = "auto",
    *,
    weight=None,
    tol: float = 0.05,
    max_order: int = _MAX_AUTO_ORDER,
) -> MagnitudeFit:
    """Fit a stable, minimum-phase, biproper ``d(s)`` to ``|d(j omega)| = magnitude``.

    Parameters
    ----------
    omega : array_like
        Strictly increasing positive frequencies, rad/s.
    magnitude : array_like
        Positive magnitudes at ``omega``.
    order : int or "auto"
        Number of poles; "auto" takes the lowest order up to ``max_order`` whose
        ``max_log_error`` is within ``tol`` (else the order with the smallest error).
    weight : array_like, optional
        Nonnegative least-squares weights of the points (e.g. emphasizing frequencies where
        the mu bound is near its peak); default all 1.
    tol : float
        Target of ``max_log_error`` for the automatic order (0.05 = about 5 %, 0.42 dB).
    max_order : int
        Highest order "auto" tries.

    Returns
    -------
    MagnitudeFit
    """
    omega, magnitude, weight = _check_data(omega, magnitude, weight)
    if order == "auto":
        max_order = _check_order(max_order, omega, "max_order")
        return _fit_auto(omega, magnitude, weight, float(tol), max_order)
    order = _check_order(order, omega, "order")
    return _fit_orders(omega, magnitude, weight, order)[-1]


fitmagfrd = fit_magnitude


def _check_data(omega, magnitude, weight):
    omega = np.asarray(omega, dtype=float)
    magnitude = np.asarray(magnitude, dtype=float)
    if omega.ndim != 1 or omega.size < 2 or not np.all(np.isfinite(omega)) or np.any(omega <= 0):
        raise DataError("'omega': expected a 1-D array of at least 2 finite positive frequencies")
    if np.any(np.diff(omega) <= 0):
        i = int(np.argmax(np.diff(omega) <= 0))
        raise DataError(f"'omega': expected strictly increasing frequencies; omega[{i + 1}] <= omega[{i}]")
    if magnitude.shape != omega.shape:
        raise DataError(f"'magnitude': expected shape {omega.shape} like 'omega', got {magnitude.shape}")
    bad = ~(np.isfinite(magnitude) & (magnitude > 0))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise DataError(f"'magnitude': expected finite positive values; magnitude[{i}] = {float(magnitude[i])!r}")
    weight = np.ones_like(omega) if weight is None else np.asarray(weight, dtype=float)
    if weight.shape != omega.shape or not np.all(np.isfinite(weight)) or np.any(weight < 0) or not weight.any():
        raise DataError("'weight': expected finite nonnegative values, not all zero, one per frequency")
    return omega, magnitude, weight


def _check_order(order, omega, name) -> int:
    if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
        raise ConfigError(f"'{name}': expected a nonnegative integer or 'auto', got {order!r}")
    if 2 * order + 1 > omega.size:
        raise ConfigError(
            f"'{name}': order {order} has {2 * order + 1} parameters but only {omega.size} frequencies"
        )
    return int(order)


def _fit_auto(omega, magnitude, weight, tol, max_order) -> MagnitudeFit:
    fits = []
    for fit in _iter_orders(omega, magnitude, weight, max_order):
        fits.append(fit)
        if fit.max_log_error <= tol:
            return fit
    return min(fits, key=lambda f: (f.max_log_error, f.order))


def _fit_orders(omega, magnitude, weight, order) -> list[MagnitudeFit]:
    return list(_iter_orders(omega, magnitude, weight, order))


def _iter_orders(omega, magnitude, weight, max_order):
    """Fits of order 0, 1, ..., max_order, each continued from the previous one."""
    problem = _Problem(omega, magnitude, weight)
    theta = np.array([np.sum(weight * np.log(magnitude)) / np.sum(weight)])
    yield problem.result(theta, 0)
    for order in range(1, max_order + 1):
        theta = problem.extend(theta, order)
        yield problem.result(theta, order)


class _Problem:
    """The weighted log-magnitude least-squares problem in normalized frequency."""

    def __init__(self, omega, magnitude, weight):
        self.omega, self.magnitude, self.weight = omega, magnitude, weight
        self.scale = math.sqrt(omega[0] * omega[-1])
        self.s = 1j * omega / self.scale
        self.target = np.log(magnitude)
        self.sqrt_w = np.sqrt(weight)
        self.lo, self.hi = omega[0] / self.scale / _SPAN, omega[-1] / self.scale * _SPAN

    def log_mag(self, theta, order):
        return self.terms(theta, order)[0]

    def terms(self, theta, order):
        """ln|d| and its Jacobian with respect to theta, at every grid point."""
        s = self.s
        value = np.full(s.shape, theta[0])
        jac = np.zeros((s.size, theta.size))
        jac[:, 0] = 1.0
        for k in range(order // 2):
            for sign, col in ((1.0, 1 + 4 * k), (-1.0, 3 + 4 * k)):
                wn, zeta = np.exp(theta[col]), np.exp(theta[col + 1])
                quad = s * s + 2 * zeta * wn * s + wn * wn
                value += sign * np.log(np.abs(quad))
                jac[:, col] = sign * np.real((2 * zeta * wn * s + 2 * wn * wn) / quad)
                jac[:, col + 1] = sign * np.real(2 * zeta * wn * s / quad)
        if order % 2:
            for sign, col in ((1.0, theta.size - 2), (-1.0, theta.size - 1)):
                root = np.exp(theta[col])
                value += sign * np.log(np.abs(s + root))
                jac[:, col] = sign * np.real(root / (s + root))
        return value, jac

    def bounds(self, order):
        lo, hi = [-np.inf], [np.inf]
        pair_lo = [math.log(self.lo), math.log(_ZETA_MIN)]
        pair_hi = [math.log(self.hi), math.log(_ZETA_MAX)]
        for _ in range(order // 2):
            lo += pair_lo * 2
            hi += pair_hi * 2
        if order % 2:
            lo += [math.log(self.lo)] * 2
            hi += [math.log(self.hi)] * 2
        return np.array(lo), np.array(hi)

    def refine(self, theta, order):
        def fun(th):
            return self.sqrt_w * (self.log_mag(th, order) - self.target)

        def jac(th):
            return self.sqrt_w[:, None] * self.terms(th, order)[1]

        lo, hi = self.bounds(order)
        theta = np.clip(theta, lo + 1e-12, hi - 1e-12)
        sol = scipy.optimize.least_squares(fun, theta, jac=jac, bounds=(lo, hi), method="trf",
                                           x_scale="jac", max_nfev=200 * theta.size)
        return sol.x, float(sol.cost)

    def extend(self, theta, order):
        """Best order-``order`` fit started from an order-(order - 1) fit plus one new pair."""
        best, best_cost = None, np.inf
        for z, p in self._candidates(theta, order - 1):
            start = _add_factor(theta, order - 1, math.log(z), math.log(p))
            trial, cost = self.refine(start, order)
            if cost < best_cost:
                best, best_cost = trial, cost
        return best

    def _candidates(self, theta, order):
        """New zero/pole pairs at the frequencies where the weighted residual is largest."""
        resid = self.sqrt_w * (self.log_mag(theta, order) - self.target)
        peaks = np.argsort(-np.abs(resid))
        centers, chosen = [], []
        for i in peaks:
            if all(abs(math.log(self.omega[i] / self.omega[j])) > 0.5 for j in chosen):
                chosen.append(i)
                centers.append(abs(self.s[i]))
            if len(chosen) == 3:
                break
        # (c, c) reproduces the previous fit, so the cost cannot grow with the order.
        return [(centers[0], centers[0])] + [(c * f, c / f) for c in centers for f in (2.0, 0.5)]

    def result(self, theta, order) -> MagnitudeFit:
        gain, zeros, poles = _factors(theta, order, self.scale)
        fitted = np.exp(self.log_mag(theta, order))
        err = np.log(fitted) - self.target
        used = self.weight > 0
        return MagnitudeFit(
            order=order, gain=gain, zeros=zeros, poles=poles, omega=self.omega,
            magnitude=self.magnitude, weight=self.weight, fitted=fitted,
            max_log_error=float(np.max(np.abs(err[used]))),
            rms_log_error=float(np.sqrt(np.sum(self.weight * err**2) / np.sum(self.weight))),
        )


def _add_factor(theta, order, log_z, log_p):
    """theta of order ``order + 1``: a first-order factor added, or merged into a pair."""
    if order % 2 == 0:
        return np.concatenate([theta, [log_z, log_p]])
    z1, p1 = np.exp(theta[-2:])
    z2, p2 = math.exp(log_z), math.exp(log_p)
    pair = []
    for a, b in ((z1, z2), (p1, p2)):
        wn = math.sqrt(a * b)
        zeta = min((a + b) / (2 * wn), _ZETA_MAX)
        pair += [math.log(wn), math.log(zeta)]
    return np.concatenate([theta[:-2], pair])


def _factors(theta, order, scale):
    """Gain, zeros and poles in rad/s from normalized parameters."""
    zeros, poles = [], []
    for k in range(order // 2):
        for col, out in ((1 + 4 * k, zeros), (3 + 4 * k, poles)):
            wn, zeta = np.exp(theta[col]), np.exp(theta[col + 1])
            out.extend(np.roots([1.0, 2 * zeta * wn, wn * wn]) * scale)
    if order % 2:
        zeros.append(-np.exp(theta[-2]) * scale)
        poles.append(-np.exp(theta[-1]) * scale)
    return float(np.exp(theta[0])), np.asarray(zeros, dtype=complex), np.asarray(poles, dtype=complex)


def _cascade(gain, zeros, poles) -> control.StateSpace:
    """Biproper state-space cascade of real first- and second-order sections.

    ``zeros`` and ``poles`` are ordered as :func:`_factors` returns them (pairs first, the
    single root last), so consecutive pairs of each give sections of equal degree.
    """
    sys = control.ss([], [], [], [[gain]])
    for num, den in zip(_real_sections(zeros), _real_sections(poles)):
        sys = control.series(sys, _section(num, den))
    return sys


def _real_sections(roots):
    """Monic real polynomials of consecutive root pairs (conjugate or both real), then a single."""
    roots = list(roots)
    return [np.real(np.poly(roots[i:i + 2])) for i in range(0, len(roots), 2)]


def _section(num, den) -> control.StateSpace:
    """Controllable-canonical realization of num/den (monic, equal degree)."""
    n = den.size - 1
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (num[1:] - den[1:])[None, :]
    return control.ss(A, B, C, [[1.0]])
