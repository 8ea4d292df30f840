"""Experiment-design advice: how long the set-point must hold, and the record, for a DC accuracy.

A plant's DC gain is observed, not extrapolated by the model structure, when the response has
settled: after a set-point change the slowest mode, of time constant tau = 1/|p| for the slowest
pole p of the identified G(s), leaves a fraction exp(-t/tau) of its final value, so the level
must hold for

    t_hold = tau ln(1/epsilon)

to bring the response within the relative accuracy epsilon of its final value (Ljung,
*System Identification*, 2nd ed., sec. 13.2: the experiment must be long against the largest
time constant). A square wave with half period t_hold, two periods long (each level reached
from both sides twice, which averages a drift of the operating point out) is the advice:

    record = 4 t_hold,    square-wave frequency = 1 / (2 t_hold)

In closed loop the loop settles faster than the plant, so this is the requirement of the
direct route (the plant's own response to u carries the DC gain) and conservative for the
indirect one. The thesis's link 1 (slowest pole -0.0517 rad/s) asks for holds of 68 s at
epsilon = 3 %, where its 8 s records hold 2 s.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import numpy as np

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import check_siso, is_continuous, poles

from .excitation import square_wave

__all__ = ["ExperimentAdvice", "advise_experiment", "advised_setpoint", "PERIODS"]

PERIODS = 2


@dataclass(frozen=True)
class ExperimentAdvice:
    """Record length for a wanted relative DC accuracy (module docstring).

    Attributes
    ----------
    slowest_pole : float
        |p| (rad/s) of the slowest pole of the identified plant.
    time_constant : float
        tau = 1/|p| (s).
    dc_accuracy : float
        epsilon, relative.
    hold : float
        tau ln(1/epsilon) (s), how long each set-point level must last.
    record_length : float
        4 holds (s).
    frequency : float
        Square-wave frequency 1/(2 hold) (Hz).
    samples : int
        Samples of the advised record at ``dt``.
    dt : float
        Sample time (s).
    current_hold, current_length : float
        The longest level and the length of the record the plant was identified from (s).
    sufficient : bool
        Whether that record already holds its levels for ``hold``.
    """

    slowest_pole: float
    time_constant: float
    dc_accuracy: float
    hold: float
    record_length: float
    frequency: float
    samples: int
    dt: float
    current_hold: float
    current_length: float
    sufficient: bool

    def describe(self) -> str:
        verdict = "the record is long enough" if self.sufficient else (
            f"the record holds its levels {self.current_hold:.3g} s: too short for that accuracy")
        return (f"slowest pole {self.slowest_pole:.4g} rad/s (time constant {self.time_constant:.4g} s): for a DC gain "
                f"within {100 * self.dc_accuracy:g} % hold each set-point level {self.hold:.4g} s, e.g. a square wave "
                f"of {self.frequency:.4g} Hz over {self.record_length:.4g} s ({self.samples} samples); {verdict}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ExperimentAdvice":
        return cls(**dict(data))


def advise_experiment(plant, *, dc_accuracy: float = 0.03, dt: float, setpoint=None) -> ExperimentAdvice:
    """The advice of the module docstring for a continuous plant G(s).

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        The identified continuous plant; its slowest stable pole sets tau.
    dc_accuracy : float
        Wanted relative accuracy of the DC gain, in (0, 1).
    dt : float
        Sample time of the experiment (s).
    setpoint : array_like, optional
        The set-point of the record the plant came from, to say whether it sufficed.
    """
    plant = check_siso(plant, "plant")
    if not is_continuous(plant):
        raise ModelError("'plant': discrete; expected the continuous G(s) (its poles in rad/s)")
    if not (isinstance(dc_accuracy, (int, float)) and 0 < dc_accuracy < 1):
        raise ConfigError(f"'dc_accuracy': {dc_accuracy!r}; expected a relative accuracy in (0, 1), e.g. 0.03")
    if not (isinstance(dt, (int, float)) and dt > 0 and math.isfinite(dt)):
        raise ConfigError(f"'dt': {dt!r}; expected a positive sample time in s")
    p = poles(plant)
    stable = p[p.real < 0]
    if stable.size == 0:
        raise ModelError("'plant': no stable pole; its DC gain is not defined (an integrator or an unstable plant)")
    slowest = float(np.min(np.abs(stable.real)))
    tau = 1.0 / slowest
    hold = tau * math.log(1.0 / dc_accuracy)
    length = 2 * PERIODS * hold
    current_hold, current_length = _levels(setpoint, dt)
    return ExperimentAdvice(slowest, tau, float(dc_accuracy), hold, length, 1.0 / (2.0 * hold),
                            int(round(length / dt)), float(dt), current_hold, current_length,
                            bool(current_hold >= hold))


def _levels(setpoint, dt) -> tuple[float, float]:
    if setpoint is None:
        return 0.0, 0.0
    r = np.asarray(setpoint, dtype=float)
    edges = np.flatnonzero(np.diff(r) != 0)
    bounds = np.r_[0, edges + 1, r.size]
    return float(np.max(np.diff(bounds)) * dt), float(r.size * dt)


def advised_setpoint(advice: ExperimentAdvice, amplitude: float = 15.0):
    """(t, r): the advised square wave, ready for :meth:`sysid.VirtualRig.run`."""
    return square_wave(advice.record_length, advice.dt, frequency=advice.frequency, amplitude=amplitude)
