"""Monte Carlo robustness of robust ILC: many admissible Delta instead of the thesis's one.

The thesis simulates one perturbation, Delta = 0.5 (sec. 5.5). The robust performance
condition (5.1) promises convergence for every stable Delta with ||Delta||_inf <= 1; this
module draws N of them (seeded), runs the trials on each G = (1 + Delta W2) Gn and reports
the fraction that converges, the worst final RMS and whether the RMS sequences are monotone.

The perturbations are real scalars and low-order dynamic systems whose H-infinity norm is
known in closed form (see :func:`random_delta`), so ||Delta||_inf <= 1 holds by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import control
import numpy as np
import scipy.fft
import scipy.linalg
import scipy.signal

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp, ss_matrices
from ilcbase.progress import progress
from robust import perturbed_plant, sos_statespace, tustin

from ._checks import (
    check_choice,
    check_continuous_siso,
    check_dt,
    check_iterations,
    check_learning_filter,
    check_reference,
)
from .norms import rms
from .robust_ilc import _learning, _trials, check_memory
from .sampled import (
    HOLDS, METHODS, Recursion, _digital_controller, _digital_loop, _sampled_plant, finite_response, hold_equivalent,
    is_discrete, sampled_loop,
)

__all__ = ["MonteCarloResult", "random_delta", "monte_carlo"]

ORDERS = (0, 1, 2)
UNCERTAINTY_SETS = ("continuous", "sampled")


def random_delta(rng: np.random.Generator, order: int) -> tuple[control.TransferFunction, float]:
    """A random stable Delta of the given order and its H-infinity norm.

    order 0: Delta = g, g ~ U[-1, 1].
    order 1: Delta = g (s - z)/(s + p), p = 10^U[-1, 3] rad/s, z = p U[-1, 1]: |Delta(jw)|^2 =
    g^2 (w^2 + z^2)/(w^2 + p^2) <= g^2, so the norm is |g| (attained as w -> inf).
    order 2: Delta = g (s^2 + 2 zeta_z w0 s + w0^2)/(s^2 + 2 zeta_p w0 s + w0^2), w0 = 10^U[-1, 3],
    zeta_p ~ U[0.05, 1], zeta_z = zeta_p U[-1, 1]: |N|^2 - |D|^2 = 4 w0^2 w^2 (zeta_z^2 - zeta_p^2)
    <= 0, so again the norm is |g|; zeta_z < 0 gives non-minimum-phase notches and all-passes.
    """
    g = float(rng.uniform(-1.0, 1.0))
    if order == 0:
        return control.tf([g], [1.0]), abs(g)
    w0 = 10.0 ** rng.uniform(-1.0, 3.0)
    if order == 1:
        return control.tf([g, -g * w0 * rng.uniform(-1.0, 1.0)], [1.0, w0]), abs(g)
    if order == 2:
        zeta_p = rng.uniform(0.05, 1.0)
        zeta_z = zeta_p * rng.uniform(-1.0, 1.0)
        return control.tf([g, 2 * g * zeta_z * w0, g * w0**2], [1.0, 2 * zeta_p * w0, w0**2]), abs(g)
    raise ConfigError(f"'order' = {order!r}: expected one of {ORDERS}")


@dataclass(frozen=True)
class MonteCarloResult:
    """Trials on N random admissible perturbations.

    Attributes
    ----------
    seed : int
        Seed of the generator that drew the perturbations.
    deltas : list of TransferFunction
        The perturbations, in the order drawn.
    orders : ndarray of int, shape (N,)
        Dynamic order of each Delta (0 = real scalar).
    norms : ndarray, shape (N,)
        ||Delta||_inf of each (closed form, <= 1).
    rms : ndarray, shape (N, K)
        RMS error of every trial of every sample (NaN rows for unstable loops).
    stable : ndarray of bool, shape (N,)
        Whether the true loop was stable.
    converged : ndarray of bool, shape (N,)
        Stable and settled: RMS(e_K - e_{K-1}) <= rtol RMS(e_1).
    monotone : ndarray of bool, shape (N,)
        RMS never increased (to 1e-12 relative).
    max_rise : ndarray, shape (N,)
        Largest increase of the RMS between consecutive trials, relative to RMS(e_1).
    contraction_peak : ndarray, shape (N,)
        Peak of the sampled |W1 S_G| of each true loop (< 1 proves convergence).
    rtol : float
        Convergence tolerance used.
    uncertainty : {"continuous", "sampled"}
        The set the perturbations were drawn in (see :func:`monte_carlo`).
    fraction_converged, worst_final_rms, fraction_monotone : float
        Summary over the samples; ``worst_index`` is the sample with the largest final RMS.
    """

    seed: int
    deltas: list
    orders: np.ndarray
    norms: np.ndarray
    rms: np.ndarray
    stable: np.ndarray
    converged: np.ndarray
    monotone: np.ndarray
    max_rise: np.ndarray
    contraction_peak: np.ndarray
    rtol: float
    uncertainty: str = "continuous"

    @property
    def fraction_converged(self) -> float:
        return float(np.mean(self.converged))

    @property
    def fraction_monotone(self) -> float:
        return float(np.mean(self.monotone))

    @property
    def worst_index(self) -> int:
        final = np.where(self.stable, self.rms[:, -1], np.inf)
        return int(np.argmax(final))

    @property
    def worst_final_rms(self) -> float:
        return float(np.where(self.stable, self.rms[:, -1], np.inf)[self.worst_index])

    def to_dict(self) -> dict:
        return {
            "seed": self.seed, "deltas": [encode_system(d) for d in self.deltas],
            "orders": self.orders, "norms": self.norms, "rms": self.rms, "stable": self.stable,
            "converged": self.converged, "monotone": self.monotone, "max_rise": self.max_rise,
            "contraction_peak": self.contraction_peak, "rtol": self.rtol, "uncertainty": self.uncertainty,
            "summary": {"samples": len(self.deltas), "fraction_converged": self.fraction_converged,
                        "worst_final_rms": self.worst_final_rms, "worst_index": self.worst_index,
                        "fraction_monotone": self.fraction_monotone},
        }

    @classmethod
    def from_dict(cls, d: dict) -> "MonteCarloResult":
        return cls(
            seed=int(d["seed"]), deltas=[decode_system(x, f"deltas.{i}") for i, x in enumerate(d["deltas"])],
            orders=np.asarray(d["orders"], int), norms=np.asarray(d["norms"], float),
            rms=np.asarray(d["rms"], float), stable=np.asarray(d["stable"], bool),
            converged=np.asarray(d["converged"], bool), monotone=np.asarray(d["monotone"], bool),
            max_rise=np.asarray(d["max_rise"], float), contraction_peak=np.asarray(d["contraction_peak"], float),
            rtol=float(d["rtol"]), uncertainty=d.get("uncertainty", "continuous"),
        )


def monte_carlo(nominal, controller, W1, W2, reference, dt: float, iterations: int = 30, *,
                samples: int = 200, seed: int = 0, orders=ORDERS, filter=None, hold: str = "zoh",
                rtol: float = 1e-3, uncertainty: str = "continuous", method: str = "auto") -> MonteCarloResult:
    """Robust ILC trials on ``samples`` random G = (1 + Delta W2) Gn, ||Delta||_inf <= 1.

    Parameters
    ----------
    nominal, controller, W1, W2 : python-control systems
        Gn, C, the learning filter and the uncertainty weight (5.10). A discrete C (the
        exported controller) runs in its digital loop, W1 as its learning law (as for
        :func:`ilc.robust_ilc`).
    reference, dt, iterations, filter, hold
        As for :func:`ilc.robust_ilc`.
    samples : int
        Number of perturbations N; they cycle through ``orders``.
    seed : int
        Seed of ``numpy.random.default_rng``.
    orders : sequence of {0, 1, 2}
        Dynamic orders of the perturbations (0: real scalar).
    rtol : float
        A sample has converged when its loop is stable and its last trial moved the error by
        at most ``rtol`` times RMS(e_1).
    uncertainty : {"continuous", "sampled"}
        "continuous": G = (1 + Delta W2) Gn in continuous time, between the DAC's hold and the
        sampler. "sampled" (a discrete controller only): the set a design at the controller's
        sample time covers (``robust.design_rilc(dt=...)`` designs in the w-plane):
        G(z) = ZOH(Gn)(z) (1 + Delta(z) W2(z)) with Delta and W2 mapped by Tustin, so
        ||Delta(z)||_inf = ||Delta||_inf <= 1. A W2 fitted to sampled models (``robust.ucover``
        with ``dt``) bounds this set, not the continuous one.
    method : {"auto", "batch", "recursive", "fft"}
        How the trials run. "fft": draw by draw, by FFT convolution with the horizon's Markov
        parameters (the path of :func:`ilc.robust_ilc`). "recursive": draw by draw, the loop and
        the learning law as state recursions. "batch" (= "auto"): the draws' trials together,
        in blocks of draws: each loop's response to y_d and its pulse response by its
        recursion, then every trial of the block as one FFT convolution and one learning-law
        pass over a (draws x samples) array; with ZOH (and a digital loop) the loop's and the
        learning law's convolutions commute, and a trial is one convolution with their product
        (see ``_convolution_trials``). Same draws, same results to rounding.
    """
    reference, dt = check_reference(reference), check_dt(dt)
    K, N = check_iterations(iterations), check_iterations(samples, "samples")
    check_choice(hold, "hold", HOLDS)
    check_memory(K, reference.size)
    Gn, W2 = check_continuous_siso(nominal, "nominal"), check_continuous_siso(W2, "W2")
    digital = is_discrete(controller)
    C = controller if digital else check_continuous_siso(controller, "controller")
    F = None if filter is None or digital else check_continuous_siso(filter, "filter")
    orders = [int(o) for o in orders]
    if not orders or any(o not in ORDERS for o in orders):
        raise ConfigError(f"'orders' = {orders!r}: expected a non-empty selection of {ORDERS}")
    check_choice(uncertainty, "uncertainty", UNCERTAINTY_SETS)
    method = "batch" if check_choice(method, "method", ("auto", "batch") + METHODS) == "auto" else method
    if uncertainty == "sampled" and not digital:
        raise ConfigError("'uncertainty' = 'sampled' needs a discrete controller: the sampled set is that of a design "
                          "at the controller's sample time")
    rng = np.random.default_rng(seed)
    draws = [random_delta(rng, orders[i % len(orders)]) for i in range(N)]
    plant = _sampled_set(Gn, W2, dt) if uncertainty == "sampled" else (lambda delta: perturbed_plant(Gn, W2, delta))
    omega = np.logspace(-3, np.log10(np.pi / dt), 400)
    if digital:
        F = filter
    learn, w1_d = _learning_pass(W1, digital, dt, reference.size, hold, method, omega)
    build = _loop_builder(C, F, dt, reference.size, hold, "recursive" if method == "batch" else method)
    rows = []
    for block in _blocks(progress(draws, desc="Monte Carlo", unit="Delta"), _BLOCK if method == "batch" else 1):
        loops = [build(plant(delta)) for delta, _ in block]
        rows += _block_rows(loops, learn, reference, K, omega, w1_d, rtol, method, digital or hold == "zoh")
    columns = list(zip(*rows))
    return MonteCarloResult(
        seed=int(seed), deltas=[d for d, _ in draws], orders=np.array([orders[i % len(orders)] for i in range(N)]),
        norms=np.array([n for _, n in draws]), rms=np.array(columns[0]), stable=np.array(columns[1]),
        converged=np.array(columns[2]), monotone=np.array(columns[3]), max_rise=np.array(columns[4]),
        contraction_peak=np.array(columns[5]), rtol=float(rtol), uncertainty=uncertainty,
    )


def _sampled_set(Gn, W2, dt):
    """Delta -> ZOH(Gn) (1 + tustin(Delta) tustin(W2)): a member of the sampled uncertainty set.

    The draws are admissible by construction (:func:`random_delta`: stable, norm <= 1 in closed
    form), so a member is assembled from the three factors' matrices (:func:`_cascade`) rather
    than through ``robust.perturbed_plant``'s checks and python-control's interconnections:
    the same system (its frequency response agrees to rounding), without what was most of a
    draw's set-up.
    """
    Gd, W2d = hold_equivalent(Gn, dt, "zoh"), tustin(W2, dt, name="W2")
    nominal, weight = ss_matrices(Gd), ss_matrices(W2d)

    def plant(delta):
        A, B, C, D = _delta_realization(delta)
        factor = ss_matrices(tustin(control.ss(A, B, C, D), dt, name="delta")) if A.size else (A, B, C, D)
        return control.ss(*_cascade(nominal, weight, factor), dt)
    return plant


def _delta_realization(delta: control.TransferFunction):
    """(A, B, C, D) of a drawn Delta = num/den: controllable canonical form, diagonally balanced
    (a second-order Delta at w0 = 10^3 rad/s has coefficients ~10^6)."""
    num, den = (np.asarray(p, float) for p in (delta.num[0][0], delta.den[0][0]))
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    num = np.concatenate([np.zeros(n + 1 - num.size), num])
    A = np.zeros((n, n))
    if n:
        A[0], A[1:, :-1] = -den[1:], np.eye(n - 1)
        A, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    else:
        scale = np.ones(0)
    B = np.zeros((n, 1))
    B[:1, 0] = 1.0
    C = (num[1:] - num[0] * den[1:])[None, :]
    return A, B / scale[:, None], C * scale[None, :], np.array([[num[0]]])


def _cascade(nominal, weight, factor):
    """(A, B, C, D) of G (1 + Delta W2): u -> G -> W2 -> Delta, plus G's output; states G's,
    W2's, Delta's."""
    (Ag, Bg, Cg, Dg), (Aw, Bw, Cw, Dw), (Ad, Bd, Cd, Dd) = nominal, weight, factor
    ng, nw, nd = Ag.shape[0], Aw.shape[0], Ad.shape[0]
    A = np.zeros((ng + nw + nd,) * 2)
    A[:ng, :ng] = Ag
    A[ng:ng + nw, :ng], A[ng:ng + nw, ng:ng + nw] = Bw @ Cg, Aw
    A[ng + nw:, :ng], A[ng + nw:, ng:ng + nw], A[ng + nw:, ng + nw:] = Bd @ Dw @ Cg, Bd @ Cw, Ad
    B = np.vstack([Bg, Bw @ Dg, Bd @ Dw @ Dg])
    C = np.hstack([Cg + Dd @ Dw @ Cg, Dd @ Cw, Cd])
    return A, B, C, Dg + Dd @ Dw @ Dg


def _learning_pass(W1, digital, dt, n, hold, method, omega):
    """``learn``: V_{k+1} from a trial's command (a (draws x samples) array with "batch"), and
    the learning filter at ``omega`` as the trials run it (both the same for every draw)."""
    if digital:
        law = _learning(W1, dt)
        return _law_update(law, method), freqresp(law.implementation, omega)[:, 0, 0]
    W1 = check_learning_filter(W1)
    response = finite_response(W1, dt, n, hold, method="fft" if method == "batch" else method)
    learn = response.many if method == "batch" else (lambda u: response(u)[:, 0])
    return learn, freqresp(hold_equivalent(W1, dt, hold), omega)[:, 0, 0]


def _law_update(law, method):
    """V_{k+1} = W1 u_k by the exported sections: scipy's sosfilt, or the same sections' state space
    (:func:`robust.sos_statespace`, the C code's recursion) run as a compiled recursion."""
    if method == "fft":
        return lambda u: law.update(np.zeros_like(u), u)
    if method == "batch":   # rows of a (draws x samples) array, as law.update does one
        return lambda u: scipy.signal.sosfilt(law.sos, u, axis=-1)
    sections = sos_statespace(law.sos, law.dt)
    recursion = Recursion.of(sections.A, sections.B, sections.C, sections.D)
    return lambda u: recursion(u)[:, 0]


def _loop_builder(C, F, dt, n, hold, method):
    """G -> the trial loop of one draw, None when it is unstable (the builders check the closed
    loop); a digital controller is checked and joined to its filter once for every draw."""
    if is_discrete(C):
        K = _digital_controller(C, dt, F)
        return partial(_loop_or_none, lambda G: _digital_loop(_sampled_plant(G, dt), K, dt, n, method))
    return partial(_loop_or_none, partial(sampled_loop, controller=C, dt=dt, n=n, filter=F, hold=hold, method=method))


def _loop_or_none(build, G):
    try:
        return build(G)
    except ModelError as error:
        if "unstable" not in str(error):
            raise
        return None


def _blocks(items, size):
    block = []
    for item in items:
        block.append(item)
        if len(block) == size:
            yield block
            block = []
    if block:
        yield block


def _block_rows(loops, learn, reference, K, omega, w1_d, rtol, method, toeplitz=False):
    """The rows of a block of draws (None: an unstable loop), trials draw by draw or together."""
    stable = [loop for loop in loops if loop is not None]
    if method == "batch":
        histories, changes = _batch_trials(stable, learn, reference, K, toeplitz) if stable else ([], [])
    else:
        records = [_trials(loop, learn, reference, K, show=False, kept=[]) for loop in stable]
        histories, changes = [r.rms for r in records], [r.change for r in records]
    results = iter(zip(_input_sensitivities(stable, omega), histories, changes))
    return [_row(*next(results), K, w1_d, rtol) if loop is not None else
            (np.full(K, np.nan), False, False, False, np.nan, np.nan) for loop in loops]


def _input_sensitivities(loops, omega):
    """V -> u of each loop at ``omega``. A digital loop's is 1/(1 + K G_d) from its parts: the
    controller (the same in every draw) is evaluated once, each draw's plant (about half the
    loop's states) once, instead of the whole closed loop per draw."""
    controller = None
    responses = []
    for loop in loops:
        if loop.parts is None:
            responses.append(freqresp(loop.discrete, omega)[:, 1, 0])
            continue
        plant, feedback = loop.parts
        if controller is None:
            controller = freqresp(feedback, omega)[:, 0, 0]
        responses.append(1.0 / (1.0 + controller * freqresp(plant, omega)[:, 0, 0]))
    return responses


def _row(sensitivity, history, change, K, w1_d, rtol):
    """(rms history, stable, converged, monotone, max rise, contraction peak) of one stable draw."""
    rise = np.diff(history) / history[0] if K > 1 else np.zeros(1)
    change = change / history[0] if K > 1 else np.inf
    converged = bool(change <= rtol)
    peak = float(np.max(np.abs(w1_d * sensitivity)))
    return history, True, converged, bool(np.all(rise <= 1e-12)), float(max(rise.max(), 0.0)), peak


# Draws whose trials run together: 64 x (2 x 5,000) complex spectra of a 5,001-sample trial is
# about 10 MB, and the FFTs of a block cost a small part of the Python work they replace.
_BLOCK = 64


def _batch_trials(loops, learn, reference, K, toeplitz=False):
    """RMS histories (D, K) and RMS(e_K - e_{K-1}) (D,) of D loops' trials, computed together.

    Each loop's response to y_d and its pulse response (the Markov parameters, plus the FOH
    equivalent's initial-state term where V is held by FOH) come from its recursion. With
    ``toeplitz`` (V and the learning law held by ZOH, or a digital loop: every map of a trial is
    a causal convolution) the trials run as :func:`_convolution_trials`; else a trial of all D
    draws is one FFT convolution of the (D, N) learned inputs and one call of the learning law
    ``learn`` on the (D, N) commands, exactly the convolution of the "fft" path. The arrays are
    channel first ((e, u), D, samples): every transform and norm runs along contiguous rows.
    """
    n = reference.size
    size = scipy.fft.next_fast_len(2 * n - 1, real=True)
    pulse = np.zeros(n)
    pulse[0] = 1.0
    base = _channels([loop.reference(reference) for loop in loops])
    markov = _channels([_at_rest(loop.learned)(pulse) for loop in loops])
    # the initial-state term is zero unless V is held by FOH (a recursion with an offset)
    initial = _channels([loop.learned(pulse) for loop in loops]) - markov \
        if any(loop.learned.offset.any() for loop in loops) else None
    spectra = scipy.fft.rfft(markov, size, axis=-1)
    if toeplitz and initial is None:
        return _convolution_trials(base, spectra, learn, K, size)
    V = np.zeros((len(loops), n))
    history, previous = np.empty((len(loops), K)), None
    for k in range(K):
        out = scipy.fft.irfft(spectra * scipy.fft.rfft(V, size, axis=-1), size, axis=-1)[:, :, :n]
        out += base
        if initial is not None:
            out += initial * V[:, :1]
        e = out[0]
        history[:, k] = rms(e)
        if k == K - 2:
            previous = e.copy()
        V = learn(np.ascontiguousarray(out[1]))
    return history, (rms(e - previous) if K > 1 else np.full(len(loops), np.nan))


def _convolution_trials(base, spectra, learn, K, size):
    """The trials of :func:`_batch_trials` when every map is a causal convolution (lower
    triangular Toeplitz on the trial's N samples): such maps commute.

    With e_k = e_0 + T_ev V_k and V_{k+1} = T_w (u_0 + T_uv V_k), the part of the error the
    learning moves, y_k = T_ev V_k, follows y_{k+1} = y_1 + T_M y_k with T_M = T_w T_uv and
    y_1 = T_ev T_w u_0: one convolution per trial (two real FFTs) instead of two and the
    learning law, the same trials to rounding. ``base``, ``spectra``: (2, D, N) responses to
    y_d and (2, D, size//2 + 1) spectra of the Markov parameters, channels (e, u).
    """
    n = base.shape[-1]
    pulse = np.zeros((1, n))
    pulse[0, 0] = 1.0
    law = scipy.fft.rfft(learn(pulse), size, axis=-1)                       # T_w's pulse response
    loop_law = scipy.fft.irfft(spectra[1] * law, size, axis=-1)[:, :n]       # T_M's, truncated to N
    loop_law = scipy.fft.rfft(loop_law, size, axis=-1)
    first = scipy.fft.irfft(spectra[0] * scipy.fft.rfft(learn(base[1]), size, axis=-1), size, axis=-1)[:, :n]
    history, y, previous = np.empty((base.shape[1], K)), np.zeros_like(first), None
    for k in range(K):
        e = base[0] + y
        history[:, k] = rms(e)
        if k == K - 2:
            previous = e
        if k < K - 1:
            y = first + scipy.fft.irfft(loop_law * scipy.fft.rfft(y, size, axis=-1), size, axis=-1)[:, :n] \
                if k else first
    return history, (rms(e - previous) if K > 1 else np.full(base.shape[1], np.nan))


def _channels(responses) -> np.ndarray:
    """(2, D, N) from D responses (N, 2): channel first, contiguous along the samples."""
    return np.ascontiguousarray(np.stack(responses).transpose(2, 0, 1))


def _at_rest(recursion: Recursion) -> Recursion:
    """The same recursion with no initial-state offset: its pulse response is the Markov parameters."""
    return Recursion.of(recursion.A, recursion.B, recursion.C, recursion.D)
