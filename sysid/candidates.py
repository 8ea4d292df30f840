"""Candidate plants of the identification stage: one per route, kind of fit and order.

Routes (the result's ``route``):

- ``"discrete"`` (indirect): T(z) from (r, y), then G(z) = T / ((1 - T) C(z)) by (4.1) with
  the digital controller the rig ran, then G(s) by inverse ZOH. Consistent for a linear loop.
- ``"thesis"``: d2c of an ARX T(z), then (4.1) in continuous time (the thesis's procedure).
- ``"direct"``: G(z) from (u, y), the measured command, by ARX or prediction error (OE, BJ);
  consistent under any feedback, saturation included, when the noise model holds (Ljung,
  *System Identification*, sec. 13.4), and OE's bias is small when the output noise is.
  Optionally with Coulomb friction at the plant input (:mod:`sysid.friction`).
- ``"projection"`` / ``"two-stage"``: G(z) by OE from the part of u explained by r
  (:mod:`sysid.twostage`), consistent whatever the noise, also under saturation.

Kinds of fit (the result's ``fit``): ``"arx"``, ``"oe"``, ``"bj"`` at the record's sample time;
``"arx/D"``, ``"oe/D"`` on the record decimated by D (:mod:`sysid.decimation`, indirect route);
``"+friction"`` appended when the fit carries a friction level. Every candidate's plant is
returned at the record's sample time and in continuous time.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Callable

import control
import numpy as np

from ilcbase.errors import DataError, ModelError
from ilcbase.lti import as_statespace, is_stable
from ilcbase.progress import progress

from .arx import ArxModel, arx, arx_sweep
from .closed_loop import indirect
from .d2c import d2c
from .decimation import decimate, to_sample_time
from .fit import _compare_signal
from .friction import CoulombFriction, motion
from .pem import bj, oe, oe_input_parameter
from .record import Record
from .twostage import project_input

__all__ = ["Candidate", "FITS", "BJ_NOISE_ORDER", "fit_model", "indirect_candidates", "thesis_candidates",
           "direct_candidates", "projection_candidates", "estimate_friction", "plant_from_model", "validate"]

FITS = ("arx", "oe", "bj")
PEM_MAX_ORDER = 30       # prediction-error fits above this order cost minutes and are never the answer
BJ_NOISE_ORDER = 2       # nc = nd of the BJ noise model: enough for a coloured measurement noise
_FRICTION_GRID = 10      # grid points (ratio 2) of the coarse friction profile
_PROFILE_ITERATIONS = 20  # LM iterations per point of the profile: it only ranks the levels


@dataclass(frozen=True, eq=False)
class Candidate:
    """One fitted model with the plant it gives.

    Attributes
    ----------
    route, fit : str
        See the module docstring.
    order : int
        n of the fit (na = nb = n for ARX; nb = nf = n for OE and BJ).
    model : ArxModel or PolynomialModel
        The fit itself (of T for the indirect routes, of G otherwise), at its own sample time.
    closed_loop : system or None
        T(z) at the record's sample time (indirect routes).
    plant_discrete : StateSpace
        G(z) at the record's sample time.
    continuous : StateSpace or None
        G(s) when the route made it (thesis); otherwise :attr:`plant` converts G(z) by inverse
        ZOH when first asked (a matrix logarithm per plant: only the plants used pay for it).
    residual : float or None
        The check of (4.1): max |G C/(1 + G C) - T| / max |T| (indirect routes).
    friction : CoulombFriction or None
    decimation : int
        D of the fit's data (1: the record's own rate).
    x, y : ndarray
        The fit's input and output at its own rate (for residual tests and the bootstrap).
    estimation_fit : float or None
        (4.3) of the fitted model simulated on the estimation record (None if it diverges).
    """

    route: str
    fit: str
    order: int
    model: Any
    closed_loop: Any
    plant_discrete: control.StateSpace
    continuous: control.StateSpace | None
    residual: float | None
    friction: CoulombFriction | None
    decimation: int
    x: np.ndarray
    y: np.ndarray
    estimation_fit: float | None

    @functools.cached_property
    def plant(self) -> control.StateSpace:
        """G(s); raises ModelError when G(z) has no ZOH preimage (a pole at z = 0)."""
        if self.continuous is not None:
            return self.continuous
        return d2c(self.plant_discrete, "zoh", negative_real="pair")

    @property
    def nyquist_pairs(self) -> int:
        """Negative real poles of G(z), each a complex pair at the Nyquist frequency in G(s)."""
        if self.continuous is not None:
            return 0
        p = np.linalg.eigvals(np.asarray(self.plant_discrete.A, float))
        return int(np.sum((p.imag == 0) & (p.real < 0)))

    @property
    def plant_order(self) -> int:
        """States of G(s)."""
        return int(self.continuous.nstates) if self.continuous is not None else \
            int(self.plant_discrete.nstates + self.nyquist_pairs)

    @property
    def stable(self) -> bool:
        return is_stable(self.plant_discrete)

    @property
    def n_parameters(self) -> int:
        model = self.model
        count = model.na + model.nb if isinstance(model, ArxModel) else model.n_parameters
        return int(count + (1 if self.friction is not None else 0))

    @property
    def loss(self) -> float:
        return float(self.model.loss)

    @property
    def rows(self) -> int:
        return int(self.model.rows)


def fit_model(kind: str, y, x, order: int, dt: float, name: str, labels: tuple[str, str], nk: int = 1):
    """One ARX, OE or BJ fit of order n (module docstring) from input x to output y.

    ``nk = 0`` (the decimated fits: a delay of one fine sample is no delay at the coarse rate)
    keeps n zeros with nb = n + 1.
    """
    nb = order + 1 - nk
    if kind == "arx":
        return arx(y, x, order, nb, nk, dt=dt, name=name, labels=labels)
    if kind == "oe":
        return oe(y, x, nb, order, nk, dt=dt, name=name, labels=labels)
    return bj(y, x, nb, BJ_NOISE_ORDER, BJ_NOISE_ORDER, order, nk, dt=dt, name=name, labels=labels)


def plant_from_model(G_d) -> control.StateSpace:
    """G(z) of a discrete plant model as a state-space system."""
    return as_statespace(G_d)


def _fits_of(kind, y, x, orders, dt, name, labels, notes, nk=1):
    """Fits of every order; ARX by one sweep, falling back to single fits to skip rank-deficient orders."""
    if kind == "arx" and nk == 1:
        try:
            sweep = arx_sweep(y, x, orders, 1, dt=dt, name=name, labels=labels)
            return {n: sweep[n] for n in orders}
        except DataError:
            pass
    fits, first = {}, None
    if kind != "arx" and orders[-1] > PEM_MAX_ORDER:
        notes.append(f"{kind} orders above {PEM_MAX_ORDER} skipped: prediction-error fits are made up to order "
                     f"{PEM_MAX_ORDER}")
        orders = [n for n in orders if n <= PEM_MAX_ORDER]
    for n in progress(orders, desc=f"{kind} fits", unit="order"):
        try:
            fits[n] = fit_model(kind, y, x, n, dt, name, labels, nk)
        except DataError as exc:
            first = first or exc
            notes.append(f"{kind} order {n} skipped: {exc}")
    if not fits and first is not None:
        raise first   # no order of this fit is possible: the data are the problem, say why
    return fits


def indirect_candidates(record: Record, C, orders, kinds, notes, *, factor: int = 1) -> list[Candidate]:
    """Candidates of the indirect route (4.1) on T(z), at the record's rate or decimated by ``factor``."""
    dt, Cd = record.dt, C.discrete(record.dt)
    r, y = (record.r, record.y) if factor == 1 else (decimate(record.r, factor), decimate(record.y, factor))
    out = []
    for kind in kinds:
        found = _fits_of(kind, y, r, orders, dt * factor, record.name, ("y", "r"), notes, 1 if factor == 1 else 0)
        for n, model in found.items():
            T = model.model if factor == 1 else to_sample_time(model.model, dt)
            label = kind if factor == 1 else f"{kind}/{factor}"
            try:
                recovery = indirect(T, Cd)
            except ModelError as exc:
                notes.append(f"discrete {label} order {n} skipped: {exc}")
                continue
            est = _compare_signal(T, record.y, record.r) if is_stable(T) else None
            out.append(Candidate("discrete", label, n, model, T, recovery.system, None, recovery.residual, None,
                                 factor, r, y, est))
    return out


def thesis_candidates(record: Record, C, orders, notes) -> list[Candidate]:
    """The thesis's procedure: ARX T(z), d2c(T), (4.1) with the continuous C(s)."""
    out = []
    C_s = C.continuous()
    for n, model in _fits_of("arx", record.y, record.r, orders, record.dt, record.name, ("y", "r"), notes).items():
        T = model.model
        try:
            T_s = d2c(control.ss(T), "zoh", negative_real="pair")
        except ModelError as exc:
            notes.append(f"thesis arx order {n} skipped: {exc}")
            continue
        recovery = indirect(T_s, C_s)
        G = recovery.system
        G_d = control.c2d(G, record.dt, "zoh")
        est = _compare_signal(T, record.y, record.r) if is_stable(T) else None
        out.append(Candidate("thesis", "arx", n, model, T, G_d, G, recovery.residual, None, 1, record.r, record.y,
                             est))
    return out


def _plant_candidates(route, record, x, orders, kinds, notes, label_x, friction=None) -> list[Candidate]:
    out = []
    for kind in kinds:
        fitted = _friction_fits(kind, record, orders, friction, notes) if friction is not None else \
            {n: (m, None, x) for n, m in _fits_of(kind, record.y, x, orders, record.dt, record.name,
                                                  ("y", label_x), notes).items()}
        label = kind + ("+friction" if friction is not None else "")
        for n, (model, level, x_n) in fitted.items():
            est = _compare_signal(model.model, record.y, x_n)
            out.append(Candidate(route, label, n, model, None, plant_from_model(model.model), None, None, level, 1,
                                 x_n, record.y, est))
    return out


def _friction_fits(kind, record, orders, friction: CoulombFriction, notes):
    """Fits with friction: OE with the level estimated jointly per order, ARX and BJ at the given level."""
    moving, direction, _ = motion(record.y, record.dt, friction.threshold)
    at = friction.input_map(record.u, moving, direction)
    if kind != "oe":
        x = at(friction.level)[0]
        return {n: (m, friction, x) for n, m in _fits_of(kind, record.y, x, orders, record.dt, record.name,
                                                          ("y", "u"), notes).items()}
    fits = {}
    for n in [n for n in orders if n <= PEM_MAX_ORDER]:
        try:
            model, level = oe_input_parameter(record.y, at, friction.level, n, n, 1, dt=record.dt)
        except DataError as exc:
            notes.append(f"oe+friction order {n} skipped: {exc}")
            continue
        fits[n] = (model, CoulombFriction(level, friction.threshold), at(level)[0])
    return fits


def direct_candidates(record: Record, orders, kinds, notes, *, friction: CoulombFriction | None = None):
    """Plant fits from the measured command u (or, with friction, the drive u - c s) to y."""
    return _plant_candidates("direct", record, record.u, orders, kinds, notes, "u", friction)


def projection_candidates(record: Record, orders, kinds, notes, *, method: str = "projection", projection=None):
    """Plant fits from the part of u explained by r (Forssell & Ljung 2000; Van den Hof & Schrama 1993)."""
    projection = projection or project_input(record.u, record.r, method=method)
    notes.append(f"{method}: FIR of r with lags {projection.lags} explains u to {projection.fit:.2f} % (4.3)")
    # u_r needs r up to lags[0] samples ahead: the record's last samples have no u_r
    keep = record.n - projection.lags[0]
    view = Record(record.t[:keep], record.r[:keep], record.u[:keep], record.y[:keep], record.dt, record.metadata,
                  record.name)
    return _plant_candidates(method, view, projection.uhat[:keep], orders, kinds, notes, "u_r"), projection


def estimate_friction(record: Record, order: int) -> tuple[CoulombFriction, float, Any]:
    """Friction level c of an OE fit of ``order`` from the drive u - c s to y, estimated jointly.

    A coarse profile of the loss over c (a geometric grid of ratio 2 on [max|u|/1024, max|u|/4]
    and 0, each point fitted from its own Steiglitz-McBride start: a start carried over from the
    neighbouring point drags its local minimum along) gives the start; c and the polynomials
    are then refined together by Levenberg-Marquardt (:func:`sysid.pem.oe_input_parameter`).
    Returns the friction, the relative loss decrease it brings over c = 0, and the fit.
    """
    moving, direction, threshold = motion(record.y, record.dt)
    top = 0.25 * float(np.max(np.abs(record.u)))
    at = CoulombFriction(0.0, threshold).input_map(record.u, moving, direction)
    grid = np.r_[0.0, top * 2.0 ** -np.arange(_FRICTION_GRID, -1, -1)]
    models = []
    for c in grid:
        try:
            models.append(oe(record.y, at(float(c))[0], order, order, 1, dt=record.dt, name=record.name,
                             max_iterations=_PROFILE_ITERATIONS))
        except DataError:
            models.append(None)
    losses = np.array([m.loss if m is not None else math.inf for m in models])
    k = int(np.argmin(losses))
    if not np.isfinite(losses[k]) or top <= 0:
        return CoulombFriction(0.0, threshold), 0.0, None
    model, level = oe_input_parameter(record.y, at, float(grid[k]), order, order, 1, dt=record.dt, initial=models[k])
    gain = (losses[0] - model.loss) / losses[0] if np.isfinite(losses[0]) and losses[0] > 0 else 0.0
    return CoulombFriction(level, threshold), float(gain), model


def validate(candidate: Candidate, follow: Callable):
    """``follow(plant, friction)``, or None when the simulated loop diverges.

    Plant fits are passed as their own transfer function (the fitted coefficients), the
    recovered plants of the indirect routes as their state-space realization.
    """
    plant = candidate.model.model if candidate.closed_loop is None else candidate.plant_discrete
    try:
        return follow(plant, candidate.friction)
    except DataError:
        return None
