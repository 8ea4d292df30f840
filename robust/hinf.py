"""H-infinity synthesis of an output-feedback controller (the K-step of D-K iteration).

The controller comes from SLICOT's SB10AD (Glover-Doyle formulas with loop shifting, via
``slycot.sb10ad``) called for one gamma at a time; the optimal gamma is bracketed and
bisected here, so the tolerance is ours and stated, and no search starts from 1e100.
A gamma counts as achieved only when the closed loop ``F_l(P, K)`` rebuilt from ``P`` and
``K`` is stable; the controller returned must also have that loop's H-infinity norm (SLICOT
AB13DD) within its gamma (to a tenth of the bisection tolerance), else the next higher
achieved gamma is taken.

Feasibility is decided by the toolkit, not by SLICOT: before any SB10AD call, the
conditions of Zhou, Doyle & Glover thm. 17.1 are checked here (the D11 (Parrott) bound;
existence and positivity of the Riccati solutions X and Y from the Hamiltonians' stable
invariant subspaces; rho(X Y) < gamma^2). A gamma that fails them is proved infeasible
(``gamma_lower`` is the largest such); one that passes is achieved only when a controller
is built and its loop checked. Neither SLICOT outcome is trusted alone: SB10AD reads its D11
floor from a workspace slot that the second DGESVD call overwrites for some plant sizes
(e.g. nw = 3, nz = 2, ncon = 1, nmeas = 2: the slot holds DGESVD's optimal workspace size,
67), so it refuses achievable gammas with info = 6 (there SB10FD, the same SB10PD/QD/RD
formulas without that floor, builds the controller); and SB10RD checks only that
I - X Y / gamma^2 is invertible, so its central controller can stabilize the loop at a gamma
it does not achieve, which misled the bisection on random plants (issue 12).

References: Glover & Doyle (1988), "State-space formulae for all stabilizing controllers
that satisfy an H-infinity norm bound"; Zhou, Doyle & Glover, *Robust and Optimal Control*
(1996), sec. 14.5 (assumptions A1-A4) and 17.1 (loop shifting); Skogestad & Postlethwaite,
*Multivariable Feedback Control*, 2nd ed. (2005), sec. 9.3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
import slycot
from slycot.exceptions import SlycotArithmeticError

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import AssumptionError, ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, is_continuous

from ._realization import scaled
from .lft import lft_lower

__all__ = ["HinfResult", "hinf_synthesis", "hinfsyn", "check_hinf_assumptions", "hinf_norm",
           "riccati_infeasibility"]

# SB10AD/SB10FD info codes for "no controller built at this gamma" (6, 7, 8, 12: not
# admissible or a Riccati equation failed; 9, 11: singular loop-shift matrices). None of them
# is taken as proof of infeasibility (see the module docstring).
_INFEASIBLE_INFO = frozenset({6, 7, 8, 9, 11, 12})
_SQRT_EPS = math.sqrt(np.finfo(float).eps)
# Near the optimum SB10AD's central controller may exceed its gamma by a few 1e-6 relative
# (ill-conditioned Riccati solutions); a gamma counts as achieved when the rebuilt closed
# loop's norm is within this fraction of the bisection tolerance of it.
_NORM_SLACK_FRACTION = 0.1
_GROWTH = 4.0
# Riccati conditions (thm. 17.1) count as failed only beyond these margins (see
# riccati_infeasibility): eigenvalues this close to the axis relative to ||H||; a stable
# subspace basis U1 this ill-conditioned; eigenvalues of X this negative relative to ||X||;
# rho(X Y) this far above gamma^2.
_AXIS_RTOL = 1e-10
_SUBSPACE_COND = 1e12
_PSD_RTOL = 1e-8
_COUPLING_RTOL = 1e-8


@dataclass(frozen=True)
class HinfResult:
    """An H-infinity controller with the evidence that it achieves its bound.

    Attributes
    ----------
    controller : StateSpace
        K, from the measurements (last ``nmeas`` outputs of P) to the controls (last ``ncon``
        inputs of P).
    closed_loop : StateSpace
        ``F_l(P, K)`` rebuilt from P and K (not SB10AD's own closed loop).
    gamma : float
        The level K was built for; ``achieved_norm <= gamma (1 + rtol / 10)`` (near the
        optimum SB10AD's controller may exceed its level by rounding, a few 1e-6 relative).
    gamma_lower : float
        The largest gamma the toolkit proved infeasible (the Riccati conditions of Zhou,
        Doyle & Glover thm. 17.1 fail there), or the Parrott lower bound from D11 when no
        tried gamma was refuted. The optimum lies in ``[gamma_lower, gamma]``.
    rtol : float
        Relative bisection tolerance: ``gamma / gamma_lower - 1 <= rtol`` unless the search
        reached ``gamma_lower == 0``, or a level where the conditions hold but SLICOT built
        no stabilizing controller (rounding at the optimum) was taken as not achieved
        without being refuted; then the bracket is wider and only what was proved is said.
    achieved_norm : float
        ``||F_l(P, K)||_inf`` computed by AB13DD on the rebuilt closed loop.
    peak_frequency : float
        Frequency (rad/s) of that norm.
    stability_margin : float
        ``-max Re(eig)`` of the closed-loop state matrix (> 0).
    rcond : tuple of 4 floats
        SB10AD's reciprocal condition numbers (control and measurement transformations,
        X- and Y-Riccati equations) for the returned controller.
    evaluations : int
        Number of SB10AD calls the search made.
    """

    controller: control.StateSpace
    closed_loop: control.StateSpace
    gamma: float
    gamma_lower: float
    rtol: float
    achieved_norm: float
    peak_frequency: float
    stability_margin: float
    rcond: tuple
    evaluations: int

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        return {
            "controller": encode_system(self.controller),
            "closed_loop": encode_system(self.closed_loop),
            "gamma": self.gamma,
            "gamma_lower": self.gamma_lower,
            "rtol": self.rtol,
            "achieved_norm": self.achieved_norm,
            "peak_frequency": self.peak_frequency,
            "stability_margin": self.stability_margin,
            "rcond": list(self.rcond),
            "evaluations": self.evaluations,
        }

    def __iter__(self):
        """Unpack as python-control's ``hinfsyn``: ``K, CL, gam, rcond = hinfsyn(P, nmeas, ncon)``."""
        return iter((self.controller, self.closed_loop, self.gamma, self.rcond))

    @classmethod
    def from_dict(cls, record: dict) -> "HinfResult":
        fields = dict(record)
        fields["controller"] = decode_system(record["controller"], "HinfResult.controller")
        fields["closed_loop"] = decode_system(record["closed_loop"], "HinfResult.closed_loop")
        fields["rcond"] = tuple(float(x) for x in record["rcond"])
        return cls(**fields)


def hinf_synthesis(
    P,
    nmeas: int,
    ncon: int,
    *,
    gamma_range: tuple[float, float] | None = None,
    rtol: float = 1e-3,
    gamma_max: float = 1e8,
) -> HinfResult:
    """Near-optimal H-infinity output-feedback controller for a generalized plant.

    Minimizes ``||F_l(P, K)||_inf`` over stabilizing K by bisection on gamma, each step one
    SB10AD solution (Glover & Doyle 1988; Zhou, Doyle & Glover 1996, thm. 17.1).

    Parameters
    ----------
    P : StateSpace or TransferFunction
        Continuous generalized plant; inputs ``[w; u]``, outputs ``[z; y]``.
    nmeas, ncon : int
        Number of measurements y (last outputs) and controls u (last inputs).
    gamma_range : (float, float), optional
        A guess ``(low, high)`` for the optimal gamma, e.g. from the previous D-K iteration.
        The search widens it when it does not bracket the optimum, so a poor guess costs
        SB10AD calls, not correctness. Default: from the D11 lower bound and 1.
    rtol : float
        Relative tolerance of the bisection on gamma, in (0, 1).
    gamma_max : float
        Give up (DesignError) when no gamma up to this value is achievable.

    Returns
    -------
    HinfResult

    Raises
    ------
    AssumptionError
        When an assumption A1-A4 fails; the message says what it means and the remedy.
    DesignError
        When no stabilizing controller reaches ``gamma_max``.
    """
    P = as_statespace(P, "P")
    _check_problem(P, nmeas, ncon)
    rtol = _check_rtol(rtol)
    check_hinf_assumptions(P, nmeas, ncon)
    low, high = _initial_bracket(P, nmeas, ncon, gamma_range)
    return _bisect(_balanced(P), nmeas, ncon, low, high, rtol, float(gamma_max))


hinfsyn = hinf_synthesis


def check_hinf_assumptions(P, nmeas: int, ncon: int) -> None:
    """Check the standard H-infinity assumptions A1-A4 and raise on the first violation.

    A1: (A, B2) stabilizable and (C2, A) detectable; A2: D12 full column rank and D21 full
    row rank; A3/A4: P12 and P21 have no zeros on the imaginary axis (Zhou, Doyle & Glover
    1996, sec. 14.1). Each error names the assumption, its physical meaning, and the usual
    remedy.
    """
    P = as_statespace(P, "P")
    _check_problem(P, nmeas, ncon)
    # the PBH and zero tests are not invariant under state scaling: a realization scaled
    # over 1e8 took a controllable mode for an uncontrollable one (TB01ID's scaling is exact)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = _partition(_balanced(P), nmeas, ncon)
    _check_stabilizable(A, B2)
    _check_stabilizable(A.T, C2.T, detect=True)
    _check_rank_d12(D12, P)
    _check_rank_d21(D21, P)
    _check_axis_zeros(A, B2, C1, D12, "A3", "P12 (controls -> performance outputs)")
    _check_axis_zeros(A.T, C2.T, B1.T, D21.T, "A4", "P21 (disturbances -> measurements)")


def hinf_norm(sys) -> tuple[float, float]:
    """H-infinity norm of a stable continuous system and its peak frequency (SLICOT AB13DD)."""
    sys = as_statespace(sys, "sys")
    if sys.nstates == 0:
        return float(np.linalg.norm(sys.D, 2)), 0.0
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    gpeak, fpeak = slycot.ab13dd(
        "C", "I", "S", "D", n, m, p, sys.A, np.eye(n), sys.B, sys.C, sys.D, 1e-10
    )
    return float(gpeak), float(fpeak)


def _check_problem(P, nmeas, ncon) -> None:
    if not is_continuous(P):
        raise ModelError(f"'P': expected a continuous-time generalized plant, got dt={P.dt}")
    for name, value in (("nmeas", nmeas), ("ncon", ncon)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ConfigError(f"'{name}': expected a positive integer, got {value!r}")
    if nmeas >= P.noutputs or ncon >= P.ninputs:
        raise ModelError(
            f"'P' has {P.noutputs} outputs and {P.ninputs} inputs; nmeas={nmeas} and ncon={ncon} "
            "must leave at least one performance output and one disturbance input"
        )
    if not np.all(np.isfinite(np.concatenate([np.ravel(P.A), np.ravel(P.B), np.ravel(P.C), np.ravel(P.D)]))):
        raise ModelError("'P': state-space matrices contain NaN or infinite entries")


def _check_rtol(rtol) -> float:
    if not (isinstance(rtol, (int, float)) and 0.0 < rtol < 1.0):
        raise ConfigError(f"'rtol': expected a relative tolerance in (0, 1), got {rtol!r}")
    return float(rtol)


def _partition(P, nmeas, ncon):
    nz, nw = P.noutputs - nmeas, P.ninputs - ncon
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    return (A, B[:, :nw], B[:, nw:], C[:nz], C[nz:], D[:nz, :nw], D[:nz, nw:], D[nz:, :nw], D[nz:, nw:])


def _check_stabilizable(A, B, detect=False) -> None:
    n = A.shape[0]
    scale = max(1.0, np.linalg.norm(np.hstack([A, B]), 2))
    for lam in np.linalg.eigvals(A):
        if lam.real < -_SQRT_EPS * max(1.0, abs(lam)):
            continue
        pbh = np.hstack([A - lam * np.eye(n), B])
        if scipy.linalg.svdvals(pbh)[-1] <= _SQRT_EPS * scale:
            if detect:
                raise AssumptionError(
                    f"violation of assumption A1 (detectability of (C2, A)): the mode at s = {lam:.6g} "
                    "is not stable and not seen by the measurements, so no controller can stabilize it. "
                    "Usually a weight with a pole on the imaginary axis sits outside the loop; "
                    "remedy: move that pole slightly into the left half-plane (e.g. s + 1e-4 instead of s)"
                )
            raise AssumptionError(
                f"violation of assumption A1 (stabilizability of (A, B2)): the mode at s = {lam:.6g} "
                "is not stable and cannot be moved by the control inputs. Usually a weight with a pole "
                "on the imaginary axis sits outside the loop; remedy: move that pole slightly into the "
                "left half-plane (e.g. s + 1e-4 instead of s)"
            )


def _check_rank_d12(D12, P) -> None:
    sv = scipy.linalg.svdvals(D12) if D12.size else np.zeros(0)
    if D12.shape[0] < D12.shape[1] or sv.size == 0 or sv[-1] <= _SQRT_EPS * max(1.0, np.abs(P.D).max()):
        raise AssumptionError(
            f"violation of assumption A2: D12 ({D12.shape[0]}x{D12.shape[1]}, singular values "
            f"{np.array2string(sv, precision=3)}) must have full column rank: every control input "
            "needs a nonzero penalty at infinite frequency, or the optimal controller has infinite "
            "bandwidth. Remedy: add a small weight on the control signal, e.g. a performance output 1e-3*u"
        )


def _check_rank_d21(D21, P) -> None:
    sv = scipy.linalg.svdvals(D21) if D21.size else np.zeros(0)
    if D21.shape[1] < D21.shape[0] or sv.size == 0 or sv[-1] <= _SQRT_EPS * max(1.0, np.abs(P.D).max()):
        raise AssumptionError(
            f"violation of assumption A2: D21 ({D21.shape[0]}x{D21.shape[1]}, singular values "
            f"{np.array2string(sv, precision=3)}) must have full row rank: every measurement must "
            "carry noise at infinite frequency, or the optimal controller would differentiate it "
            "perfectly. Remedy: add a small sensor-noise weight, e.g. a disturbance 1e-3*n added to "
            "each measurement"
        )


def _check_axis_zeros(A, B, C, D, label, what) -> None:
    n, m = B.shape
    p = C.shape[0]
    if n == 0:
        return
    nu, *_rest, Af, Bf = slycot.ab08nd(n, m, p, A, B, C, D, equil="S")
    if nu == 0:
        return
    zeros = scipy.linalg.eigvals(Af[:nu, :nu], Bf[:nu, :nu])
    zeros = zeros[np.isfinite(zeros)]
    on_axis = zeros[np.abs(zeros.real) <= _SQRT_EPS * np.maximum(1.0, np.abs(zeros))]
    if on_axis.size:
        z = on_axis[np.argmin(np.abs(on_axis))]
        raise AssumptionError(
            f"violation of assumption {label}: {what} has a zero at s = {z:.6g} on the imaginary axis, "
            f"so at {abs(z.imag):.6g} rad/s the signals cannot be influenced (usually an integrator or "
            "a notch in a weight). Remedy: shift that weight's pole or zero slightly into the left "
            "half-plane, e.g. s + 1e-4 instead of s"
        )


def _parrott_bound(P, nmeas, ncon) -> float:
    """gamma_opt >= max(||U12perp' D11||, ||D11 V21perp||) (Zhou, Doyle & Glover, sec. 17.2)."""
    _, _, _, _, _, D11, D12, D21, _ = _partition(P, nmeas, ncon)
    u_perp = scipy.linalg.null_space(D12.T)
    v_perp = scipy.linalg.null_space(D21)
    left = np.linalg.norm(u_perp.T @ D11, 2) if u_perp.size else 0.0
    right = np.linalg.norm(D11 @ v_perp, 2) if v_perp.size else 0.0
    return float(max(left, right))


def _initial_bracket(P, nmeas, ncon, gamma_range):
    floor = _parrott_bound(P, nmeas, ncon)
    if gamma_range is None:
        return floor, max(1.0, 2.0 * floor)
    try:
        low, high = (float(g) for g in gamma_range)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"'gamma_range': expected (low, high), got {gamma_range!r}") from exc
    if not (np.isfinite(low) and np.isfinite(high) and 0.0 <= low < high):
        raise ConfigError(f"'gamma_range': expected finite 0 <= low < high, got {gamma_range!r}")
    return max(low, floor), max(high, 1.0001 * max(low, floor))


def _balanced(P) -> control.StateSpace:
    """Diagonal state scaling (SLICOT TB01ID); the transfer function is unchanged."""
    return scaled(P)


def riccati_infeasibility(P, nmeas: int, ncon: int, gamma: float) -> str | None:
    """Why no stabilizing controller reaches ``||F_l(P, K)||_inf < gamma``, or None.

    The conditions of Zhou, Doyle & Glover (1996), thm. 17.1, checked directly: (i) gamma
    above the D11 bound; (ii) the Hamiltonian H of the X equation has no eigenvalue on the
    imaginary axis, its stable subspace [U1; U2] has U1 invertible and X = U2 U1^-1 >= 0;
    (iii) the same for Y (the dual equation); (iv) rho(X Y) < gamma^2. With

        R = [D11 D12]' [D11 D12] - diag(gamma^2 I, 0),
        H = [A 0; -C1'C1 -A'] - [B; -C1' [D11 D12]] R^-1 [[D11 D12]' C1, B'],

    the conditions hold in the plant's own coordinates (they are invariant under the
    orthogonal and input/output scalings SB10PD uses to normalize D12 and D21), and D22
    does not enter them (loop shifting). A condition counts as failed only when it fails
    clearly (eigenvalues on the axis to 1e-10 of ||H||, negative eigenvalues of X beyond
    1e-8 of ||X||, rho beyond gamma^2 by 1e-8; nothing when gamma is within rounding of the
    D11 bound, where R is singular), so None means "not refuted", not "achieved": a
    controller is achieved only when one is built and checked.
    """
    P = as_statespace(P, "P")
    _check_problem(P, nmeas, ncon)
    return _refutation(_partition(P, nmeas, ncon), _parrott_bound(P, nmeas, ncon), float(gamma))


def _refutation(parts, floor, gamma):
    """Kernel of :func:`riccati_infeasibility` on a partitioned plant and its D11 bound."""
    A, B1, B2, C1, C2, D11, D12, D21, _ = parts
    if gamma <= floor:
        return f"gamma = {gamma:.6g} is not above the D11 (Parrott) bound {floor:.6g}"
    X, why = _riccati(A, np.hstack([B1, B2]), C1, np.hstack([D11, D12]), B1.shape[1], gamma)
    if why:
        return f"X equation: {why}"
    Y, why = _riccati(A.T, np.hstack([C1.T, C2.T]), B1.T, np.vstack([D11, D21]).T, C1.shape[0], gamma)
    if why:
        return f"Y equation: {why}"
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y)))) if A.size else 0.0
    if rho > gamma**2 * (1.0 + _COUPLING_RTOL):
        return f"rho(X Y) = {rho:.6g} is not below gamma^2 = {gamma**2:.6g}"
    return None


def _riccati(A, B, C1, D1, nw, gamma):
    """(X, None) with X the stabilizing solution of the H-infinity Riccati equation of
    thm. 17.1, or (None, reason) when it does not exist or is not positive semidefinite."""
    n = A.shape[0]
    if n == 0:
        return np.zeros((0, 0)), None
    R = D1.T @ D1
    R[:nw, :nw] -= gamma**2 * np.eye(nw)
    if np.linalg.cond(R) > _SUBSPACE_COND:
        return np.zeros((n, n)), None   # gamma at the D11 bound to rounding: nothing is refuted
    left = np.vstack([B, -C1.T @ D1])
    right = np.linalg.solve(R, np.hstack([D1.T @ C1, B.T]))
    H = np.empty((2 * n, 2 * n))
    H[:n, :n], H[:n, n:], H[n:, :n], H[n:, n:] = A, 0.0, -C1.T @ C1, -A.T
    H -= left @ right
    # Balancing (a diagonal similarity) keeps the eigenvalues and makes them accurate when
    # R^-1 is large (gamma near the D11 bound); the axis test is relative to each eigenvalue.
    Hb, T = scipy.linalg.matrix_balance(H, permute=False, separate=True)
    scale = T[0]
    try:
        Tq, Z, stable = scipy.linalg.schur(Hb, output="real", sort="lhp")
        lam = np.linalg.eigvals(Tq)     # quasi-triangular: cheap
    except np.linalg.LinAlgError:       # reordering moved eigenvalues across the axis
        Z, stable, lam = None, 0, np.linalg.eigvals(Hb)
    floor = 100.0 * np.finfo(float).eps * np.linalg.norm(Hb, 1)
    on_axis = lam[np.abs(lam.real) <= _AXIS_RTOL * np.abs(lam) + floor]
    if on_axis.size:
        return None, (f"its Hamiltonian has eigenvalues on the imaginary axis (e.g. {on_axis[0]:.4g}), "
                      "so no stabilizing solution exists")
    if Z is None:
        return np.zeros((n, n)), None   # eigenvalues too close to the axis to order: undecided
    if stable != n:
        return None, f"its Hamiltonian has {stable} stable eigenvalues, not {n}"
    Z = Z[:, :n] * scale[:, None]
    Z, _ = np.linalg.qr(Z)          # an orthonormal basis of H's own stable subspace
    U1, U2 = Z[:n, :n], Z[n:, :n]
    sv = scipy.linalg.svdvals(U1)
    if sv[-1] < sv[0] / _SUBSPACE_COND:
        return None, "the stable subspace is not complementary (the solution is unbounded)"
    X = np.linalg.solve(U1.T, U2.T).T
    X = 0.5 * (X + X.T)
    eig = np.linalg.eigvalsh(X)
    # X = U2 U1^-1 with [U1; U2] orthonormal: its rounding error scales with ||U1^-1|| >= 1,
    # so X = 0 (e.g. the optimum at the D11 bound) is not refuted by -1e-16 eigenvalues
    if eig[0] < -_PSD_RTOL * max(np.abs(eig).max(), 1.0 / sv[-1]):
        return None, f"the solution is not positive semidefinite (eigenvalue {eig[0]:.4g})"
    return X, None


class _Search:
    """SLICOT calls at single gammas; the closed loop of each is rebuilt and checked stable,
    the norm of the one finally returned is checked against its gamma, and a gamma without
    a controller counts as proved infeasible only when :func:`riccati_infeasibility` says so."""

    def __init__(self, P, nmeas, ncon, rtol):
        self.P, self.nmeas, self.ncon = P, nmeas, ncon
        self.slack = _NORM_SLACK_FRACTION * rtol
        self.evaluations = 0
        self.parts = _partition(P, nmeas, ncon)
        self.floor = _parrott_bound(P, nmeas, ncon)
        self.proved = self.floor   # largest gamma proved infeasible

    def attempt(self, gamma):
        """(gamma, K, closed loop, margin, rcond) when the Riccati conditions are not refuted
        and a controller with a stable loop is built, else None; ``proved`` rises to each
        gamma the conditions refute."""
        self.evaluations += 1
        if _refutation(self.parts, self.floor, gamma):
            self.proved = max(self.proved, gamma)
            return None
        trial, info = self._sb10(slycot.sb10ad, gamma, job=4)
        if trial is None and info == 6:
            # SB10AD's own D11 floor, possibly the overwritten workspace slot: not a proof
            trial, _ = self._sb10(slycot.sb10fd, gamma)
        return trial

    def _sb10(self, routine, gamma, **options):
        """(trial or None, SLICOT info) from SB10AD or SB10FD at one gamma."""
        P = self.P
        try:
            out = routine(P.nstates, P.ninputs, P.noutputs, self.ncon, self.nmeas, gamma,
                          P.A, P.B, P.C, P.D, **options)
        except SlycotArithmeticError as exc:
            if exc.info in _INFEASIBLE_INFO:
                return None, exc.info
            raise DesignError(f"SLICOT failed at gamma={gamma:.6g} (info {exc.info}): {exc}") from exc
        ak, bk, ck, dk = out[1:5] if routine is slycot.sb10ad else out[:4]
        K = control.ss(ak, bk, ck, dk)
        N = lft_lower(P, K)
        margin = -float(np.max(np.linalg.eigvals(N.A).real)) if N.nstates else np.inf
        if not margin > 0.0:
            return None, 0
        return (gamma, K, N, margin, tuple(float(r) for r in out[-1])), 0

    def verified(self, feasible):
        """The lowest-gamma result whose closed-loop norm (AB13DD) is within its gamma, with the norm."""
        for gamma, K, N, margin, rcond in sorted(feasible, key=lambda r: r[0]):
            norm, peak = hinf_norm(N)
            if norm <= gamma * (1.0 + self.slack):
                return gamma, K, N, norm, peak, margin, rcond
        raise DesignError(
            f"no SB10AD controller achieves its gamma on the rebuilt closed loop (tried "
            f"{len(feasible)} levels); numerical trouble in the Riccati solutions: scale the plant"
        )


def _bisect(P, nmeas, ncon, low, high, rtol, gamma_max) -> HinfResult:
    """Widen the bracket until it holds the optimum, then bisect it geometrically.

    An end on the wrong side moves by the bracket's own ratio, squared on each further miss
    (at most x4 per step), so a good guess costs few SB10AD calls and a poor one is corrected
    quickly.
    """
    search = _Search(P, nmeas, ncon, rtol)
    step = _first_step(low, high, rtol)
    feasible = [r for r in [search.attempt(high)] if r is not None]
    while not feasible:
        low, high, step = high, high * step, min(step * step, _GROWTH)
        if high > gamma_max:
            raise DesignError(
                f"no stabilizing controller achieves ||F_l(P, K)||_inf <= {gamma_max:.3g}; "
                "check the weights (they must be stable) and the plant's scaling"
            )
        feasible = [r for r in [search.attempt(high)] if r is not None]
    low, high = _lower_end(search, low, high, rtol, step, feasible)
    while low > 0.0 and high / low - 1.0 > rtol:
        mid = math.sqrt(low * high)
        trial = search.attempt(mid)
        if trial is None:
            low = mid
        else:
            feasible.append(trial)
            high = mid
    gamma, K, N, norm, peak, margin, rcond = search.verified(feasible)
    lower = min(search.proved, low) if low > 0.0 else 0.0
    return HinfResult(K, N, float(gamma), float(lower), rtol, norm, peak, margin, rcond, search.evaluations)


def _first_step(low, high, rtol) -> float:
    return _GROWTH if low <= 0.0 else min(max(high / low, 1.0 + 10.0 * rtol), _GROWTH)


def _lower_end(search, low, high, rtol, step, feasible):
    """Move the low end down until it is infeasible; feasible results join ``feasible``.
    Returns the new (low, high)."""
    if low > 0.0 and high / low - 1.0 <= rtol:
        return low, high
    top = high
    trial_gamma = low if low > 0.0 else high / _GROWTH
    while True:
        trial = search.attempt(trial_gamma)
        if trial is None:
            return trial_gamma, high
        feasible.append(trial)
        high = trial_gamma
        if trial_gamma < 1e-12 * top:
            return 0.0, high
        trial_gamma, step = trial_gamma / step, min(step * step, _GROWTH)
