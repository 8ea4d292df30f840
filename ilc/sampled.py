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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
import scipy.fft
import scipy.linalg

from ilcbase.errors import ModelError
from ilcbase.lti import as_statespace

from ._checks import check_choice, check_continuous_siso, check_dt

__all__ = [
    "HOLDS", "FiniteResponse", "SampledLoop", "finite_response", "hold_equivalent", "loop_poles", "sampled_loop",
]

HOLDS = ("zoh", "foh")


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
    reference : FiniteResponse
        From y_d to (e, u), shape (n, 2, 1).
    learned : FiniteResponse
        From V to (e, u), shape (n, 2, 1).
    discrete : control.StateSpace
        Hold equivalent from V to (e, u), for sampled frequency responses.
    poles : ndarray
        Poles of the continuous closed loop (all in the open left half-plane).
    """

    dt: float
    hold: str
    reference: FiniteResponse
    learned: FiniteResponse
    discrete: control.StateSpace
    poles: np.ndarray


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


def finite_response(sys, dt: float, n: int, hold: str = "zoh") -> FiniteResponse:
    """Exact sampled response of a continuous system at rest to held inputs, for n samples."""
    dt = check_dt(dt)
    check_choice(hold, "hold", HOLDS)
    return _finite_response(_balanced(as_statespace(sys)), dt, int(n), hold)


def sampled_loop(plant, controller, dt: float, n: int, *, filter=None, hold: str = "zoh") -> SampledLoop:
    """Sample the ILC trial loop of figure 5.2 exactly.

    The loop is u = F C e + V, e = y_d - y, y = G u, with the implementation filter F of
    sec. 5.6 in series with the controller (F = 1 when ``filter`` is None).

    Raises
    ------
    ModelError
        If the loop is ill-posed (1 + D_G D_C = 0) or unstable: no ILC learns on a loop
        that diverges within one trial.
    """
    dt = check_dt(dt)
    check_choice(hold, "hold", HOLDS)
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
        reference=_finite_response(r_part, dt, n, "foh"),
        learned=_finite_response(v_part, dt, n, hold),
        discrete=control.ss(Phi, Bd, v_part.C, Dd, dt),
        poles=p,
    )


def loop_poles(plant, controller, *, filter=None) -> np.ndarray:
    """Poles of the continuous trial loop u = F C e + V, e = y_d - G u (stable: all Re < 0)."""
    closed = _loop(plant, controller, filter)
    return np.linalg.eigvals(closed.A) if closed.nstates else np.zeros(0, complex)


def _loop(plant, controller, filter) -> control.StateSpace:
    G = check_continuous_siso(plant, "plant")
    C = check_continuous_siso(controller, "controller")
    if filter is not None:
        C = as_statespace(check_continuous_siso(filter, "filter")) * as_statespace(C)
    return _closed_loop(_balanced(as_statespace(G)), _balanced(as_statespace(C)))


def _closed_loop(G: control.StateSpace, K: control.StateSpace) -> control.StateSpace:
    """Inputs (y_d, V), outputs (e, u) of e = y_d - G u, u = K e + V, solved for the D loop."""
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
