"""The bilinear (Tustin) map between the s- or w-plane and the z-plane.

    s = c (z - 1) / (z + 1),   z = (c + s) / (c - s),   c = 2 / T  (or w_p / tan(w_p T / 2))

maps the open left half-plane onto the open unit disc and the imaginary axis onto the unit
circle, w = j nu <-> z = e^{j omega T} with nu = c tan(omega T / 2) (Franklin, Powell &
Workman, *Digital Control of Dynamic Systems*, 3rd ed., sec. 6.3.2 and 8.4.3). Forward it
discretizes a continuous controller or weight (:func:`tustin`); backward it gives the
"w-plane" image of a discrete system (:func:`w_plane`), a continuous system whose frequency
response at nu is the discrete one at omega, exactly. Because the map is a bijection of the
stability regions and of the frequency axes, an H-infinity norm, a mu peak or a stability
test of a discrete system equals that of its w-plane image: the discrete design
(:func:`robust.design_rilc` with ``dt``) and :func:`robust.musyn` of a discrete plant run
their continuous machinery on the w-plane images and map the controller back by Tustin.

When cI - A looks singular, Tustin factors it again in TB01ID-scaled state coordinates (a
diagonal similarity by powers of 2, exact) and returns the result in the given ones; only a
matrix singular there too means a pole at s = c. SB10AD's controllers come with state
scalings over many decades (6e-5 .. 1e2, ||A|| 1e10 against poles below 3e3 for a D-scaled
2x2 plant), where cond(cI - A) of the raw realization reached 1e13 and the test took c for a
pole ("K has a pole at s = 500", the image of z = infinity) that was not there. Scaling only
then keeps every map that worked before bit for bit: a D-K iteration amplifies a last-bit
change of a weight's realization (a digital design's mu moved 5e-5 relative when it was
always scaled), and the figures of the designs made so far would move with it.

State-space formulas (for ``sqrt(2c)`` splitting of B and C, which keeps the map symmetric)::

    Tustin:   Ad = (cI - A)^-1 (cI + A),  Bd = sqrt(2c) (cI - A)^-1 B,
              Cd = sqrt(2c) C (cI - A)^-1,  Dd = D + C (cI - A)^-1 B
    inverse:  A = c (Ad + I)^-1 (Ad - I),  B = sqrt(2c) (Ad + I)^-1 Bd,
              C = sqrt(2c) Cd (Ad + I)^-1,  D = Dd - Cd (Ad + I)^-1 Bd
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.linalg

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, is_continuous, sample_time, ss_matrices

from ._realization import tb01id_scaled

__all__ = ["tustin", "w_plane", "w_frequency", "z_frequency", "tustin_constant"]

# (cI - A) or (Ad + I) with a reciprocal condition number below this counts as singular: a
# pole at s = c (z = infinity) or at z = -1 (w = infinity) has no image.
_RCOND_MIN = 1e3 * np.finfo(float).eps


def tustin_constant(dt: float, prewarp: float | None = None) -> float:
    """c of s = c (z - 1)/(z + 1): 2/T, or w_p / tan(w_p T / 2) when prewarped at w_p."""
    return 2.0 / dt if prewarp is None else prewarp / math.tan(prewarp * dt / 2.0)


def tustin(sys, dt: float, *, prewarp: float | None = None, name: str = "sys") -> control.StateSpace:
    """Tustin discretization of a continuous system (exact for rational systems), sample time ``dt``.

    A static gain stays a static gain (with sample time ``dt``).
    """
    sys = as_statespace(sys, name)
    if sys.nstates and not is_continuous(sys):
        raise ModelError(f"'{name}': expected a continuous-time system to discretize, got dt={sys.dt}")
    dt = _check_dt(dt)
    c = tustin_constant(dt, prewarp)
    A, B, C, D = ss_matrices(sys)
    n, s = A.shape[0], np.ones(A.shape[0])
    if n == 0:
        return control.ss([], [], [], D, dt)
    if _singular(c * np.eye(n) - A):
        A, B, C, D, s = _scaled_matrices(sys)
    lu = _factor(c * np.eye(n) - A, f"'{name}' has a pole at s = {c:.6g} (the image of z = infinity)")
    root = math.sqrt(2.0 * c)
    Ad = scipy.linalg.lu_solve(lu, c * np.eye(n) + A)
    Bd = root * scipy.linalg.lu_solve(lu, B)
    Cd = root * scipy.linalg.lu_solve(lu, C.T, trans=1).T
    Dd = D + C @ scipy.linalg.lu_solve(lu, B)
    # back to the given coordinates: powers of 2, exact
    return control.ss(s[:, None] * Ad / s[None, :], s[:, None] * Bd, Cd / s[None, :], Dd, dt)


def w_plane(sys, *, name: str = "sys") -> control.StateSpace:
    """The continuous w-plane image of a discrete system: G_w(w) = G(z), z = (1 + wT/2)/(1 - wT/2).

    Its response at nu = (2/T) tan(omega T / 2) equals the discrete response at omega; a
    static gain stays a static gain (continuous).
    """
    sys = as_statespace(sys, name)
    dt = sample_time(sys)
    if sys.nstates and dt == 0.0:
        raise ModelError(f"'{name}': expected a discrete-time system, got a continuous one")
    A, B, C, D = ss_matrices(sys)
    n = A.shape[0]
    if n == 0:
        return control.ss([], [], [], D)
    c = 2.0 / dt
    lu = _factor(A + np.eye(n), f"'{name}' has a pole at z = -1 (the image of w = infinity)")
    root = math.sqrt(2.0 * c)
    Aw = c * scipy.linalg.lu_solve(lu, A - np.eye(n))
    Bw = root * scipy.linalg.lu_solve(lu, B)
    Cw = root * scipy.linalg.lu_solve(lu, C.T, trans=1).T
    Dw = D - C @ scipy.linalg.lu_solve(lu, B)
    return control.ss(Aw, Bw, Cw, Dw)


def w_frequency(omega, dt: float) -> np.ndarray:
    """nu = (2/T) tan(omega T / 2): the w-plane frequency of omega on the unit circle (< Nyquist)."""
    omega = np.asarray(omega, dtype=float)
    return (2.0 / dt) * np.tan(omega * dt / 2.0)


def z_frequency(nu, dt: float) -> np.ndarray:
    """omega = (2/T) atan(nu T / 2): the unit-circle frequency of the w-plane frequency nu."""
    nu = np.asarray(nu, dtype=float)
    return (2.0 / dt) * np.arctan(nu * dt / 2.0)


def _check_dt(dt) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt': expected a positive sample time in seconds, got {dt!r}")
    return float(dt)


def _scaled_matrices(sys):
    """(A, B, C, D) in TB01ID-scaled coordinates and the scaling s (x = diag(s) x_scaled)."""
    A, B, C, s = tb01id_scaled(sys)
    return A, B, C, ss_matrices(sys)[3], s


def _singular(M) -> bool:
    return 1.0 / max(np.linalg.cond(M), 1.0) < _RCOND_MIN


def _factor(M, message):
    """LU factors of M, or ModelError(message) when M is singular to working precision."""
    if _singular(M):
        raise ModelError(message)
    return scipy.linalg.lu_factor(M)
