"""Mu-synthesis by D-K iteration.

For a generalized plant P (inputs [w; u], outputs [z; y]) and a block structure of the
uncertainty (including the performance block), D-K iteration minimizes the peak over
frequency of the mu upper bound of N = F_l(P, K) by alternating (thesis ch. 5, steps 1-3;
Skogestad & Postlethwaite 2005, sec. 8.12.1; Doyle 1985):

1. K-step: H-infinity synthesis for the D-scaled plant, min_K ||D N(K) D^-1||_inf
   (:func:`robust.hinf.hinf_synthesis`);
2. D-step: at each grid frequency the D-scalings of the mu upper bound of N (:func:`robust.mussv`);
3. D-fit: each scaling's magnitude fitted by stable, minimum-phase rational functions of
   every order up to ``max_dfit_order`` (:mod:`robust.dfit`), weighted by how sensitive the
   scaled bound is to the scaling.

The fits of each order are candidates for the next K-step, and the one whose K-step reaches
the lowest gamma is kept (each losing candidate costs one SB10AD call, a feasibility test
just below the best gamma so far). Choosing the fit by its effect rather than by its fitting
error matters: the D that reproduces the current bound best is not always the one that
lets the next controller do best, and D-K iteration has many fixed points. The first
candidate tried is the lowest order whose scaled bound follows the pointwise bound to
within ``dfit_rtol`` of the peak.

The iteration stops when the peak is below ``target``, when it stops decreasing, or at the
iteration cap, and returns the best iteration. Repeated-scalar blocks are scaled by
diagonal D (a subset of the admissible full scalings) so that every fitted scaling is a
scalar rational function; their mu bounds are still computed with full scalings.

A discrete generalized plant (sample time T) is designed through the bilinear w-plane map
(:mod:`robust.bilinear`): P_w(w) = P(z), z = (1 + wT/2)/(1 - wT/2), maps the unit circle onto
the imaginary axis, e^{j omega T} <-> j nu with nu = (2/T) tan(omega T / 2), and the unit disc
onto the left half-plane. The K-steps and D-fits run on P_w over the images nu of the
design grid, so a fitted scaling is a function of w (D(z) is its Tustin image); the
controller is mapped back by Tustin, K(z) = K_w(w), and every mu reported (design and check
grids) is that of the discrete N = F_l(P, K) on the unit circle, frequencies in rad/s up to
the Nyquist frequency pi/T. The map preserves H-infinity norms and stability, so this is the
discrete H-infinity / mu problem itself, not an approximation of it; SLICOT's discrete
H-infinity solver (SB10DD) would solve the same K-step but would need its own feasibility
search and D-fits in z, a second copy of the machinery.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import AssumptionError, ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, freqresp, sample_time
from ilcbase.progress import get_logger, progress

from .bilinear import tustin, w_frequency, w_plane, z_frequency
from .blocks import block_structure
from .dfit import MagnitudeFit, iter_magnitude_fits
from .hinf import hinf_synthesis
from .lft import lft_lower
from .mussv import mussv

__all__ = ["DKIteration", "MusynResult", "musyn"]

_log = get_logger("dksyn")
_CHECK_REFINE, _CHECK_MIN = 4, 500   # default check grid: 4x the design grid, >= 500 points
# K-step bracket around the fitted bound (the K-step rarely gains more than 10 %; hinfsyn
# widens a bracket that misses)
_BRACKET = (0.9, 1.02)
_CURVATURE_STEP = 0.05   # step in ln d for the curvature of the scaled bound
_WEIGHT_FLOOR = 1e-6


@dataclass(frozen=True)
class DKIteration:
    """One D-K iteration: the K-step with the current scalings, then the D-step and D-fit.

    Attributes
    ----------
    index : int
        1 for the first K-step (D = I).
    gamma : float
        H-infinity level of the K-step on the D-scaled plant.
    scaled_norm : float
        ||D F_l(P, K) D^-1||_inf recomputed (AB13DD): bounds mu at *every* frequency.
    mu_peak, mu_peak_frequency : float
        Peak over the design grid of the pointwise mu upper bound of F_l(P, K), and where.
    d_orders : tuple of int
        Orders of the fitted scalings this K-step used (0 = constant), one per scaling.
    candidates : int
        Scaling candidates (fit orders) offered to this K-step; the lowest gamma won.
    fit_peak : float or None
        Peak over the grid of sigma_max(D_fit N D_fit^-1) with the scalings this K-step used
        and the previous iteration's N: the bound the K-step started from (None for D = I).
    pointwise_peak : float or None
        Peak of the previous iteration's pointwise bound with the scalings the fit saw (its
        ``mu_peak`` unless repeated-scalar blocks were diagonalized), to compare with
        ``fit_peak``: how much the fit raised the bound.
    fit_errors : tuple of float
        Max log-magnitude error of each fitted scaling this K-step used (empty for D = I).
    controller_order : int
    seconds : float
        Wall time of the iteration.
    """

    index: int
    gamma: float
    scaled_norm: float
    mu_peak: float
    mu_peak_frequency: float
    d_orders: tuple
    candidates: int
    fit_peak: float | None
    pointwise_peak: float | None
    fit_errors: tuple
    controller_order: int
    seconds: float

    def to_dict(self) -> dict:
        record = dict(self.__dict__)
        record["d_orders"], record["fit_errors"] = list(self.d_orders), list(self.fit_errors)
        return record

    @classmethod
    def from_dict(cls, record: dict) -> "DKIteration":
        fields = dict(record)
        fields["d_orders"], fields["fit_errors"] = tuple(record["d_orders"]), tuple(record["fit_errors"])
        return cls(**fields)


@dataclass(frozen=True)
class MusynResult:
    """The best controller of a D-K iteration with the evidence for its mu peak.

    Attributes
    ----------
    controller : StateSpace
        K of the best iteration (lowest ``mu_peak`` on the design grid); discrete, with the
        sample time of P, for a discrete P.
    closed_loop : StateSpace
        N = F_l(P, K).
    blocks : list of [r, c]
        Block structure (MATLAB ``blk``), performance block included.
    omega, mu_upper : ndarray
        Design grid and the pointwise mu upper bound of N on it.
    omega_check, mu_upper_check, mu_lower_check : ndarray
        Dense check grid, and the upper and lower bounds of mu of N on it.
    mu_peak, mu_peak_frequency : float
        Peak of ``mu_upper`` (design grid) and where.
    mu_peak_check, mu_peak_check_frequency : float
        Peak of ``mu_upper_check`` and where: the figure to quote.
    scaled_norm : float
        ||D N D^-1||_inf of the best iteration: a bound on mu valid at every frequency.
    best_iteration : int
        Index (1-based) of the iteration returned.
    history : tuple of DKIteration
    stop_reason : str
        "target" (peak below target), "stalled" (no decrease by ``stall_rtol`` for
        ``patience`` iterations), "max_iterations", or "K-step failed: ..." (keeps the best
        iteration so far).
    scalings : tuple of MagnitudeFit
        Fitted scalings the best K-step used (empty for the first iteration); for a discrete
        P, functions of the w-plane variable fitted on the images nu of ``omega``.
    target : float or None
    """

    controller: control.StateSpace
    closed_loop: control.StateSpace
    blocks: list
    omega: np.ndarray
    mu_upper: np.ndarray
    omega_check: np.ndarray
    mu_upper_check: np.ndarray
    mu_lower_check: np.ndarray
    mu_peak: float
    mu_peak_frequency: float
    mu_peak_check: float
    mu_peak_check_frequency: float
    scaled_norm: float
    best_iteration: int
    history: tuple
    stop_reason: str
    scalings: tuple
    target: float | None

    @property
    def target_met(self) -> bool:
        """True when a target was given and the dense-grid peak is below it."""
        return self.target is not None and self.mu_peak_check < self.target

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        record = {k: v for k, v in self.__dict__.items()}
        record["controller"] = encode_system(self.controller)
        record["closed_loop"] = encode_system(self.closed_loop)
        for name in _ARRAYS:
            record[name] = encode_array(getattr(self, name))
        record["blocks"] = [list(map(int, b)) for b in self.blocks]
        record["history"] = [it.to_dict() for it in self.history]
        record["scalings"] = [fit.to_dict() for fit in self.scalings]
        return record

    @classmethod
    def from_dict(cls, record: dict) -> "MusynResult":
        fields = dict(record)
        fields["controller"] = decode_system(record["controller"], "musyn 'controller'")
        fields["closed_loop"] = decode_system(record["closed_loop"], "musyn 'closed_loop'")
        for name in _ARRAYS:
            fields[name] = decode_array(record[name])
        fields["blocks"] = [list(b) for b in record["blocks"]]
        fields["history"] = tuple(DKIteration.from_dict(it) for it in record["history"])
        fields["scalings"] = tuple(MagnitudeFit.from_dict(f) for f in record["scalings"])
        return cls(**fields)

    def to_frd(self, which: str = "closed_loop", omega=None) -> control.FrequencyResponseData:
        """N = F_l(P, K) or K as python-control frequency response data (outputs, inputs, frequencies).

        Parameters
        ----------
        which : {"closed_loop", "controller"}
        omega : array_like, optional
            Frequencies (rad/s); default the check grid ``omega_check``, where the mu bounds
            to quote were computed. The mu curves are bounds, not responses: they stay arrays.
        """
        from ilcbase._plotting import check_choice, check_grid, frd

        system = {"closed_loop": self.closed_loop, "controller": self.controller}[
            check_choice(which, "which", ("closed_loop", "controller"))]
        omega = check_grid(self.omega_check if omega is None else omega)
        return frd(freqresp(system, omega), omega, sample_time(system), name={"closed_loop": "N", "controller": "K"}[which])

    def plot(self, plot_type: str = "mu", *, ax=None):
        """The mu bounds of the returned controller's loop, or the D-K iterations' history.

        Parameters
        ----------
        plot_type : {"mu", "history"}
            "mu" (axes 1 x 1): upper and lower bound of mu of N on the check grid, the design
            grid's upper bound (markers), ||D N D^-1||_inf (a bound at every frequency) and the
            target. "history" (axes 1 x 1): per iteration the mu peak on the design grid, the
            K-step's gamma and the scaled norm, the returned iteration marked.
        ax : matplotlib Axes, optional
            Axes to draw into; default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (1 x 1), ``.lines`` (the Line2D drawn), ``.figure``.
        """
        from ilcbase._plotting import Canvas, check_choice

        kind = check_choice(plot_type, "plot_type", ("mu", "history"))
        canvas = Canvas(ax)
        a = canvas[0, 0]
        if kind == "history":
            index = [it.index for it in self.history]
            a.plot(index, [it.mu_peak for it in self.history], "o-", label="mu peak (design grid)")
            a.plot(index, [it.gamma for it in self.history], "s--", label="gamma of the K-step")
            a.plot(index, [it.scaled_norm for it in self.history], "^:", label="||D N D^-1||_inf")
            best = next(it for it in self.history if it.index == self.best_iteration)
            a.plot([best.index], [best.mu_peak], "*", color="k", markersize=12,
                   label=f"returned: iteration {best.index}")
            a.set_xlabel("D-K iteration")
            a.set_ylabel("peak")
            return canvas.finish(title=f"D-K iteration ({self.stop_reason})")
        a.semilogx(self.omega_check, self.mu_upper_check, color="C0", linewidth=1.4, label="mu upper bound")
        a.semilogx(self.omega_check, self.mu_lower_check, "--", color="C1", linewidth=1.0, label="mu lower bound")
        a.semilogx(self.omega, self.mu_upper, "o", color="C0", markersize=3, label="upper bound, design grid")
        a.axhline(self.scaled_norm, color="C2", linestyle="-.", linewidth=0.9,
                  label=f"||D N D^-1||_inf = {self.scaled_norm:.4g}")
        if self.target is not None:
            a.axhline(self.target, color="k", linestyle=":", linewidth=0.9, label=f"target {self.target:g}")
        a.set_xlabel("frequency (rad/s)")
        a.set_ylabel("mu")
        return canvas.finish(title=f"mu of N = F_l(P, K): peak {self.mu_peak_check:.4g} "
                                   f"at {self.mu_peak_check_frequency:.4g} rad/s")


_ARRAYS = ("omega", "mu_upper", "omega_check", "mu_upper_check", "mu_lower_check")


def musyn(
    P,
    nmeas: int,
    ncon: int,
    blocks,
    omega,
    *,
    omega_check=None,
    max_iterations: int = 10,
    target: float | None = None,
    stall_rtol: float = 1e-4,
    patience: int = 3,
    dfit_order: int | str = "auto",
    max_dfit_order: int = 6,
    dfit_rtol: float = 1e-2,
    hinf_rtol: float = 1e-5,
    callback=None,
) -> MusynResult:
    """Mu-synthesis of an output-feedback controller by D-K iteration.

    Parameters
    ----------
    P : StateSpace or TransferFunction
        Generalized plant, continuous or discrete (then designed through the w-plane, see
        the module notes): inputs [w; u] (``sum r`` uncertainty/performance inputs, then
        ``ncon`` controls), outputs [z; y] (``sum c``, then ``nmeas``).
    nmeas, ncon : int
        Numbers of measurements and controls.
    blocks : array_like
        Block structure in MATLAB's ``blk`` convention (see :mod:`robust.blocks`), the
        performance block last (usually a full block).
    omega : array_like
        Design grid (rad/s): where the D-scalings are computed and fitted; below the Nyquist
        frequency pi/T for a discrete P.
    omega_check : array_like, optional
        Dense grid on which the returned controller's mu is reported; default 4 times as many
        points as the design grid (at least 500), log-spaced over its range. For a discrete
        P it may end at the Nyquist frequency.
    max_iterations : int
        Cap on the number of K-steps.
    target : float, optional
        Stop as soon as the design-grid peak is below this (e.g. 1 for robust performance).
    stall_rtol, patience : float, int
        Stop when ``patience`` iterations in a row fail to lower the best peak by ``stall_rtol``.
    dfit_order : int or "auto"
        Order of every fitted scaling, or "auto": fits of every order up to
        ``max_dfit_order`` are offered to the K-step and the one reaching the lowest gamma is
        kept; the first tried is the lowest order whose scaled bound follows the pointwise
        bound at every grid frequency to within ``dfit_rtol`` of the peak.
    hinf_rtol : float
        Finest bisection tolerance of the K-steps: the first two bisect to it, later ones to
        a hundredth of the last iteration's relative gain, within [hinf_rtol, 1e-3].
    callback : callable, optional
        Called with each :class:`DKIteration` as it completes (progress reports).

    Returns
    -------
    MusynResult
        For a discrete P: a discrete controller (sample time of P), mu on the unit circle.
    """
    P = as_statespace(P, "P")
    dt = sample_time(P)
    structure, omega, omega_check = _check_problem(P, nmeas, ncon, blocks, omega, omega_check, dt)
    options = _check_options(max_iterations, target, stall_rtol, patience, dfit_order, max_dfit_order,
                             dfit_rtol, hinf_rtol)
    if not dt:
        return _Loop(P, nmeas, ncon, structure, omega, options, callback).run(P, omega, omega_check)
    loop = _Loop(w_plane(P, name="P"), nmeas, ncon, structure, w_frequency(omega, dt), options, callback,
                 discrete=dt)
    return loop.run(P, omega, omega_check)


def _check_problem(P, nmeas, ncon, blocks, omega, omega_check, dt):
    for name, value, what, total in (("nmeas", nmeas, "measurements (the last outputs of P)", P.noutputs),
                                     ("ncon", ncon, "controls (the last inputs of P)", P.ninputs)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value < total:
            raise ConfigError(f"'{name}': expected the number of {what}, an integer from 1 to {total - 1} "
                              f"(P has {P.noutputs} outputs x {P.ninputs} inputs), got {value!r}")
    structure = block_structure(blocks)
    nz, nw = structure.shape
    if (P.noutputs - nmeas, P.ninputs - ncon) != (nz, nw):
        raise ModelError(
            f"'blocks' {structure.to_blk()} close a {nz}x{nw} matrix, but P with nmeas={nmeas}, ncon={ncon} "
            f"leaves {P.noutputs - nmeas} outputs x {P.ninputs - ncon} inputs for the uncertainty and "
            "performance channels; they must match"
        )
    nyquist = np.pi / dt if dt else np.inf
    omega = _check_grid(omega, "omega", nyquist, strict=True)
    if omega_check is None:
        omega_check = np.logspace(np.log10(omega[0]), np.log10(omega[-1]), max(_CHECK_MIN, _CHECK_REFINE * omega.size))
    return structure, omega, _check_grid(omega_check, "omega_check", nyquist, strict=False)


def _check_grid(omega, name, nyquist=np.inf, strict=True) -> np.ndarray:
    try:
        omega = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"'{name}': expected an array of frequencies (rad/s), got {omega!r}") from None
    if omega.ndim != 1 or omega.size < 8 or not np.all(np.isfinite(omega)) or np.any(omega <= 0):
        raise ConfigError(f"'{name}': expected at least 8 finite positive frequencies (rad/s)")
    if np.any(np.diff(omega) <= 0):
        raise ConfigError(f"'{name}': expected strictly increasing frequencies")
    if omega[-1] > nyquist or (strict and omega[-1] == nyquist):
        bound = "below" if strict else "up to"
        raise ConfigError(f"'{name}': a discrete plant has frequencies {bound} its Nyquist frequency "
                          f"{nyquist:.6g} rad/s; the grid ends at {omega[-1]:.6g}")
    return omega


def _check_options(max_iterations, target, stall_rtol, patience, dfit_order, max_dfit_order, dfit_rtol, hinf_rtol):
    def positive_int(name, value):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ConfigError(f"'{name}': expected a positive integer, got {value!r}")

    positive_int("max_iterations", max_iterations)
    positive_int("patience", patience)
    for name, value in (("stall_rtol", stall_rtol), ("dfit_rtol", dfit_rtol), ("hinf_rtol", hinf_rtol)):
        if not (isinstance(value, (int, float)) and 0 < value < 1):
            raise ConfigError(f"'{name}': expected a relative tolerance in (0, 1), got {value!r}")
    if target is not None and not (isinstance(target, (int, float)) and target > 0):
        raise ConfigError(f"'target': expected a positive number or None, got {target!r}")
    if dfit_order != "auto":
        if isinstance(dfit_order, bool) or not isinstance(dfit_order, (int, np.integer)) or dfit_order < 0:
            raise ConfigError(f"'dfit_order': expected a nonnegative integer or 'auto', got {dfit_order!r}")
        max_dfit_order = dfit_order
    elif isinstance(max_dfit_order, bool) or not isinstance(max_dfit_order, (int, np.integer)) or max_dfit_order < 0:
        raise ConfigError(f"'max_dfit_order': expected a nonnegative integer, got {max_dfit_order!r}")
    return {"max_iterations": int(max_iterations), "target": target, "stall_rtol": float(stall_rtol),
            "patience": int(patience), "fixed_order": dfit_order != "auto", "max_order": int(max_dfit_order),
            "dfit_rtol": float(dfit_rtol), "hinf_rtol": float(hinf_rtol)}


class _Loop:
    """State of one D-K iteration run."""

    def __init__(self, P, nmeas, ncon, structure, omega, options, callback, discrete=0.0):
        self.P, self.nmeas, self.ncon = P, nmeas, ncon
        self.structure, self.omega, self.opt, self.callback = structure, omega, options, callback
        # For a discrete plant P and omega are the w-plane images; ``discrete`` is the sample
        # time that maps controllers and frequencies back to the unit circle.
        self.dt = discrete
        self.units = _scaling_units(structure)
        self.history: list[DKIteration] = []
        self.best = None
        self.warm = None   # the previous D-fits of every order, warm starts of the next

    def run(self, P_out, omega_out, omega_check) -> MusynResult:
        """Iterate; the result is stated for ``P_out`` (P itself, or the discrete plant whose
        w-plane image is P) on ``omega_out`` and ``omega_check``."""
        candidates, reason, stall = [_Candidate((), None)], "max_iterations", 0
        for index in progress(range(1, self.opt["max_iterations"] + 1), desc="D-K iteration", unit="iter"):
            start = time.perf_counter()
            try:
                chosen, hinf, tried = self._kstep(candidates, self._kstep_rtol())
            except DesignError as exc:
                if self.best is None:
                    raise
                reason = f"K-step failed: {exc}"
                break
            N = lft_lower(self.P, hinf.controller)
            Nw = freqresp(N, self.omega)
            mu = mussv(Nw, self.structure.to_blk(), self.omega)
            improved = self.best is None or mu.peak < self.best["mu"].peak * (1 - self.opt["stall_rtol"])
            if self.best is None or mu.peak < self.best["mu"].peak:
                self.best = {"index": index, "hinf": hinf, "N": N, "mu": mu, "fits": chosen.fits}
            stall = 0 if improved else stall + 1
            reason = self._stop_reason(index, mu.peak, stall)
            self._record(index, hinf, mu, chosen, tried, start)
            if reason:
                break
            candidates = self._dstep(Nw, mu)
        return self._result(P_out, omega_out, omega_check, reason)

    def _kstep_rtol(self) -> float:
        """Bisection tolerance: a hundredth of the last iteration's relative gain (a K-step need
        only resolve the changes the iteration still makes), within [hinf_rtol, 1e-3]."""
        if len(self.history) < 2:
            return self.opt["hinf_rtol"]
        previous, last = self.history[-2].mu_peak, self.history[-1].mu_peak
        gain = max(previous - last, 0.0) / previous
        return min(max(0.01 * gain, self.opt["hinf_rtol"]), 1e-3)

    def _kstep(self, candidates, rtol):
        """H-infinity synthesis for each candidate scaling; the lowest gamma wins.

        The first candidate is bisected fully; each further one is first tried just below
        the best gamma so far, and dropped after that single SB10AD call when it cannot beat
        it. A candidate whose synthesis fails is dropped; when all fail, the first error is
        raised.
        """
        best, best_hinf, tried, first_error = None, None, 0, None
        for cand in candidates:
            Pd = _scaled_plant(self.P, self.nmeas, self.ncon, self.units, cand.fits)
            tried += 1
            try:
                if best_hinf is None:
                    bracket = None if cand.peak is None else (_BRACKET[0] * cand.peak, _BRACKET[1] * cand.peak)
                    hinf = hinf_synthesis(Pd, self.nmeas, self.ncon, gamma_range=bracket, rtol=rtol)
                else:
                    ceiling = best_hinf.gamma * (1 - rtol)
                    hinf = hinf_synthesis(Pd, self.nmeas, self.ncon, gamma_range=(_BRACKET[0] * ceiling, ceiling),
                                          rtol=rtol, gamma_max=ceiling)
            except (DesignError, AssumptionError) as exc:
                first_error = first_error or exc
                continue
            if best_hinf is None or hinf.gamma < best_hinf.gamma:
                best, best_hinf = cand, hinf
        if best_hinf is None:
            raise first_error
        return best, best_hinf, tried

    def _stop_reason(self, index, peak, stall):
        if self.opt["target"] is not None and peak < self.opt["target"]:
            return "target"
        if stall >= self.opt["patience"]:
            return "stalled"
        if index == self.opt["max_iterations"]:
            return "max_iterations"
        return None

    def _dstep(self, Nw, mu) -> list["_Candidate"]:
        """D-step scalings and their fits of every order up to ``max_dfit_order``, as
        K-step candidates: the lowest order whose scaled bound follows the pointwise bound to
        within ``dfit_rtol`` of the peak first, then the others (with a fixed order, only it).
        """
        pointwise, magnitudes = _pointwise_scalings(Nw, self.structure, mu)
        weights = _curvature_weights(Nw, self.units, np.log(magnitudes))
        warm = self.warm or [None] * len(weights)
        sequences = [iter_magnitude_fits(self.omega, m, self.opt["max_order"], weight=w, initial=start)
                     for m, w, start in zip(magnitudes[:-1], weights, warm)]
        per_order = [tuple(fits) for fits in zip(*sequences)]
        self.warm = [list(fits) for fits in zip(*per_order)]
        if self.opt["fixed_order"]:
            per_order = per_order[-1:]
        candidates = []
        for fits in per_order:
            curve = _fitted_bound(Nw, self.units, fits, self.omega)
            err = float(np.max(np.abs(curve - pointwise.upper)) / pointwise.peak)
            candidates.append(_Candidate(fits, float(np.max(curve)), err, pointwise.peak))
        first = next((c for c in candidates if c.curve_error <= self.opt["dfit_rtol"]),
                     min(candidates, key=lambda c: c.curve_error))
        return [first] + [c for c in candidates if c is not first]

    def _record(self, index, hinf, mu, chosen, tried, start):
        it = DKIteration(
            index=index, gamma=hinf.gamma, scaled_norm=hinf.achieved_norm, mu_peak=mu.peak,
            mu_peak_frequency=self._frequency_out(mu.peak_frequency),
            d_orders=tuple(f.order for f in chosen.fits) or (0,) * (len(self.units) - 1),
            candidates=tried, fit_peak=chosen.peak, pointwise_peak=chosen.pointwise,
            fit_errors=tuple(f.max_log_error for f in chosen.fits),
            controller_order=hinf.controller.nstates, seconds=time.perf_counter() - start,
        )
        self.history.append(it)
        _log.info("iteration %d: gamma %.6g, mu peak %.6g at %.4g rad/s, D orders %s, K order %d",
                  index, it.gamma, it.mu_peak, it.mu_peak_frequency, it.d_orders, it.controller_order)
        if self.callback is not None:
            self.callback(it)

    def _frequency_out(self, nu) -> float:
        return float(z_frequency(nu, self.dt)) if self.dt else float(nu)

    def _result(self, P_out, omega_out, omega_check, reason) -> MusynResult:
        best = self.best
        controller, N = best["hinf"].controller, best["N"]
        if self.dt:
            controller = tustin(controller, self.dt, name="K")
            N = lft_lower(P_out, controller)
        check = mussv(freqresp(N, omega_check), self.structure.to_blk(), omega_check)
        return MusynResult(
            controller=controller, closed_loop=N, blocks=self.structure.to_blk(),
            omega=omega_out, mu_upper=best["mu"].upper, omega_check=omega_check,
            mu_upper_check=check.upper, mu_lower_check=check.lower,
            mu_peak=best["mu"].peak, mu_peak_frequency=self._frequency_out(best["mu"].peak_frequency),
            mu_peak_check=check.peak, mu_peak_check_frequency=float(check.peak_frequency),
            scaled_norm=best["hinf"].achieved_norm, best_iteration=best["index"], history=tuple(self.history),
            stop_reason=reason, scalings=tuple(best["fits"]), target=self.opt["target"],
        )


@dataclass(frozen=True)
class _Candidate:
    """Fitted scalings offered to the K-step, with the bound they give on the grid."""

    fits: tuple
    peak: float | None
    curve_error: float = 0.0
    pointwise: float | None = None


def _scaling_units(structure):
    """Scalar scalings: (rows of N, columns of N) each one multiplies; repeated blocks split."""
    units = []
    for block, rs, cs in zip(structure.blocks, structure.row_slices, structure.col_slices):
        rows, cols = list(range(rs.start, rs.stop)), list(range(cs.start, cs.stop))
        if block.repeated:
            units.extend(([r], [c]) for r, c in zip(rows, cols))
        else:
            units.append((rows, cols))
    return units


def _pointwise_scalings(Nw, structure, mu):
    """The pointwise bound the fit aims at and one magnitude curve per scaling unit,
    normalized so that the last unit's scaling is 1."""
    if structure.n_repeated:
        split = []
        for block in structure.blocks:
            split.extend([[1, 1]] * block.rows if block.repeated else [block.to_blk()])
        mu = mussv(Nw, split)
    magnitudes = np.array([np.asarray(d, dtype=float) for d in mu.dscales])
    magnitudes = np.clip(magnitudes / magnitudes[-1], 1e-8, 1e8)
    return mu, magnitudes


def _unit_responses(units, fits, omega):
    """(n_freq, n_units) complex responses of the fitted scalings (the last is 1)."""
    cols = [fit.response(omega) for fit in fits] + [np.ones(omega.size, complex)]
    return np.stack(cols, axis=1)


def _scaled_bound(Nw, units, d) -> np.ndarray:
    """sigma_max(D_l N D_r^-1) at each frequency for unit scalings d, shape (n_freq, n_units)."""
    left = np.ones(Nw.shape[:2], d.dtype)
    right = np.ones((Nw.shape[0], Nw.shape[2]), d.dtype)
    for k, (rows, cols) in enumerate(units):
        left[:, rows] = d[:, [k]]
        right[:, cols] = d[:, [k]]
    return np.linalg.norm(left[:, :, None] * Nw / right[:, None, :], ord=2, axis=(1, 2))


def _fitted_bound(Nw, units, fits, omega) -> np.ndarray:
    """sigma_max(D_fit N D_fit^-1) at each grid frequency."""
    return _scaled_bound(Nw, units, _unit_responses(units, fits, omega))


def _curvature_weights(Nw, units, log_d) -> list[np.ndarray]:
    """Least-squares weights of the D-fits: the curvature of the scaled bound in ln d_k.

    At the optimal scalings the bound is flat to first order, so a log-magnitude error e
    raises it by about kappa e^2 / 2: weighting e^2 by kappa makes the fit accurate where
    the bound is sensitive to the scaling and loose where it is not (cf. the sensitivity
    weighting of MATLAB's D-fit, Balas et al., mu-Analysis and Synthesis Toolbox, sec. 5.4).
    """
    d = np.exp(log_d).T
    base = _scaled_bound(Nw, units, d)
    weights = []
    for k in range(len(units) - 1):
        up, down = d.copy(), d.copy()
        up[:, k] *= np.exp(_CURVATURE_STEP)
        down[:, k] /= np.exp(_CURVATURE_STEP)
        kappa = (_scaled_bound(Nw, units, up) + _scaled_bound(Nw, units, down) - 2 * base) / _CURVATURE_STEP**2
        kappa = np.maximum(kappa, 0.0)
        weights.append(np.maximum(kappa / max(kappa.max(), np.finfo(float).tiny), _WEIGHT_FLOOR))
    return weights


def _scaled_plant(P, nmeas, ncon, units, fits) -> control.StateSpace:
    """diag(D_l, I) P diag(D_r^-1, I) with the fitted scalings (P itself when none)."""
    if not fits:
        return P
    nz, nw = P.noutputs - nmeas, P.ninputs - ncon
    left, right = [None] * nz, [None] * nw
    identity = control.ss([], [], [], [[1.0]])
    for k, (rows, cols) in enumerate(units):
        d, dinv = (fits[k].system, fits[k].inverse) if k < len(fits) else (identity, identity)
        for r in rows:
            left[r] = d
        for c in cols:
            right[c] = dinv
    Dl = control.append(*left, control.ss([], [], [], np.eye(nmeas)))
    Dr = control.append(*right, control.ss([], [], [], np.eye(ncon)))
    return Dl * P * Dr
