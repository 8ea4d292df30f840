"""Robust ILC trials (thesis fig. 5.2, sec. 5.1 and 5.5).

Trial k applies u_k = F C e_k + V_k to the true plant G, starting from rest, and the learning
rule V_{k+1} = W1 (V_k + U_k), V_1 = 0, with U_k = F C e_k, prepares the next trial. The
fixed point is the limit error (5.2),
e_inf = L^-1{(1 - W1) / (1 - W1 + F C G) Y_d}, and the map V_k -> V_{k+1} contracts at
frequency w by |W1 S_G(jw)|, S_G = 1 / (1 + F C G) the sensitivity of the *true* loop:
where that factor exceeds 1, error content grows from trial to trial.

A discrete controller (the exported one) is simulated in its digital loop (:func:`ilc.digital_loop`):
the continuous plant between the DAC's zero-order hold and the encoder's sampler, the learning law
by the exported coefficients (W1 by Tustin, :func:`robust.learning_law`), and the limit is the
fixed point of that sampled-data trial map, e_inf = (1 - W1_d)/(1 - W1_d + F_d C_d G_d) y_d at the
samples (on a finite horizon from rest the lifted trial operators are lower-triangular Toeplitz
and commute, so this is the horizon's fixed point exactly). With the rig's effects (encoder
quantization, measurement noise, command saturation) the trials run sample by sample
(:func:`ilc.rig_trial`); with saturation the learning law sees the command actually applied,
V_{k+1} = W1 sat(V_k + U_k), the usual anti-windup of ILC: learning from commands the actuator
never delivered makes V grow without bound wherever the reference asks for more.

Long records: ``method="recursive"`` runs the trials, the learning law and the limit (5.2) as
state recursions (:class:`ilc.sampled.Recursion`) instead of FFT convolutions and
``forced_response``; ``keep="norms"`` stores the norms of every trial and the signals of the
``keep_trials`` only (plus the last two errors, for the final change), so memory no longer
grows with the number of trials.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, freqresp
from ilcbase.progress import progress
from robust import LearningLaw, learning_law

from ._checks import (
    check_choice,
    check_continuous_siso,
    check_dt,
    check_iterations,
    check_learning_filter,
    check_reference,
)
from .norms import rms, sup
from .rig import RigEffects, rig_trial
from .sampled import (
    HOLDS, METHODS, Recursion, _balanced, _hold_matrices, digital_loop, finite_response, hold_equivalent, is_discrete,
    sampled_loop,
)

__all__ = ["KEEP", "Contraction", "RobustILCResult", "robust_ilc", "limit_error", "frequency_contraction",
           "check_memory"]

# Refuse a run whose trial records (errors, inputs, learned inputs: 3 x K x N doubles) would
# take more than this fraction of the machine's memory.
_MEMORY_FRACTION = 0.5
KEEP = ("all", "norms")
# "auto" runs the recursion from this many samples on: there the horizon's Markov parameters and
# spectra (tens of MB, seconds to build) cost more than the trials (benchmarks/bench_ilc.py
# --part long measures both); shorter runs keep the FFT path and its results bit for bit.
_RECURSIVE_FROM = 100_000


@dataclass(frozen=True)
class Contraction:
    """Per-frequency contraction factor |W1 S_G| of the learning map on the true loop.

    Attributes
    ----------
    omega : ndarray
        Frequencies, rad/s (up to the Nyquist frequency pi/dt).
    continuous : ndarray or None
        |W1(jw) S_G(jw)| of the continuous loop; None for a digital controller (no continuous
        loop exists).
    sampled : ndarray
        |W1_d S_d(e^{jw dt})| of the sampled loop the simulator runs (hold of V, W1 and S).
    peak, peak_omega : float
        Maximum of ``sampled`` and where it occurs.
    growing : list of [float, float]
        Frequency bands where ``sampled`` exceeds 1: error content there grows per trial.
    """

    omega: np.ndarray
    continuous: np.ndarray
    sampled: np.ndarray
    peak: float
    peak_omega: float
    growing: list

    def to_dict(self) -> dict:
        return {"omega": self.omega, "continuous": self.continuous, "sampled": self.sampled,
                "peak": self.peak, "peak_omega": self.peak_omega, "growing": [list(b) for b in self.growing]}

    @classmethod
    def from_dict(cls, d: dict) -> "Contraction":
        continuous = None if d["continuous"] is None else np.asarray(d["continuous"])
        return cls(np.asarray(d["omega"]), continuous, np.asarray(d["sampled"]),
                   float(d["peak"]), float(d["peak_omega"]), [list(map(float, b)) for b in d["growing"]])

    def plot(self, *, ax=None):
        """|W1 S_G| per frequency, sampled (and continuous), the bound 1 and the bands where error grows.

        The factors are magnitudes, not responses, so there is no ``to_frd``.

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
        a.loglog(self.omega, self.sampled, color="C0", linewidth=1.3, label="|W1 S| of the sampled loop")
        if self.continuous is not None:
            a.loglog(self.omega, self.continuous, "--", color="C1", linewidth=1.0, label="|W1 S_G| continuous")
        a.plot([self.peak_omega], [self.peak], "v", color="C3", label=f"peak {self.peak:.4g} at {self.peak_omega:.4g} rad/s")
        a.axhline(1.0, color="k", linestyle=":", linewidth=0.9, label="1: error content grows above")
        for k, (low, high) in enumerate(self.growing):
            a.axvspan(low, high, color="C3", alpha=0.15, label="grows per trial" if k == 0 else None)
        a.set_xlabel("frequency (rad/s)")
        a.set_ylabel("contraction factor")
        return canvas.finish(title="contraction of the learning map")


@dataclass(frozen=True)
class RobustILCResult:
    """Trials of the robust ILC scheme and the checks that explain them.

    Attributes
    ----------
    dt : float
        Sample time, s.
    hold : str
        Hold of the learned input V and of W1: "zoh" (DAC) or "foh".
    reference : ndarray, shape (N,)
        y_d at t = n dt.
    errors, inputs, learned : ndarray, shape (K, N)
        e_k, total plant input u_k = F C e_k + V_k, and V_k, for trials k = 1..K; with
        ``keep="norms"`` only the rows of the trials numbered in ``trials``.
    rms, sup : ndarray, shape (K,)
        Norms of sec. 5.5 of each trial's error.
    limit_error : ndarray (N,) or None
        e_inf of (5.2), simulated independently of the trials: in continuous time for a
        continuous controller, at the samples for a digital one (the fixed point of the
        sampled-data trial map; with rig effects, that of the linear loop); None when
        (1 - W1 + F C G) has unstable zeros, where (5.2) has no stable meaning.
    limit_rms, limit_sup : float or None
        Norms of ``limit_error``.
    contraction : Contraction
        |W1 S_G| per frequency of the true loop.
    stability_margin : float
        -max Re(pole) of the true closed loop, 1/s; 1 - max |z| for a digital loop (> 0: the
        loop is stable).
    monotone : bool
        Whether the RMS sequence never increases (to 1e-12 relative).
    final_change : float or None
        RMS(e_K - e_{K-1}) / RMS(e_1): how far the last trial still moved (None for K = 1).
    diagnosis : str
        What the contraction and the limit mean for this run, in words.
    systems : dict of str to LTI
        The plant, controller, W1 and filter (or None) that were simulated (for a digital
        loop also "learning": W1 as run, discrete).
    digital : bool
        True when the controller ran as a discrete system in the sampled-data loop.
    rig : RigEffects or None
        Quantization, noise and saturation of the run (None: the linear loop).
    saturated : ndarray (K,) or None
        Fraction of each trial's samples at which the command saturated (None without
        saturation).
    trials : ndarray of int or None
        Trial numbers (from 1) of the rows of ``errors``, ``inputs`` and ``learned`` when only
        chosen trials were kept (``keep="norms"``); None: every trial, in order.
    """

    dt: float
    hold: str
    reference: np.ndarray
    errors: np.ndarray
    inputs: np.ndarray
    learned: np.ndarray
    rms: np.ndarray
    sup: np.ndarray
    limit_error: np.ndarray | None
    limit_rms: float | None
    limit_sup: float | None
    contraction: Contraction
    stability_margin: float
    monotone: bool
    final_change: float | None
    diagnosis: str
    systems: dict
    digital: bool = False
    rig: RigEffects | None = None
    saturated: np.ndarray | None = None
    trials: np.ndarray | None = None

    @property
    def iterations(self) -> int:
        return int(self.rms.size)

    def error(self, trial: int) -> np.ndarray:
        """e_k of trial ``trial`` (from 1), if its signal was kept."""
        numbers = np.arange(1, self.iterations + 1) if self.trials is None else self.trials
        where = np.flatnonzero(numbers == trial)
        if not where.size:
            raise ConfigError(f"trial {trial!r}: its signals were not kept (kept: {numbers.tolist()}); "
                              "run with keep_trials including it")
        return self.errors[int(where[0])]

    def to_dict(self) -> dict:
        """Lossless dict; long signals stay numpy arrays (see :func:`ilc.records.split_arrays`)."""
        return {
            "dt": self.dt, "hold": self.hold, "iterations": self.iterations,
            "reference": self.reference, "errors": self.errors, "inputs": self.inputs,
            "learned": self.learned, "rms": self.rms.tolist(), "sup": self.sup.tolist(),
            "limit_error": self.limit_error, "limit_rms": self.limit_rms, "limit_sup": self.limit_sup,
            "contraction": self.contraction.to_dict(), "stability_margin": self.stability_margin,
            "monotone": self.monotone, "final_change": self.final_change, "diagnosis": self.diagnosis,
            "systems": {k: (None if v is None else encode_system(v)) for k, v in self.systems.items()},
            "digital": self.digital, "rig": None if self.rig is None else self.rig.to_dict(),
            "saturated": None if self.saturated is None else self.saturated.tolist(),
            "trials": None if self.trials is None else self.trials.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "RobustILCResult":
        limit = d["limit_error"]
        return cls(
            dt=float(d["dt"]), hold=d["hold"], reference=np.asarray(d["reference"]),
            errors=np.asarray(d["errors"]), inputs=np.asarray(d["inputs"]), learned=np.asarray(d["learned"]),
            rms=np.asarray(d["rms"], float), sup=np.asarray(d["sup"], float),
            limit_error=None if limit is None else np.asarray(limit),
            limit_rms=d["limit_rms"], limit_sup=d["limit_sup"],
            contraction=Contraction.from_dict(d["contraction"]), stability_margin=float(d["stability_margin"]),
            monotone=bool(d["monotone"]), final_change=d["final_change"], diagnosis=d["diagnosis"],
            systems={k: (None if v is None else decode_system(v, f"systems.{k}")) for k, v in d["systems"].items()},
            digital=bool(d.get("digital", False)),
            rig=None if d.get("rig") is None else RigEffects.from_dict(d["rig"]),
            saturated=None if d.get("saturated") is None else np.asarray(d["saturated"], float),
            trials=None if d.get("trials") is None else np.asarray(d["trials"], int),
        )

    def plot(self, plot_type: str = "convergence", *, trials=None, ax=None):
        """The trials' error norms, the error of chosen trials, or the contraction factor.

        Parameters
        ----------
        plot_type : {"convergence", "error", "contraction"}
            "convergence" (axes 1 x 1): RMS and sup of e_k per trial k (sec. 5.5), log scale,
            with the limit (5.2) dashed when it exists. "error" (axes 1 x 1): e_k(t) of the
            chosen ``trials`` and the limit error. "contraction": :meth:`Contraction.plot`.
        trials : int or sequence of int, optional
            "error": trial numbers from 1 to ``iterations``; default the first and the last.
        ax : matplotlib Axes, optional
            Axes to draw into; default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (1 x 1), ``.lines`` (the Line2D drawn), ``.figure``.
        """
        from ilcbase._plotting import check_choice, check_trials, per_trial, time_panels

        kind = check_choice(plot_type, "plot_type", ("convergence", "error", "contraction"))
        what = "digital loop" if self.digital else "robust ILC"
        if kind == "contraction":
            return self.contraction.plot(ax=ax)
        if kind == "convergence":
            return per_trial(ax, {"RMS": self.rms, "sup": self.sup},
                             limits={"RMS": self.limit_rms, "sup": self.limit_sup}, ylabel="error norm (deg)",
                             title=f"{what}: {self.iterations} trials")
        default = (1, self.iterations) if self.trials is None else (int(self.trials[0]), int(self.trials[-1]))
        chosen = check_trials(trials, self.iterations, default)
        signals = {f"trial {k}": self.error(k) for k in chosen}
        if self.limit_error is not None:
            signals["limit e_inf"] = self.limit_error
        t = self.dt * np.arange(self.reference.size)
        return time_panels(ax, t, [("error e_k (deg)", signals)], title=f"{what}: error of trials {chosen}")


def robust_ilc(plant, controller, W1, reference, dt: float, iterations: int = 30, *, filter=None,
               hold: str = "zoh", omega=None, quantization: float | None = None, noise: float | None = None,
               saturation: float | None = None, seed: int = 0, method: str = "auto", keep: str = "all",
               keep_trials=None) -> RobustILCResult:
    """Simulate K trials of the robust ILC scheme of fig. 5.2 exactly.

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        The true plant G: Gn, a perturbed (1 + Delta W2) Gn (``robust.perturbed_plant``), or
        a higher-order "truth" such as (4.5). Continuous time.
    controller : TransferFunction or StateSpace
        Feedback controller C: continuous, or discrete with sample time ``dt`` (the exported
        controller, e.g. ``robust.read_export(path).implementation``: then the digital loop
        is simulated, see the module notes).
    W1 : TransferFunction, StateSpace, float or robust.LearningLaw
        Learning filter: proper, stable (W1 = 1 is the boundary case of sec. 5.5),
        continuous; with a digital controller it runs as :func:`robust.learning_law` makes
        it, or as a given ``LearningLaw`` (the export's, ``robust.read_learning``).
    reference : array_like, shape (N,)
        y_d(n dt), n = 0..N-1 (the thesis: 100 sin(0.1571 t), y_d(0) = 0).
    dt : float
        Sample time, s (the rig: 0.004).
    iterations : int
        Number of trials K.
    filter : TransferFunction or StateSpace, optional
        Implementation low-pass F of sec. 5.6, in series with C (run digitally, by Tustin,
        with a digital controller).
    hold : {"zoh", "foh"}
        Hold of V and W1 (see :mod:`ilc.sampled`); y_d is always interpolated linearly. A
        digital loop holds its command by the DAC: "zoh" only.
    omega : array_like, optional
        Frequencies for the contraction factor; default 2000 points from 1e-3 rad/s to pi/dt.
    quantization, noise, saturation : float, optional
        Rig effects of a digital loop: encoder resolution (deg), measurement noise standard
        deviation (deg), DAC limit (V) (see :class:`ilc.RigEffects`).
    seed : int
        Seed of the measurement noise.
    method : {"auto", "fft", "recursive"}
        Linear trials by FFT convolution with the horizon's Markov parameters and the limit by
        ``forced_response`` ("fft"), or everything by state recursions ("recursive", for long
        records: see the module notes). "auto": "recursive" from 100,000 samples or with
        ``keep="norms"``, else "fft". Both give the same results to rounding.
    keep : {"all", "norms"}
        "all": the signals of every trial. "norms": the norms of every trial and the signals of
        the ``keep_trials`` only (the result's ``trials`` names them).
    keep_trials : sequence of int, optional
        With ``keep="norms"``: trial numbers (1..K) whose signals are kept; default the first and
        the last.

    Returns
    -------
    RobustILCResult
    """
    reference = check_reference(reference)
    dt, K = check_dt(dt), check_iterations(iterations)
    check_choice(hold, "hold", HOLDS)
    kept = _kept(keep, keep_trials, K)
    method = _method(method, reference.size, kept)
    check_memory(K if kept is None else len(kept), reference.size)
    effects = RigEffects(quantization, noise, saturation, seed)
    G = check_continuous_siso(plant, "plant")
    if is_discrete(controller):
        return _digital_run(G, controller, W1, reference, dt, K, filter, hold, omega, effects, method, kept)
    if effects.active:
        raise ConfigError("'quantization', 'noise' and 'saturation' are effects of the digital loop: give the "
                          "discrete controller that runs on the rig (e.g. robust.read_export(path).implementation)")
    W1 = check_learning_filter(W1)
    C = check_continuous_siso(controller, "controller")
    F = None if filter is None else check_continuous_siso(filter, "filter")
    loop = sampled_loop(G, C, dt, reference.size, filter=F, hold=hold, method=method)
    learn = finite_response(W1, dt, reference.size, hold, method=method)
    record = _trials(loop, lambda u: learn(u)[:, 0], reference, K, kept=kept)
    omega = _default_omega(dt) if omega is None else _check_omega(omega)
    contraction = frequency_contraction(G, C, W1, omega, filter=F, dt=dt, hold=hold, loop=loop)
    limit = _limit_or_none(G, C, W1, reference, dt, F, method)
    return _result(dt, hold, reference, record, limit, contraction, loop,
                   {"plant": G, "controller": C, "W1": W1, "filter": F})


def _kept(keep, keep_trials, K):
    """None (every trial kept) or the sorted 0-based indices of the trials whose signals are kept."""
    check_choice(keep, "keep", KEEP)
    if keep == "all":
        if keep_trials is not None:
            raise ConfigError("'keep_trials' chooses the trials kept with keep='norms'; with keep='all' every trial "
                              "is kept")
        return None
    chosen = [1, K] if keep_trials is None else np.atleast_1d(np.asarray(keep_trials, dtype=object)).tolist()
    for k in chosen:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= K:
            raise ConfigError(f"'keep_trials' = {keep_trials!r}: expected trial numbers from 1 to {K}, got {k!r}")
    return sorted({int(k) - 1 for k in chosen})


def _method(method, samples, kept) -> str:
    check_choice(method, "method", ("auto",) + METHODS)
    if method != "auto":
        return method
    return "recursive" if samples >= _RECURSIVE_FROM or kept is not None else "fft"


def check_memory(iterations: int, samples: int, arrays: int = 3) -> None:
    """Refuse, before allocating, a run whose trial records would not fit in memory.

    ``arrays`` records of ``iterations`` x ``samples`` doubles are kept; the run is refused
    when they would take more than half of the machine's physical memory.
    """
    needed = 8.0 * arrays * iterations * samples
    available = _physical_memory()
    if needed > _MEMORY_FRACTION * available:
        raise ConfigError(
            f"'iterations' = {iterations} trials of {samples} samples need about {_bytes(needed)} for the trial "
            f"records ({arrays} x iterations x samples doubles), more than half of this machine's "
            f"{_bytes(available)}: use fewer iterations or a shorter trial"
        )


def _physical_memory() -> float:
    import os

    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return 16.0 * 2**30   # no sysconf: assume a 16 GiB machine


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} TiB"


def _digital_run(G, controller, W1, reference, dt, K, filter, hold, omega, effects, method="fft",
                 kept=None) -> RobustILCResult:
    """The trials of a discrete controller in its sampled-data loop (linear or with rig effects)."""
    if hold != "zoh":
        raise ConfigError(f"'hold' = {hold!r}: a digital controller's command is held by the DAC; use 'zoh'")
    law = _learning(W1, dt)
    loop = digital_loop(G, controller, dt, reference.size, filter=filter, method=method)
    if effects.active:
        record = _rig_trials(loop, law, reference, K, effects, kept)
    else:
        record = _trials(loop, lambda u: law.update(np.zeros_like(u), u), reference, K, kept=kept)
    omega = _default_omega(dt) if omega is None else _check_omega(omega)
    s_d = freqresp(loop.discrete, omega)[:, 1, 0]
    sampled = np.abs(freqresp(law.implementation, omega)[:, 0, 0] * s_d)
    i = int(np.argmax(sampled))
    contraction = Contraction(omega, None, sampled, float(sampled[i]), float(omega[i]), _bands(omega, sampled > 1.0))
    limit = _digital_limit(loop, law, reference, method)
    systems = {"plant": G, "controller": controller, "W1": law.continuous,
               "filter": filter, "learning": law.implementation}
    return _result(dt, "zoh", reference, record, limit, contraction, loop, systems,
                   rig=effects if effects.active else None)


def _learning(W1, dt) -> LearningLaw:
    if isinstance(W1, LearningLaw):
        if not np.isclose(W1.dt, dt, rtol=1e-12, atol=0):
            raise ModelError(f"'W1': the learning law was exported for dt = {W1.dt:g} s, the trials run at {dt:g} s")
        return W1
    return learning_law(check_learning_filter(W1), dt)


def _rig_trials(loop, law, reference, K, effects, kept=None):
    """Trials sample by sample; V_{k+1} = W1 u_k with u_k the applied (saturated) command."""
    n = reference.size
    record = _Record(K, n, kept, saturation=effects.saturation)
    rng = np.random.default_rng(effects.seed)
    V = np.zeros(n)
    for k in progress(range(K), desc="ILC trials (rig)", unit="trial"):
        noise = None if effects.noise is None else effects.noise * rng.standard_normal(n)
        e, u = rig_trial(loop, reference, V, effects, noise)
        record.add(k, e, u, V)
        V = law.update(np.zeros(n), u)
    return record


class _Record:
    """What a run keeps of its trials: every norm, the signals of the kept trials (all when
    ``kept`` is None) and the last two errors (for RMS(e_K - e_{K-1}))."""

    def __init__(self, K, n, kept, saturation=None):
        rows = K if kept is None else len(kept)
        self.kept = None if kept is None else {k: i for i, k in enumerate(kept)}
        self.errors, self.inputs, self.learned = (np.empty((rows, n)) for _ in range(3))
        self.rms, self.sup = np.empty(K), np.empty(K)
        self.saturation = saturation
        self.saturated = None if saturation is None else np.zeros(K)
        self.last, self.previous = None, None

    def add(self, k, e, u, V):
        row = k if self.kept is None else self.kept.get(k)
        if row is not None:
            self.errors[row], self.inputs[row], self.learned[row] = e, u, V
        self.rms[k], self.sup[k] = rms(e), sup(e)
        if self.saturated is not None:
            self.saturated[k] = float(np.mean(np.abs(u) >= self.saturation))
        self.previous, self.last = self.last, np.array(e, copy=True)

    @property
    def change(self):
        """RMS(e_K - e_{K-1}), None for a single trial."""
        return None if self.previous is None else float(rms(self.last - self.previous))

    @property
    def trials(self):
        return None if self.kept is None else np.array(sorted(self.kept), int) + 1


def _digital_limit(loop, law, reference, method="fft"):
    """e_inf = (1 - W1_d)/(1 - W1_d + F_d C_d G_d) y_d at the samples, by python-control's discrete
    simulation (independent of the trial kernels; with ``method="recursive"`` by the recursion of
    this system, another realization than the trials'); None when that system is unstable."""
    Gd, Kd = loop.parts
    one = control.ss([], [], [], [[1.0]], loop.dt)
    W = law.implementation
    if np.allclose(freqresp(one - W, [0.0, 1.0, 100.0])[:, 0, 0], 0.0, atol=1e-14):
        return np.zeros_like(reference)  # W1 = 1: the limit is identically zero
    H = control.feedback(one, Kd * Gd - W) * (one - W)
    p = np.linalg.eigvals(H.A) if H.nstates else np.zeros(0)
    if p.size and np.abs(p).max() >= 1.0:
        return None
    if method == "recursive":
        return Recursion.of(H.A, H.B, H.C, H.D)(reference)[:, 0]
    t = np.arange(reference.size) * loop.dt
    return np.asarray(control.forced_response(H, t, reference).outputs, float).reshape(-1)


def limit_error(plant, controller, W1, reference, dt: float, *, filter=None) -> np.ndarray:
    """Limit error (5.2), e_inf = L^-1{(1 - W1)/(1 - W1 + F C G) Y_d}, in continuous time.

    Simulated with python-control's ``forced_response`` (y_d linear between samples), which
    shares nothing with the trial simulator. Raises ModelError when the transfer function is
    unstable, i.e. (1 - W1 + F C G) has closed right half-plane zeros.
    """
    reference, dt = check_reference(reference), check_dt(dt)
    W1 = check_learning_filter(W1)
    G, C = check_continuous_siso(plant, "plant"), check_continuous_siso(controller, "controller")
    F = None if filter is None else check_continuous_siso(filter, "filter")
    return _limit_kernel(G, C, W1, reference, dt, F)


def frequency_contraction(plant, controller, W1, omega, *, filter=None, dt: float, hold: str = "zoh",
                          loop=None) -> Contraction:
    """|W1 S_G| per frequency, continuous and as sampled by the simulator (sec. 5.1).

    ``loop`` (a :class:`ilc.sampled.SampledLoop` of the same systems) avoids re-sampling.
    """
    omega, dt = _check_omega(omega), check_dt(dt)
    G, C = check_continuous_siso(plant, "plant"), check_continuous_siso(controller, "controller")
    W1 = check_learning_filter(W1)
    filter = None if filter is None else check_continuous_siso(filter, "filter")
    L = freqresp(G, omega)[:, 0, 0] * freqresp(C, omega)[:, 0, 0]
    if filter is not None:
        L = L * freqresp(filter, omega)[:, 0, 0]
    continuous = np.abs(freqresp(W1, omega)[:, 0, 0] / (1.0 + L))
    loop = loop or sampled_loop(G, C, dt, 2, filter=filter, hold=hold)
    s_d = freqresp(loop.discrete, omega)[:, 1, 0]
    sampled = np.abs(freqresp(hold_equivalent(W1, dt, hold), omega)[:, 0, 0] * s_d)
    i = int(np.argmax(sampled))
    return Contraction(omega, continuous, sampled, float(sampled[i]), float(omega[i]), _bands(omega, sampled > 1.0))


def _trials(loop, learn, reference: np.ndarray, K: int, show: bool = True, kept=None) -> _Record:
    """Linear trials; ``learn(u)`` maps a trial's total input V_k + U_k to V_{k+1}."""
    n = reference.size
    from_reference = loop.reference(reference)
    record = _Record(K, n, kept)
    V = np.zeros(n)
    for k in progress(range(K), desc="ILC trials", unit="trial") if show else range(K):
        out = from_reference + loop.learned(V)
        record.add(k, out[:, 0], out[:, 1], V)
        V = learn(out[:, 1])
    return record


def _limit_kernel(G, C, W1, reference, dt, F, method="fft") -> np.ndarray:
    t = np.arange(reference.size) * dt
    one = control.ss([], [], [], [[1.0]])
    W = _balanced(as_statespace(W1))
    loop_gain = _balanced(as_statespace(C)) * _balanced(as_statespace(G))
    if F is not None:
        loop_gain = _balanced(as_statespace(F)) * loop_gain
    if np.allclose(freqresp(one - W, [0.0, 1.0, 1e3])[:, 0, 0], 0.0, atol=1e-14):
        return np.zeros_like(reference)  # W1 = 1: (5.2) is identically zero
    H = control.feedback(one, loop_gain - W) * (one - W)
    p = np.linalg.eigvals(H.A) if H.nstates else np.zeros(0)
    if p.size and p.real.max() >= 0:
        raise ModelError(
            f"(5.2) is unstable: 1 - W1 + F C G has a zero at {p[np.argmax(p.real)]:.6g}; "
            "the iteration has no bounded limit"
        )
    if method == "recursive":
        # forced_response interpolates y_d linearly: the FOH equivalent of H, exactly
        Phi, Bd, Gamma2, Dd = _hold_matrices(H, dt, "foh")
        return Recursion.of(Phi, Bd, H.C, Dd, -Gamma2)(reference)[:, 0]
    return np.asarray(control.forced_response(H, t, reference).outputs, float).reshape(-1)


def _limit_or_none(G, C, W1, reference, dt, F, method="fft"):
    try:
        return _limit_kernel(G, C, W1, reference, dt, F, method)
    except ModelError:
        return None


def _check_omega(omega) -> np.ndarray:
    try:
        grid = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"'omega': expected an array of frequencies (rad/s), got {omega!r}") from None
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        raise ConfigError(f"'omega': expected at least one positive, finite frequency (rad/s), got {grid.size} values"
                          + ("" if np.all(np.isfinite(grid)) else " with NaN or inf"))
    return grid


def _default_omega(dt: float) -> np.ndarray:
    return np.logspace(-3, np.log10(np.pi / dt), 2000)


def _bands(omega: np.ndarray, mask: np.ndarray) -> list:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [[float(omega[a]), float(omega[b - 1])] for a, b in zip(edges[::2], edges[1::2])]


def _result(dt, hold, reference, record, limit, contraction, loop, systems, rig=None):
    norms_rms, norms_sup, saturated = record.rms, record.sup, record.saturated
    change = None if record.change is None else float(record.change / max(norms_rms[0], 1e-300))
    monotone = bool(np.all(np.diff(norms_rms) <= 1e-12 * norms_rms[0]))
    limit_rms = None if limit is None else float(rms(limit))
    limit_sup = None if limit is None else float(sup(limit))
    return RobustILCResult(
        dt=dt, hold=hold, reference=reference, errors=record.errors, inputs=record.inputs, learned=record.learned,
        rms=norms_rms, sup=norms_sup, limit_error=limit, limit_rms=limit_rms, limit_sup=limit_sup,
        contraction=contraction, stability_margin=loop.stability_margin, monotone=monotone, final_change=change,
        diagnosis=_diagnosis(norms_rms, limit_rms, contraction, rig, saturated), systems=systems,
        digital=loop.digital, rig=rig, saturated=saturated, trials=record.trials,
    )


def _diagnosis(norms_rms, limit_rms, c: Contraction, rig=None, saturated=None) -> str:
    best = int(np.argmin(norms_rms))
    text = [f"RMS error {norms_rms[0]:.4g} at trial 1, {norms_rms[-1]:.4g} at trial {norms_rms.size}"
            f" (lowest {norms_rms[best]:.4g} at trial {best + 1})."]
    if limit_rms is not None:
        which = "of the linear digital loop " if rig is not None else ""
        text.append(f"The limit (5.2) {which}has RMS {limit_rms:.4g}.")
    if rig is not None:
        effects = ", ".join(f"{name} {getattr(rig, name):g}" for name in ("quantization", "noise", "saturation")
                            if getattr(rig, name) is not None)
        text.append(f"Rig effects: {effects}.")
        if saturated is not None and saturated[-1] > 0:
            text.append(f"The command saturated in {100 * saturated[-1]:.3g} % of the last trial's samples; "
                        "the learning law learned from the applied command.")
        text.append("The contraction below is that of the linear loop; the effects add what it cannot remove "
                    "(noise, rounding) and, where the command saturates, what the actuator cannot deliver.")
    if c.peak < 1.0:
        text.append(f"The contraction |W1 S_G| of the true loop stays below 1 (peak {c.peak:.4g} at "
                    f"{c.peak_omega:.4g} rad/s), so the learned input converges to its fixed point.")
        return " ".join(text)
    bands = ", ".join(f"{lo:.4g}-{hi:.4g} rad/s" for lo, hi in c.growing)
    text.append(
        f"The contraction |W1 S_G| of the true loop exceeds 1 in {bands} (peak {c.peak:.4g} at "
        f"{c.peak_omega:.4g} rad/s): error content there grows by up to {100 * (c.peak - 1):.3g} % per trial. "
        "Low frequencies learn quickly, so the error first falls; the growing band takes over later and the "
        "error rises again. With W1 = 1 this is the boundary of the robust performance condition (5.1): "
        "|W1 S| -> 1 at high frequency, so any loop with max |S_G| > 1 there diverges eventually. "
        "Remedies: a W1 that rolls off below that band (a Q-filter), or a controller with |S_G| < 1/|W1| in it; "
        "in practice stop learning at the trial with the lowest error."
    )
    return " ".join(text)
