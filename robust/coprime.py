"""Coprime factorization Gn = N1 / N2 with Bezout identity N1 X + N2 Y = 1 (thesis sec. 5.3).

Steps 1-3 of the thesis (Zhou, Doyle & Glover 1996, Theorem 5.9 / sec. 12.2)::

    N1 = [A+BF | B; C+DF | D],  N2 = [A+BF | B; F | 1],
    X  = [A+HC | H; F | 0],     Y  = [A+HC | -(B+HD); F | 1],

with F a stabilizing state feedback (A + BF stable) and H a stabilizing output injection
(A + HC stable). For a stable plant F = 0 and H = 0 are stabilizing, and the same formulas
give N1 = Gn, N2 = 1, X = 0, Y = 1: the internal-model parameterization of the thesis is
this special case, not separate code.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
import scipy.signal

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, check_siso, freqresp, is_stable, sample_time

from ._realization import covering_grid, minimal_realization

__all__ = ["CoprimeFactors", "coprime_factors"]

_METHODS = ("auto", "zero", "lqr", "place")
_BEZOUT_MAX = 1e-6
# A pole this close to the stability boundary counts as on it: F = 0 would leave it in N1.
_MARGIN = 1e-8


@dataclass(frozen=True, eq=False)
class CoprimeFactors:
    """Factors of a SISO plant, with the gains that made them and the measured Bezout residual.

    Attributes
    ----------
    plant : StateSpace
        The realization (A, B, C, D) of Gn the factors are built on.
    N1, N2, X, Y : StateSpace
        Stable factors, Gn = N1 / N2 and N1 X + N2 Y = 1.
    F : ndarray, shape (1, n)
        State feedback, A + B F stable.
    H : ndarray, shape (n, 1)
        Output injection, A + H C stable.
    method : str
        How F and H were chosen: "zero" (stable plant), "lqr" or "place".
    bezout_residual : float
        max over ``omega`` of |N1 X + N2 Y - 1|.
    omega : ndarray
        The frequency grid (rad/s) of the residual.
    """

    plant: control.StateSpace
    N1: control.StateSpace
    N2: control.StateSpace
    X: control.StateSpace
    Y: control.StateSpace
    F: np.ndarray
    H: np.ndarray
    method: str
    bezout_residual: float
    omega: np.ndarray

    @property
    def stable_plant_case(self) -> bool:
        """True for N1 = Gn, N2 = 1, X = 0, Y = 1 (F = 0, H = 0)."""
        return not np.any(self.F) and not np.any(self.H)

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        data = {name: encode_system(getattr(self, name)) for name in ("plant", "N1", "N2", "X", "Y")}
        data.update(F=encode_array(self.F), H=encode_array(self.H), method=self.method,
                    bezout_residual=float(self.bezout_residual), omega=encode_array(self.omega))
        return data

    @classmethod
    def from_dict(cls, data: dict) -> "CoprimeFactors":
        systems = {name: decode_system(data[name], where=f"coprime factors '{name}'")
                   for name in ("plant", "N1", "N2", "X", "Y")}
        return cls(**systems, F=decode_array(data["F"]), H=decode_array(data["H"]), method=data["method"],
                   bezout_residual=float(data["bezout_residual"]), omega=decode_array(data["omega"]))


def coprime_factors(G, method: str = "auto", *, poles=None, observer_poles=None, omega=None) -> CoprimeFactors:
    """Coprime factors N1, N2 and Bezout solutions X, Y of a SISO plant (thesis sec. 5.3).

    Parameters
    ----------
    G : TransferFunction or StateSpace
        Nominal SISO plant Gn, continuous or discrete, stabilizable and detectable.
    method : {"auto", "zero", "lqr", "place"}
        "zero": F = 0, H = 0 (stable plants only); "lqr": F and H from the LQR and Kalman
        Riccati equations with unit weights; "place": pole placement to ``poles`` and
        ``observer_poles``; "auto": "zero" for a stable plant, else "lqr".
    poles, observer_poles : array_like, optional
        Eigenvalues of A + B F and A + H C for ``method="place"`` (n each).
    omega : array_like, optional
        Grid for the Bezout residual (default: covering the plant and the factors).

    Returns
    -------
    CoprimeFactors

    Raises
    ------
    ConfigError
        On an unknown method or missing/ill-sized poles.
    ModelError
        If ``method="zero"`` is asked for an unstable plant.
    DesignError
        If the factors come out unstable or the Bezout residual exceeds 1e-6.
    """
    plant = _balanced(as_statespace(check_siso(G, "G"), "G"))
    if method not in _METHODS:
        raise ConfigError(f"'method': unknown {method!r}; expected one of {', '.join(_METHODS)}")
    if method == "auto":
        method = "zero" if is_stable(plant, _MARGIN) else "lqr"
    F, H = _gains(plant, method, poles, observer_poles)
    return _factor(plant, F, H, method, omega)


def _balanced(sys: control.StateSpace) -> control.StateSpace:
    if sys.nstates == 0:
        return sys
    A, T = scipy.linalg.matrix_balance(sys.A, permute=False, separate=True)
    scale = T[0]
    return control.ss(A, sys.B / scale[:, None], sys.C * scale[None, :], sys.D, sys.dt)


def _gains(plant, method, poles, observer_poles) -> tuple[np.ndarray, np.ndarray]:
    A, B, C = plant.A, plant.B, plant.C
    n = A.shape[0]
    if method == "zero":
        if not is_stable(plant, _MARGIN):
            raise ModelError("G is not stable: F = 0, H = 0 do not stabilize it; use method='lqr' or 'place'")
        return np.zeros((1, n)), np.zeros((n, 1))
    if method == "lqr":
        return -_lqr(A, B, C.T @ C, plant), -_lqr(A.T, C.T, B @ B.T, plant).T
    for name, value in (("poles", poles), ("observer_poles", observer_poles)):
        if value is None or np.size(value) != n:
            raise ConfigError(f"'{name}': method='place' needs {n} poles (the plant order), got {value!r}")
    F = -scipy.signal.place_poles(A, B, np.asarray(poles)).gain_matrix
    H = -scipy.signal.place_poles(A.T, C.T, np.asarray(observer_poles)).gain_matrix.T
    return F, H


def _lqr(A, B, Q, plant) -> np.ndarray:
    """Gain K of the LQR u = -K x with weights (Q + tiny I, 1); continuous or discrete."""
    Q = Q + 1e-12 * max(np.trace(Q), 1.0) * np.eye(A.shape[0])
    R = np.eye(B.shape[1])
    try:
        if sample_time(plant):
            P = scipy.linalg.solve_discrete_are(A, B, Q, R)
            return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
        return np.linalg.solve(R, B.T @ P)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"coprime factors: the LQR Riccati equation has no stabilizing solution ({exc}); "
                          "is the plant stabilizable and detectable?") from exc


def _factor(plant, F, H, method, omega) -> CoprimeFactors:
    A, B, C, D, dt = plant.A, plant.B, plant.C, plant.D, plant.dt
    AF, AH = A + B @ F, A + H @ C
    N1 = control.ss(AF, B, C + D @ F, D, dt)
    N2 = control.ss(AF, B, F, np.eye(1), dt)
    X = control.ss(AH, H, F, np.zeros((1, 1)), dt)
    Y = control.ss(AH, -(B + H @ D), F, np.eye(1), dt)
    for name, sys in (("A + B F", N1), ("A + H C", X)):
        if sys.nstates and not is_stable(sys, _MARGIN):
            raise DesignError(f"coprime factors: {name} is not stable with the chosen gains ({method})")
    omega = covering_grid(plant, N1, X) if omega is None else np.asarray(omega, dtype=float)
    # Drop the states a factor cannot see or reach (all of them in N2, X, Y when F = H = 0).
    N1, N2, X, Y = (minimal_realization(sys, omega) for sys in (N1, N2, X, Y))
    bezout = freqresp(N1, omega) * freqresp(X, omega) + freqresp(N2, omega) * freqresp(Y, omega) - 1.0
    residual = float(np.max(np.abs(bezout)))
    if residual > _BEZOUT_MAX:
        raise DesignError(f"coprime factors: Bezout residual max|N1 X + N2 Y - 1| = {residual:.2e} > "
                          f"{_BEZOUT_MAX:g}; the realization is too ill-conditioned")
    return CoprimeFactors(plant=plant, N1=N1, N2=N2, X=X, Y=Y, F=F, H=H, method=method,
                          bezout_residual=residual, omega=omega)
