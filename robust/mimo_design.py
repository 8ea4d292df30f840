"""MIMO robust ILC design of a multi-joint machine: mu-synthesis of one n x n digital controller.

The decentralized design (:mod:`robust.decentralized`) makes one SISO controller per joint
and judges it afterwards on the coupled plant; here the controller is designed for the
coupled plant itself (issue 14, item 3):

1. The plant is T, the coupled machine with its inner digital loops closed (discrete at
   ``dt``, e.g. :func:`robust.inner_closed` of the identified 2x2 plant and the joints' PD
   loops): the same plant and the same uncertainty T (I + W2 Delta), Delta = diag(Delta_1,
   ..., Delta_n) (one multiplicative complex scalar per joint, thesis (5.10)), and the same
   full n x n performance block on W1 S as :func:`robust.coupled_mu`, so the mu peak of this
   design and that of the decentralized one for the coupled plant are the same figure.
2. The generalized plant (inputs [w_Delta; r; u], outputs [z_Delta; z_perf; e], e = r - y
   the controller's input) is::

       z_Delta = W2 u,   z_perf = W1 (r - T (u + w_Delta)),   e = r - T (u + w_Delta)

   whose lower LFT with K is the interconnection of :mod:`robust.decentralized` (Skogestad
   & Postlethwaite, *Multivariable Feedback Control*, 2nd ed., sec. 8.10). The weights are
   discretized by Tustin. D12 = [W2(-1) I; -W1(-1) T(-1)] has full column rank because W2 is
   biproper (w-plane image: its value at z = -1), and D21 = [-T(-1), I] full row rank, so no
   noise input is needed.
3. K by :func:`robust.musyn` (D-K iteration through the w-plane, exact on the unit circle),
   discrete at ``dt``. Unlike the SISO design (Youla parameter of thesis (5.3)), K is
   designed directly: the n x n plant has no scalar coprime factors, and the direct LFT is
   the interconnection whose mu is reported.
4. K reduced by balanced singular perturbation (:func:`robust.balanced_reduction`, unstable
   modes kept), lowest order first: the first order whose loop is stable and whose mu peak
   on the check grid stays within ``reduce_rtol`` of the full controller's is used, as
   :func:`robust.design_rilc` does for one joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, is_continuous, sample_time
from ilcbase.progress import get_logger

from ._realization import scaled
from .bilinear import tustin
from .decentralized import _coupled_blocks, _default_check_grid, _interconnection, _per_joint
from .dksyn import MusynResult, musyn
from .mussv import MussvResult, mussv
from .reduce import balanced_reduction
from .rilc import ReducedController
from .weights import check_weight

__all__ = ["MimoDesign", "mimo_rilc"]

_log = get_logger("mimo_design")
_DESIGN_POINTS = 60
_LOW = 1e-2          # rad/s, the low end of the default grids (as robust.coupled_mu's)
_DESIGN_TOP = 0.98   # the design grid ends below Nyquist (strict), the check grid at 0.999 x


@dataclass(frozen=True, eq=False)
class MimoDesign:
    """A MIMO robust ILC controller for the coupled plant, with the evidence for its mu.

    Attributes
    ----------
    controller : StateSpace
        The n x n controller to use (input e = r - y, output the joints' commands to the inner
        loops), discrete at ``dt``: the reduced one when an order qualified, else ``full``.
    full : StateSpace
        The D-K iteration's controller (in TB01ID-scaled coordinates).
    plant : StateSpace
        T, the coupled plant with its inner loops closed (discrete), as designed for.
    W1, W2 : tuple of LTI
        The continuous weights per joint, as given.
    dt : float
    synthesis : MusynResult
        The D-K iteration (history, mu on its design and check grids).
    mu, mu_full : MussvResult
        mu of the interconnection (module notes) with ``controller`` / ``full`` on the check grid.
    reductions : tuple of ReducedController
        Every order tried (``peak`` is the mu peak), lowest first.
    reduced_order : int or None
        Order of ``controller`` when it is a reduction.
    reduce_rtol : float
    loop_radius : float
        Largest |z| of the closed loop of T and ``controller`` (< 1: stable).
    """

    controller: control.StateSpace
    full: control.StateSpace
    plant: control.StateSpace
    W1: tuple
    W2: tuple
    dt: float
    synthesis: MusynResult
    mu: MussvResult
    mu_full: MussvResult
    reductions: tuple
    reduced_order: int | None
    reduce_rtol: float
    loop_radius: float

    @property
    def mu_peak(self) -> float:
        """mu peak of the controller to use on the check grid (robust performance when < 1)."""
        return float(self.mu.peak)

    @property
    def mu_peak_full(self) -> float:
        return float(self.mu_full.peak)

    @property
    def order(self) -> int:
        """States of the controller to use."""
        return int(self.controller.nstates)

    @property
    def rp_achieved(self) -> bool:
        return self.mu_peak < 1.0

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        return {
            **{name: encode_system(getattr(self, name)) for name in ("controller", "full", "plant")},
            "W1": [encode_system(w) for w in self.W1], "W2": [encode_system(w) for w in self.W2],
            "dt": self.dt, "synthesis": self.synthesis.to_dict(), "mu": self.mu.to_dict(),
            "mu_full": self.mu_full.to_dict(), "reductions": [r.to_dict() for r in self.reductions],
            "reduced_order": self.reduced_order, "reduce_rtol": self.reduce_rtol, "loop_radius": self.loop_radius,
        }

    @classmethod
    def from_dict(cls, record: dict) -> "MimoDesign":
        systems = {name: decode_system(record[name], f"MIMO design '{name}'")
                   for name in ("controller", "full", "plant")}
        weights = {name: tuple(decode_system(w, f"MIMO design '{name}'") for w in record[name])
                   for name in ("W1", "W2")}
        return cls(
            **systems, **weights, dt=float(record["dt"]), synthesis=MusynResult.from_dict(record["synthesis"]),
            mu=MussvResult.from_dict(record["mu"]), mu_full=MussvResult.from_dict(record["mu_full"]),
            reductions=tuple(ReducedController.from_dict(r) for r in record["reductions"]),
            reduced_order=record["reduced_order"], reduce_rtol=float(record["reduce_rtol"]),
            loop_radius=float(record["loop_radius"]),
        )


def mimo_rilc(
    T,
    W1,
    W2,
    *,
    dt: float,
    omega=None,
    omega_check=None,
    max_iterations: int = 12,
    max_reduced_order: int = 12,
    reduce_rtol: float = 0.02,
    callback=None,
    **musyn_options,
) -> MimoDesign:
    """MIMO robust ILC controller for the coupled plant T by mu-synthesis (module notes).

    Parameters
    ----------
    T : StateSpace or TransferFunction
        Square plant with its inner loops closed, discrete at ``dt`` (e.g. :func:`robust.inner_closed`).
    W1, W2 : TransferFunction or StateSpace, or sequences with one per joint
        Continuous SISO weights: the ILC filter weighting S, and the multiplicative
        uncertainty weight of each joint (5.10). Discretized by Tustin.
    dt : float
        Sample time of the digital loop (the rig: 0.004 s).
    omega : array_like, optional
        Design grid of the D-K iteration (rad/s, below pi/dt); default 60 points from
        1e-2 rad/s to 0.98 pi/dt.
    omega_check : array_like, optional
        Grid of every reported mu (up to pi/dt); default that of :func:`robust.coupled_mu`
        (400 points from 1e-2 rad/s to 0.999 pi/dt), so the peaks compare.
    max_iterations : int
        Cap on the D-K iterations.
    max_reduced_order : int
        Highest order the BSPA reduction tries.
    reduce_rtol : float
        The reduced controller's mu peak may exceed the full controller's by this fraction.
    callback : callable, optional
        Called with each :class:`robust.DKIteration`.
    **musyn_options
        Passed to :func:`robust.musyn` (``dfit_order``, ``max_dfit_order``, ``target``, ...).

    Returns
    -------
    MimoDesign
        Returned also when robust performance is not achieved (``rp_achieved`` False).

    Raises
    ------
    ModelError
        If T is not square and discrete at ``dt``, a weight is not a stable proper SISO system,
        or no controller (full or reduced) stabilizes the loop.
    ConfigError
        If ``dt``, a grid or a reduction option is invalid.
    """
    dt = _check_dt(dt)
    T = _check_plant(T, dt)
    n = T.noutputs
    W1s, W2s = (tuple(check_weight(W, f"{name}[{i}]") for i, W in enumerate(_per_joint(Ws, n, name)))
                for Ws, name in ((W1, "W1"), (W2, "W2")))
    _check_reduction(max_reduced_order, reduce_rtol)
    nyquist = np.pi / dt
    omega = np.logspace(np.log10(_LOW), np.log10(_DESIGN_TOP * nyquist), _DESIGN_POINTS) if omega is None else omega
    omega_check = _default_check_grid(dt) if omega_check is None else np.asarray(omega_check, float)
    P = mimo_generalized_plant(T, W1s, W2s, dt)
    synthesis = musyn(P, n, n, _coupled_blocks(n), omega, omega_check=omega_check,
                      max_iterations=max_iterations, callback=callback, **musyn_options)
    # SB10AD's own coordinates can be scaled over many decades (robust.bilinear's notes), which
    # the reductions and the export would inherit
    full = scaled(synthesis.controller)
    evaluate = _Evaluator(T, W1s, W2s, dt, synthesis.omega_check)
    mu_full = evaluate(full)
    if mu_full is None:
        raise DesignError(f"the D-K iteration's controller (order {full.nstates}) does not stabilize the loop of "
                          f"'T' (largest |z| {evaluate.radius(full):.6g}); numerical trouble in the K-step")
    reductions, chosen = _reduce(full, evaluate, mu_full.peak, max_reduced_order, reduce_rtol)
    controller, mu = (full, mu_full) if chosen is None else chosen
    _log.info("MIMO design: full order %d, mu %.6g; controller used: order %d, mu %.6g",
              full.nstates, mu_full.peak, controller.nstates, mu.peak)
    return MimoDesign(
        controller=controller, full=full, plant=T, W1=W1s, W2=W2s, dt=dt, synthesis=synthesis, mu=mu,
        mu_full=mu_full, reductions=tuple(reductions), reduced_order=None if chosen is None else controller.nstates,
        reduce_rtol=float(reduce_rtol), loop_radius=evaluate.radius(controller),
    )


def mimo_generalized_plant(T, W1, W2, dt: float) -> control.StateSpace:
    """P of the module notes (step 2): inputs [w_Delta; r; u], outputs [z_Delta; z_perf; e].

    W1, W2: sequences of n continuous SISO weights (Tustin at ``dt``).
    """
    n = T.noutputs
    A, B, C, D = (np.asarray(M, float) for M in (T.A, T.B, T.C, T.D))
    eye, zero = np.eye(n), np.zeros((n, n))
    # T sees v = u + w_Delta; the three output groups before weighting are u, e, e
    core = control.ss(A, np.hstack([B, np.zeros_like(B), B]), np.vstack([np.zeros_like(C), -C, -C]),
                      np.block([[zero, zero, eye], [-D, eye, -D], [-D, eye, -D]]), dt)
    weights = [tustin(W, dt, name="W2") for W in W2] + [tustin(W, dt, name="W1") for W in W1]
    return control.append(*weights, control.ss([], [], [], eye, dt)) * core


class _Evaluator:
    """Stability of the loop of T with a controller, and the mu of its interconnection."""

    def __init__(self, T, W1, W2, dt, omega):
        self.T, self.W1, self.W2, self.dt, self.omega = T, W1, W2, dt, omega
        self.blocks = _coupled_blocks(T.noutputs)

    def radius(self, K) -> float:
        loop = control.feedback(self.T * K, np.eye(self.T.noutputs))
        return float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A, float))))) if loop.nstates else 0.0

    def __call__(self, K) -> MussvResult | None:
        """mu on the check grid, or None when K does not stabilize the loop."""
        if not self.radius(K) < 1.0:
            return None
        return mussv(_interconnection(self.T, K, self.W1, self.W2, self.dt, self.omega), self.blocks, self.omega)


def _reduce(full, evaluate, full_peak, max_order, rtol):
    """BSPA of the full controller, lowest order first; the first stable order within ``rtol`` wins."""
    tried, chosen = [], None
    unstable = int(np.sum(np.abs(np.linalg.eigvals(np.asarray(full.A, float))) >= 1.0)) if full.nstates else 0
    for order in range(max(unstable, 1), min(max_order, full.nstates - 1) + 1):
        try:
            reduction = balanced_reduction(full, order, "spa")
        except (ModelError, DesignError) as exc:
            _log.info("order %d: no reduction (%s)", order, exc)
            continue
        mu = evaluate(reduction.system)
        tried.append(ReducedController(order, mu is not None, None if mu is None else float(mu.peak),
                                       None if mu is None else float(mu.peak_frequency), float(reduction.error)))
        if mu is not None and mu.peak <= full_peak * (1.0 + rtol):
            chosen = (reduction.system, mu)
            break
    return tried, chosen


def _check_dt(dt) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt': expected a positive sample time in seconds, got {dt!r}")
    return float(dt)


def _check_plant(T, dt) -> control.StateSpace:
    T = as_statespace(T, "T")
    if T.ninputs != T.noutputs or T.ninputs < 2:
        raise ModelError(f"'T': {T.noutputs} x {T.ninputs}; expected a square plant of at least 2 joints "
                         "(one joint: robust.design_rilc)")
    if T.nstates and (is_continuous(T) or not np.isclose(sample_time(T), dt, rtol=1e-9)):
        raise ModelError(f"'T': expected the plant with its inner loops closed, discrete at dt = {dt} s "
                         f"(robust.inner_closed), got dt = {T.dt}")
    if T.nstates and np.max(np.abs(np.linalg.eigvals(np.asarray(T.A, float)))) >= 1.0:
        raise ModelError("'T' is not stable: close the inner position loops first (robust.inner_closed); the "
                         "uncertainty T (I + W2 Delta) is relative to a stable plant")
    return control.ss(T.A, T.B, T.C, T.D, dt)


def _check_reduction(max_reduced_order, reduce_rtol) -> None:
    if isinstance(max_reduced_order, bool) or not isinstance(max_reduced_order, (int, np.integer)) \
            or max_reduced_order < 0:
        raise ConfigError(f"'max_reduced_order': expected a nonnegative integer, got {max_reduced_order!r}")
    if not (isinstance(reduce_rtol, (int, float)) and 0 <= reduce_rtol < 1):
        raise ConfigError(f"'reduce_rtol': expected a fraction in [0, 1), got {reduce_rtol!r}")
