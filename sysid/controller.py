"""The PD controller of the identification experiments (thesis eq. 4.2) and its digital form.

The rig runs the controller on a DSP at the sample time of the experiment, so the loop that
produced a record is the ZOH plant in feedback with a *discretized* controller. The
discretization method is part of the experiment and travels with the record (sidecar field
``controller.discretization``); the indirect method needs the same digital controller.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import control

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import check_siso, is_continuous

__all__ = ["PDController", "pd_controller", "digital_controller", "DISCRETIZATIONS"]

DISCRETIZATIONS = ("tustin", "zoh", "backward_diff")


def pd_controller(kp: float, kd: float, fc: float) -> control.TransferFunction:
    """C(s) = Kp + Kd s / (s/fc + 1), thesis eq. (4.2).

    Parameters
    ----------
    kp, kd : float
        Proportional (V/deg) and derivative (V s/deg) gains, non-negative.
    fc : float
        Cut-off of the derivative's low-pass filter (rad/s), positive.

    Returns
    -------
    TransferFunction
        ``((Kp + Kd fc) s + Kp fc) / (s + fc)``, continuous.
    """
    return PDController(kp, kd, fc).continuous()


def digital_controller(C, dt: float, method: str = "tustin") -> control.TransferFunction:
    """The digital implementation of a continuous controller at sample time ``dt``.

    ``method`` is one of :data:`DISCRETIZATIONS` (python-control ``c2d`` names). A controller
    that is already discrete is returned unchanged when its sample time is ``dt``.
    """
    C = check_siso(C, "controller")
    if not (isinstance(dt, (int, float)) and dt > 0 and math.isfinite(dt)):
        raise ConfigError(f"'dt': {dt!r}; expected a positive sample time in s")
    if not is_continuous(C):
        if not math.isclose(float(C.dt), dt, rel_tol=1e-9):
            raise ModelError(f"'controller': discrete with dt={C.dt}; expected dt={dt} or a continuous controller")
        return control.tf(C)
    if method not in DISCRETIZATIONS:
        raise ConfigError(f"'discretization': {method!r}; expected one of {', '.join(DISCRETIZATIONS)}")
    return control.tf(control.c2d(control.tf(C), dt, method=method))


@dataclass(frozen=True)
class PDController:
    """The gains of (4.2) and how the rig's DSP discretizes the controller.

    Attributes
    ----------
    kp, kd, fc : float
        Gains and filter cut-off of (4.2); thesis sec. 4.2: link 1 (0.5, 0.1, 20), link 2 (1.5, 0.1, 30).
    discretization : str
        One of :data:`DISCRETIZATIONS`.
    """

    kp: float
    kd: float
    fc: float
    discretization: str = "tustin"

    def __post_init__(self):
        for name in ("kp", "kd", "fc"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"controller '{name}': {value!r}; expected a finite number >= 0")
            object.__setattr__(self, name, float(value))
        if self.fc <= 0:
            raise ConfigError(f"controller 'fc': {self.fc!r}; expected a positive cut-off in rad/s")
        if self.kp + self.kd * self.fc == 0:
            raise ConfigError("controller: kp + kd*fc = 0 makes C(s) strictly proper or zero; "
                              "expected a biproper PD controller (4.2)")
        if self.discretization not in DISCRETIZATIONS:
            raise ConfigError(f"controller 'discretization': {self.discretization!r}; "
                              f"expected one of {', '.join(DISCRETIZATIONS)}")

    def continuous(self) -> control.TransferFunction:
        """C(s) of (4.2)."""
        return control.tf([self.kp + self.kd * self.fc, self.kp * self.fc], [1.0, self.fc])

    def discrete(self, dt: float) -> control.TransferFunction:
        """C(z), the controller as the DSP runs it at sample time ``dt``."""
        return digital_controller(self.continuous(), dt, self.discretization)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "pd", **asdict(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "controller") -> "PDController":
        """Inverse of :meth:`to_dict`; ``where`` names the source in errors (e.g. a sidecar)."""
        if not isinstance(data, Mapping) or data.get("type", "pd") != "pd":
            raise ConfigError(f"{where}: expected a PD controller record {{'type': 'pd', 'kp', 'kd', 'fc'}}, "
                              f"got {data!r}")
        missing = [k for k in ("kp", "kd", "fc") if k not in data]
        if missing:
            raise ConfigError(f"{where}: missing field {', '.join(repr(k) for k in missing)}")
        return cls(data["kp"], data["kd"], data["fc"], data.get("discretization", "tustin"))

    @classmethod
    def parse(cls, text: str, discretization: str = "tustin") -> "PDController":
        """Read ``"kp,kd,fc"`` as written on the command line, e.g. ``"1.5,0.1,30"``."""
        parts = [p.strip() for p in str(text).split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) != 3:
            raise ConfigError(f"'--controller': {text!r}; expected three numbers kp,kd,fc such as 1.5,0.1,30")
        return cls(*values, discretization=discretization)
