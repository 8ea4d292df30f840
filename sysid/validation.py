"""Set-point-following validation (thesis sec. 4.3).

The recovered plant is put back in the loop it came from: sampled by ZOH at the record's sample
time, in feedback with the digital controller the experiment ran, and driven by the record's
set-point from rest. The simulated position is scored against the measured one with (4.3).
This checks the whole chain (ARX, indirect method, d2c), not only the closed-loop model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import control
import numpy as np

from ilcbase.errors import ModelError
from ilcbase.lti import as_statespace, check_siso, is_continuous, sample_time

from .controller import PDController, digital_controller
from .fit import fit_percent, simulate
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


def setpoint_following(G, controller, record: Record) -> SetpointFollowing:
    """Simulate the loop of plant ``G`` and ``controller`` on ``record``'s set-point; score with (4.3).

    Parameters
    ----------
    G : TransferFunction or StateSpace
        The recovered plant, continuous (sampled here by ZOH) or discrete with the record's dt.
    controller : PDController or system
        A :class:`PDController` is discretized as it says; a continuous system by Tustin; a
        discrete one is used as it is.
    record : Record

    Returns
    -------
    SetpointFollowing
    """
    G = check_siso(G, "G")
    dt = record.dt
    if is_continuous(G):
        Gd = control.c2d(as_statespace(G, "G"), dt, "zoh")
    elif math.isclose(sample_time(G), dt, rel_tol=1e-9):
        Gd = as_statespace(G, "G")
    else:
        raise ModelError(f"'G': sample time {sample_time(G)} s; expected continuous or the record's dt = {dt} s")
    Cd = controller.discrete(dt) if isinstance(controller, PDController) else digital_controller(controller, dt)
    loop = control.feedback(Gd * control.ss(Cd), 1)
    yhat = simulate(loop, record.r)
    return SetpointFollowing(fit_percent(record.y, yhat), yhat, record.name, np.asarray(record.y, float),
                             np.asarray(record.r, float), float(dt))
