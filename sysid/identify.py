"""The identification stage: order sweep, plant recovery per order, selection by validation fit.

For every order n of the sweep (thesis Tables 4.1/4.2):

1. ARX closed loop T(z) with na = nb = n, nk = 1 from the estimation record's (r, y);
2. the discrete plant G(z) = T / ((1 - T) C(z)) by (4.1) with the digital controller C(z) the
   experiment ran (exact for a ZOH plant under digital control, unlike applying (4.1) to
   d2c(T) with the analog C(s), which ignores that ZOH and feedback do not commute);
3. the continuous plant G(s) = d2c(G(z)) by inverse ZOH; poles of G(z) on the negative real
   axis (the thesis's link-2 pair sits at the 785 rad/s Nyquist frequency of 4 ms sampling, so
   any estimate splits it into such poles) become complex pairs at the Nyquist frequency,
   MATLAB's choice, which keeps c2d(G(s)) = G(z) exactly;
4. fits (4.3): T simulated on the estimation record, and set-point following of G(s) with the
   controller on the validation record (sec. 4.3).

The order with the best validation fit is selected. ``route="thesis"`` replaces steps 2-3 by
d2c of T followed by (4.1) in continuous time, for comparison with the thesis's procedure.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping

import control

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, DesignError
from ilcbase.lti import is_stable
from ilcbase.progress import progress

from .arx import ArxModel, arx_sweep, order_range
from .closed_loop import indirect
from .controller import PDController
from .d2c import d2c
from .fit import compare
from .record import Record
from .validation import SetpointFollowing, setpoint_following

__all__ = ["OrderRow", "Identification", "identify", "record_controller", "ROUTES"]

ROUTES = ("discrete", "thesis")


@dataclass(frozen=True)
class OrderRow:
    """One row of the order table.

    Attributes
    ----------
    order : int
        ARX order n (na = nb = n, nk = 1).
    estimation_fit : float or None
        (4.3) of T(z) simulated from the estimation record's set-point, percent; None when
        T(z) is unstable (its simulation diverges; such an order is never selected).
    validation_fit : float or None
        (4.3) of set-point following with the recovered G(s) on the validation record, percent.
    plant_order : int
        States of the continuous G(s).
    stable : bool
        Whether G(s) is stable.
    nyquist_pairs : int
        Complex pairs at the Nyquist frequency created from negative real poles by d2c.
    residual : float
        Relative error of G C/(1 + G C) against T, the check of (4.1).
    loss : float
        ARX loss (mean squared equation error, deg^2).
    """

    order: int
    estimation_fit: float | None
    validation_fit: float | None
    plant_order: int
    stable: bool
    nyquist_pairs: int
    residual: float
    loss: float


@dataclass(frozen=True, eq=False)
class Identification:
    """Result of the identification stage.

    Attributes
    ----------
    rows : tuple of OrderRow
        The order table.
    order : int
        Selected order (best validation fit).
    closed_loop : TransferFunction
        The selected ARX closed loop T(z).
    plant_discrete : StateSpace
        G(z) recovered by (4.1) (``route="discrete"``; for ``"thesis"``, c2d of G(s)).
    plant : StateSpace
        The continuous plant G(s).
    arx : ArxModel
        The selected ARX fit (coefficients, covariance).
    controller : PDController
    validation : SetpointFollowing
        Set-point following of the selected plant on the validation record.
    route : str
    estimation, validation_record : str
        Record names.
    """

    rows: tuple
    order: int
    closed_loop: control.TransferFunction
    plant_discrete: control.StateSpace
    plant: control.StateSpace
    arx: ArxModel
    controller: PDController
    validation: SetpointFollowing
    route: str
    estimation: str
    validation_record: str

    @property
    def selected(self) -> OrderRow:
        return next(row for row in self.rows if row.order == self.order)

    def to_dict(self) -> dict[str, Any]:
        """The plant artifact's payload: ``system`` is the continuous G(s)."""
        return {
            "system": encode_system(self.plant), "plant_discrete": encode_system(self.plant_discrete),
            "closed_loop": encode_system(self.closed_loop), "order": self.order,
            "selection": {"order": self.order, "criterion": "best validation fit (4.3), set-point following",
                          "validation_fit": self.selected.validation_fit,
                          "estimation_fit": self.selected.estimation_fit},
            "table": [asdict(row) for row in self.rows], "arx": self.arx.to_dict(),
            "controller": self.controller.to_dict(), "validation": self.validation.to_dict(),
            "route": self.route, "records": {"estimation": self.estimation, "validation": self.validation_record},
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Identification":
        return cls(
            rows=tuple(OrderRow(**row) for row in data["table"]), order=data["order"],
            closed_loop=decode_system(data["closed_loop"], "plant 'closed_loop'"),
            plant_discrete=decode_system(data["plant_discrete"], "plant 'plant_discrete'"),
            plant=decode_system(data["system"], "plant 'system'"), arx=ArxModel.from_dict(data["arx"]),
            controller=PDController.from_dict(data["controller"]),
            validation=SetpointFollowing.from_dict(data["validation"]), route=data["route"],
            estimation=data["records"]["estimation"], validation_record=data["records"]["validation"],
        )

    def format_table(self) -> str:
        """The order table in the layout of thesis Tables 4.1/4.2, with the selection."""
        lines = [f"{'order':>5}  {'est. fit %':>10}  {'val. fit %':>10}  {'G states':>8}  {'stable':>6}",
                 *(f"{r.order:>5}  {_percent(r.estimation_fit)}  {_percent(r.validation_fit)}  {r.plant_order:>8}  "
                   f"{'yes' if r.stable else 'no':>6}" for r in self.rows)]
        row = self.selected
        lines.append(f"selected: order {row.order} (best validation fit {row.validation_fit:.4f} %; "
                     f"estimation fit {row.estimation_fit:.4f} %)")
        return "\n".join(lines)


def _percent(fit: float | None) -> str:
    return f"{fit:>10.4f}" if fit is not None else f"{'unstable T':>10}"


def record_controller(record: Record) -> PDController:
    """The PD controller stored in a record's sidecar (field ``controller``)."""
    if "controller" not in record.metadata:
        raise ConfigError(f"experiment '{record.name}': its sidecar has no field 'controller'; "
                          "give the controller as kp,kd,fc")
    return PDController.from_dict(record.metadata["controller"], where=f"sidecar of '{record.name}', field 'controller'")


def identify(estimation: Record, validation: Record, orders="3:15", controller: PDController | None = None,
             *, route: str = "discrete") -> Identification:
    """Identify the plant from closed-loop records (thesis ch. 4), see the module docstring.

    Parameters
    ----------
    estimation, validation : Record
        Square-wave estimation and varying-square validation experiments.
    orders : str or iterable of int
        ARX orders, e.g. ``"3:15"``.
    controller : PDController, optional
        Default: the one in each record's sidecar.
    route : {"discrete", "thesis"}

    Returns
    -------
    Identification
    """
    if route not in ROUTES:
        raise ConfigError(f"'route': {route!r}; expected one of {', '.join(ROUTES)}")
    orders = order_range(orders)
    c_est = controller or record_controller(estimation)
    c_val = controller or record_controller(validation)
    sweep = arx_sweep(estimation.y, estimation.r, orders, 1, dt=estimation.dt, name=estimation.name,
                      labels=("y", "r"))
    results = {}
    for n in progress(orders, desc="orders", unit="order"):
        results[n] = _one_order(sweep[n], c_est, c_val, estimation, validation, route)
    candidates = [n for n in orders if results[n][0].validation_fit is not None]
    if not candidates:
        raise DesignError(f"experiment '{estimation.name}': every ARX closed loop of orders {orders[0]}..{orders[-1]} "
                          "is unstable, so none can be validated; check the records (r, y columns) and the orders")
    best = max(candidates, key=lambda n: results[n][0].validation_fit)
    row, plant_d, plant, follow = results[best]
    return Identification(tuple(results[n][0] for n in orders), best, sweep[best].model, plant_d, plant,
                          sweep[best], c_est, follow, route, estimation.name, validation.name)


def _one_order(model: ArxModel, c_est, c_val, estimation, validation, route):
    T = model.model
    if route == "discrete":
        recovery = indirect(T, c_est.discrete(estimation.dt))
        plant_d = recovery.system
        plant = d2c(plant_d, "zoh", negative_real="pair")
        pairs = plant.nstates - plant_d.nstates
    else:
        T_s = d2c(control.ss(T), "zoh", negative_real="pair")
        recovery = indirect(T_s, c_est.continuous())
        plant = recovery.system
        plant_d = control.c2d(plant, estimation.dt, "zoh")
        pairs = T_s.nstates - model.na
    follow, est_fit = None, None
    if is_stable(T):
        follow = setpoint_following(plant, c_val, validation)
        est_fit = compare(T, estimation).fit
    row = OrderRow(order=model.na, estimation_fit=est_fit, validation_fit=follow.fit if follow else None,
                   plant_order=int(plant.nstates), stable=is_stable(plant), nyquist_pairs=int(pairs),
                   residual=recovery.residual, loss=model.loss)
    return row, plant_d, plant, follow
