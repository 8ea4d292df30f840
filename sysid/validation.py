"""Set-point-following validation (thesis sec. 4.3).

The recovered plant is put back in the loop it came from: sampled by ZOH at the record's sample
time, in feedback with the digital controller the experiment ran, and driven by the record's
set-point from rest. The simulated position is scored against the measured one with (4.3).
This checks the whole chain (ARX, indirect method, d2c), not only the closed-loop model.

A loop that saturated is simulated with its rails, and a plant identified with Coulomb
friction with that friction (its velocity the backward difference of the simulated position):
the model validated is then the rig's loop, not a linear loop the rig never ran, which on a
saturating record ranks a wrong plant above the true one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import control
import numpy as np

from ilcbase.errors import DataError, ModelError
from ilcbase.lti import as_statespace, check_siso, is_continuous, sample_time

from .controller import LTIController, PDController, digital_controller
from .fit import _matrices, _step_ss, fit_percent
from .friction import CoulombFriction
from .record import Record

__all__ = ["SetpointFollowing", "setpoint_following"]


@dataclass(frozen=True, eq=False)
class SetpointFollowing:
    """Result of a set-point-following validation.

    Attributes
    ----------
    fit : float
        (4.3) of the simulated against the measured position, percent.
    yhat : ndarray
        Simulated position (deg).
    record : str
        Name of the validation record.
    y : ndarray
        Measured position of the record (deg), kept so the comparison of figs. 4.4/4.5 can be
        drawn from the result alone.
    r : ndarray
        Set-point of the record (deg).
    dt : float
        Sample time of the record (s).
    """

    fit: float
    yhat: np.ndarray
    record: str
    y: np.ndarray
    r: np.ndarray
    dt: float

    def to_dict(self) -> dict[str, Any]:
        return {"fit": self.fit, "yhat": self.yhat.tolist(), "record": self.record, "y": self.y.tolist(),
                "r": self.r.tolist(), "dt": self.dt}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SetpointFollowing":
        return cls(data["fit"], np.asarray(data["yhat"], float), data["record"], np.asarray(data["y"], float),
                   np.asarray(data["r"], float), float(data["dt"]))

    def plot(self, *, ax=None):
        """Measured and simulated position over the set-point, and their difference (cf. thesis figs. 4.4/4.5).

        Parameters
        ----------
        ax : array of 2 x 1 matplotlib Axes, optional
            Axes to draw into; default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (2 x 1: outputs, residual), ``.lines`` (the Line2D drawn, per axes), ``.figure``.
        """
        from ilcbase._plotting import fit_panels

        t = self.dt * np.arange(self.y.size)
        return fit_panels(ax, t, self.y, self.yhat, setpoint=self.r,
                          model_label=f"set-point following, fit {self.fit:.2f} %", ylabel="position (deg)",
                          title=f"validation on '{self.record}'")


def setpoint_following(G, controller, record: Record, *, rails: tuple[float, float] | None = None,
                       friction: CoulombFriction | None = None) -> SetpointFollowing:
    """Simulate the loop of plant ``G`` and ``controller`` on ``record``'s set-point; score with (4.3).

    Parameters
    ----------
    G : TransferFunction or StateSpace
        The recovered plant, continuous (sampled here by ZOH) or discrete with the record's dt.
    controller : PDController, LTIController or system
        A PD or LTI controller is discretized as it says; a continuous system by Tustin; a
        discrete one is used as it is.
    record : Record
    rails : (float, float), optional
        Lower and upper saturation of the command (module docstring).
    friction : CoulombFriction, optional
        Friction at the plant input.

    Returns
    -------
    SetpointFollowing
    """
    G = check_siso(G, "G")
    dt = record.dt
    if is_continuous(G):
        Gd = control.c2d(as_statespace(G, "G"), dt, "zoh")
    elif math.isclose(sample_time(G), dt, rel_tol=1e-9):
        Gd = G if isinstance(G, control.TransferFunction) else as_statespace(G, "G")
    else:
        raise ModelError(f"'G': sample time {sample_time(G)} s; expected continuous or the record's dt = {dt} s")
    Cd = controller.discrete(dt) if isinstance(controller, (PDController, LTIController)) \
        else digital_controller(controller, dt)
    if rails is None and (friction is None or friction.level == 0):
        A, B, C, D = _closed_loop(Gd, Cd)
        radius = float(np.max(np.abs(np.linalg.eigvals(A)), initial=0.0))
        if radius >= 1.0:
            raise DataError(f"set-point following on '{record.name}': the loop of 'G' and the controller is unstable "
                            f"(closed-loop pole of modulus {radius:.6g}); its simulation diverges")
        yhat = _step_ss(A, B, C, D, np.asarray(record.r, float))
    else:
        yhat = _nonlinear_loop(Gd, Cd, record.r, rails, friction, dt)
    return SetpointFollowing(fit_percent(record.y, yhat), yhat, record.name, np.asarray(record.y, float),
                             np.asarray(record.r, float), float(dt))


def _closed_loop(G, K):
    """(A, B, C, D) of the unity feedback loop of plant G and controller K, set-point to output."""
    A, B, C, D = _matrices(G)
    Ak, Bk, Ck, Dk = _matrices(K)
    g = 1.0 / (1.0 + float(D[0, 0]) * float(Dk[0, 0]))
    # u = Ck xk + Dk (r - y), y = C x + D u  ->  y = g (C x + D Ck xk + D Dk r)
    Acl = np.block([[A - g * Dk[0, 0] * B @ C, g * B @ Ck], [-g * Bk @ C, Ak - g * float(D[0, 0]) * Bk @ Ck]])
    Bcl = np.vstack([g * Dk[0, 0] * B, g * Bk])
    Ccl = g * np.hstack([C, float(D[0, 0]) * Ck])
    return Acl, Bcl, Ccl, np.array([[g * float(D[0, 0]) * float(Dk[0, 0])]])


def _nonlinear_loop(Gd, Cd, r, rails, friction, dt) -> np.ndarray:
    """The rig's loop sample by sample: controller, clipping at the rails, friction, plant.

    A transfer-function plant (the coefficients of an OE or ARX fit) runs as its difference
    equation on Python floats, several times faster than matrix products on tiny arrays; a
    state-space plant keeps its realization.
    """
    low, high = rails if rails is not None else (-math.inf, math.inf)
    level, threshold = (friction.level, friction.threshold) if friction is not None else (0.0, math.inf)
    kernel = _tf_loop if isinstance(Gd, control.TransferFunction) else _ss_loop
    with np.errstate(over="ignore", invalid="ignore"):
        return kernel(Gd, control.tf(Cd), np.asarray(r, float), low, high, level, threshold, 1.0 / dt)


def _monic(sys) -> tuple[list, list]:
    num, den = (np.trim_zeros(np.asarray(c, float), "f") for c in (sys.num[0][0], sys.den[0][0]))
    num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    return num.tolist(), (den / den[0]).tolist()


def _drive(u, level, threshold, velocity):
    """Coulomb friction with stiction at the plant input (sysid.friction.CoulombFriction.step)."""
    if not level:
        return u
    if velocity > threshold:
        return u - level
    if velocity < -threshold:
        return u + level
    return 0.0 if -level <= u <= level else (u - level if u > 0 else u + level)


def _tf_loop(G, C, r, low, high, level, threshold, inv_dt):
    num, den = _monic(G)
    cnum, cden = _monic(C)
    if num[0] != 0.0:
        raise ModelError("'G': has direct feedthrough, so the loop with saturation is algebraic; expected a "
                         "strictly proper plant")
    L, M, n = len(den), len(cden), r.size
    y, u = [0.0] * (n + L), [0.0] * (n + L)
    e, uc = [0.0] * (n + M), [0.0] * (n + M)
    setpoint = r.tolist()
    previous = 0.0
    for k in range(n):
        ky, ke = k + L - 1, k + M - 1
        position = 0.0
        for j in range(1, L):
            position += num[j] * u[ky - j] - den[j] * y[ky - j]
        y[ky] = position
        error = setpoint[k] - position
        e[ke] = error
        command = cnum[0] * error
        for j in range(1, M):
            command += cnum[j] * e[ke - j] - cden[j] * uc[ke - j]
        uc[ke] = command
        command = low if command < low else (high if command > high else command)
        u[ky] = _drive(command, level, threshold, (position - previous) * inv_dt)
        previous = position
    return np.array(y[L - 1:L - 1 + n])


def _ss_loop(G, C, r, low, high, level, threshold, inv_dt):
    A, B, Cm, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    if abs(float(D[0, 0])) > 0:
        raise ModelError("'G': has direct feedthrough, so the loop with saturation is algebraic; expected a "
                         "strictly proper plant")
    Ak, Bk, Ck, Dk = _matrices(C)
    b, c, bk, ck, dk = B[:, 0], Cm[0], Bk[:, 0], Ck[0], float(Dk[0, 0])
    x, xk = np.zeros(A.shape[0]), np.zeros(Ak.shape[0])
    y = np.empty(r.size)
    previous = 0.0
    for k in range(r.size):
        position = float(c @ x)
        y[k] = position
        error = r[k] - position
        command = min(max(float(ck @ xk) + dk * error, low), high)
        xk = Ak @ xk + bk * error
        x = A @ x + b * _drive(command, level, threshold, (position - previous) * inv_dt)
        previous = position
    return y
