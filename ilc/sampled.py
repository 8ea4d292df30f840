"""Exact sampled-data simulation of the feedback loop of one ILC trial.

Within a trial the loop of figure 5.2 is linear and time invariant, and every signal that
enters it is known at the samples t_n = n dt: the reference y_d, which is a continuous
signal and is interpolated linearly between samples (first-order hold, FOH), and the learned
input V, which the rig stores as samples and plays through its DAC (zero-order hold, ZOH, the
default; FOH models a continuous-time learning law as in the thesis's SIMULINK runs). With
either hold, the samples of every output are an exact discrete LTI function of the input
samples (Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, sec. 6.3.2 for the
FOH equivalent). A trial is then a causal convolution with the Markov parameters of that
discrete system, computed once, and evaluated by FFT: exact to rounding, with no time step
other than the sampling itself.

A digital controller (the exported one, discrete at dt) makes the whole loop discrete at the
samples: the plant between the DAC's zero-order hold and the encoder's sampler is its ZOH
equivalent, and only the samples of y_d matter (:func:`digital_loop`). With the rig's
nonlinearities, encoder quantization, measurement noise and command saturation
(:class:`ilc.rig.RigEffects`), the loop is simulated sample by sample by the same state-space
recursions (:func:`ilc.rig.rig_trial`, a compiled loop: a reading is rounded, so a trial is no
convolution).

Long records (``method="recursive"``): the convolution needs the horizon's Markov parameters and
their spectrum (two n x 2 arrays per loop, an FFT of 2n points per trial), which at 10^6 samples
costs more than the trials. The same hold equivalent can instead be run as its state recursion
(:class:`Recursion`, a compiled loop, :func:`ilc._kernels.state_space_response`): no setup, one
state in memory, N (n + 2)(n + 1) multiply-adds per trial for a loop of n states. It is a loop
and not ``scipy.signal.lfilter``/``sosfilt`` because those need the loop as polynomials or
sections, and the loop's poles cluster near z = 1 (|z| 0.9998 at 4 ms): the coefficients of a
tenth-order polynomial with such roots lose most of their digits, while the balanced
state-space realization the simulator already has keeps them. Both methods give the same
samples to rounding (the tests compare them to 1e-12 relative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.fft
import scipy.linalg

from ilcbase.errors import ModelError
from ilcbase.lti import as_lti, as_statespace, check_siso, sample_time
from robust import tustin

from ._checks import check_choice, check_continuous_siso, check_dt

__all__ = [
    "HOLDS", "METHODS", "FiniteResponse", "Recursion", "SampledLoop", "finite_response", "hold_equivalent",
    "loop_poles", "sampled_loop", "digital_loop",
]

HOLDS = ("zoh", "foh")
METHODS = ("fft", "recursive")


@dataclass(frozen=True)
class FiniteResponse:
    """Exact response of a continuous system to held input samples, on a horizon of n samples.

    ``y[n] = sum_j markov[j] u[n - j] + initial[n] u[0]`` for a system at rest at t = 0. The
    ``initial`` term is zero for ZOH; for FOH it removes the state offset of the FOH
    equivalent, so that the continuous state starts at zero whatever u[0] is.

    Attributes
    ----------
    markov : ndarray, shape (n, p, m)
        Markov parameters of the hold equivalent.
    initial : ndarray, shape (n, p, m)
        Response to u[0] that corrects the hold equivalent's initial state.
    """

    markov: np.ndarray
    initial: np.ndarray
    _size: int = field(init=False, repr=False, compare=False)
    _spectrum: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        # The FFT length is fixed by the horizon; the kernel's spectrum is computed once and
        # reused by every trial.
        size = scipy.fft.next_fast_len(2 * self.markov.shape[0] - 1, real=True)
        object.__setattr__(self, "_size", size)
        object.__setattr__(self, "_spectrum", scipy.fft.rfft(self.markov, size, axis=0))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Outputs (n, p) for inputs ``u`` of shape (n, m), or (n,) for a single input."""
        u = np.asarray(u, dtype=float)
        u2 = u[:, None] if u.ndim == 1 else u
        n = self.markov.shape[0]
        spectrum_u = scipy.fft.rfft(u2, self._size, axis=0)
        y = scipy.fft.irfft(np.einsum("fpm,fm->fp", self._spectrum, spectrum_u), self._size, axis=0)[:n]
        return y + self.initial @ u2[0]

    def many(self, u: np.ndarray) -> np.ndarray:
        """Outputs (D, n) of a single-input single-output response for D inputs ``u`` (D, n) at once."""
        n = self.markov.shape[0]
        spectrum_u = scipy.fft.rfft(u, self._size, axis=-1)
        y = scipy.fft.irfft(self._spectrum[None, :, 0, 0] * spectrum_u, self._size, axis=-1)[:, :n]
        return y + self.initial[None, :, 0, 0] * u[:, :1]


@dataclass(frozen=True)
class Recursion:
    """The same response as :class:`FiniteResponse`, run as the hold equivalent's recursion.

    ``x[n+1] = A x[n] + B u[n]``, ``y[n] = C x[n] + D u[n]``, with ``x[0] = offset u[0]``: zero
    for ZOH; for FOH ``-Gamma_2 u[0]``, the state of the FOH equivalent when the continuous state
    starts at rest (Franklin, Powell & Workman sec. 6.3.2). Any horizon; nothing is stored but
    the matrices.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    offset: np.ndarray

    @classmethod
    def of(cls, A, B, C, D, offset=None) -> "Recursion":
        A, B, C, D = (np.ascontiguousarray(np.asarray(M, float)) for M in (A, B, C, D))
        offset = np.zeros_like(B) if offset is None else np.ascontiguousarray(np.asarray(offset, float))
        return cls(A, B, C, D, offset)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Outputs (n, p) for inputs ``u`` of shape (n, m), or (n,) for a single input."""
        from ._kernels import state_space_response   # numba: imported only where a recursion runs

        u = np.asarray(u, dtype=float)
        u2 = np.ascontiguousarray(u[:, None] if u.ndim == 1 else u)
        y = np.empty((u2.shape[0], self.C.shape[0]))
        if not u2.shape[0]:
            return y
        state_space_response(self.A, self.B, self.C, self.D, u2, self.offset @ u2[0], y)
        return y


@dataclass(frozen=True)
class SampledLoop:
    """The feedback loop of one trial, sampled exactly.

    Inputs are the reference y_d (FOH) and the learned input V (``hold``); outputs the error
    e = y_d - y and the total plant input u = F C e + V, all at the samples.

    Attributes
    ----------
    dt : float
        Sample time, s.
    hold : str
        Hold of V: "zoh" or "foh".
    reference : FiniteResponse or Recursion
        From y_d to (e, u), shape (n, 2, 1) (a Recursion with ``method="recursive"``).
    learned : FiniteResponse or Recursion
        From V to (e, u), shape (n, 2, 1).
    discrete : control.StateSpace
        Hold equivalent from V to (e, u), for sampled frequency responses.
    poles : ndarray
        Poles of the closed loop, all stable: in s (open left half-plane) for a continuous
        controller, in z (open unit disc) for a digital one.
    digital : bool
        True when the controller is discrete (:func:`digital_loop`).
    parts : tuple of control.StateSpace or None
        For a digital loop, (ZOH plant, discrete controller with its filter) at ``dt``: what
        :func:`rig_trial` runs sample by sample.
    method : {"fft", "recursive"}
        How ``reference`` and ``learned`` compute a trial (see the module notes).
    """

    dt: float
    hold: str
    reference: FiniteResponse
    learned: FiniteResponse
    discrete: control.StateSpace
    poles: np.ndarray
    digital: bool = False
    parts: tuple | None = None
    method: str = "fft"

    @property
    def stability_margin(self) -> float:
        """-max Re(p) (1/s) of a continuous loop, 1 - max |z| of a digital one (> 0: stable)."""
        if not self.poles.size:
            return float("inf")
        return float(1.0 - np.abs(self.poles).max()) if self.digital else float(-self.poles.real.max())


def hold_equivalent(sys, dt: float, hold: str = "zoh") -> control.StateSpace:
    """The discrete system whose output samples equal those of ``sys`` under a hold.

    ZOH: Phi = e^{A dt}, Gamma = int_0^dt e^{A s} ds B. FOH (inputs linear between samples):
    B_d = Gamma + (Phi - I) Gamma_2, D_d = D + C Gamma_2 with Gamma_2 = int_0^dt e^{A s}
    (dt - s)/dt ds B, for the state z = x - Gamma_2 u (Franklin, Powell & Workman sec. 6.3.2).

    Parameters
    ----------
    sys : StateSpace or TransferFunction
        Continuous-time system.
    dt : float
        Sample time, s.
    hold : {"zoh", "foh"}

    Returns
    -------
    control.StateSpace
        Discrete-time, sample time ``dt``.
    """
    dt = check_dt(dt)
    check_choice(hold, "hold", HOLDS)
    sys = _balanced(as_statespace(sys))
    Phi, Bd, _, Dd = _hold_matrices(sys, dt, hold)
    return control.ss(Phi, Bd, sys.C, Dd, dt)


def finite_response(sys, dt: float, n: int, hold: str = "zoh", *, method: str = "fft"):
    """Exact sampled response of a continuous system at rest to held inputs, for n samples:
    a :class:`FiniteResponse` ("fft"), or a :class:`Recursion` of any horizon ("recursive")."""
    dt = check_dt(dt)
    check_choice(hold, "hold", HOLDS)
    check_choice(method, "method", METHODS)
    return _response(_balanced(as_statespace(sys)), dt, int(n), hold, method)


def _response(sys, dt, n, hold, method):
    if method == "fft":
        return _finite_response(sys, dt, n, hold)
    Phi, Bd, Gamma2, Dd = _hold_matrices(sys, dt, hold)
    return Recursion.of(Phi, Bd, sys.C, Dd, -Gamma2)


def sampled_loop(plant, controller, dt: float, n: int, *, filter=None, hold: str = "zoh",
                 method: str = "fft") -> SampledLoop:
    """Sample the ILC trial loop of figure 5.2 exactly.

    The loop is u = F C e + V, e = y_d - y, y = G u, with the implementation filter F of
    sec. 5.6 in series with the controller (F = 1 when ``filter`` is None). ``method``: the
    trials by FFT convolution of the horizon's Markov parameters or by the recursion (module notes).

    Raises
    ------
    ModelError
        If the loop is ill-posed (1 + D_G D_C = 0) or unstable: no ILC learns on a loop
        that diverges within one trial.
    """
    dt = check_dt(dt)
    check_choice(hold, "hold", HOLDS)
    check_choice(method, "method", METHODS)
    closed = _loop(plant, controller, filter)
    p = np.linalg.eigvals(closed.A) if closed.nstates else np.zeros(0)
    if p.size and p.real.max() >= 0:
        worst = p[np.argmax(p.real)]
        raise ModelError(
            f"the loop of controller and plant is unstable (closed-loop pole at {worst:.6g}); "
            "the error would diverge within a trial, so no learning law can converge"
        )
    r_part = control.ss(closed.A, closed.B[:, :1], closed.C, closed.D[:, :1])
    v_part = control.ss(closed.A, closed.B[:, 1:], closed.C, closed.D[:, 1:])
    Phi, Bd, _, Dd = _hold_matrices(v_part, dt, hold)
    return SampledLoop(
        dt=dt,
        hold=hold,
        reference=_response(r_part, dt, n, "foh", method),
        learned=_response(v_part, dt, n, hold, method),
        discrete=control.ss(Phi, Bd, v_part.C, Dd, dt),
        poles=p, method=method,
    )


def loop_poles(plant, controller, *, filter=None) -> np.ndarray:
    """Poles of the trial loop u = F C e + V, e = y_d - G u: in s for a continuous controller
    (stable: all Re < 0), in z for a discrete one, with the ZOH plant at its sample time
    (stable: all |z| < 1)."""
    if is_discrete(controller):
        dt = sample_time(controller)
        closed = _closed_loop(_sampled_plant(plant, dt), _digital_controller(controller, dt, filter))
    else:
        closed = _loop(plant, controller, filter)
    return np.linalg.eigvals(closed.A) if closed.nstates else np.zeros(0, complex)


def is_discrete(sys) -> bool:
    """True for a discrete-time system with states (a static gain fits either time base)."""
    sys = as_lti(sys)
    return bool(sys.nstates if isinstance(sys, control.StateSpace) else np.asarray(sys.poles()).size) \
        and control.isdtime(sys, strict=True)


def digital_loop(plant, controller, dt: float, n: int, *, filter=None, method: str = "fft") -> SampledLoop:
    """The trial loop with a digital controller, exactly at the samples.

    The controller C (and a filter F in series with it) runs at ``dt``; the continuous plant
    sits between the DAC (zero-order hold) and the encoder (sampler), i.e. it is its ZOH
    equivalent at the samples. Inputs: y_d and V at the samples; outputs e and u = F C e + V.

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        Continuous plant G, or a plant already discrete at ``dt`` (a model of the samples:
        used as it is).
    controller : StateSpace or TransferFunction
        Discrete controller with sample time ``dt`` (e.g. the exported sections'
        :func:`robust.sos_statespace`).
    dt : float
        Sample time, s.
    n : int
        Samples per trial.
    filter : TransferFunction or StateSpace, optional
        Discrete at ``dt``, or continuous (then discretized by Tustin, as the export does).
    method : {"fft", "recursive"}
        Trials by the horizon's Markov parameters or by the loop's recursion (module notes).

    Raises
    ------
    ModelError
        If the controller is not discrete at ``dt``, the loop is ill-posed, or unstable
        (largest |z| named).
    """
    dt = check_dt(dt)
    check_choice(method, "method", METHODS)
    K = _digital_controller(controller, dt, filter)
    return _digital_loop(_sampled_plant(plant, dt), K, dt, n, method)


def _digital_loop(Gd, K, dt, n, method) -> SampledLoop:
    """:func:`digital_loop` of a plant at the samples and a controller with its filter, both
    checked (a Monte Carlo checks its one controller once, not once per draw)."""
    closed = _closed_loop(Gd, K)
    p = np.linalg.eigvals(closed.A) if closed.nstates else np.zeros(0, complex)
    if p.size and np.abs(p).max() >= 1.0:
        worst = p[np.argmax(np.abs(p))]
        raise ModelError(
            f"the digital loop of controller and plant is unstable at dt = {dt:g} s (closed-loop pole at "
            f"z = {worst:.6g}, |z| = {abs(worst):.6g}); the error would diverge within a trial, so no learning "
            "law can converge"
        )
    A, B, C, D = closed.A, closed.B, closed.C, closed.D
    if method == "fft":
        empty = np.zeros((n, 2, 1))
        reference = FiniteResponse(_markov(A, B[:, :1], C, D[:, :1], n), empty)
        learned = FiniteResponse(_markov(A, B[:, 1:], C, D[:, 1:], n), empty)
    else:
        reference, learned = Recursion.of(A, B[:, :1], C, D[:, :1]), Recursion.of(A, B[:, 1:], C, D[:, 1:])
    return SampledLoop(
        dt=dt, hold="zoh", reference=reference, learned=learned,
        discrete=control.ss(A, B[:, 1:], C, D[:, 1:], dt), poles=p, digital=True, parts=(Gd, K), method=method,
    )


def _sampled_plant(plant, dt) -> control.StateSpace:
    """The plant at the samples: the ZOH equivalent of a continuous plant, or a plant already
    discrete at ``dt`` (a model of the samples, e.g. a perturbation of the ZOH nominal)."""
    if is_discrete(plant):
        G = as_statespace(check_siso(as_lti(plant, "plant"), "plant"), "plant")
        if not math.isclose(sample_time(G), dt, rel_tol=1e-12):
            raise ModelError(f"'plant' is discrete with dt = {G.dt}, but the controller runs at dt = {dt:g} s")
        return G
    return hold_equivalent(check_continuous_siso(plant, "plant"), dt, "zoh")


def _digital_controller(controller, dt, filter) -> control.StateSpace:
    C = as_statespace(check_siso(as_lti(controller, "controller"), "controller"), "controller")
    if not is_discrete(C) or not math.isclose(sample_time(C), dt, rel_tol=1e-12):
        raise ModelError(f"'controller': expected a discrete controller with sample time dt = {dt:g} s, "
                         f"got dt = {C.dt}")
    if filter is None:
        return C
    F = as_statespace(check_siso(as_lti(filter, "filter"), "filter"), "filter")
    if is_discrete(F):
        if not math.isclose(sample_time(F), dt, rel_tol=1e-12):
            raise ModelError(f"'filter' is discrete with dt = {F.dt}, but the controller runs at dt = {dt:g} s")
    else:
        F = tustin(F, dt, name="filter")   # run digitally beside the controller, as exported
    return control.ss(*_series(F, C), dt)


def _series(F, C):
    """(A, B, C, D) of F after C (u = F C e), discrete, states: C's then F's."""
    n_c, n_f = C.nstates, F.nstates
    A = np.block([[C.A, np.zeros((n_c, n_f))], [F.B @ C.C, F.A]])
    B = np.vstack([C.B, F.B @ C.D])
    return A, B, np.hstack([F.D @ C.C, F.C]), F.D @ C.D


def _loop(plant, controller, filter) -> control.StateSpace:
    G = check_continuous_siso(plant, "plant")
    C = check_continuous_siso(controller, "controller")
    if filter is not None:
        C = as_statespace(check_continuous_siso(filter, "filter")) * as_statespace(C)
    return _closed_loop(_balanced(as_statespace(G)), _balanced(as_statespace(C)))


def _closed_loop(G: control.StateSpace, K: control.StateSpace) -> control.StateSpace:
    """Inputs (y_d, V), outputs (e, u) of e = y_d - G u, u = K e + V, solved for the D loop
    (the same algebra in continuous and in discrete time; the result carries no sample time)."""
    Ap, Bp, Cp, Dp = (np.asarray(M, float) for M in (G.A, G.B, G.C, G.D))
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (K.A, K.B, K.C, K.D))
    posed = 1.0 + Dp[0, 0] * Dc[0, 0]
    if abs(posed) < 1e-12:
        raise ModelError("the loop is ill-posed: 1 + D_plant D_controller = 0 (algebraic loop)")
    n_p, n_c = Ap.shape[0], Ac.shape[0]
    Ce = np.hstack([-Cp, -Dp @ Cc]) / posed
    De = np.array([[1.0, -Dp[0, 0]]]) / posed
    Cu = np.hstack([np.zeros((1, n_p)), Cc]) + Dc @ Ce
    Du = Dc @ De + np.array([[0.0, 1.0]])
    A = np.block([[Ap, np.zeros((n_p, n_c))], [np.zeros((n_c, n_p)), Ac]]) + np.vstack([Bp @ Cu, Bc @ Ce])
    B = np.vstack([Bp @ Du, Bc @ De])
    return control.ss(A, B, np.vstack([Ce, Cu]), np.vstack([De, Du]))


def _balanced(sys: control.StateSpace) -> control.StateSpace:
    """Diagonal similarity balancing: canonical forms of TFs with coefficients ~1e9 are badly
    scaled, and the matrix exponential and powers below lose digits on them."""
    if sys.nstates == 0:
        return sys
    A, (scale, _) = scipy.linalg.matrix_balance(np.asarray(sys.A, float), permute=False, separate=True)
    return control.ss(A, sys.B / scale[:, None], sys.C * scale[None, :], sys.D)


def _hold_matrices(sys: control.StateSpace, dt: float, hold: str):
    """(Phi, B_d, Gamma_2, D_d) of the hold equivalent; Gamma_2 = 0 for ZOH."""
    A, B, C, D = (np.asarray(M, float) for M in (sys.A, sys.B, sys.C, sys.D))
    n, m = B.shape
    if n == 0:
        return A, B, B, D
    if hold == "zoh":
        block = np.zeros((n + m, n + m))
        block[:n, :n], block[:n, n:] = A * dt, B * dt
        E = scipy.linalg.expm(block)
        return E[:n, :n], E[:n, n:], np.zeros_like(B), D
    block = np.zeros((n + 2 * m, n + 2 * m))
    block[:n, :n], block[:n, n : n + m] = A * dt, B * dt
    block[n : n + m, n + m :] = np.eye(m)
    E = scipy.linalg.expm(block)
    Phi, Gamma1, Gamma2 = E[:n, :n], E[:n, n : n + m], E[:n, n + m :]
    # Gamma1 - Gamma2 weights u[n], Gamma2 weights u[n+1]: shift the state by Gamma2 u.
    return Phi, Gamma1 + (Phi - np.eye(n)) @ Gamma2, Gamma2, D + C @ Gamma2


def _finite_response(sys: control.StateSpace, dt: float, n: int, hold: str) -> FiniteResponse:
    Phi, Bd, Gamma2, Dd = _hold_matrices(sys, dt, hold)
    C = np.asarray(sys.C, float)
    markov = _markov(Phi, Bd, C, Dd, n)
    if hold == "zoh" or Phi.shape[0] == 0:
        return FiniteResponse(markov, np.zeros_like(markov))
    free = _powers_times(Phi, -Gamma2, n)  # Phi^k (-Gamma2), k = 0..n-1
    return FiniteResponse(markov, np.einsum("pi,kim->kpm", C, free))


def _markov(Phi, Bd, C, Dd, n: int) -> np.ndarray:
    """h[0] = D, h[k] = C Phi^(k-1) B for k = 1..n-1."""
    out = np.empty((n,) + Dd.shape)
    out[0] = Dd
    if n > 1:
        out[1:] = np.einsum("pi,kim->kpm", C, _powers_times(Phi, Bd, n - 1))
    return out


def _powers_times(Phi: np.ndarray, X: np.ndarray, count: int) -> np.ndarray:
    """Phi^k X for k = 0..count-1, by blocks of ~sqrt(count) powers (a few dozen matrix
    products instead of thousands of Python-level ones)."""
    size, m = X.shape
    out = np.empty((count, size, m))
    if count == 0:
        return out
    block = max(1, int(np.sqrt(count)))
    first = np.empty((block, size, m))
    first[0] = X
    for k in range(1, block):
        first[k] = Phi @ first[k - 1]
    step = np.linalg.matrix_power(Phi, block)
    current = first
    for start in range(0, count, block):
        stop = min(count, start + block)
        out[start:stop] = current[: stop - start]
        current = np.einsum("ij,kjm->kim", step, current)
    return out
