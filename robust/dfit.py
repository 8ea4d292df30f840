"""Stable, minimum-phase rational fits of a magnitude curve (the D-fit of D-K iteration).

A D-scaling is known only by its magnitude at the grid frequencies; the K-step needs a
stable rational ``d(s)`` with a stable inverse whose magnitude follows it (Skogestad &
Postlethwaite 2005, sec. 8.12.1, step 3; Doyle 1985). The phase is free, so the fit is done
on the log magnitude alone: a weighted nonlinear least-squares problem over

    d(s) = k * prod_i (s^2 + 2 z_i w_i s + w_i^2) / (s^2 + 2 x_i v_i s + v_i^2)
             * [(s + a) / (s + b)]          (one first-order factor when the order is odd),

with every ``w, z, v, x, a, b > 0``, so the fit is stable, minimum phase and biproper by
construction (a quadratic with positive coefficients is Hurwitz), solved by Levenberg-Marquardt
(Moré 1978; compiled in one piece, :mod:`robust._dfit_lm`) on box-free coordinates. Each order
refines several starts and keeps the best: the previous
order's fit with one pole-zero pair added where the residual is worst (greedy continuation;
one candidate is the cancelling pair that reproduces the previous fit, so the cost never grows
with the order), a vector fit (Gustavsen & Semlyen 1999) of the minimum-phase response whose
phase follows from the magnitude by Bode's gain-phase relation, and optionally a warm start
from the fits of earlier data (the previous D-K iteration).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import control
import numpy as np
import scipy.optimize
import scipy.signal

from ilcbase.artifacts import decode_array, encode_array
from ilcbase.errors import ConfigError, DataError

__all__ = ["MagnitudeFit", "fit_magnitude", "iter_magnitude_fits", "fitmagfrd"]

# Damping of a quadratic: >= 0.02 keeps roots off the imaginary axis; <= 10 keeps its two
# real roots within a factor of 400, so no root lies far below the data's range.
_ZETA_MIN, _ZETA_MAX = 0.02, 10.0
_SPAN = 100.0  # corner frequencies may lie up to this factor outside the data's range
_MAX_AUTO_ORDER = 8
# A warm start is kept unless another start lowers the cost below this fraction of it.
_WARM_PREFERENCE = 1.0 / 0.9
_VF_ITERATIONS = 8
_LM_TOL = 1e-7   # relative change of cost and parameters at which a refinement stops
_LM_GTOL = 1e-8  # gradient test: cosine between the residual and any Jacobian column (MINPACK's)
_LM_EVALUATIONS = 30   # per parameter: flat directions (near-cancelling pairs) make LM crawl
_LM_MAX_STEP = 3.0     # longest LM step in a box-free coordinate (tanh(3) = 0.995: the box's width)
_PHASE_STEP, _PHASE_PAD = 0.02, 6.0    # grid step and flat extension (in ln w) of the phase integral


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
    return list(_iter_orders(omega, magnitude, weight, order))[-1]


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


def iter_magnitude_fits(omega, magnitude, max_order: int, *, weight=None, initial=None):
    """Yield the fits of order 0, 1, ..., ``max_order``, each continued from the one before.

    Lazy, for callers that choose the order by their own criterion and stop early (the D-K
    iteration takes the lowest order whose scaled mu bound follows the pointwise one).
    Arguments as for :func:`fit_magnitude`; the weighted least-squares cost is nonincreasing
    along the sequence. ``initial``: fits of similar data indexed by order (e.g. the previous
    D-K iteration's), used as warm starts.
    """
    omega, magnitude, weight = _check_data(omega, magnitude, weight)
    max_order = _check_order(max_order, omega, "max_order")
    return _iter_orders(omega, magnitude, weight, max_order, initial)


def _fit_auto(omega, magnitude, weight, tol, max_order) -> MagnitudeFit:
    fits = []
    for fit in _iter_orders(omega, magnitude, weight, max_order):
        fits.append(fit)
        if fit.max_log_error <= tol:
            return fit
    return min(fits, key=lambda f: (f.max_log_error, f.order))


def _iter_orders(omega, magnitude, weight, max_order, initial=None):
    """Fits of order 0, 1, ..., max_order.

    Each order refines its starts and keeps the best. Without ``initial`` the starts are the
    previous order's fit with one pole-zero pair added (greedy continuation, which makes
    the cost nonincreasing in the order) and a vector fit of the minimum-phase response (a
    global start, :func:`_vector_fit_start`). With ``initial`` (fits of similar data indexed
    by order, e.g. the previous D-K iteration's) the warm start replaces the continuation,
    and it is kept unless the vector fit is clearly better, so fits of slowly changing data
    change slowly too.
    """
    problem = _Problem(omega, magnitude, weight)
    theta = np.array([np.sum(weight * np.log(magnitude)) / np.sum(weight)])
    yield problem.result(theta, 0)
    for order in range(1, max_order + 1):
        warm = initial[order] if initial is not None and order < len(initial) else None
        if warm is not None and warm.order == order:
            theta, cost = problem.refine(_theta_of(warm, problem.scale), order)
            cost *= 1.0 / _WARM_PREFERENCE
        else:
            theta, cost = problem.extend(theta, order)
        vf = _vector_fit_start(problem, order)
        if vf is not None:
            trial, trial_cost = problem.refine(vf, order)
            if trial_cost < cost:
                theta, cost = trial, trial_cost
        yield problem.result(theta, order)


def _theta_of(fit: MagnitudeFit, scale: float) -> np.ndarray:
    """Normalized parameters of a fit (inverse of :func:`_factors`)."""
    return _theta_of_roots(fit.gain, fit.zeros / scale, fit.poles / scale, fit.order)


def _theta_of_roots(gain, zeros, poles, order) -> np.ndarray:
    """Parameters for left-half-plane roots (normalized): complex pairs and pairs of real
    roots become quadratics, a leftover real root the first-order factor."""
    theta = [math.log(gain)]
    single = []
    for roots in (zeros, poles):
        quads, rest = _quadratics(roots)
        single.append(rest)
        theta_roots = []
        for wn, zeta in quads:
            theta_roots += [math.log(wn), math.log(min(max(zeta, _ZETA_MIN), _ZETA_MAX))]
        theta.append(theta_roots)
    pairs = []
    for k in range(order // 2):
        pairs += theta[1][2 * k:2 * k + 2] + theta[2][2 * k:2 * k + 2]
    tail = [math.log(single[0]), math.log(single[1])] if order % 2 else []
    return np.array([theta[0]] + pairs + tail)


def _quadratics(roots):
    """(w_n, zeta) of conjugate pairs and of consecutive real roots; the odd real root left."""
    roots = np.asarray(roots, dtype=complex)
    upper = roots[roots.imag > 1e-12 * np.maximum(1.0, np.abs(roots))]
    real = np.sort(-np.abs(roots[np.abs(roots.imag) <= 1e-12 * np.maximum(1.0, np.abs(roots))].real))
    quads = [(abs(r), max(-r.real, 1e-300) / abs(r)) for r in upper]
    for a, b in zip(real[0::2], real[1::2]):
        wn = math.sqrt(a * b)
        quads.append((wn, -(a + b) / (2 * wn)))
    rest = -real[-1] if real.size % 2 else None
    return quads, rest


def _vector_fit_start(problem, order):
    """Parameters from a vector fit (Gustavsen & Semlyen 1999) of the minimum-phase response
    with the data's magnitude, its phase from Bode's gain-phase relation; None if degenerate."""
    s = np.concatenate([problem.s, np.conj(problem.s)])
    f = np.exp(np.concatenate([problem.target + 1j * problem.phase, problem.target - 1j * problem.phase]))
    w = np.concatenate([problem.sqrt_w, problem.sqrt_w]) / np.abs(f)   # relative error
    band = np.abs(problem.s[[0, -1]])
    poles = -np.logspace(np.log10(band[0]), np.log10(band[1]), order).astype(complex)
    ones = np.ones(s.size)
    for _ in range(_VF_ITERATIONS):
        phi = 1.0 / (s[:, None] - poles[None, :])
        M = np.hstack([phi, ones[:, None], -f[:, None] * phi]) * w[:, None]
        x = np.linalg.lstsq(M, f * w, rcond=None)[0]
        poles = _lhp(np.linalg.eigvals(np.diag(poles) - np.outer(np.ones(order), x[order + 1:])))
    phi = 1.0 / (s[:, None] - poles[None, :])
    x = np.linalg.lstsq(np.hstack([phi, ones[:, None]]) * w[:, None], f * w, rcond=None)[0]
    d = x[order]
    if not np.isfinite(d) or abs(d) < 1e-12 * np.max(np.abs(f)):
        return None
    zeros = _lhp(np.linalg.eigvals(np.diag(poles) - np.outer(np.ones(order), x[:order]) / d))
    if not (np.all(np.isfinite(zeros)) and np.all(zeros.real < 0) and np.all(poles.real < 0)):
        return None
    return _theta_of_roots(abs(d), zeros, poles, order)


def _lhp(roots):
    """Real-coefficient roots reflected into the left half-plane (magnitude on j w unchanged)."""
    roots = np.roots(np.real(np.poly(roots))) if roots.size else roots
    return -np.abs(roots.real) + 1j * roots.imag


def _minimum_phase(omega_n, log_mag):
    """Phase of the minimum-phase function with log-magnitude ``log_mag`` (Bode 1945):
    phi(u0) = (1/pi) int dA/du ln coth(|u - u0| / 2) du, u = ln w, the data extended flat."""
    u = np.log(omega_n)
    h = min(_PHASE_STEP, float(np.min(np.diff(u))) if u.size > 1 else _PHASE_STEP)
    grid = np.arange(u[0] - _PHASE_PAD, u[-1] + _PHASE_PAD + h, h)
    slope = np.gradient(np.interp(grid, u, log_mag), h)
    x = np.arange(-(grid.size - 1), grid.size) * h
    with np.errstate(divide="ignore"):
        kernel = np.log(1.0 / np.tanh(np.abs(x) / 2.0))
    kernel[grid.size - 1] = math.log(4.0 / h) + 1.0        # mean over the cell at u = u0
    phase = scipy.signal.fftconvolve(slope, kernel)[grid.size - 1:2 * grid.size - 1] * h / math.pi
    return np.interp(u, grid, phase)


class _Problem:
    """The weighted log-magnitude least-squares problem in normalized frequency."""

    def __init__(self, omega, magnitude, weight):
        self.omega, self.magnitude, self.weight = omega, magnitude, weight
        self.scale = math.sqrt(omega[0] * omega[-1])
        self.s = 1j * omega / self.scale
        self.w2 = (omega / self.scale) ** 2
        self.target = np.log(magnitude)
        self.sqrt_w = np.sqrt(weight)
        self.lo, self.hi = omega[0] / self.scale / _SPAN, omega[-1] / self.scale * _SPAN
        self.phase = _minimum_phase(omega / self.scale, self.target)

    def log_mag(self, theta, order):
        """ln|d(j w)| at every grid point."""
        return self.evaluate(theta, order).value

    def evaluate(self, theta, order) -> "_Terms":
        """ln|d| at every grid point with the intermediates its Jacobian needs (:func:`_weighted_jacobian`).

        On s = j w a quadratic is (w_n^2 - w^2) + j 2 zeta w_n w, so everything is real:
        with a = w_n^2 - w^2, b = 2 zeta w_n w, Q = a^2 + b^2, ln|.| = ln(Q) / 2,
        d/d ln w_n = (2 a w_n^2 + b^2) / Q and d/d ln zeta = b^2 / Q.
        """
        w2 = self.w2[:, None]
        value, quadratic, first = theta[0], None, None
        npairs = order // 2
        if npairs:
            pairs = np.exp(theta[1:1 + 4 * npairs].reshape(npairs, 2, 2))   # [pair, zero/pole, (wn, zeta)]
            wn2 = pairs[:, :, 0] ** 2
            a = wn2.reshape(1, -1) - w2
            b2 = 4.0 * (pairs[:, :, 1] ** 2 * wn2).reshape(1, -1) * w2
            Q = a * a + b2
            value = value + 0.5 * np.log(Q) @ _signs(npairs)
            quadratic = (wn2.reshape(1, -1), a, b2, Q)
        if order % 2:
            r2 = np.exp(2 * theta[-2:])[None, :]
            value = value + 0.5 * (np.log(w2 + r2[:, :1]) - np.log(w2 + r2[:, 1:]))[:, 0]
            first = (r2, w2 + r2)
        if np.ndim(value) == 0:   # order 0
            value = np.full(self.w2.size, value)
        return _Terms(value, quadratic, first)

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

    def _box(self, order):
        """``free, mid, half`` of the box-free coordinates: each bounded parameter is
        ``mid + half * tanh(phi)``, the gain (unbounded) is ``phi`` itself."""
        lo, hi = self.bounds(order)
        free = ~np.isfinite(lo)
        lo, hi = np.where(free, -1.0, lo), np.where(free, 1.0, hi)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return free, mid, half

    def _phi_of(self, theta, free, mid, half):
        """Box-free coordinates of ``theta`` (a parameter on its bound just inside it)."""
        ratio = np.clip((theta - mid) / half, -1 + 1e-9, 1 - 1e-9)
        return np.where(free, theta, np.arctanh(ratio))

    def refine(self, theta, order):
        """Levenberg-Marquardt (:mod:`robust._dfit_lm`) from ``theta`` on box-free coordinates.

        Each bounded parameter is ``mid + half * tanh(phi)``, so the iterates stay inside the
        box without the machinery of a bounded solver. Residual, Jacobian, step and acceptance
        test are one compiled function of plain arithmetic, so the same start gives the same
        bits in every process (the D-K iteration and a cover's order choice amplify any
        difference into another controller); returns the parameters and the cost.
        On the pipeline's refine calls it is ~5x faster than scipy's ``trf`` and ends lower in
        aggregate (``benchmarks/bench_dfit.py``).
        """
        free, mid, half = self._box(order)
        theta, cost, _, _ = _compiled_lm()(
            self._phi_of(theta, free, mid, half), free, mid, half, self.w2, self.target, self.sqrt_w,
            order // 2, bool(order % 2), _LM_EVALUATIONS * theta.size, _LM_TOL, _LM_TOL, _LM_GTOL, _LM_MAX_STEP)
        return theta, float(cost)

    def _refine_trf(self, theta, order):
        """The same refinement by scipy's ``trf`` (the method before :meth:`refine`; kept to
        compare against in the tests and ``benchmarks/bench_dfit.py``).

        The Jacobian is one compiled pass over :meth:`evaluate`'s intermediates.
        """
        free, mid, half = self._box(order)

        def to_theta(phi):
            return np.where(free, phi, mid + half * np.tanh(phi))

        # The solver asks for the Jacobian at the point whose residual it evaluated last: both
        # come from one evaluation (same numbers as evaluating twice, half the work).
        last = {"key": None}

        def evaluate(phi):
            key = phi.tobytes()   # the exact point (array_equal costs 50 times as much)
            if key != last["key"]:
                t = np.tanh(phi)
                last.update(key=key, t=t, terms=self.evaluate(np.where(free, phi, mid + half * t), order))
            return last

        def fun(phi):
            return self.sqrt_w * (evaluate(phi)["terms"].value - self.target)

        def jac(phi):
            state = evaluate(phi)
            slope = np.where(free, 1.0, half * (1.0 - state["t"] ** 2))
            out = np.empty((self.w2.size, phi.size))
            quadratic, first = state["terms"].quadratic or _NO_QUADRATIC, state["terms"].first or _NO_FIRST
            _compiled_jacobian()(*quadratic, *first, self.sqrt_w, slope, out)
            return out

        # Not MINPACK's lmder (leastsq, least_squares(method="lm")), although it is ~1.6x faster
        # here: given the same residuals and Jacobians at every point, its iterates differ from
        # one process to the next (issue 13: measured on scipy 1.17.1, the first differing step
        # follows five identical evaluations; with glibc's MALLOC_PERTURB_ set the runs agree,
        # so its result depends on the contents of memory it did not write). The fit converges
        # within _LM_TOL either way, but the D-K iteration and the order choice of a cover
        # amplify that difference into another controller. "trf" is numpy and LAPACK only, and
        # gives the same bits in every process.
        sol = scipy.optimize.least_squares(fun, self._phi_of(theta, free, mid, half), jac=jac, method="trf",
                                           x_scale="jac", ftol=_LM_TOL, xtol=_LM_TOL, gtol=_LM_GTOL,
                                           max_nfev=_LM_EVALUATIONS * theta.size)
        return to_theta(sol.x), float(0.5 * np.dot(sol.fun, sol.fun))

    def extend(self, theta, order):
        """Best order-``order`` fit (and its cost) from an order-(order - 1) fit plus one new pair."""
        best, best_cost = None, np.inf
        for z, p in self._candidates(theta, order - 1):
            start = _add_factor(theta, order - 1, math.log(z), math.log(p))
            trial, cost = self.refine(start, order)
            if cost < best_cost:
                best, best_cost = trial, cost
        return best, best_cost

    def _candidates(self, theta, order):
        """New zero/pole pairs at the frequencies where the weighted residual is largest."""
        resid = self.sqrt_w * (self.log_mag(theta, order) - self.target)
        peaks = np.argsort(-np.abs(resid))
        centers, chosen = [], []
        for i in peaks:
            if all(abs(math.log(self.omega[i] / self.omega[j])) > 0.5 for j in chosen):
                chosen.append(i)
                centers.append(abs(self.s[i]))
            if len(chosen) == 2:
                break
        # A cancelling pair (c, c) reproduces the previous fit, so the cost cannot grow with the
        # order; merged with a first-order factor (a, b) it is placed at sqrt(a b), which keeps
        # both new quadratics within the damping bound.
        cancel = math.sqrt(math.prod(np.exp(theta[-2:]))) if order % 2 else centers[0]
        return [(cancel, cancel)] + [(c * f, c / f) for c in centers[:2] for f in (2.0, 0.5)]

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


def _weighted_jacobian(wn2, a, b2, Q, r2, shifted, sqrt_w, slope, jac):
    """sqrt(w) (d ln|d| / d theta) slope into ``jac`` from :meth:`_Problem.evaluate`'s
    intermediates (``_NO_QUADRATIC`` / ``_NO_FIRST`` for absent factors): the weighted Jacobian
    and the chain rule of the box in one pass (compiled by :func:`_compiled_jacobian`).

    d ln|quadratic| / d ln w_n = (2 a w_n^2 + b^2) / Q, d / d ln zeta = b^2 / Q (signs: + for
    zeros, - for poles); d ln|s + r| / d ln r = r^2 / (w^2 + r^2). Written as the numpy form
    was, operation by operation (no fastmath), so the numbers are the same to the last bit:
    the D-K iteration downstream amplifies any rounding change to the size of its K-step
    tolerance (1e-5 on the thesis and distillation problems).
    """
    m, n = jac.shape
    nq = Q.shape[1]
    for i in range(m):
        jac[i, 0] = sqrt_w[i] * 1.0 * slope[0]
        for k in range(nq):
            sign = 1.0 - 2.0 * (k % 2)
            jac[i, 1 + 2 * k] = sqrt_w[i] * ((sign * (2.0 * a[i, k] * wn2[0, k] + b2[i, k])) / Q[i, k]) * slope[1 + 2 * k]
            jac[i, 2 + 2 * k] = sqrt_w[i] * ((sign * b2[i, k]) / Q[i, k]) * slope[2 + 2 * k]
        if shifted.shape[0] > 0:
            jac[i, n - 2] = sqrt_w[i] * (r2[0, 0] / shifted[i, 0]) * slope[n - 2]
            jac[i, n - 1] = sqrt_w[i] * (-(r2[0, 1] / shifted[i, 1])) * slope[n - 1]


_NO_QUADRATIC = (np.empty((1, 0)), np.empty((0, 0)), np.empty((0, 0)), np.empty((0, 0)))
_NO_FIRST = (np.empty((1, 2)), np.empty((0, 2)))


@functools.cache
def _compiled_lm():
    """:func:`robust._dfit_lm._levenberg_marquardt`, imported (numba loads, ~0.5 s, and
    compiles or reads its cache) on the first fit, not on import."""
    from ._dfit_lm import _levenberg_marquardt

    return _levenberg_marquardt


@functools.cache
def _compiled_jacobian():
    """numba loads (~0.5 s) and compiles (or reads its cache) on the first fit, not on import."""
    from ilcbase.compiled import jit

    return jit(_weighted_jacobian)


class _Terms(NamedTuple):
    """ln|d| on the grid and the intermediates of its Jacobian: (w_n^2, a, b^2, Q) of the
    quadratics and (r^2, w^2 + r^2) of the first-order factor (None when absent)."""

    value: np.ndarray
    quadratic: tuple | None
    first: tuple | None


@functools.cache
def _signs(npairs: int) -> np.ndarray:
    """+1 for each quadratic zero, -1 for each pole, in parameter order."""
    return np.tile([1.0, -1.0], npairs)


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
