"""The controller of the identification experiments: PD gains (thesis eq. 4.2) or any LTI system.

The rig runs the controller on a DSP at the sample time of the experiment, so the loop that
produced a record is the ZOH plant in feedback with a *discretized* controller. The
discretization method is part of the experiment and travels with the record (sidecar field
``controller.discretization``); the indirect method needs the same digital controller.

Two kinds share one interface (``continuous()``, ``discrete(dt)``, ``to_dict()``):
:class:`PDController`, the gains of (4.2), and :class:`LTIController`, any SISO transfer
function or state-space controller, continuous (discretized as the DSP did) or already
discrete (run as it is). :func:`as_controller` turns what a user passes (either object, a
python-control system, or a sidecar record) into one of them, naming what it could not read.
Sidecar forms::

    {"type": "pd", "kp": 1.5, "kd": 0.1, "fc": 30, "discretization": "tustin"}
    {"type": "tf", "num": [0.5, 1], "den": [0.05, 1], "dt": 0, "discretization": "tustin"}
    {"type": "tf", "text": "(0.5s+1)/(0.05s+1)"}          (text: read by the command line)
    {"type": "lti", "system": <a system record of ilcbase.artifacts.encode_system>}
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from typing import Any, Callable, Mapping

import control
import numpy as np

from ilcbase.artifacts import decode_system, encode_system
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, check_siso, is_continuous, sample_time

__all__ = ["PDController", "LTIController", "pd_controller", "digital_controller", "as_controller",
           "controller_from_dict", "DISCRETIZATIONS"]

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
        return _discrete_pd(self, float(dt))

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
        try:
            return cls(data["kp"], data["kd"], data["fc"], data.get("discretization", "tustin"))
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None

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


@functools.lru_cache(maxsize=64)
def _discrete_pd(pd: PDController, dt: float) -> control.TransferFunction:
    # a sweep asks for the same digital controller for every candidate: discretize it once
    return digital_controller(pd.continuous(), dt, pd.discretization)


@dataclass(frozen=True, eq=False)
class LTIController:
    """Any SISO LTI controller the rig ran, e.g. a lead-lag.

    Attributes
    ----------
    system : TransferFunction or StateSpace
        Continuous (the DSP discretizes it by ``discretization``) or discrete (run as it is;
        its sample time must be the record's). Proper.
    discretization : str
        One of :data:`DISCRETIZATIONS`, for a continuous ``system``.
    text : str
        The text the controller was given as, if any (kept for the artifact).
    """

    system: Any
    discretization: str = "tustin"
    text: str = ""

    def __post_init__(self):
        system = check_siso(self.system, "controller")
        realization = as_statespace(system, "controller")   # raises for an improper system
        values = np.concatenate([np.ravel(np.asarray(m, float)) for m in (realization.A, realization.B,
                                                                          realization.C, realization.D)])
        if not np.all(np.isfinite(values)):
            raise ModelError("'controller': has non-finite coefficients; expected a finite LTI controller")
        if self.discretization not in DISCRETIZATIONS:
            raise ConfigError(f"controller 'discretization': {self.discretization!r}; "
                              f"expected one of {', '.join(DISCRETIZATIONS)}")
        object.__setattr__(self, "system", system)

    @property
    def is_discrete(self) -> bool:
        return not is_continuous(self.system)

    def continuous(self):
        """C(s); a discrete controller has none to give (the thesis route needs one)."""
        if self.is_discrete:
            raise ConfigError(f"controller: discrete (dt = {sample_time(self.system)} s) and the route needs the "
                              "continuous C(s); use route 'discrete' or give the controller in s")
        return self.system

    def discrete(self, dt: float) -> control.TransferFunction:
        """C(z) as the DSP ran it at sample time ``dt``."""
        cache = self.__dict__.setdefault("_discrete", {})
        if dt not in cache:
            cache[dt] = digital_controller(self.system, dt, self.discretization)
        return cache[dt]

    def to_dict(self) -> dict[str, Any]:
        record = {"type": "lti", "system": encode_system(self.system), "discretization": self.discretization}
        if self.text:
            record["text"] = self.text
        return record


def controller_from_dict(data, where: str = "controller", parse: Callable | None = None):
    """A :class:`PDController` or :class:`LTIController` from its sidecar record (module docstring).

    ``parse(text, dt)`` reads a ``"text"`` transfer function (the command line passes
    ``robust.parse_tf``); without it a text controller is an error saying so.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: {type(data).__name__} {data!r}; expected a controller record such as "
                          "{'type': 'pd', 'kp': 1.5, 'kd': 0.1, 'fc': 30} or {'type': 'tf', 'num': [...], 'den': [...]}")
    kind = data.get("type", "pd")
    if kind == "pd":
        return PDController.from_dict(data, where)
    method = data.get("discretization", "tustin")
    if kind == "lti":
        if "system" not in data:
            raise ConfigError(f"{where}: type 'lti' needs the field 'system'")
        return LTIController(decode_system(data["system"], f"{where}, field 'system'"), method, data.get("text", ""))
    if kind != "tf":
        raise ConfigError(f"{where}: field 'type' is {kind!r}; expected 'pd', 'tf' or 'lti'")
    dt = data.get("dt", 0.0)
    if not (isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt) and dt >= 0):
        raise ConfigError(f"{where}: field 'dt' is {dt!r}; expected 0 (continuous) or the sample time in s")
    if "text" in data:
        if parse is None:
            raise ConfigError(f"{where}: a transfer function as text ({data['text']!r}) is read by the command line "
                              "(ilc identify); in Python pass controller=robust.parse_tf(text)")
        return LTIController(parse(str(data["text"]), dt), method, str(data["text"]))
    return LTIController(_tf_from_fields(data, where, dt), method)


def _tf_from_fields(data, where, dt) -> control.TransferFunction:
    coefficients = []
    for key in ("num", "den"):
        value = data.get(key)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            array = np.zeros(0)
        if value is None or array.ndim != 1 or array.size == 0 or not np.all(np.isfinite(array)):
            raise ConfigError(f"{where}: field '{key}' is {value!r}; expected a list of finite coefficients, "
                              "highest power first")
        coefficients.append(array)
    num, den = coefficients
    if not np.any(den):
        raise ConfigError(f"{where}: field 'den' is all zeros; expected a nonzero denominator")
    return control.tf(num, den, dt)


def as_controller(spec, where: str = "'controller'", parse: Callable | None = None):
    """The controller object for what a user passed: PD/LTI controller, python-control system or record."""
    if isinstance(spec, (PDController, LTIController)):
        return spec
    if isinstance(spec, (control.TransferFunction, control.StateSpace)):
        return LTIController(spec)
    if isinstance(spec, Mapping):
        return controller_from_dict(spec, where, parse)
    raise ConfigError(f"{where}: {type(spec).__name__} {spec!r}; expected a PDController, an LTIController, a "
                      "python-control system or a controller record such as {'type': 'pd', 'kp': 1.5, 'kd': 0.1, "
                      "'fc': 30} (on the command line: --controller kp,kd,fc or a transfer function)")
