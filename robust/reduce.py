"""Balanced model reduction: singular perturbation approximation (BSPA) and balanced truncation.

Thesis sec. 4.3.1, eqs. (4.6)-(4.9); Liu & Anderson (1989), "Singular perturbation
approximation of balanced systems"; square-root balancing as in Tombs & Postlethwaite (1987).

1. Realize the system and equilibrate A (diagonal scaling). Poles on the stability
   boundary are refused by default (a balanced realization does not exist there); with
   ``boundary="keep"`` they are kept exactly instead (step 2), as MATLAB's ``balred`` does.
2. Unstable systems are split G = Gs + Gu by an ordered real Schur form and a Sylvester
   equation; Gu is kept as it is and the stable part Gs is reduced. With
   ``boundary="keep"``, Gu also holds the poles within a relative distance ``AXIS_RTOL``
   of the boundary, measured on the system's own frequency scale: continuous, a pole p
   with Re p >= -AXIS_RTOL * max_i |p_i|; discrete, the same for s = ln(z) / dt (poles at
   z = 0 excluded from the scale). An identified integrator lands a little off s = 0
   (after d2c of an output-error fit: -6e-8 rad/s beside poles up to 773 rad/s), and there
   its position is rounding noise: with eigenvector condition numbers of 1e8 (a companion
   form) rounding A moves it by 1e-5, across s = 0. Left in Gs, it dominates the gramians
   (sigma_1 = 2e9) and any transformation moves it, so G - Gr below it is not determined
   and the error check fails. Kept exactly, the bound 2 sum(discarded sigma_i) holds for
   G - Gr = Gs - Gsr, and the error is measured on that difference.
3. Cholesky factors of the gramians (Hammarling's method, SLICOT SB03OD) give the Hankel
   singular values sigma_i = sv(Uo Uc) and the balancing maps T = Uc V S^-1/2,
   T^-1 = S^-1/2 U^T Uo; states with sigma_i at rounding level are dropped first (they
   do not affect the transfer function).
4. Truncation keeps the first r balanced states; SPA residualizes the others (4.9), which
   preserves the DC gain (continuous: s = 0; discrete: z = 1, with (I - A22)^-1).

Both satisfy ||G - Gr||_inf <= 2 (sigma_{r+1} + ... + sigma_n); the result stores this bound
next to the error measured on a frequency grid, and the DC gains of both models.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
import slycot

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import ConfigError, DesignError, ModelError
from ilcbase.lti import as_lti, as_statespace, freqresp, sample_time

from ._realization import covering_grid

__all__ = ["AXIS_RTOL", "ReductionResult", "balanced_reduction", "balred", "hankel_singular_values"]

_METHODS = ("spa", "truncate")
_BOUNDARY_CHOICES = ("refuse", "keep")
# A pole this close to the boundary, relative to the system's fastest pole, is an integrator
# (or undamped mode) for reduction: its time constant is over 1e6 times the fastest one, so no
# experiment on the system's own time scale tells it from one, and in an ill-conditioned
# realization rounding alone moves it that far (1e-5 rad/s of 773 in the arm plant, issue 14).
AXIS_RTOL = 1e-6
_ALIASES = {"matchdc": "spa"}   # MATLAB's balred option name for the DC-matching method
_BOUNDARY_RTOL = 1e-9     # pole this close (relative) to the stability boundary counts as on it
_MINIMAL_RTOL = 1e-14     # sigma_i / sigma_1 below this: state at rounding level, dropped
_EQUAL_RTOL = 1e-8        # sigma_r and sigma_{r+1} this close: the split is not unique
_GRID_POINTS = 2000


@dataclass(frozen=True, eq=False)
class ReductionResult:
    """A reduced model with the numbers that qualify it.

    Attributes
    ----------
    system : StateSpace
        The reduced model (balanced coordinates for the stable part).
    full : StateSpace
        The realization of the input that was reduced.
    order, method : int, str
        Order of ``system``; "spa" or "truncate".
    hsv : ndarray
        Hankel singular values of the stable part, descending.
    n_unstable : int
        Unstable poles kept unchanged (the split of step 2); 0 for a stable input.
    n_boundary : int
        Poles on or within ``AXIS_RTOL`` of the stability boundary kept unchanged
        (``boundary="keep"``); 0 otherwise. ``hsv`` and ``bound`` are those of the rest.
    bound : float
        A-priori H-infinity error bound 2 * sum of the discarded Hankel singular values.
    error, error_frequency : float
        max over ``omega`` of sigma_max(G - Gr), and where it occurs; with boundary poles
        kept, of sigma_max(Gs - Gsr), the reduced part (G - Gr in exact arithmetic).
    omega : ndarray
        The grid of the error measurement (rad/s).
    dc_full, dc_reduced : ndarray
        DC gains (s = 0 or z = 1) of the input and of the reduced model; with boundary
        poles kept, of the reduced part only (full and reduced Gs: G itself has none).
    note : str
        What was done, e.g. the stable/unstable split.
    """

    system: control.StateSpace
    full: control.StateSpace
    order: int
    method: str
    hsv: np.ndarray
    n_unstable: int
    bound: float
    error: float
    error_frequency: float
    omega: np.ndarray
    dc_full: np.ndarray
    dc_reduced: np.ndarray
    note: str
    n_boundary: int = 0

    @property
    def dc_error(self) -> float:
        """Relative DC mismatch ||G(0) - Gr(0)|| / ||G(0)||: rounding level for SPA."""
        return float(np.linalg.norm(self.dc_full - self.dc_reduced, 2) / max(np.linalg.norm(self.dc_full, 2), 1e-300))

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        return {
            "system": encode_system(self.system), "full": encode_system(self.full), "order": self.order,
            "method": self.method, "hsv": encode_array(self.hsv), "n_unstable": self.n_unstable,
            "bound": self.bound, "error": self.error, "error_frequency": self.error_frequency,
            "omega": encode_array(self.omega), "dc_full": encode_array(self.dc_full),
            "dc_reduced": encode_array(self.dc_reduced), "note": self.note, "n_boundary": self.n_boundary,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "ReductionResult":
        arrays = {k: decode_array(data[k]) for k in ("hsv", "omega", "dc_full", "dc_reduced")}
        return cls(system=decode_system(data["system"], where="reduction 'system'"),
                   full=decode_system(data["full"], where="reduction 'full'"), order=int(data["order"]),
                   method=data["method"], n_unstable=int(data["n_unstable"]), bound=float(data["bound"]),
                   error=float(data["error"]), error_frequency=float(data["error_frequency"]),
                   note=data["note"], n_boundary=int(data.get("n_boundary", 0)), **arrays)

    def to_frd(self, which: str = "reduced") -> control.FrequencyResponseData:
        """The reduced model, the full one or their difference on the error grid ``omega``, as FRD.

        Parameters
        ----------
        which : {"reduced", "full", "error"}
            Gr, G, or G - Gr (its largest singular value over the grid is ``error``).
        """
        from ilcbase._plotting import check_choice, frd

        check_choice(which, "which", ("reduced", "full", "error"))
        full, reduced = freqresp(self.full, self.omega), freqresp(self.system, self.omega)
        response = {"reduced": reduced, "full": full, "error": full - reduced}[which]
        name = {"reduced": f"Gr (order {self.order})", "full": f"G (order {self.full.nstates})", "error": "G - Gr"}
        return frd(response, self.omega, sample_time(self.full), name=name[which])

    def plot(self, plot_type: str = "bode", *, ax=None):
        """The full and the reduced model's Bode plots, or the Hankel singular values kept and discarded.

        Parameters
        ----------
        plot_type : {"bode", "hsv"}
            "bode": :func:`control.bode_plot` of :meth:`to_frd` "full" and "reduced" (axes
            2 outputs x inputs, python-control's layout; frequencies above 0 of ``omega``).
            "hsv" (axes 1 x 1): the Hankel singular values of the stable part on a log scale,
            those kept and those discarded, with the error bound and the measured error.
        ax : matplotlib Axes or array of Axes, optional
            Axes to draw into (the shape above); default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (2-D array of Axes), ``.lines`` (the Line2D drawn, per axes), ``.figure``.
        """
        from ilcbase._plotting import Canvas, bode, check_choice, frd

        if check_choice(plot_type, "plot_type", ("bode", "hsv")) == "bode":
            positive = self.omega > 0
            responses = []
            for which in ("full", "reduced"):
                data = self.to_frd(which)
                responses.append(frd(np.moveaxis(data.frdata, -1, 0)[positive], self.omega[positive], data.dt,
                                     name=data.name))
            return bode(responses, [responses[0].name, f"{responses[1].name}, {self.method}"], ax)
        canvas = Canvas(ax)
        a = canvas[0, 0]
        kept = self.order - self.n_unstable - self.n_boundary
        index = np.arange(1, self.hsv.size + 1)
        a.semilogy(index[:kept], self.hsv[:kept], "o", color="C0", label=f"kept ({kept})")
        a.semilogy(index[kept:], self.hsv[kept:], "x", color="C3", label=f"discarded ({self.hsv.size - kept})")
        if self.bound > 0:   # nothing discarded: bound and error are 0, off a log axis
            a.axhline(self.bound, color="k", linestyle=":", linewidth=0.9,
                      label=f"bound 2 sum discarded = {self.bound:.3g}")
            a.axhline(self.error, color="C1", linestyle="--", linewidth=0.9, label=f"measured error {self.error:.3g}")
        a.set_xlabel("state i (balanced)")
        a.set_ylabel("Hankel singular value")
        return canvas.finish(title=self.note.split(";")[0])


def hankel_singular_values(sys, *, boundary: str = "refuse") -> np.ndarray:
    """Hankel singular values, descending; ``inf`` for each unstable pole (as MATLAB's ``hsvd``).

    Parameters
    ----------
    sys : TransferFunction or StateSpace
    boundary : {"refuse", "keep"}
        "keep": poles on or within ``AXIS_RTOL`` of the stability boundary count as unstable
        (``inf``) instead of being refused; see :func:`balanced_reduction`.

    Raises
    ------
    ModelError
        If a pole lies on the imaginary axis (continuous) or the unit circle (discrete) and
        ``boundary`` is "refuse".
    """
    full = _realize(sys, _check_boundary_choice(boundary))
    stable, kept = _split(full, _stable_threshold(full) if boundary == "keep" else 0.0)
    return np.concatenate([np.full(kept.nstates, np.inf), _balance(stable)[0]])


def balanced_reduction(sys, order: int, method: str = "spa", *, omega=None,
                       boundary: str = "refuse") -> ReductionResult:
    """Reduce a system to ``order`` states by balanced SPA (thesis eq. (4.9)) or truncation.

    Parameters
    ----------
    sys : TransferFunction or StateSpace
        Continuous or discrete, SISO or MIMO. Unstable poles are kept (stable/unstable split).
    order : int
        States of the reduced model, at least the number of poles kept.
    method : {"spa", "truncate", "matchdc"}
        Singular perturbation approximation (exact at DC) or balanced truncation (exact at
        infinite frequency for continuous systems, not at DC); "matchdc" (MATLAB's name) is
        "spa".
    omega : array_like, optional
        Grid (rad/s) on which the H-infinity error is measured: a non-empty 1-D array of
        finite frequencies >= 0; default: 2000 points covering the poles and zeros of both
        models.
    boundary : {"refuse", "keep"}
        Poles on the stability boundary: "refuse" (default) raises; "keep" keeps every pole
        within ``AXIS_RTOL`` (relative to the largest pole magnitude, module docstring) of
        the boundary exactly, split off with the unstable ones, and reduces the rest; the
        error bound is then that of the reduced part, which is also the bound on G - Gr.

    Returns
    -------
    ReductionResult

    Raises
    ------
    ModelError
        If a pole lies on the stability boundary and ``boundary`` is "refuse" (the message
        names it and suggests ``boundary="keep"`` or a shift).
    ConfigError
        If ``order``, ``method`` or ``boundary`` is invalid.
    DesignError
        If the measured error exceeds the a-priori bound (numerical trouble; the message
        names poles near the boundary when there are any).
    """
    full = _realize(sys, _check_boundary_choice(boundary))
    method = _ALIASES.get(method, method) if isinstance(method, str) else method
    if method not in _METHODS:
        raise ConfigError(f"'method': unknown {method!r}; expected one of {', '.join(_METHODS)} (or 'matchdc')")
    omega = None if omega is None else _check_omega(omega)
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order <= full.nstates:
        raise ConfigError(f"'order' must be an integer from 0 to {full.nstates} (the full order), got {order!r}")
    threshold = _stable_threshold(full) if boundary == "keep" else 0.0
    stable, kept = _split(full, threshold)
    n_unstable = _count_unstable(kept, threshold)
    if order < kept.nstates:
        what = (f"{n_unstable} unstable poles" if n_unstable == kept.nstates else
                f"{kept.nstates} poles kept ({kept.nstates - n_unstable} on or near the stability boundary, "
                f"{n_unstable} unstable)")
        raise ConfigError(f"'order' = {order} is below the {what}, which are kept; use order >= {kept.nstates}")
    hsv, reduced_stable = _reduce_stable(stable, order - kept.nstates, method)
    reduced = _parallel(reduced_stable, kept)
    parts = (stable, reduced_stable) if kept.nstates > n_unstable else None
    return _qualify(sys, full, reduced, order, method, hsv, (n_unstable, kept.nstates - n_unstable), omega, parts)


balred = balanced_reduction


# ----- realization, checks, split ---------------------------------------------------------------

def _check_boundary_choice(boundary) -> bool:
    """True if boundary poles are to be refused."""
    if boundary not in _BOUNDARY_CHOICES:
        raise ConfigError(f"'boundary': unknown {boundary!r}; expected one of {', '.join(_BOUNDARY_CHOICES)}")
    return boundary == "refuse"


def _check_omega(omega) -> np.ndarray:
    try:
        grid = np.asarray(omega, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"'omega': expected an array of frequencies in rad/s, got {omega!r}") from exc
    if grid.ndim != 1 or grid.size == 0:
        raise ConfigError(f"'omega': expected a non-empty 1-D array of frequencies, got shape {grid.shape}")
    bad = np.flatnonzero(~np.isfinite(grid) | (grid < 0))
    if bad.size:
        raise ConfigError(f"'omega': entry {int(bad[0])} is {grid[bad[0]]}; expected finite frequencies >= 0 rad/s")
    return grid


def _realize(sys, refuse_boundary: bool = True) -> control.StateSpace:
    ss = as_statespace(as_lti(sys, "sys"), "sys")
    if ss.nstates == 0:
        raise ModelError("'sys' has no states; there is nothing to reduce")
    A, T = scipy.linalg.matrix_balance(ss.A, permute=False, separate=True)
    scale = T[0]
    ss = control.ss(A, ss.B / scale[:, None], ss.C * scale[None, :], ss.D, ss.dt)
    if refuse_boundary:
        _check_boundary(ss)
    return ss


def _check_boundary(ss: control.StateSpace) -> None:
    p = np.linalg.eigvals(ss.A)
    if sample_time(ss):
        bad = p[np.abs(np.abs(p) - 1.0) <= _BOUNDARY_RTOL]
        hint = ("scale the variable: reduce G(rho z) with rho slightly above 1 (poles move inside) and "
                "substitute back, or remove the integrator before reducing")
        where = "on the unit circle"
    else:
        bad = p[np.abs(p.real) <= _BOUNDARY_RTOL * np.maximum(1.0, np.abs(p))]
        hint = ("shift the axis: reduce G(s + a) with a small a > 0 (poles move left) and use Gr(s - a), "
                "or remove the integrator before reducing")
        where = "on the imaginary axis"
    if bad.size:
        raise ModelError(f"'sys' has poles {np.round(bad, 9).tolist()} {where}; balanced reduction needs them "
                         f"off the stability boundary: {hint}; or keep them exactly: boundary='keep' "
                         "(ilc reduce --keep-integrators)")


def _speeds(ss: control.StateSpace) -> np.ndarray:
    """Poles as continuous-time rates: p, or ln(z) / dt (z = 0, infinitely fast, left out)."""
    p = np.linalg.eigvals(ss.A)
    dt = sample_time(ss)
    if not dt:
        return p
    p = p[np.abs(p) > 0]
    return np.log(p.astype(complex)) / dt


def _stable_threshold(ss: control.StateSpace) -> float:
    """Rate AXIS_RTOL * max |p|: a pole with Re p above minus this is kept (on the boundary)."""
    s = _speeds(ss)
    return float(AXIS_RTOL * np.abs(s).max()) if s.size else 0.0


def _count_unstable(kept: control.StateSpace, threshold: float) -> int:
    return int(np.sum(_speeds(kept).real > threshold)) if kept.nstates else 0


def _split(ss: control.StateSpace, threshold: float = 0.0) -> tuple[control.StateSpace, control.StateSpace]:
    """G = Gs + Gk, Gs with its rates Re p < -threshold and Gk the rest (ordered Schur form + Sylvester).

    ``threshold`` 0: Gk is the antistable part. The Sylvester equation is well conditioned as
    long as the two spectra are apart, which the threshold (far from both groups) ensures.
    """
    dt = sample_time(ss)
    if dt:
        radius = np.exp(-threshold * dt)
        order = "iuc" if threshold == 0 else (lambda re, im: np.hypot(re, im) < radius)
    else:
        order = "lhp" if threshold == 0 else (lambda re, im: re < -threshold)
    Tm, Z, k = scipy.linalg.schur(ss.A, output="real", sort=order)
    B, C = Z.T @ ss.B, ss.C @ Z
    if k == Tm.shape[0]:
        return control.ss(Tm, B, C, ss.D, ss.dt), control.ss([], [], [], np.zeros_like(ss.D), ss.dt)
    X = scipy.linalg.solve_sylvester(Tm[:k, :k], -Tm[k:, k:], -Tm[:k, k:])
    B1, B2 = B[:k] - X @ B[k:], B[k:]
    C1, C2 = C[:, :k], C[:, :k] @ X + C[:, k:]
    stable = control.ss(Tm[:k, :k], B1, C1, ss.D, ss.dt) if k else control.ss([], [], [], ss.D, ss.dt)
    return stable, control.ss(Tm[k:, k:], B2, C2, np.zeros_like(ss.D), ss.dt)


def _parallel(a: control.StateSpace, b: control.StateSpace) -> control.StateSpace:
    if b.nstates == 0:
        return a
    if a.nstates == 0:
        return control.ss(b.A, b.B, b.C, a.D + b.D, b.dt)
    A = scipy.linalg.block_diag(a.A, b.A)
    return control.ss(A, np.vstack([a.B, b.B]), np.hstack([a.C, b.C]), a.D + b.D, a.dt)


# ----- balancing and reduction -------------------------------------------------------------------

def _gramian_factors(ss: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    """Upper-triangular Uc, Uo with Wc = Uc Uc^T and Wo = Uo^T Uo (SLICOT SB03OD)."""
    n, m, p = ss.nstates, ss.ninputs, ss.noutputs
    dico = "D" if sample_time(ss) else "C"
    Bt = np.zeros((n, max(n, m)))
    Bt[:, :m] = ss.B
    Ct = np.zeros((max(n, p), n))
    Ct[:p] = ss.C
    Uc, scale_c, _ = slycot.sb03od(n, m, ss.A.copy(), np.zeros((n, n)), Bt, dico, fact="N", trans="T")
    Uo, scale_o, _ = slycot.sb03od(n, p, ss.A.copy(), np.zeros((n, n)), Ct, dico, fact="N", trans="N")
    return np.triu(Uc[:n, :n]) / scale_c, np.triu(Uo[:n, :n]) / scale_o


def _balance(ss: control.StateSpace):
    """Hankel singular values and the balanced minimal realization (A, B, C) of a stable system."""
    if ss.nstates == 0:
        return np.zeros(0), (ss.A, ss.B, ss.C)
    Uc, Uo = _gramian_factors(ss)
    U, sigma, Vt = np.linalg.svd(Uo @ Uc)
    keep = sigma > _MINIMAL_RTOL * max(sigma[0], np.finfo(float).tiny)
    root = 1.0 / np.sqrt(sigma[keep])
    T = (Uc @ Vt[keep].T) * root[None, :]
    Ti = root[:, None] * (U[:, keep].T @ Uo)
    return sigma, (Ti @ ss.A @ T, Ti @ ss.B, ss.C @ T)


def _reduce_stable(stable: control.StateSpace, r: int, method: str):
    hsv, (A, B, C) = _balance(stable)
    D, dt = stable.D, stable.dt
    n = A.shape[0]
    if 0 < r < hsv.size and hsv[r] >= hsv[r - 1] * (1 - _EQUAL_RTOL):
        warnings.warn(f"balanced_reduction: sigma_{r} = sigma_{r + 1} = {hsv[r]:.6g}; order {r} splits equal "
                      f"Hankel singular values, so the reduced model is not unique: use order {r - 1} or "
                      f"{r + 1}", RuntimeWarning, stacklevel=3)
    if r >= n:
        return hsv, control.ss(A, B, C, D, dt)
    A11, A12, A21, A22 = A[:r, :r], A[:r, r:], A[r:, :r], A[r:, r:]
    B1, B2, C1, C2 = B[:r], B[r:], C[:, :r], C[:, r:]
    if method == "truncate":
        return hsv, control.ss(A11, B1, C1, D, dt)
    # (4.9): residualize x2 (continuous: dx2/dt = 0; discrete: x2(k+1) = x2(k)).
    pivot = A22 if not sample_time(stable) else A22 - np.eye(n - r)
    Pa, Pb = np.linalg.solve(pivot, A21), np.linalg.solve(pivot, B2)
    return hsv, control.ss(A11 - A12 @ Pa, B1 - A12 @ Pb, C1 - C2 @ Pa, D - C2 @ Pb, dt)


# ----- verification ----------------------------------------------------------------------------

def _qualify(sys, full, reduced, order, method, hsv, kept, omega, parts) -> ReductionResult:
    n_unstable, n_boundary = kept
    r_stable = order - n_unstable - n_boundary
    bound = float(2.0 * hsv[r_stable:].sum())
    omega = covering_grid(full, reduced, points=_GRID_POINTS) if omega is None else omega
    # Kept boundary poles cancel exactly in G - Gr = Gs - Gsr, and only that difference is
    # numerically determined: a pole within AXIS_RTOL of the axis moves by rounding of the
    # realization (eigenvalue condition numbers of 1e8 in an identified companion form) by
    # more than its distance to s = 0, and so does G below that frequency.
    truth, model = (sys, reduced) if parts is None else parts   # the input itself: TFs evaluated exactly
    diff = freqresp(truth, omega) - freqresp(model, omega)
    sv = np.linalg.norm(diff, ord=2, axis=(1, 2))
    k = int(np.argmax(sv))
    scale = float(np.linalg.norm(freqresp(full if parts is None else truth, omega), ord=2, axis=(1, 2)).max())
    if sv[k] > bound * (1 + 1e-6) + 1e-9 * scale:
        raise DesignError(f"balanced_reduction: measured error {sv[k]:.3e} exceeds the bound {bound:.3e}; "
                          f"{_diagnosis(full, n_boundary)}")
    dc_var = "z = 1" if sample_time(full) else "s = 0"
    note = f"{method} of the balanced realization to order {order}"
    if n_unstable:
        note += (f"; the system has {n_unstable} unstable poles, kept unchanged: the stable part "
                 f"(order {full.nstates - n_unstable - n_boundary}) was reduced to order {r_stable}")
    if n_boundary:
        note += (f"; {n_boundary} poles on or within {AXIS_RTOL:g} x max|p| of the stability boundary "
                 f"(integrators), kept unchanged: the rest (order {full.nstates - n_unstable - n_boundary}) "
                 f"was reduced to order {r_stable}, and the bound is its bound")
    note += f"; DC gain compared at {dc_var}" + ("" if parts is None else " for the reduced part")
    return ReductionResult(
        system=reduced, full=full, order=order, method=method, hsv=hsv, n_unstable=n_unstable, bound=bound,
        error=float(sv[k]), error_frequency=float(omega[k]), omega=omega,
        dc_full=freqresp(truth, [0.0])[0], dc_reduced=freqresp(model, [0.0])[0], note=note,
        n_boundary=n_boundary,
    )


def _diagnosis(full, n_boundary) -> str:
    """Why the bound failed: poles near the boundary left in the balanced part, if there are any."""
    threshold = _stable_threshold(full)
    s = _speeds(full)
    near = s[np.abs(s.real) <= threshold]
    if n_boundary or not near.size:
        return "the realization is too ill-conditioned for this reduction"
    return (f"'sys' has poles {np.array2string(near.real, precision=3)} within {AXIS_RTOL:g} x max|p| "
            f"({np.abs(s).max():.4g} rad/s) of the stability boundary: integrators in effect, whose position (and "
            "the response below it) is at the rounding level of the realization; keep them exactly with boundary='keep' "
            "(ilc reduce --keep-integrators)")
