"""Closed-loop identification of a multi-channel plant: the indirect route (4.1) in matrix form,
set-point-following validation per output, and measures of the coupling between channels.

Indirect route. With the loop u = C (r - y), y = G u, the closed loop is T = G C (I + G C)^-1,
so I - T = (I + G C)^-1 and T (I - T)^-1 = G C: the plant is G = T (I - T)^-1 C^-1, the
matrix form of thesis eq. (4.1). It is computed on state-space realizations (positive
feedback of T around the identity, then the inverse of the biproper controller in series),
never on polynomial matrices. The controller's own dynamics cancel in the product; those
cancellations are exact in the mathematics and exact to rounding in the construction, so the
result is made minimal by SLICOT TB01PD on the equilibrated realization with an explicit
rank tolerance ``rtol`` relative to the scale of the blocks it decides on (not python-control's
``minreal`` default), and the reduction is kept only if it reproduces the unreduced system's
frequency response. Near-cancellations that an estimated T leaves (a plant zero close to a
controller pole) are information, not rounding, and stay; a model-order reduction (BSPA)
removes them where the design wants it. The result stores the check that proves it: the
closed loop rebuilt from G and C against T.

Validation (thesis sec. 4.3, per output): the recovered G, sampled by ZOH, in the loop with
the digital controller the experiment ran, driven by the validation record's set-points from
rest about its operating point; fit (4.3) for every output.

Coupling: the relative gain array Lambda(G) = G .* (G^-1)^T per frequency (Bristol; Skogestad
& Postlethwaite, *Multivariable Feedback Control*, sec. 3.4), Lambda = I for a decoupled
plant, and the gain ratio |G_ij| / |G_ii| of every off-diagonal element to the diagonal
element of the same output (row), i.e. how strongly input j moves output i relative to the
input meant for it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import control
import numpy as np
import slycot

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, freqresp, is_continuous, is_stable, sample_time
from ilcbase.progress import progress

from .arx import MimoArxModel, arx_mimo_sweep, order_range
from .closed_loop import _check_grid
from .controller import PDController
from .d2c import d2c
from .fit import fit_percent
from .mimo_pem import MimoOEModel, oe_mimo
from .mimo_record import MimoRecord

__all__ = ["MimoIndirectResult", "indirect_mimo", "MimoSetpointFollowing", "setpoint_following_mimo", "Coupling",
           "coupling", "MimoOrderRow", "MimoIdentification", "identify_mimo", "controller_system",
           "record_controllers"]

# Rank tolerance of the cancellation, relative to the equilibrated blocks' scale: far above the
# rounding of the construction (~1e-13 relative for the realizations here), far below any
# near-cancellation that an identified T carries (>= 1e-6), so only exact ones are removed.
_CANCEL_RTOL = 1e-9
# A reduction is kept only if its frequency response matches the unreduced one to this.
_MATCH_RTOL = 1e-6
MIMO_ROUTES = ("indirect", "direct")
_MODEL_KEY = {"indirect": "arx", "direct": "oe"}


def controller_system(controllers, dt: float) -> control.StateSpace:
    """The digital controller from error to command at sample time ``dt`` as one StateSpace.

    Parameters
    ----------
    controllers : sequence of PDController, or StateSpace / TransferFunction
        One PD controller (4.2) per channel (block diagonal, each discretized as it says), or
        one system: continuous (discretized by Tustin) or discrete with sample time ``dt``.
    dt : float
    """
    if not (isinstance(dt, (int, float)) and 0 < dt < math.inf):
        raise ConfigError(f"'dt': {dt!r}; expected a positive sample time in s")
    if isinstance(controllers, (control.StateSpace, control.TransferFunction)):
        K = as_statespace(controllers, "controller")
        if is_continuous(K):
            return control.c2d(K, dt, "tustin")
        if not math.isclose(sample_time(K), dt, rel_tol=1e-9):
            raise ModelError(f"'controller': discrete with dt = {sample_time(K)} s; expected dt = {dt} s or a "
                             "continuous controller")
        return K
    controllers = tuple(controllers) if isinstance(controllers, (list, tuple)) else (controllers,)
    if not controllers or not all(isinstance(c, PDController) for c in controllers):
        raise ConfigError("'controller': expected PDController objects (one per channel) or a python-control system")
    return control.append(*(control.ss(c.discrete(dt)) for c in controllers))


def record_controllers(record: MimoRecord):
    """The controller stored in a multi-channel record's sidecar: a tuple of PDController, or a system."""
    field = record.metadata.get("controller")
    where = f"sidecar of '{record.name}', field 'controller'"
    if field is None:
        raise ConfigError(f"experiment '{record.name}': its sidecar has no field 'controller'; give the controllers")
    if isinstance(field, Mapping) and field.get("type") == "lti":
        return decode_system(field.get("system"), where)
    if not isinstance(field, list) or len(field) != record.outputs:
        raise ConfigError(f"{where}: expected a list of {record.outputs} controller records (one per channel), "
                          f"got {field!r}")
    return tuple(PDController.from_dict(c, where=f"{where}[{j}]") for j, c in enumerate(field))


@dataclass(frozen=True, eq=False)
class MimoIndirectResult:
    """The plant recovered by G = T (I - T)^-1 C^-1.

    Attributes
    ----------
    system : StateSpace
        G, minimal, in the domain of T.
    order, order_before : int
        States of G and of T (I - T)^-1 C^-1 before the cancellation.
    residual : float
        max_w sigma_max(G C (I + G C)^-1 - T) / max_w sigma_max(T) over ``omega``.
    omega : ndarray
        Frequencies (rad/s) of the checks.
    rtol : float
        Rank tolerance of the cancellation that was used.
    """

    system: control.StateSpace
    order: int
    order_before: int
    residual: float
    omega: np.ndarray
    rtol: float

    def to_dict(self) -> dict[str, Any]:
        return {"system": encode_system(self.system), "order": self.order, "order_before": self.order_before,
                "residual": self.residual, "omega": self.omega.tolist(), "rtol": self.rtol}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MimoIndirectResult":
        return cls(decode_system(data["system"], "indirect 'system'"), data["order"], data["order_before"],
                   data["residual"], np.asarray(data["omega"], float), data["rtol"])


def indirect_mimo(T, C, *, rtol: float = _CANCEL_RTOL) -> MimoIndirectResult:
    """Plant from closed loop and controller, G = T (I - T)^-1 C^-1 (matrix form of (4.1)).

    Parameters
    ----------
    T : StateSpace or TransferFunction
        Closed loop from the p set-points to the p outputs; I - T(inf) must be invertible.
    C : StateSpace or TransferFunction
        Controller from the p errors to the m = p commands, in T's domain (for a discrete T
        the digital controller the experiment ran, see :func:`controller_system`), biproper:
        C(inf) invertible so that C^-1 is proper.
    rtol : float
        Relative rank tolerance of the cancellation (module docstring).

    Returns
    -------
    MimoIndirectResult
    """
    Ts, Cs = as_statespace(T, "T"), as_statespace(C, "C")
    p = Ts.noutputs
    if Ts.ninputs != p:
        raise ModelError(f"'T': {Ts.noutputs} outputs x {Ts.ninputs} inputs; expected a square closed loop "
                         "(one set-point per output)")
    if (Cs.ninputs, Cs.noutputs) != (p, p):
        raise ModelError(f"'C': {Cs.noutputs} outputs x {Cs.ninputs} inputs; expected {p} x {p} (one command per "
                         "error, so that C^-1 exists)")
    if is_continuous(Ts) != is_continuous(Cs) or not math.isclose(sample_time(Ts), sample_time(Cs), rel_tol=1e-9):
        raise ModelError(f"'C': sample time {sample_time(Cs)} s but 'T' has {sample_time(Ts)} s; expected the same "
                         "domain (for a discrete T use the digital controller the experiment ran)")
    if not (isinstance(rtol, float) and 0 < rtol < 1):
        raise ConfigError(f"'rtol': {rtol!r}; expected a relative tolerance in (0, 1)")
    d_t, d_c = np.asarray(Ts.D, float), np.asarray(Cs.D, float)
    if np.linalg.cond(np.eye(p) - d_t) > 1e12:
        raise ModelError("'T': I - T(inf) is singular, so T (I - T)^-1 is improper; expected T(inf) without "
                         "eigenvalue 1")
    if np.linalg.cond(d_c) > 1e12:
        raise ModelError("'C': C(inf) is singular, so C^-1 is improper; the indirect route needs a biproper "
                         "controller such as (4.2) on every channel")
    full = _positive_identity_feedback(Ts) * _inverse(Cs)
    omega = _check_grid(Ts, decades=4.0, points=300)
    G = _minimal(full, rtol, omega)
    residual = _closed_loop_residual(G, Cs, Ts, omega)
    return MimoIndirectResult(G, int(G.nstates), int(full.nstates), residual, omega, rtol)


def _positive_identity_feedback(T: control.StateSpace) -> control.StateSpace:
    """T (I - T)^-1 with T's order: w = e + y around T gives (A + B F C, B F, F C, F D), F = (I - D)^-1."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (T.A, T.B, T.C, T.D))
    F = np.linalg.inv(np.eye(D.shape[0]) - D)
    return control.ss(A + B @ F @ C, B @ F, F @ C, F @ D, T.dt)


def _inverse(C: control.StateSpace) -> control.StateSpace:
    A, B, Cc, D = (np.asarray(M, dtype=float) for M in (C.A, C.B, C.C, C.D))
    Dinv = np.linalg.inv(D)
    return control.ss(A - B @ Dinv @ Cc, B @ Dinv, -Dinv @ Cc, Dinv, C.dt)


def _minimal(sys: control.StateSpace, rtol: float, omega: np.ndarray) -> control.StateSpace:
    """Remove uncontrollable and unobservable states to the relative rank tolerance ``rtol``.

    TB01PD equilibrates (A, B, C) first (``equil='S'``, TB01ID), so its rank decisions compare
    each block with the scale of the equilibrated system; the reduction is kept only if its
    frequency response matches ``sys`` to _MATCH_RTOL on ``omega``.
    """
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    if n == 0:
        return sys
    A, B, C, D = (np.array(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    width = max(m, p)
    Bw, Cw = np.zeros((n, width)), np.zeros((width, n))
    Bw[:, :m], Cw[:p] = B, C
    Ar, Br, Cr, nr = slycot.tb01pd(n, m, p, A, Bw, Cw, job="M", equil="S", tol=rtol)
    if nr == n:
        return sys
    reduced = control.ss(Ar[:nr, :nr], Br[:nr, :m], Cr[:p, :nr], D, sys.dt)
    if _mismatch(reduced, sys, omega) > _MATCH_RTOL:
        return sys
    return reduced


def _mismatch(a, b, omega) -> float:
    ra, rb = freqresp(a, omega), freqresp(b, omega)
    error = np.linalg.norm(ra - rb, ord=2, axis=(1, 2))
    return float(np.max(error / np.maximum(np.linalg.norm(rb, ord=2, axis=(1, 2)), 1e-300)))


def _closed_loop_residual(G, C, T, omega) -> float:
    g, c, t = (freqresp(s, omega) for s in (G, C, T))
    gc = g @ c
    rebuilt = gc @ np.linalg.inv(np.eye(gc.shape[1]) + gc)
    error = np.linalg.norm(rebuilt - t, ord=2, axis=(1, 2))
    return float(np.max(error) / np.max(np.linalg.norm(t, ord=2, axis=(1, 2))))


@dataclass(frozen=True, eq=False)
class MimoSetpointFollowing:
    """Result of a set-point-following validation of a multi-channel plant.

    Attributes
    ----------
    fit : ndarray, shape (p,)
        (4.3) of the simulated against the measured output, per output, percent.
    yhat : ndarray, shape (n, p)
        Simulated outputs (absolute, record units).
    record : str
        Name of the validation record.
    y, r : ndarray, shape (n, p)
        Measured outputs and set-points of the record.
    dt : float
    """

    fit: np.ndarray
    yhat: np.ndarray
    record: str
    y: np.ndarray
    r: np.ndarray
    dt: float

    def to_dict(self) -> dict[str, Any]:
        return {"fit": self.fit.tolist(), "yhat": self.yhat.tolist(), "record": self.record, "y": self.y.tolist(),
                "r": self.r.tolist(), "dt": self.dt}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MimoSetpointFollowing":
        return cls(*(np.asarray(data[k], float) for k in ("fit", "yhat")), data["record"],
                   *(np.asarray(data[k], float) for k in ("y", "r")), float(data["dt"]))


def setpoint_following_mimo(G, controller, record: MimoRecord) -> MimoSetpointFollowing:
    """Simulate the loop of plant ``G`` and the digital controller on ``record``'s set-points
    (the arguments of :func:`~sysid.validation.setpoint_following`, matrix-valued).

    Parameters
    ----------
    G : StateSpace or TransferFunction
        The plant, p outputs x m inputs: continuous (sampled here by ZOH) or discrete at the
        record's dt.
    controller : sequence of PDController, system, or None
        As :func:`controller_system`; None takes the one in the record's sidecar
        (:func:`record_controllers`).
    record : MimoRecord
        The loop starts at rest at the record's operating point and follows its set-points.

    Returns
    -------
    MimoSetpointFollowing
    """
    Gs = as_statespace(G, "G")
    if (Gs.noutputs, Gs.ninputs) != (record.outputs, record.inputs):
        raise ModelError(f"'G': {Gs.noutputs} outputs x {Gs.ninputs} inputs; record '{record.name}' has "
                         f"{record.outputs} outputs and {record.inputs} commands")
    dt = record.dt
    if is_continuous(Gs):
        Gd = control.c2d(Gs, dt, "zoh")
    elif math.isclose(sample_time(Gs), dt, rel_tol=1e-9):
        Gd = Gs
    else:
        raise ModelError(f"'G': sample time {sample_time(Gs)} s; expected continuous or the record's dt = {dt} s")
    Cd = controller_system(record_controllers(record) if controller is None else controller, dt)
    loop = control.feedback(Gd * Cd, np.eye(record.outputs))
    y0, _ = record.operating_point()
    yhat = _simulate(loop, record.r - y0) + y0
    fits = np.array([fit_percent(record.y[:, i], yhat[:, i]) for i in range(record.outputs)])
    return MimoSetpointFollowing(fits, yhat, record.name, np.asarray(record.y, float), np.asarray(record.r, float),
                                 float(dt))


def _simulate(sys: control.StateSpace, u: np.ndarray) -> np.ndarray:
    """Output of a discrete system from rest, stepped in its own coordinates."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    x = np.zeros(A.shape[0])
    y = np.empty((u.shape[0], C.shape[0]))
    with np.errstate(over="ignore", invalid="ignore"):
        for k, uk in enumerate(u):
            y[k] = C @ x + D @ uk
            x = A @ x + B @ uk
    return y


@dataclass(frozen=True, eq=False)
class Coupling:
    """How strongly the channels of a square plant interact, per frequency.

    Attributes
    ----------
    omega : ndarray, shape (k,)
        Frequencies (rad/s).
    rga : ndarray, shape (k, p, p), complex
        Relative gain array Lambda(G(jw)) = G .* (G^-1)^T; rows sum to 1.
    ratio : ndarray, shape (k, p, p)
        |G_ij| / |G_ii|: gain from input j to output i relative to output i's own input
        (the diagonal is 1).
    """

    omega: np.ndarray
    rga: np.ndarray
    ratio: np.ndarray

    @property
    def ratio_db(self) -> np.ndarray:
        """:attr:`ratio` in dB."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.ratio)

    @property
    def rga_number(self) -> np.ndarray:
        """sum |Lambda - I| per frequency (0 for a decoupled plant; Skogestad & Postlethwaite sec. 3.4)."""
        eye = np.eye(self.rga.shape[1])
        return np.sum(np.abs(self.rga - eye), axis=(1, 2))

    def summary(self) -> dict[str, Any]:
        """Peak off-diagonal ratio per element (dB, at which frequency), RGA diagonal range, peak RGA number."""
        p = self.ratio.shape[1]
        peaks = {}
        for i in range(p):
            for j in range(p):
                if i != j:
                    k = int(np.argmax(self.ratio[:, i, j]))
                    peaks[f"G{i + 1}{j + 1}/G{i + 1}{i + 1}"] = {"peak_db": float(self.ratio_db[k, i, j]),
                                                               "at_rad_s": float(self.omega[k])}
        diagonal = np.abs(np.diagonal(self.rga, axis1=1, axis2=2))
        k = int(np.argmax(self.rga_number))
        return {"ratio": peaks, "rga_diagonal_abs": [float(diagonal.min()), float(diagonal.max())],
                "rga_number_peak": float(self.rga_number[k]), "rga_number_peak_at_rad_s": float(self.omega[k])}

    def to_dict(self) -> dict[str, Any]:
        return {"omega": self.omega.tolist(), "rga": encode_array(self.rga), "ratio": self.ratio.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Coupling":
        return cls(np.asarray(data["omega"], float), decode_array(data["rga"]), np.asarray(data["ratio"], float))


def coupling(G, omega=None) -> Coupling:
    """Relative gain array and off-diagonal-to-diagonal gain ratios of a square plant per frequency.

    Parameters
    ----------
    G : StateSpace or TransferFunction
        Square plant (continuous or discrete).
    omega : array_like, optional
        Frequencies (rad/s); default 200 points from 0.01 to 100 rad/s (below the Nyquist
        frequency of a discrete G).

    Returns
    -------
    Coupling
    """
    Gs = as_statespace(G, "G")
    if Gs.noutputs != Gs.ninputs or Gs.noutputs < 2:
        raise ModelError(f"'G': {Gs.noutputs} outputs x {Gs.ninputs} inputs; expected a square plant with at least "
                         "two channels")
    if omega is None:
        top = 100.0 if is_continuous(Gs) else min(100.0, 0.999 * math.pi / sample_time(Gs))
        omega = np.logspace(-2, math.log10(top), 200)
    omega = np.asarray(omega, dtype=float)
    F = freqresp(Gs, omega)
    diagonal = np.abs(np.diagonal(F, axis1=1, axis2=2))
    if np.any(diagonal == 0):
        raise ModelError("'G': a diagonal element has zero gain at some frequency; the ratios to it are undefined")
    try:
        inverse = np.linalg.inv(F)
    except np.linalg.LinAlgError:
        raise ModelError("'G': singular at some frequency of 'omega'; the relative gain array needs G^-1") from None
    return Coupling(omega, F * np.swapaxes(inverse, 1, 2), np.abs(F) / diagonal[:, :, None])


@dataclass(frozen=True)
class MimoOrderRow:
    """One row of the multi-channel order table.

    Attributes
    ----------
    order : int
        ARX order n (na = nb = n, nk = 1), matrix polynomials.
    estimation_fit : list of float or None
        (4.3) per output of T(z) simulated from the estimation record's set-points; None when
        T(z) is unstable.
    validation_fit : list of float or None
        (4.3) per output of set-point following with the recovered G(s) on the validation record.
    plant_order : int
        States of the continuous G(s).
    stable : bool
        Whether G(s) is stable (the arm's integrators make it marginally unstable at best).
    residual : float or None
        Relative error of G C (I + G C)^-1 against T, the check of the indirect route (None
        for the direct route, which forms T from G).
    """

    order: int
    estimation_fit: list | None
    validation_fit: list | None
    plant_order: int
    stable: bool
    residual: float | None

    @property
    def score(self) -> float | None:
        """Mean validation fit over the outputs (the selection criterion)."""
        return None if self.validation_fit is None else float(np.mean(self.validation_fit))


@dataclass(frozen=True, eq=False)
class MimoIdentification:
    """Result of multi-channel closed-loop identification.

    Attributes
    ----------
    rows : tuple of MimoOrderRow
    order : int
        Selected order (best mean validation fit).
    closed_loop : StateSpace
        The selected ARX closed loop T(z).
    plant_discrete, plant : StateSpace
        G(z) by the route and G(s) = d2c(G(z)) (inverse ZOH).
    arx : MimoArxModel or MimoOEModel
        The selected fit: the ARX closed loop (indirect route) or the OE plant (direct route).
    validation : MimoSetpointFollowing
    controller : dict or list
        The controller record of the estimation experiment.
    estimation, validation_record : str
        Record names.
    route : {"indirect", "direct"}
    """

    rows: tuple
    order: int
    closed_loop: control.StateSpace
    plant_discrete: control.StateSpace
    plant: control.StateSpace
    arx: MimoArxModel
    validation: MimoSetpointFollowing
    controller: Any
    estimation: str
    validation_record: str
    route: str = "indirect"

    @property
    def selected(self) -> MimoOrderRow:
        return next(row for row in self.rows if row.order == self.order)

    def to_dict(self) -> dict[str, Any]:
        return {"system": encode_system(self.plant), "plant_discrete": encode_system(self.plant_discrete),
                "closed_loop": encode_system(self.closed_loop), "order": self.order,
                "table": [asdict(row) for row in self.rows], _MODEL_KEY[self.route]: self.arx.to_dict(),
                "validation": self.validation.to_dict(), "controller": self.controller,
                "records": {"estimation": self.estimation, "validation": self.validation_record}, "route": self.route}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MimoIdentification":
        route = data.get("route", "indirect")
        model = (MimoArxModel if route == "indirect" else MimoOEModel).from_dict(data[_MODEL_KEY[route]])
        return cls(tuple(MimoOrderRow(**row) for row in data["table"]), data["order"],
                   *(decode_system(data[k], f"plant '{k}'") for k in ("closed_loop", "plant_discrete", "system")),
                   model, MimoSetpointFollowing.from_dict(data["validation"]),
                   data["controller"], data["records"]["estimation"], data["records"]["validation"], route)


def identify_mimo(estimation: MimoRecord, validation: MimoRecord, orders="1:6", controller=None, *,
                  route: str = "indirect", integrators=0) -> MimoIdentification:
    """Identify a multi-channel plant from closed-loop records (thesis ch. 4 in matrix form).

    Indirect route (default): for every order n, the multi-output ARX closed loop T(z)
    (na = nb = n, nk = 1) from the estimation record's set-points to its outputs, both taken
    about the record's operating point; G(z) = T (I - T)^-1 C(z)^-1 with the digital controller
    the experiment ran (:func:`indirect_mimo`). Direct route: for every order n, the MIMO OE
    plant from the measured commands to the outputs (:func:`sysid.oe_mimo`, nf = nb = n,
    nk = 1, with ``integrators``), which never divides by the sensitivity and so keeps the
    low frequencies where |S| << 1 (the indirect route needs T there to |S|). Both: G(s) by
    inverse ZOH (negative real poles become pairs at the Nyquist frequency, as in
    :func:`~sysid.identify.identify`); set-point following of G(s) on the validation record
    per output. The order with the best mean validation fit wins.

    Parameters
    ----------
    estimation, validation : MimoRecord
        Experiments exciting every channel (e.g. uncorrelated square waves on all joints)
        and a different one for validation.
    orders : str or iterable of int
    controller : sequence of PDController or system, optional
        Default: the one in each record's sidecar.
    route : {"indirect", "direct"}
    integrators : int, sequence or matrix of int
        Direct route: the known integrators K_ij of :func:`sysid.oe_mimo` (the arm:
        ``[[1, 0], [0, 1]]``, each joint integrates its own drive).

    Returns
    -------
    MimoIdentification
    """
    orders = order_range(orders)
    if route not in MIMO_ROUTES:
        raise ConfigError(f"'route': {route!r}; expected one of {', '.join(MIMO_ROUTES)}")
    for record in (estimation, validation):
        if record.outputs != record.inputs:
            raise ModelError(f"experiment '{record.name}': {record.outputs} outputs but {record.inputs} commands; the "
                             "closed-loop routes need one command per output")
    c_est = record_controllers(estimation) if controller is None else controller
    C = controller_system(c_est, estimation.dt)
    y0, u0 = estimation.operating_point()
    if route == "indirect":
        sweep = arx_mimo_sweep(estimation.y - y0, estimation.r - y0, orders, 1, dt=estimation.dt,
                               name=estimation.name, labels=("y", "r"))
        models = {n: sweep[n] for n in orders}
    else:
        # nb = nf: with nk = 1 no element then needs a pole at z = 0 in the row's common
        # denominator (a pure delay, which d2c cannot map back to continuous time)
        models = {n: oe_mimo(estimation.y - y0, estimation.u - u0, n, n, 1, integrators=integrators,
                             dt=estimation.dt, name=estimation.name) for n in orders}
    results = {n: _one_order(n, models[n], C, controller, estimation, validation, route)
               for n in progress(orders, desc="orders", unit="order")}
    candidates = [n for n in orders if results[n][0].score is not None]
    if not candidates:
        raise DesignError(f"experiment '{estimation.name}': every closed loop of orders {orders[0]}..{orders[-1]} "
                          f"({route} route) is unstable, so none can be validated; check the records and the orders")
    best = max(candidates, key=lambda n: results[n][0].score)
    row, closed, plant_d, plant, follow = results[best]
    record = estimation.metadata.get("controller") if controller is None else _controller_field(controller)
    return MimoIdentification(tuple(results[n][0] for n in orders), best, closed, plant_d, plant,
                              models[best], follow, record, estimation.name, validation.name, route)


def _controller_field(controller):
    if isinstance(controller, (control.StateSpace, control.TransferFunction)):
        return {"type": "lti", "system": encode_system(controller)}
    return [c.to_dict() for c in controller]


def _one_order(n, model, C, controller, estimation: MimoRecord, validation: MimoRecord, route):
    if route == "indirect":
        T = model.model
        recovery = indirect_mimo(T, C)
        plant_d, residual = recovery.system, recovery.residual
    else:
        plant_d, residual = model.model, None
        T = control.feedback(plant_d * C, np.eye(plant_d.noutputs))
    plant = d2c(plant_d, "zoh", negative_real="pair")
    follow, est_fit = None, None
    if is_stable(T):
        follow = setpoint_following_mimo(plant, controller, validation)
        y0, _ = estimation.operating_point()
        yhat = _simulate(T, estimation.r - y0)
        est_fit = [fit_percent(estimation.y[:, i] - y0[i], yhat[:, i]) for i in range(estimation.outputs)]
    row = MimoOrderRow(order=n, estimation_fit=est_fit,
                       validation_fit=None if follow is None else follow.fit.tolist(),
                       plant_order=int(plant.nstates), stable=is_stable(plant), residual=residual)
    return row, T, plant_d, plant, follow
