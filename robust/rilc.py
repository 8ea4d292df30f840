"""The robust ILC controller of the thesis (ch. 5): mu-synthesis of the Youla parameter.

Design steps (thesis sec. 5.3-5.5):

1. coprime factors of the nominal plant, Gn = N1 / N2, N1 X + N2 Y = 1 (steps 1-3);
2. the generalized plant M_Q of (5.8), whose lower LFT with Q is M1 of (5.5);
3. Q by D-K iteration on M_Q with the blocks (Delta, performance), two complex scalars,
   minimizing sup_w mu(M1) = || |W1 S| + |W2 T| ||_inf (5.7);
4. C = (X + N2 Q) / (Y - N1 Q) (5.3), internal stability and the robust performance
   condition (5.1) checked on a dense grid;
5. C reduced by balanced singular perturbation (BSPA, (4.9)) to the lowest order whose
   robust performance peak stays within ``reduce_rtol`` of the full controller's.

When the loop has a filter F (sec. 5.6, the 10 rad/s low-pass), the design is made for the
loop it closes, L = C F Gn: the factors are those of F Gn, and the uncertainty
(1 + Delta W2) multiplies Gn, which is the same as multiplying F Gn.

With a sample time ``dt`` the design is made for the digital loop the rig runs: the same
steps on the ZOH plant G_d(z) (the DAC holds the command, the encoder samples the output),
with the weights and the filter discretized by Tustin (a filter runs digitally beside the
controller). M_Q (5.8) is then discrete, :func:`robust.musyn` solves it through the bilinear
w-plane map (exact on the unit circle; see :mod:`robust.dksyn` for why this map rather than
SLICOT's discrete SB10DD), and C(z), its BSPA reductions and every robust performance peak
are discrete, judged on the unit circle up to the Nyquist frequency pi/dt. The controller
returned is the one to export: ``ilc export`` writes it without a second discretization.
Because W1 and W2 are discretized by Tustin, their w-plane images are the continuous
weights themselves, and the default grids are the images of the continuous design's grids
for the w-plane plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, check_siso, freqresp, is_continuous, poles, sample_time
from ilcbase.progress import get_logger

from .bilinear import tustin, w_plane, z_frequency
from .coprime import coprime_factors
from .dksyn import MusynResult, musyn
from .performance import RobustPerformance, robust_performance, robust_performance_peak
from .reduce import balanced_reduction
from .sampled import zoh
from .weights import check_weight
from .youla import generalized_plant, youla_controller

__all__ = ["ReducedController", "RilcDesign", "design_rilc"]

_log = get_logger("rilc")
_BLOCKS = [[1, 1], [1, 1]]          # Delta (from W2 T) and the performance block (W1 S)
_NOISY_BLOCKS = [[1, 1], [2, 1]]    # the performance block also closes the sensor-noise input
# Auto sensor noise: added when |F Gn(j inf)| < 1e-6 x its peak (numerically strictly proper),
# with weight 1e-4 x the peak (the thesis plants (4.10), (4.11) have |D| / peak = 7.5e-5 and
# 1.6e-4 and need none).
_STRICTLY_PROPER, _NOISE_FRACTION = 1e-6, 1e-4
_DESIGN_PER_DECADE, _CHECK_PER_DECADE = 40, 400
_DECADES_BELOW, _DECADES_ABOVE = 3.0, 2.0
_AXIS_RTOL = 1e-9   # a pole this close (relative) to the imaginary axis / unit circle is on it


@dataclass(frozen=True)
class ReducedController:
    """One order tried in the BSPA reduction of the full controller.

    Attributes
    ----------
    order : int
    stabilizing : bool
        False when the reduced controller does not stabilize the nominal loop.
    peak, peak_frequency : float or None
        Robust performance peak || |W1 S| + |W2 T| ||_inf on the check grid and where
        (None when not stabilizing).
    error : float
        H-infinity error of the reduction, max_w |C - C_r|, on the reduction's grid.
    """

    order: int
    stabilizing: bool
    peak: float | None
    peak_frequency: float | None
    error: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, record: dict) -> "ReducedController":
        return cls(**record)


@dataclass(frozen=True)
class RilcDesign:
    """A robust ILC controller with its design record and the checks that qualify it.

    Attributes
    ----------
    controller : StateSpace
        The controller to use: the reduced one when an order qualified, else ``full``;
        discrete with sample time ``dt`` for a digital design.
    full : StateSpace
        C(Q) of (5.3) for the D-K iteration's Q.
    Q : StateSpace
        The Youla parameter from the D-K iteration.
    plant, W1, W2 : StateSpace or TransferFunction
        Nominal plant Gn and the weights, as given (continuous).
    filter : StateSpace, TransferFunction or None
        A filter in the loop (L = C F Gn), or None.
    synthesis : MusynResult
        The D-K iteration on M_Q (history per iteration, mu on design and check grids).
    performance : RobustPerformance
        Robust performance (5.1) of ``controller`` on the check grid.
    performance_full : RobustPerformance
        The same for ``full``.
    reductions : tuple of ReducedController
        Every order tried, lowest first.
    reduced_order : int or None
        Order of ``controller`` when it is a reduction, else None.
    reduce_rtol : float
        Accepted relative increase of the peak by the reduction.
    noise_weight : float
        Weight of the sensor-noise input added to M_Q (0 when none was needed).
    dt : float or None
        Sample time of the digital design (controller, performance on the unit circle with
        the ZOH plant and Tustin weights), or None for a continuous design.
    """

    controller: control.StateSpace
    full: control.StateSpace
    Q: control.StateSpace
    plant: control.LTI
    W1: control.LTI
    W2: control.LTI
    filter: control.LTI | None
    synthesis: MusynResult
    performance: RobustPerformance
    performance_full: RobustPerformance
    reductions: tuple
    reduced_order: int | None
    reduce_rtol: float
    noise_weight: float
    dt: float | None = None

    @property
    def mu_peak(self) -> float:
        """Robust performance peak of the controller to use, on the check grid."""
        return self.performance.peak

    @property
    def mu_peak_full(self) -> float:
        return self.performance_full.peak

    @property
    def rp_achieved(self) -> bool:
        """Robust performance condition (5.1) holds for the controller to use (peak < 1)."""
        return self.performance.holds

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        systems = {name: encode_system(getattr(self, name)) for name in ("controller", "full", "Q", "plant", "W1", "W2")}
        return {
            **systems,
            "filter": None if self.filter is None else encode_system(self.filter),
            "synthesis": self.synthesis.to_dict(),
            "performance": self.performance.to_dict(),
            "performance_full": self.performance_full.to_dict(),
            "reductions": [r.to_dict() for r in self.reductions],
            "reduced_order": self.reduced_order,
            "reduce_rtol": self.reduce_rtol,
            "noise_weight": self.noise_weight,
            "dt": self.dt,
        }

    @classmethod
    def from_dict(cls, record: dict) -> "RilcDesign":
        systems = {name: decode_system(record[name], f"design '{name}'")
                   for name in ("controller", "full", "Q", "plant", "W1", "W2")}
        return cls(
            **systems,
            filter=None if record["filter"] is None else decode_system(record["filter"], "design 'filter'"),
            synthesis=MusynResult.from_dict(record["synthesis"]),
            performance=RobustPerformance.from_dict(record["performance"]),
            performance_full=RobustPerformance.from_dict(record["performance_full"]),
            reductions=tuple(ReducedController.from_dict(r) for r in record["reductions"]),
            reduced_order=record["reduced_order"],
            reduce_rtol=float(record["reduce_rtol"]),
            noise_weight=float(record["noise_weight"]),
            dt=None if record.get("dt") is None else float(record["dt"]),
        )

    def loop_systems(self):
        """(plant, W1, W2, filter) as the design saw them: as given for a continuous design;
        ZOH plant and Tustin weights and filter at ``dt`` for a digital one."""
        return _design_systems(self.plant, self.W1, self.W2, self.filter, self.dt)


def design_rilc(
    Gn,
    W1,
    W2,
    *,
    dt: float | None = None,
    filter=None,
    noise_weight="auto",
    omega=None,
    omega_check=None,
    max_iterations: int = 12,
    max_reduced_order: int = 6,
    reduce_rtol: float = 0.02,
    callback=None,
    **musyn_options,
) -> RilcDesign:
    """Robust ILC controller for Gn with weights W1, W2 by mu-synthesis (thesis ch. 5).

    Parameters
    ----------
    Gn : TransferFunction or StateSpace
        Continuous nominal plant, SISO (e.g. the reduced model (4.11)); for a digital design
        it may also be the sampled plant itself (discrete with sample time ``dt``).
    W1 : TransferFunction or StateSpace
        The ILC filter of V_{k+1} = W1 (V_k + U_k), weighting the sensitivity in (5.1).
    W2 : TransferFunction or StateSpace
        Multiplicative uncertainty weight, G = (1 + Delta W2) Gn (5.10).
    dt : float, optional
        Sample time of the digital loop (the rig: 0.004 s): the design is made on the ZOH
        plant with Tustin weights and returns a discrete controller with this sample time
        (see the module notes). None (default): a continuous design.
    filter : TransferFunction or StateSpace, optional
        A filter in the loop, L = C F Gn; the design accounts for it (run digitally, by
        Tustin, in a digital design).
    noise_weight : float, None or "auto"
        Weight of a sensor-noise input added to the measurement of M_Q, the usual remedy
        when F Gn is strictly proper (then D21 of M_Q is zero and H-infinity synthesis is
        singular, assumption A2); the performance block then also closes that input.
        "auto": 1e-4 x the peak of |F Gn| on the design grid when |F Gn| at the end of the
        frequency axis (s = j inf, or z = -1 for a digital design) is below 1e-6 x that
        peak, else none (the thesis plants need none). The reported peaks are those of (5.1)
        without the noise.
    omega : array_like, optional
        Design grid of the D-K iteration (rad/s; below pi/dt for a digital design); default
        40 points per decade from 3 decades below the slowest to 2 decades above the fastest
        pole or zero of Gn, W1, W2 (and F) (of their w-plane images for a digital design,
        mapped to the unit circle).
    omega_check : array_like, optional
        Dense grid of every reported peak; default 400 points per decade over the same
        range (a digital design's ends at the Nyquist frequency).
    max_iterations : int
        Cap on the D-K iterations.
    max_reduced_order : int
        Highest order the BSPA reduction tries.
    reduce_rtol : float
        The reduced controller's peak may exceed the full controller's by this fraction.
    callback : callable, optional
        Called with each :class:`robust.dksyn.DKIteration` (progress reports).
    **musyn_options
        Passed to :func:`robust.musyn` (``dfit_order``, ``max_dfit_order``, ``hinf_rtol``,
        ``stall_rtol``, ``patience``, ``target``, ...).

    Returns
    -------
    RilcDesign
        Returned also when robust performance is not achieved (``rp_achieved`` False).
    """
    dt = _check_dt(dt)
    Gn, W1, W2, F = _check_systems(Gn, W1, W2, filter, dt)
    G, V1, V2, Fd = _design_systems(Gn, W1, W2, F, dt)
    loop_plant = G if Fd is None else as_statespace(Fd, "filter") * as_statespace(G, "Gn")
    omega, omega_check = _grids(omega, omega_check, dt, G, V1, V2, Fd)
    _check_reduction(max_reduced_order, reduce_rtol)
    factors = coprime_factors(loop_plant)
    MQ = generalized_plant(factors, V1, V2)
    noise = _noise_weight(noise_weight, MQ, loop_plant, omega)
    blocks = _BLOCKS if noise == 0.0 else _NOISY_BLOCKS
    synthesis = musyn(_with_noise(MQ, noise), 1, 1, blocks, omega, omega_check=omega_check,
                      max_iterations=max_iterations, callback=callback, **musyn_options)
    full = youla_controller(factors, synthesis.controller)
    performance_full = robust_performance(full, G, V1, V2, omega_check, filter=Fd)
    reductions, chosen = _reduce(full, G, V1, V2, Fd, omega_check, performance_full.peak,
                                 max_reduced_order, reduce_rtol)
    controller, performance = (full, performance_full) if chosen is None else chosen
    _log.info("full controller order %d: peak %.6g; controller used: order %d, peak %.6g",
              full.nstates, performance_full.peak, controller.nstates, performance.peak)
    return RilcDesign(
        controller=controller, full=full, Q=synthesis.controller, plant=Gn, W1=W1, W2=W2, filter=F,
        synthesis=synthesis, performance=performance, performance_full=performance_full,
        reductions=tuple(reductions), reduced_order=None if chosen is None else controller.nstates,
        reduce_rtol=float(reduce_rtol), noise_weight=noise, dt=dt,
    )


def _check_dt(dt):
    if dt is None:
        return None
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt': expected a positive sample time in seconds (or None for a continuous design), "
                          f"got {dt!r}")
    return float(dt)


def _check_systems(Gn, W1, W2, filter, dt):
    Gn = check_siso(Gn, "Gn")
    if not is_continuous(Gn) and poles(Gn).size:
        if dt is None:
            raise ModelError(f"'Gn': the robust ILC design works in continuous time unless a sample time is given; "
                             f"got a discrete plant (dt={Gn.dt}): pass dt={Gn.dt} to design for the digital loop "
                             "(Gn is then the sampled plant), or convert it (sysid.d2c)")
        if not np.isclose(sample_time(Gn), dt, rtol=1e-12, atol=0):
            raise ModelError(f"'Gn' is discrete with dt={Gn.dt}, but the design asks for dt={dt}")
    _check_axis_poles(Gn)
    W1, W2 = check_weight(W1, "W1"), check_weight(W2, "W2")
    F = None if filter is None else check_weight(filter, "filter")
    for name, sys in (("W1", W1), ("W2", W2), ("filter", F)):
        # a static gain (no poles) fits any time base
        if sys is not None and poles(sys).size and not is_continuous(sys):
            raise ModelError(f"'{name}': expected a continuous-time system (the design discretizes it), "
                             f"got dt={sys.dt}")
    return Gn, W1, W2, F


def _check_axis_poles(Gn) -> None:
    """A pole on the stability boundary has no coprime factorization with a stable inverse
    margin; H-infinity synthesis then fails with a misleading rank message, so name it here."""
    p = poles(Gn)
    if not p.size:
        return
    if is_continuous(Gn):
        on = p[np.abs(p.real) <= _AXIS_RTOL * np.maximum(1.0, np.abs(p))]
        where, example, var = "on the imaginary axis", "s + 1e-4 instead of s", "s"
    else:
        on = p[np.abs(np.abs(p) - 1.0) <= _AXIS_RTOL]
        where, example, var = "on the unit circle", "z - 0.9999 instead of z - 1", "z"
    if on.size:
        pole = on[np.argmin(np.abs(on))]
        real = 0.0 if var == "s" else pole.real
        at = f"{real:.6g}" if pole.imag == 0 else f"{real:.6g} +/- {abs(pole.imag):.6g}j"
        raise ModelError(
            f"'Gn' has a pole at {var} = {at} {where} (an integrator or an undamped mode); the robust ILC "
            "design (5.3)-(5.8) needs a plant without poles on the stability boundary, whose uncertainty "
            "(5.10) is relative to a finite gain. Remedy: move the pole slightly into the stable region "
            f"(e.g. {example}), or design for the plant with its inner position loop closed"
        )


def _design_systems(Gn, W1, W2, F, dt):
    """The plant, weights and filter in the design's time base."""
    if dt is None:
        return Gn, W1, W2, F
    discrete = [None if W is None else tustin(W, dt, name=name) for W, name in ((W1, "W1"), (W2, "W2"), (F, "filter"))]
    return (zoh(Gn, dt, name="Gn"), *discrete)


def _grids(omega, omega_check, dt, *systems):
    """Default or checked design and check grids; a digital design's are the unit-circle
    images of log grids over its systems' w-plane images."""
    given = {"omega": omega, "omega_check": omega_check}
    nyquist = np.pi / dt if dt else np.inf
    for name, grid in given.items():
        if grid is not None:
            given[name] = _check_grid(grid, name, nyquist, strict=name == "omega")
    if given["omega"] is not None and given["omega_check"] is not None:
        return given["omega"], given["omega_check"]
    images = [s if s is None or not dt else w_plane(s) for s in systems]
    low, high = _corner_decades(images)
    decades = high - low
    default = {"omega": np.logspace(low, high, int(np.ceil(_DESIGN_PER_DECADE * decades)) + 1),
               "omega_check": np.logspace(low, high, int(np.ceil(_CHECK_PER_DECADE * decades)) + 1)}
    if dt:
        default = {name: z_frequency(grid, dt) for name, grid in default.items()}
        default["omega_check"] = np.append(default["omega_check"], nyquist)
    return tuple(default[name] if given[name] is None else given[name] for name in ("omega", "omega_check"))


def _corner_decades(systems):
    corners = []
    for sys in systems:
        if sys is None:
            continue
        roots = np.concatenate([poles(sys), np.asarray(control.zeros(sys), dtype=complex).ravel()])
        size = np.abs(roots[np.isfinite(roots)])
        corners.extend(size[size > 0].tolist())
    corners = corners or [1.0]
    return np.log10(min(corners)) - _DECADES_BELOW, np.log10(max(corners)) + _DECADES_ABOVE


def _check_grid(grid, name, nyquist, strict) -> np.ndarray:
    try:
        grid = np.asarray(grid, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"'{name}': expected an array of frequencies (rad/s), got {grid!r}") from None
    if grid.ndim != 1 or grid.size < 8 or not np.all(np.isfinite(grid)) or np.any(grid <= 0) \
            or np.any(np.diff(grid) <= 0):
        raise ConfigError(f"'{name}': expected at least 8 increasing, positive, finite frequencies (rad/s), "
                          f"got {grid.size} values" + (" with NaN or inf" if not np.all(np.isfinite(grid)) else ""))
    if grid[-1] > nyquist or (strict and grid[-1] == nyquist):
        raise ConfigError(f"'{name}': a digital design's frequencies lie {'below' if strict else 'up to'} the "
                          f"Nyquist frequency {nyquist:.6g} rad/s; the grid ends at {grid[-1]:.6g}")
    return grid


def _noise_weight(spec, MQ, loop_plant, omega) -> float:
    peak = float(np.max(np.abs(freqresp(loop_plant, omega)[:, 0, 0])))
    if spec == "auto":
        dt = sample_time(loop_plant)
        # the response at the end of the frequency axis: s = j inf (D), or z = -1 (the
        # w-plane image's D, what the K-step sees)
        end = as_statespace(loop_plant, "Gn").D[0, 0] if not dt else freqresp(loop_plant, [np.pi / dt])[0, 0, 0]
        return 0.0 if abs(end) >= _STRICTLY_PROPER * peak else _NOISE_FRACTION * peak
    if spec is None:
        return 0.0
    if isinstance(spec, bool) or not isinstance(spec, (int, float)) or not (np.isfinite(spec) and spec >= 0):
        raise ConfigError(f"'noise_weight': expected a nonnegative number, None or 'auto', got {spec!r}")
    return float(spec)


def _with_noise(MQ, noise) -> control.StateSpace:
    """M_Q with a third disturbance input n entering the measurement as noise * n."""
    if noise == 0.0:
        return MQ
    B = np.hstack([MQ.B[:, :2], np.zeros((MQ.nstates, 1)), MQ.B[:, 2:]])
    D = np.hstack([MQ.D[:, :2], np.array([[0.0], [0.0], [noise]]), MQ.D[:, 2:]])
    return control.ss(MQ.A, B, MQ.C, D, MQ.dt)


def _check_reduction(max_reduced_order, reduce_rtol) -> None:
    if isinstance(max_reduced_order, bool) or not isinstance(max_reduced_order, (int, np.integer)) \
            or max_reduced_order < 0:
        raise ConfigError(f"'max_reduced_order': expected a nonnegative integer, got {max_reduced_order!r}")
    if not (isinstance(reduce_rtol, (int, float)) and 0 <= reduce_rtol < 1):
        raise ConfigError(f"'reduce_rtol': expected a fraction in [0, 1), got {reduce_rtol!r}")


def _reduce(full, Gn, W1, W2, F, omega_check, full_peak, max_order, rtol):
    """BSPA of the full controller, lowest order first; the first order within ``rtol`` wins.

    An order is judged by its peak alone; only the winner gets the full analysis (with the mu
    cross-check on the check grid, most of an analysis's time), which gives the same peak.
    """
    tried, chosen = [], None
    for order in range(1, min(max_order, full.nstates - 1) + 1):
        reduction = balanced_reduction(full, order, "spa")
        try:
            peak, frequency = robust_performance_peak(reduction.system, Gn, W1, W2, omega_check, filter=F)
        except ModelError:
            tried.append(ReducedController(order, False, None, None, reduction.error))
            continue
        tried.append(ReducedController(order, True, peak, frequency, reduction.error))
        if peak <= full_peak * (1.0 + rtol):
            chosen = (reduction.system, robust_performance(reduction.system, Gn, W1, W2, omega_check, filter=F))
            break
    return tried, chosen
