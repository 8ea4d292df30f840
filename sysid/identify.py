"""The identification stage: routes, order sweep, selection, diagnostics (thesis ch. 4 and beyond).

1. **Route.** ``route="auto"`` (default) reads the records: when the command u holds a rail
   (:func:`sysid.friction.detect_saturation`), the loop is not T = GC/(1 + GC) and the
   indirect method (4.1) is inconsistent, so the direct and projection routes are fitted
   (both consistent under saturation); otherwise the indirect route on T(z). The result states
   the saturation fraction and the reason. Every route of :mod:`sysid.candidates` can be asked
   for by name; ``"discrete"`` and ``"thesis"`` are the routes of the first release.
2. **Candidates.** For every order of the sweep and every kind of fit (ARX; OE and BJ by
   prediction error; on the indirect route also ARX and OE of the record decimated to a sample
   time chosen from the loop's bandwidth; on the direct route also with a Coulomb friction
   estimated from the data), the plant at the record's sample time and in continuous time.
3. **Validation.** Set-point following (sec. 4.3) on the validation record: the plant in the
   loop with the controller the rig ran, with its rails when it saturated and the candidate's
   friction. Table per candidate: estimation fit, validation fit, AIC, FPE, MDL, stability.
4. **Selection** (:mod:`sysid.selection`): by default the lowest order within 0.5 points of the
   best validation fit; a warning at the edge of the order range.
5. **Diagnostics.** Residual tests of the chosen fit (99 % bounds); a warning when the
   validation fit is far below the estimation fit (the controller of the sidecar is a likely
   cause); the uncertainty set for a cover (the stable plants of the chosen fit's sweep, the
   chosen plant, bootstrap re-identifications); experiment-design advice from the slowest pole.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Mapping

import control
import numpy as np
import scipy.signal

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, DataError, DesignError, ModelError
from ilcbase.lti import freqresp, is_stable, sample_time

from ._warning import IdentificationWarning
from .arx import ArxModel, order_range
from .bootstrap import bootstrap_plants
from .candidates import (FITS, Candidate, direct_candidates, estimate_friction, indirect_candidates,
                         projection_candidates, thesis_candidates, validate)
from .controller import as_controller, controller_from_dict
from .decimation import decimation_factor, loop_bandwidth
from .experiment import ExperimentAdvice, advise_experiment
from .friction import CoulombFriction, Saturation, detect_saturation, motion
from .pem import PolynomialModel, pem_residuals
from .record import Record
from .twostage import project_input
from .selection import SELECTION_RULES, ResidualTest, information_criteria, residual_test, select_candidate
from .validation import SetpointFollowing, setpoint_following

__all__ = ["OrderRow", "Identification", "identify", "record_controller", "ROUTES", "UNCERTAINTY_GRID"]

ROUTES = ("auto", "discrete", "thesis", "direct", "projection", "two-stage")
# Validation this many points below estimation: the plant does not carry over to the other record.
_FIT_GAP = 10.0
# Friction is kept as a candidate when it lowers the fit's loss by at least this fraction.
_FRICTION_GAIN = 0.01
# Beside the direct route, the projection route is fitted only if r explains u to this fit (4.3).
_PROJECTION_FIT = 90.0
UNCERTAINTY_GRID = (1e-2, 1e4, 400)   # rad/s, points: where the uncertainty set's responses are stored


@dataclass(frozen=True)
class OrderRow:
    """One row of the order table (one candidate).

    Attributes
    ----------
    order : int
        n of the fit (na = nb = n for ARX, nb = nf = n for OE and BJ; nk = 1).
    estimation_fit : float or None
        (4.3) of the fitted model simulated on the estimation record (T from r, or G from u),
        initial state estimated; None when it diverges.
    validation_fit : float or None
        (4.3) of set-point following with the recovered plant on the validation record.
    plant_order, stable, nyquist_pairs : int, bool, int
        States of G(s), its stability, and the Nyquist-frequency pairs d2c made.
    residual : float or None
        The check of (4.1) (indirect routes), else None.
    loss : float
        The fit's own mean squared prediction error.
    route, fit : str
        Route and kind of fit (:mod:`sysid.candidates`), e.g. "discrete" and "oe/5".
    dt : float
        Sample time of the fit (s).
    parameters : int
        Number of estimated parameters.
    aic, fpe, mdl : float or None
        Information criteria of the fit (:mod:`sysid.selection`); None when the loss is zero.
    friction : float or None
        Coulomb friction level of the fit (V).
    whiteness, cross_correlation : float or None
        Largest residual auto-correlation (lags 1..25) and cross-correlation with the input,
        relative to the 99 % band (above 1: outside).
    independent : bool
        Ljung's portmanteau test of the cross-correlation at 99 % (:mod:`sysid.selection`).
    cross_statistic, cross_threshold : float or None
        N sum r_eu(k)^2 and its 99 % chi^2 quantile, used by the parsimony rule.
    """

    order: int
    estimation_fit: float | None
    validation_fit: float | None
    plant_order: int
    stable: bool
    nyquist_pairs: int
    residual: float | None
    loss: float
    route: str = "discrete"
    fit: str = "arx"
    dt: float = 0.0
    parameters: int = 0
    aic: float | None = None
    fpe: float | None = None
    mdl: float | None = None
    friction: float | None = None
    whiteness: float | None = None
    cross_correlation: float | None = None
    independent: bool = False
    cross_statistic: float | None = None
    cross_threshold: float | None = None


@dataclass(frozen=True, eq=False)
class Identification:
    """Result of the identification stage (module docstring).

    Attributes
    ----------
    rows : tuple of OrderRow
        Every candidate, in the order fitted.
    order : int
        Order of the chosen candidate.
    closed_loop : system
        T(z) of the chosen fit (indirect routes), or G C/(1 + G C) of the chosen plant.
    plant_discrete, plant : StateSpace
        G(z) at the record's sample time and G(s).
    model : ArxModel or PolynomialModel
        The chosen fit (coefficients, covariance) at its own sample time.
    controller : PDController or LTIController
    validation : SetpointFollowing
    route, fit : str
        The chosen candidate's route and kind of fit.
    estimation, validation_record : str
        Record names.
    selection : dict
        ``rule``, ``tolerance``, ``reason``, ``orders`` (the range swept).
    route_reason : str
        Why this route (the saturation found, or "route given").
    saturation : dict
        :class:`Saturation` of the estimation and validation records.
    residuals : ResidualTest
    friction : CoulombFriction or None
    uncertainty : tuple of (label, kind, G(s))
        The uncertainty set: "sweep", "selected" and "bootstrap" plants.
    advice : ExperimentAdvice or None
    notes, warnings : tuple of str
    """

    rows: tuple
    order: int
    closed_loop: Any
    plant_discrete: control.StateSpace
    plant: control.StateSpace
    model: Any
    controller: Any
    validation: SetpointFollowing
    route: str
    estimation: str
    validation_record: str
    fit: str = "arx"
    selection: dict = field(default_factory=dict)
    route_reason: str = ""
    saturation: dict = field(default_factory=dict)
    residuals: ResidualTest | None = None
    friction: CoulombFriction | None = None
    uncertainty: tuple = ()
    advice: ExperimentAdvice | None = None
    notes: tuple = ()
    warnings: tuple = ()

    @property
    def selected(self) -> OrderRow:
        return next(r for r in self.rows if (r.order, r.route, r.fit) == (self.order, self.route, self.fit))

    @property
    def arx(self) -> ArxModel | None:
        """The chosen fit when it is an ARX model (the field of the first release)."""
        return self.model if isinstance(self.model, ArxModel) else None

    def uncertainty_response(self, omega=None) -> tuple[np.ndarray, np.ndarray]:
        """(omega, responses): G_i(j omega) of the uncertainty set, shape (len(omega), n_plants)."""
        omega = np.logspace(math.log10(UNCERTAINTY_GRID[0]), math.log10(UNCERTAINTY_GRID[1]),
                            UNCERTAINTY_GRID[2]) if omega is None else np.asarray(omega, float)
        columns = [freqresp(G, omega)[:, 0, 0] for _, _, G in self.uncertainty]
        return omega, np.column_stack(columns) if columns else np.zeros((omega.size, 0), complex)

    def to_dict(self) -> dict[str, Any]:
        """The plant artifact's payload: ``system`` is the continuous G(s)."""
        row = self.selected
        model = {"kind": "arx" if isinstance(self.model, ArxModel) else "pem", **self.model.to_dict()}
        payload = {
            "system": encode_system(self.plant), "plant_discrete": encode_system(self.plant_discrete),
            "closed_loop": encode_system(self.closed_loop), "order": self.order, "route": self.route,
            "fit": self.fit, "route_reason": self.route_reason, "saturation": self.saturation,
            "selection": {**self.selection, "order": self.order, "route": self.route, "fit": self.fit,
                          "validation_fit": row.validation_fit, "estimation_fit": row.estimation_fit},
            "table": [asdict(r) for r in self.rows], "model": model,
            "controller": self.controller.to_dict(), "validation": self.validation.to_dict(),
            "records": {"estimation": self.estimation, "validation": self.validation_record},
            "residuals": self.residuals.to_dict() if self.residuals else None,
            "friction": self.friction.to_dict() if self.friction else None,
            "uncertainty": {"grid": {"low": UNCERTAINTY_GRID[0], "high": UNCERTAINTY_GRID[1],
                                     "points": UNCERTAINTY_GRID[2], "spacing": "log"},
                            "nominal": "system",
                            "plants": [{"label": label, "kind": kind, "system": encode_system(G)}
                                       for label, kind, G in self.uncertainty]},
            "advice": self.advice.to_dict() if self.advice else None,
            "notes": list(self.notes), "warnings": list(self.warnings),
        }
        if isinstance(self.model, ArxModel):
            payload["arx"] = self.model.to_dict()
        return payload

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Identification":
        model = data.get("model") or {"kind": "arx", **data["arx"]}
        fields = {k: v for k, v in model.items() if k != "kind"}
        fitted = ArxModel.from_dict(fields) if model["kind"] == "arx" else PolynomialModel.from_dict(fields)
        selection = {k: v for k, v in data["selection"].items()
                     if k not in ("order", "route", "fit", "validation_fit", "estimation_fit")}
        return cls(
            rows=tuple(OrderRow(**row) for row in data["table"]), order=data["order"],
            closed_loop=decode_system(data["closed_loop"], "plant 'closed_loop'"),
            plant_discrete=decode_system(data["plant_discrete"], "plant 'plant_discrete'"),
            plant=decode_system(data["system"], "plant 'system'"), model=fitted,
            controller=controller_from_dict(data["controller"], "plant 'controller'"),
            validation=SetpointFollowing.from_dict(data["validation"]), route=data["route"],
            estimation=data["records"]["estimation"], validation_record=data["records"]["validation"],
            fit=data.get("fit", "arx"), selection=selection, route_reason=data.get("route_reason", ""),
            saturation=dict(data.get("saturation", {})),
            residuals=ResidualTest.from_dict(data["residuals"]) if data.get("residuals") else None,
            friction=CoulombFriction.from_dict(data["friction"]) if data.get("friction") else None,
            uncertainty=tuple((p["label"], p["kind"], decode_system(p["system"], "plant 'uncertainty'"))
                              for p in data.get("uncertainty", {}).get("plants", [])),
            advice=ExperimentAdvice.from_dict(data["advice"]) if data.get("advice") else None,
            notes=tuple(data.get("notes", ())), warnings=tuple(data.get("warnings", ())),
        )

    def format_table(self) -> str:
        """The order table (cf. thesis Tables 4.1/4.2) with every criterion, and the selection."""
        head = (f"{'route':>10} {'fit':>12} {'order':>5}  {'est. fit %':>10}  {'val. fit %':>10}  {'AIC':>10}  "
                f"{'FPE':>9}  {'MDL':>10}  {'G states':>8}  {'stable':>6}")
        lines = [head]
        for r in self.rows:
            mark = " <" if (r.order, r.route, r.fit) == (self.order, self.route, self.fit) else ""
            aic, fpe, mdl = (math.nan if v is None else v for v in (r.aic, r.fpe, r.mdl))
            lines.append(f"{r.route:>10} {r.fit:>12} {r.order:>5}  {_percent(r.estimation_fit)}  "
                         f"{_percent(r.validation_fit)}  {aic:>10.4g}  {fpe:>9.3g}  {mdl:>10.4g}  "
                         f"{r.plant_order:>8}  {'yes' if r.stable else 'no':>6}{mark}")
        row = self.selected
        estimated = "diverges" if row.estimation_fit is None else f"{row.estimation_fit:.4f} %"
        lines.append(f"selected: order {row.order}, route {row.route}, fit {row.fit} ({self.selection.get('reason', '')}; "
                     f"validation fit {row.validation_fit:.4f} %, estimation fit {estimated})")
        return "\n".join(lines)

    def to_frd(self, which: str = "plant", omega=None) -> control.FrequencyResponseData:
        """The chosen fit's response as python-control frequency response data.

        Parameters
        ----------
        which : {"plant", "discrete", "closed_loop"}
            G(s), G(z) at the record's sample time, or the closed loop T of the chosen fit.
        omega : array_like, optional
            Frequencies (rad/s); default the uncertainty set's grid (:data:`UNCERTAINTY_GRID`),
            for a discrete system its points up to the Nyquist frequency.
        """
        from ilcbase._plotting import check_choice, check_grid, frd

        system = {"plant": self.plant, "discrete": self.plant_discrete,
                  "closed_loop": self.closed_loop}[check_choice(which, "which", _FRD_SYSTEMS)]
        dt = sample_time(system)
        if omega is None:
            omega = _uncertainty_grid()
            omega = omega[omega <= math.pi / dt] if dt else omega
        omega = check_grid(omega)
        return frd(freqresp(system, omega), omega, dt, name=_FRD_NAMES[which])

    def plot(self, plot_type: str = "orders", *, ax=None, criterion: str | None = None, reference=None,
             omega=None):
        """Plot the order sweep, the identified plant against references, or the validation.

        Parameters
        ----------
        plot_type : {"orders", "bode", "validation"}
            "orders" (axes 2 x 1): validation fit (line) and estimation fit (dashed) of (4.3)
            per order, one curve per route and kind of fit, the chosen candidate starred
            (fits below 0 %, worse than the mean, fall off the bottom); below, an information
            criterion per order. "bode": :func:`control.bode_plot` of G(s) and of each
            ``reference`` (axes 2 x 1). "validation": :meth:`SetpointFollowing.plot`.
        ax : matplotlib Axes or array of Axes, optional
            Axes to draw into (the shape above); default a new figure.
        criterion : {"aic", "mdl", "fpe"}, optional
            "orders": the criterion of the lower panel; default the selection rule's when it is
            one of them, else AIC.
        reference : system or dict of str to system, optional
            "bode": models to compare with (e.g. the true plant of a virtual rig), labelled by
            their keys ("reference" for a single system).
        omega : array_like, optional
            "bode": frequencies (rad/s); default as :meth:`to_frd`.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (2-D array of Axes), ``.lines`` (the Line2D drawn, per axes), ``.figure``.
        """
        from ilcbase._plotting import check_choice

        check_choice(plot_type, "plot_type", ("orders", "bode", "validation"))
        if plot_type == "validation":
            return self.validation.plot(ax=ax)
        if plot_type == "bode":
            return self._plot_bode(reference, omega, ax)
        return self._plot_orders(criterion, ax)

    def _plot_bode(self, reference, omega, ax):
        from ilcbase._plotting import bode, frd
        from ilcbase.lti import as_lti

        identified = self.to_frd("plant", omega)
        references = {} if reference is None else (
            dict(reference) if isinstance(reference, Mapping) else {"reference": reference})
        responses, labels = [identified], [f"identified G(s) ({self.route} {self.fit} order {self.order})"]
        for label, system in references.items():
            system = as_lti(system, f"reference '{label}'")
            responses.append(frd(freqresp(system, identified.omega), identified.omega, sample_time(system), str(label)))
            labels.append(str(label))
        return bode(responses, labels, ax)

    def _plot_orders(self, criterion, ax):
        from matplotlib.ticker import MaxNLocator

        from ilcbase._plotting import Canvas, check_choice

        rule = self.selection.get("rule")
        criterion = criterion or (rule if rule in ("aic", "mdl", "fpe") else "aic")
        check_choice(criterion, "criterion", ("aic", "mdl", "fpe"))
        canvas = Canvas(ax, (2, 1))
        fits, scores = canvas[0, 0], canvas[1, 0]
        families = list(dict.fromkeys((r.route, r.fit) for r in self.rows))
        for k, family in enumerate(families):
            rows = sorted((r for r in self.rows if (r.route, r.fit) == family), key=lambda r: r.order)
            orders, name, color = [r.order for r in rows], " ".join(family), f"C{k % 10}"
            fits.plot(orders, [_nan(r.validation_fit) for r in rows], "o-", color=color, label=name)
            fits.plot(orders, [_nan(r.estimation_fit) for r in rows], "x--", color=color, linewidth=0.8,
                      label=f"{name} (estimation)")
            scores.plot(orders, [_nan(getattr(r, criterion)) for r in rows], "o-", color=color, label=name)
        row = self.selected
        fits.plot([row.order], [row.validation_fit], "*", color="k", markersize=12,
                  label=f"selected: {row.route} {row.fit} order {row.order}")
        values = [r.validation_fit for r in self.rows if r.validation_fit is not None]
        fits.set_ylim(bottom=max(min(values), min(0.0, max(values) - 100.0)) - 1.0, top=101.0)
        fits.set_ylabel("fit (4.3), %")
        scores.set_ylabel(criterion.upper())
        if criterion == "fpe":
            scores.set_yscale("log")
        scores.set_xlabel("order n")
        scores.xaxis.set_major_locator(MaxNLocator(integer=True))
        return canvas.finish(title=f"order sweep of '{self.estimation}' (validation on '{self.validation_record}')")


def _percent(fit: float | None) -> str:
    return f"{fit:>10.4f}" if fit is not None else f"{'diverges':>10}"


_FRD_SYSTEMS = ("plant", "discrete", "closed_loop")
_FRD_NAMES = {"plant": "G(s)", "discrete": "G(z)", "closed_loop": "T"}


def _nan(value: float | None) -> float:
    return math.nan if value is None else value


def _uncertainty_grid() -> np.ndarray:
    low, high, points = UNCERTAINTY_GRID
    return np.logspace(math.log10(low), math.log10(high), points)


def record_controller(record: Record, parse=None):
    """The controller stored in a record's sidecar (field ``controller``), PD gains or any LTI form."""
    if "controller" not in record.metadata:
        raise ConfigError(f"experiment '{record.name}': its sidecar has no field 'controller'; "
                          "give the controller as kp,kd,fc or a transfer function")
    return controller_from_dict(record.metadata["controller"], f"sidecar of '{record.name}', field 'controller'",
                                parse)


def _check_record(value, name: str) -> Record:
    if isinstance(value, Record):
        return value
    if isinstance(value, (str, os.PathLike)):
        raise ConfigError(f"'{name}': the path {os.fspath(value)!r}; expected a sysid.Record, read it with "
                          "sysid.read_record(path)")
    raise ConfigError(f"'{name}': {type(value).__name__}; expected a sysid.Record (read one with "
                      "sysid.read_record(path))")


def identify(estimation: Record, validation: Record, orders="3:15", controller=None, *, route: str = "auto",
             select: str = "parsimony", tolerance: float = 0.5, fits=None, decimate: bool = True,
             friction="auto", bootstrap: int = 0, seed: int = 0, dc_accuracy: float = 0.03) -> Identification:
    """Identify the plant from closed-loop records, see the module docstring.

    Parameters
    ----------
    estimation, validation : Record
        Estimation (e.g. square wave) and validation (varying square wave) experiments.
    orders : str or iterable of int
        Orders of the sweep, e.g. ``"3:15"``.
    controller : optional
        PDController, LTIController, python-control system or controller record; default the
        one in each record's sidecar.
    route : str
        One of :data:`ROUTES`.
    select, tolerance : str, float
        Selection rule (:data:`sysid.selection.SELECTION_RULES`) and the parsimony tolerance in
        percentage points.
    fits : sequence of str, optional
        Kinds of fit among :data:`sysid.candidates.FITS`; default ARX and OE (the thesis route:
        ARX only).
    decimate : bool
        Add fits on the record decimated to a sample time chosen from the loop's bandwidth
        (indirect route), when that gives a factor of at least 2.
    friction : "auto", "none" or float
        Direct route: estimate a Coulomb friction level and add the fits with it, none, or a
        given level (V).
    bootstrap : int
        Number of bootstrap re-identifications for the uncertainty set.
    seed : int
        Seed of the bootstrap.
    dc_accuracy : float
        Relative DC accuracy the experiment advice aims at.

    Returns
    -------
    Identification
    """
    estimation, validation = _check_record(estimation, "estimation"), _check_record(validation, "validation")
    options = _check_options(route, select, fits, friction, bootstrap)
    orders = order_range(orders)
    c_est = as_controller(controller) if controller is not None else record_controller(estimation)
    c_val = as_controller(controller) if controller is not None else record_controller(validation)
    sat_est, sat_val = detect_saturation(estimation.u), detect_saturation(validation.u)
    routes, reason = _routes(route, sat_est, sat_val)
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", IdentificationWarning)
        pool, follow = _candidates(routes, options, estimation, validation, c_est, c_val, sat_val, orders, decimate,
                                   notes)
        rows = [_row(c, follow(c)) for c in pool]
        skipped = [n.split(": ", 1)[1].split(" not fitted")[0] for n in notes if n.startswith("route: ")]
        if skipped:
            reason += f" ({', '.join(skipped)} not fitted: see the notes)"
        if not any(r.validation_fit is not None for r, _ in rows):
            raise DesignError(f"experiment '{estimation.name}': every candidate of orders {orders[0]}..{orders[-1]} "
                              "diverges in simulation, so none can be validated; check the records (r, u, y "
                              "columns), the controller and the orders")
        chosen, follow_chosen, chosen_row, why = _select(pool, rows, select, tolerance, orders, notes)
        _warn_fit_gap(chosen_row, controller, estimation, validation)
        result = _assemble(rows, chosen, follow_chosen, c_est, estimation, validation, orders, select, tolerance,
                           why, reason, sat_est, sat_val, pool, options, seed, dc_accuracy, notes)
    caught = [str(w.message) for w in seen if issubclass(w.category, IdentificationWarning)]
    for message in caught:
        warnings.warn(message, IdentificationWarning, stacklevel=2)
    return _with_warnings(result, caught)


def _with_warnings(result: Identification, caught) -> Identification:
    return replace(result, warnings=tuple(caught))


def _check_options(route, select, fits, friction, bootstrap) -> dict:
    if route not in ROUTES:
        raise ConfigError(f"'route': {route!r}; expected one of {', '.join(ROUTES)}")
    if select not in SELECTION_RULES:
        raise ConfigError(f"'select': {select!r}; expected one of {', '.join(SELECTION_RULES)}")
    if fits is not None:
        fits = (fits,) if isinstance(fits, str) else tuple(fits)
        bad = [f for f in fits if f not in FITS]
        if bad or not fits:
            raise ConfigError(f"'fits': {list(fits)!r}; expected some of {', '.join(FITS)}")
    if not (friction in ("auto", "none") or (isinstance(friction, (int, float)) and not isinstance(friction, bool)
                                             and math.isfinite(friction) and friction >= 0)):
        raise ConfigError(f"'friction': {friction!r}; expected 'auto', 'none' or a level >= 0 in V")
    if not isinstance(bootstrap, (int, np.integer)) or isinstance(bootstrap, bool) or bootstrap < 0:
        raise ConfigError(f"'bootstrap': {bootstrap!r}; expected a number of re-identifications >= 0")
    return {"fits": fits, "friction": friction, "bootstrap": int(bootstrap)}


def _routes(route, sat_est: Saturation, sat_val: Saturation) -> tuple[list[str], str]:
    saturated = sat_est.saturated or sat_val.saturated
    where = f"estimation record: {sat_est.describe()}; validation record: {sat_val.describe()}"
    if route != "auto":
        warn = " (the indirect method (4.1) is inconsistent under saturation)" \
            if saturated and route in ("discrete", "thesis") else ""
        return [route], f"route {route!r} given; {where}{warn}"
    if saturated:
        return ["direct", "projection"], (
            f"{where}: the saturated loop is not T = GC/(1+GC), so the indirect method (4.1) is inconsistent; "
            "fitted the direct route (u -> y, consistent under any feedback when the noise model holds, Ljung "
            "sec. 13.4) and the projection route (Forssell & Ljung 2000, consistent under nonlinear feedback)")
    return ["discrete"], (f"{where}: the loop stays linear, so the indirect method (4.1) on T(z) is consistent")


def _candidates(routes, options, est, val, c_est, c_val, sat_val, orders, decimate, notes):
    rails = sat_val.rails

    def follow(plant_d, friction):
        return setpoint_following(plant_d, c_val, val, rails=rails, friction=friction)

    pool: list[Candidate] = []
    fits = options["fits"]
    for route in routes:
        if route == "discrete":
            pool += _indirect(est, c_est, orders, fits or ("arx", "oe"), decimate, follow, notes)
        elif route == "thesis":
            pool += thesis_candidates(est, c_est, orders, notes)
        elif route == "direct":
            pool += _direct(est, orders, fits or ("arx", "oe"), options["friction"], notes)
        else:
            pool += _projection(est, orders, fits or ("oe",), route, len(routes) == 1, notes)

    def follow_candidate(c):
        return validate(c, follow)
    return pool, follow_candidate


def _indirect(est, c_est, orders, kinds, decimate, follow, notes):
    pool = indirect_candidates(est, c_est, orders, kinds, notes)
    if not decimate or not pool:
        return pool
    scored = [(validate(c, follow), c) for c in pool if c.closed_loop is not None and is_stable(c.closed_loop)]
    scored = [(v.fit, c) for v, c in scored if v is not None]
    if not scored:
        return pool
    preliminary = max(scored, key=lambda item: item[0])[1]
    bandwidth = loop_bandwidth(preliminary.closed_loop)
    factor = decimation_factor(bandwidth, est.dt, est.n)
    notes.append(f"loop bandwidth {bandwidth:.4g} rad/s (from {preliminary.fit} order {preliminary.order}): "
                 f"decimation factor {factor} (sample time {factor * est.dt:.4g} s)")
    if factor >= 2:
        # OE carries the decimated record (ARX's bias is what decimation is there to avoid); BJ's
        # noise model would describe the anti-alias filter's colouring, not the rig's noise
        decimated = ["oe"] if "oe" in kinds else [k for k in kinds if k != "bj"]
        pool += indirect_candidates(est, c_est, orders, decimated, notes, factor=factor)
    return pool


def _projection(est, orders, kinds, method, alone, notes):
    """The projection or two-stage route; offered beside others only when r explains u well."""
    try:
        projection = project_input(est.u, est.r, method=method)
    except DataError as exc:
        if alone:
            raise
        notes.append(f"{method} route not fitted: {exc}")
        return []
    if not alone and projection.fit < _PROJECTION_FIT:
        notes.append(f"route: {method} not fitted")
        notes.append(f"{method} route not fitted: the FIR of r explains u to {projection.fit:.2f} % only (below "
                     f"{_PROJECTION_FIT:g} %), so its plant would be fitted to an input far from the rig's; "
                     "longer records (more periods of the set-point) help")
        return []
    return projection_candidates(est, orders, kinds, notes, method=method, projection=projection)[0]


def _direct(est, orders, kinds, friction, notes):
    pool = direct_candidates(est, orders, kinds, notes)
    if friction == "none":
        return pool
    if friction == "auto":
        reference = min(orders[len(orders) // 2], 8)
        level, gain, _ = estimate_friction(est, reference)
        notes.append(f"friction: level {level.level:.4g} V estimated by OE of order {reference} (loss {100 * gain:.1f} % "
                     f"below no friction; refined per order), motion above {level.threshold:.3g} units/s")
        if gain < _FRICTION_GAIN or level.level == 0:
            return pool
    else:
        level = CoulombFriction(float(friction), motion(est.y, est.dt)[2])
    # friction is modelled with the prediction-error fits only: ARX's equation error gains nothing from it
    pem = [k for k in kinds if k != "arx"]
    return pool + (direct_candidates(est, orders, pem, notes, friction=level) if pem else [])


def _row(c: Candidate, follow: SetpointFollowing | None):
    criteria = information_criteria(c.loss, c.n_parameters, c.rows)
    test = _residual_test(c)
    row = OrderRow(order=c.order, estimation_fit=c.estimation_fit, validation_fit=follow.fit if follow else None,
                   plant_order=c.plant_order, stable=c.stable, nyquist_pairs=c.nyquist_pairs,
                   residual=c.residual, loss=c.loss, route=c.route, fit=c.fit, dt=float(c.model.dt),
                   parameters=c.n_parameters, **{k: v if math.isfinite(v) else None for k, v in criteria.items()},
                   friction=c.friction.level if c.friction else None,
                   whiteness=test.worst_autocorrelation if test else None,
                   cross_correlation=test.worst_cross_correlation if test else None,
                   independent=bool(test.independent) if test else False,
                   cross_statistic=test.cross_statistic if test else None,
                   cross_threshold=test.cross_threshold if test else None)
    return row, follow


def _select(pool, rows, select, tolerance, orders, notes):
    """The selected candidate whose G(z) has a continuous preimage (else the next one by the rule)."""
    table = [r for r, _ in rows]
    excluded: set[int] = set()
    failures: list[str] = []
    while True:
        usable = [r for k, r in enumerate(table) if k not in excluded]
        try:
            row, why = select_candidate(usable, select, tolerance, orders)
        except DataError:
            raise DesignError(f"no candidate's G(z) has an accurate continuous-time (inverse ZOH) counterpart, "
                              f"the last one: {failures[-1]}; try lower orders (--orders)") from None
        index = next(k for k, r in enumerate(table) if r is row and k not in excluded)
        try:
            pool[index].plant
        except ModelError as exc:
            # d2c's advice (method='tustin') is for its own callers: here the remedy is the order
            reason = str(exc).split("; use method")[0]
            failures.append(f"{row.route} {row.fit} order {row.order}: {reason}")
            notes.append(f"{row.route} {row.fit} order {row.order} not selectable: {reason}")
            excluded.add(index)
            continue
        return pool[index], rows[index][1], row, why


def _continuous(c: Candidate):
    try:
        return c.plant
    except ModelError:
        return None


def _warn_fit_gap(row: OrderRow, controller, estimation: Record, validation: Record) -> None:
    if row.estimation_fit is None or row.validation_fit is None or row.estimation_fit - row.validation_fit < _FIT_GAP:
        return
    if controller is not None:
        source = f"the controller given ({as_controller(controller).to_dict()})"
    else:
        c_est, c_val = (r.metadata.get("controller") for r in (estimation, validation))
        same = "the same controller" if c_est == c_val else "different controllers"
        source = (f"the controller of the sidecars ({same}: '{estimation.name}' has {c_est}, '{validation.name}' "
                  f"has {c_val})")
    warnings.warn(f"the validation fit {row.validation_fit:.2f} % is far below the estimation fit "
                  f"{row.estimation_fit:.2f} %: the plant does not carry over to '{validation.name}'; a likely cause "
                  f"is {source} not being the one the rig ran (check its gains), or records of different rigs",
                  IdentificationWarning, stacklevel=4)


def _assemble(rows, chosen: Candidate, follow, c_est, est, val, orders, select, tolerance, why, reason,
              sat_est, sat_val, pool, options, seed, dc_accuracy, notes) -> Identification:
    closed = chosen.closed_loop if chosen.closed_loop is not None else \
        control.feedback(chosen.plant_discrete * control.ss(c_est.discrete(est.dt)), 1)
    uncertainty = [(f"{c.route} {c.fit} order {c.order}", "sweep", _continuous(c)) for c in pool
                   if (c.route, c.fit) == (chosen.route, chosen.fit) and c is not chosen and c.stable]
    uncertainty = [item for item in uncertainty if item[2] is not None]
    uncertainty.append((f"{chosen.route} {chosen.fit} order {chosen.order}", "selected", chosen.plant))
    boot = bootstrap_plants(chosen, c_est, est.dt, options["bootstrap"], seed)
    uncertainty += [(f"bootstrap {k + 1}", "bootstrap", G) for k, G in enumerate(boot) if is_stable(G)]
    if options["bootstrap"]:
        notes.append(f"bootstrap: {len(boot)} of {options['bootstrap']} re-identifications formed a plant")
    try:
        advice = advise_experiment(chosen.plant, dc_accuracy=dc_accuracy, dt=est.dt, setpoint=est.r)
    except ModelError as exc:   # an unstable or integrating plant has no DC gain to advise on
        advice = None
        notes.append(f"no experiment advice: {exc}")
    selection = {"rule": select, "tolerance": tolerance, "reason": why, "orders": f"{orders[0]}:{orders[-1]}"}
    saturation = {"estimation": sat_est.to_dict(), "validation": sat_val.to_dict()}
    return Identification(
        rows=tuple(r for r, _ in rows), order=chosen.order, closed_loop=closed, plant_discrete=chosen.plant_discrete,
        plant=chosen.plant, model=chosen.model, controller=c_est, validation=follow, route=chosen.route,
        estimation=est.name, validation_record=val.name, fit=chosen.fit, selection=selection, route_reason=reason,
        saturation=saturation, residuals=_residual_test(chosen), friction=chosen.friction,
        uncertainty=tuple(uncertainty), advice=advice, notes=tuple(notes))


def _residual_test(c: Candidate) -> ResidualTest | None:
    model = c.model
    if isinstance(model, ArxModel):
        e = scipy.signal.lfilter(model.a, [1.0], c.y) - scipy.signal.lfilter(np.r_[np.zeros(model.nk), model.b],
                                                                            [1.0], c.x)
        e = e[max(model.na, model.nb + model.nk - 1):]
        x = c.x[c.x.size - e.size:]
    else:
        e, x = pem_residuals(model, c.y, c.x), c.x
    name = "r" if c.closed_loop is not None else ("u_r" if c.route in ("projection", "two-stage") else "u")
    try:
        return residual_test(e, x, first_cross_lag=0 if name == "r" else 1, input=name)
    except DataError:
        return None
