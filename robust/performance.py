"""Robust performance of the ILC loop: || |W1 S| + |W2 T| ||_inf < 1 (thesis eq. (5.1)).

With S = 1 / (1 + L), T = L / (1 + L) and L = C F Gn (F the optional filter in the loop,
sec. 5.6), the condition is checked two ways on one frequency grid:

- directly, |W1 S| + |W2 T|;
- as mu of M1 = [[-W2 T, W2 T], [-W1 S, W1 S]] (5.5) for two 1x1 complex blocks (5.7).

M1 is rank one, so mu(M1) = |W2 T| + |W1 S| exactly: the two must agree, and the result
stores their largest difference. The peak is refined between grid points, and the frequency
bands where the condition fails are located to rounding by root finding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ilcbase.artifacts import decode_array, encode_array
from ilcbase.errors import ModelError
from ilcbase.lti import check_siso, freqresp

from ._timebase import common_dt
from .mussv import MussvResult, _mussv_rank_one
from .stability import check_stabilizing
from .weights import check_weight

__all__ = ["RobustPerformance", "robust_performance", "robust_performance_peak"]

_M1_BLOCKS = [[1, 1], [1, 1]]


@dataclass(frozen=True, eq=False)
class RobustPerformance:
    """Robust performance of a controller on the nominal plant.

    Attributes
    ----------
    omega : ndarray
        Frequency grid (rad/s).
    direct : ndarray
        |W1 S| + |W2 T| on the grid.
    nominal : ndarray
        |W1 S| (nominal performance) on the grid.
    stability : ndarray
        |W2 T| (robust stability) on the grid.
    mu : MussvResult
        mu of M1 (5.5) on the grid, two 1x1 complex blocks.
    peak, peak_frequency : float
        The peak of |W1 S| + |W2 T| and its frequency, refined between grid points.
    agreement : float
        max over the grid of |mu upper bound - direct| / direct (rank-one M1: exactly 0).
    violations : list of [float, float]
        Frequency bands (rad/s) where |W1 S| + |W2 T| > 1, edges found by root finding.
    closed_loop_poles : ndarray
        Poles of the loop with C, the filter and Gn (all stable, or this raised).
    filtered : bool
        True when a filter was in the loop (L = C F Gn).
    """

    omega: np.ndarray
    direct: np.ndarray
    nominal: np.ndarray
    stability: np.ndarray
    mu: MussvResult
    peak: float
    peak_frequency: float
    agreement: float
    violations: list
    closed_loop_poles: np.ndarray
    filtered: bool

    @property
    def holds(self) -> bool:
        """True when the robust performance condition (5.1) holds on the grid (peak < 1)."""
        return self.peak < 1.0

    @property
    def mu_peak(self) -> float:
        return self.mu.peak

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        arrays = {name: encode_array(getattr(self, name))
                  for name in ("omega", "direct", "nominal", "stability", "closed_loop_poles")}
        return {**arrays, "mu": self.mu.to_dict(), "peak": self.peak, "peak_frequency": self.peak_frequency,
                "agreement": self.agreement, "violations": [list(v) for v in self.violations],
                "filtered": self.filtered}

    @classmethod
    def from_dict(cls, data: dict) -> "RobustPerformance":
        arrays = {name: decode_array(data[name])
                  for name in ("omega", "direct", "nominal", "stability", "closed_loop_poles")}
        return cls(**arrays, mu=MussvResult.from_dict(data["mu"]), peak=float(data["peak"]),
                   peak_frequency=float(data["peak_frequency"]), agreement=float(data["agreement"]),
                   violations=[list(map(float, v)) for v in data["violations"]], filtered=bool(data["filtered"]))

    def plot(self, *, ax=None):
        """|W1 S| + |W2 T| of (5.1) with its parts, the bound 1, the peak and the bands that violate it.

        The curves are magnitudes, not transfer functions, so this result has no ``to_frd``
        (S and T themselves: :meth:`robust.DigitalLoop.to_frd`, or ``control.frd`` of the loop).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw into; default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (1 x 1), ``.lines`` (the Line2D drawn), ``.figure``.
        """
        from ilcbase._plotting import Canvas

        canvas = Canvas(ax)
        a = canvas[0, 0]
        a.loglog(self.omega, self.direct, color="C0", linewidth=1.4, label="|W1 S| + |W2 T|")
        a.loglog(self.omega, self.nominal, "--", color="C1", linewidth=1.0, label="|W1 S| (nominal performance)")
        a.loglog(self.omega, self.stability, "--", color="C2", linewidth=1.0, label="|W2 T| (robust stability)")
        a.axhline(1.0, color="k", linestyle=":", linewidth=0.9, label="bound 1")
        a.plot([self.peak_frequency], [self.peak], "v", color="C3",
               label=f"peak {self.peak:.4g} at {self.peak_frequency:.4g} rad/s")
        for k, (low, high) in enumerate(self.violations):
            a.axvspan(low, high, color="C3", alpha=0.15, label="violates (5.1)" if k == 0 else None)
        a.set_xlabel("frequency (rad/s)")
        a.set_ylabel("magnitude")
        return canvas.finish(title="robust performance (5.1)" + (" with the filter in the loop" if self.filtered else ""))


def robust_performance(C, Gn, W1, W2, omega, filter=None) -> RobustPerformance:
    """Robust performance peak of C on Gn with weights W1, W2 (thesis (5.1), (5.5), (5.7)).

    Parameters
    ----------
    C : TransferFunction or StateSpace
        Controller, SISO; must stabilize the loop.
    Gn : TransferFunction or StateSpace
        Nominal plant, SISO.
    W1, W2 : TransferFunction or StateSpace
        Performance and uncertainty weights, stable and proper.
    omega : array_like
        Frequency grid (rad/s), increasing, positive, at least 3 points.
    filter : TransferFunction or StateSpace, optional
        A filter in the loop, L = C F Gn (e.g. the 10 rad/s low-pass of sec. 5.6).

    Returns
    -------
    RobustPerformance

    Raises
    ------
    ModelError
        If a system is not SISO, a weight is improper or unstable, the grid is unusable, or
        the controller does not stabilize the loop (closed-loop poles named).
    """
    W1, W2, omega, loop_poles, evaluate = _checked_loop(C, Gn, W1, W2, omega, filter)
    direct, nominal, stability, S, T = evaluate(omega)
    mu = _mussv_rank_one(_m1(S, T, freqresp(W1, omega)[:, 0, 0], freqresp(W2, omega)[:, 0, 0]), _M1_BLOCKS, omega)
    peak, peak_frequency = _refine_peak(lambda w: evaluate(np.atleast_1d(w))[0][0], omega, direct)
    return RobustPerformance(
        omega=omega, direct=direct, nominal=nominal, stability=stability, mu=mu, peak=peak,
        peak_frequency=peak_frequency, agreement=float(np.max(np.abs(mu.upper - direct) / direct)),
        violations=_violations(lambda w: evaluate(np.atleast_1d(w))[0][0] - 1.0, omega, direct),
        closed_loop_poles=loop_poles, filtered=filter is not None,
    )


def robust_performance_peak(C, Gn, W1, W2, omega, filter=None) -> tuple[float, float]:
    """The peak of (5.1) and its frequency, as :func:`robust_performance` finds them (same checks,
    same refinement, same numbers), without the mu cross-check: for callers that compare peaks
    of many candidates (the reduction's orders) and need the full result of one."""
    _, _, omega, _, evaluate = _checked_loop(C, Gn, W1, W2, omega, filter)
    direct = evaluate(omega)[0]
    return _refine_peak(lambda w: evaluate(np.atleast_1d(w))[0][0], omega, direct)


def _checked_loop(C, Gn, W1, W2, omega, filter):
    """Inputs checked, the loop's stability checked (its poles), and the evaluator of (5.1)."""
    C, Gn = check_siso(C, "C"), check_siso(Gn, "Gn")
    W1, W2 = check_weight(W1, "W1"), check_weight(W2, "W2")
    if filter is not None:
        filter = check_weight(filter, "filter")
    common_dt(Gn=Gn, C=C, W1=W1, W2=W2, filter=filter)
    omega = _check_grid(omega)
    loop_poles = check_stabilizing(C, Gn, filter, name="C")
    parts = [C, Gn] + ([filter] if filter is not None else [])
    return W1, W2, omega, loop_poles, _evaluator(parts, W1, W2)


def _check_grid(omega) -> np.ndarray:
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or omega.size < 3 or not np.all(np.isfinite(omega)) or np.any(omega <= 0) \
            or np.any(np.diff(omega) <= 0):
        raise ModelError("'omega': expected at least 3 increasing, positive, finite frequencies (rad/s)")
    return omega


def _evaluator(parts, W1, W2):
    def evaluate(w):
        L = np.prod([freqresp(p, w)[:, 0, 0] for p in parts], axis=0)
        S, T = 1.0 / (1.0 + L), L / (1.0 + L)
        nominal = np.abs(freqresp(W1, w)[:, 0, 0] * S)
        stability = np.abs(freqresp(W2, w)[:, 0, 0] * T)
        return nominal + stability, nominal, stability, S, T
    return evaluate


def _m1(S, T, w1, w2) -> np.ndarray:
    """M1 of (5.5) on the grid, with S = N2 (Y - N1 Q) and T = N1 (X + N2 Q)."""
    a, b = w2 * T, w1 * S
    return np.stack([np.stack([-a, a], -1), np.stack([-b, b], -1)], 1)


def _refine_peak(f, omega, values) -> tuple[float, float]:
    k = int(np.argmax(values))
    lo, hi = np.log(omega[max(k - 1, 0)]), np.log(omega[min(k + 1, omega.size - 1)])
    best = scipy.optimize.minimize_scalar(lambda x: -f(np.exp(x)), bounds=(lo, hi), method="bounded",
                                          options={"xatol": 1e-10})
    if -best.fun > values[k]:
        return float(-best.fun), float(np.exp(best.x))
    return float(values[k]), float(omega[k])


def _violations(g, omega, values) -> list:
    """Bands where g = value - 1 > 0, edges by Brent's method between grid points."""
    above = values > 1.0
    bands = []
    edges = np.flatnonzero(np.diff(above.astype(int)))
    starts = ([0] if above[0] else []) + [e + 1 for e in edges if not above[e]]
    for start in starts:
        stop = start
        while stop + 1 < omega.size and above[stop + 1]:
            stop += 1
        lo = omega[0] if start == 0 else scipy.optimize.brentq(g, omega[start - 1], omega[start], xtol=1e-12)
        hi = omega[-1] if stop == omega.size - 1 else scipy.optimize.brentq(g, omega[stop], omega[stop + 1],
                                                                           xtol=1e-12)
        bands.append([float(lo), float(hi)])
    return bands
