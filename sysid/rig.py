"""The virtual rig: a closed-loop position experiment on a simulated link whose truth is known.

The loop is that of the thesis's rig (sec. 3.3, 4.2): a DSP samples the encoder every ``dt``,
runs the digital controller (the PD controller (4.2) or any LTI controller) and writes the
command to a DAC that holds it until the next sample. Between samples the plant evolves in continuous time, so the plant is discretized
*exactly* by zero-order hold; the controller is the digital one of
:class:`~sysid.controller.PDController` or :class:`~sysid.controller.LTIController`. Optional non-idealities, each off by default (without the last three the loop is linear and
is simulated as an LTI system, which makes long records cheap):

- measurement noise, Gaussian, standard deviation ``noise_std`` (deg), seeded;
- encoder quantization to multiples of ``quantum`` (deg), applied after the noise;
- DAC saturation at +-``saturation`` (V) (the DS1102 DACs span +-10 V);
- Coulomb friction of ``friction`` (V, referred to the plant input) opposing the link's
  velocity; below ``stiction_velocity`` it holds the link, cancelling up to ``friction`` of
  the command. It is evaluated once per sample from the state at the sample instant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import control
import numpy as np

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, check_siso, is_continuous

from .controller import LTIController, PDController
from .excitation import settling_time
from .fit import _step_ss
from .record import UNITS, Record

__all__ = ["VirtualRig"]


@dataclass(frozen=True)
class VirtualRig:
    """A simulated link under digital control (PD or any LTI controller).

    Attributes
    ----------
    plant : TransferFunction or StateSpace
        Continuous, strictly proper SISO plant from DAC voltage (V) to position (deg), the truth.
    controller : PDController or LTIController
        Gains of (4.2), or any proper LTI controller, and the DSP's discretization.
    dt : float
        Sample time (s); the thesis's rig runs at 4 ms.
    noise_std, quantum, saturation, friction : float
        Non-idealities as described in the module docstring; 0 (or ``inf`` for ``saturation``)
        switches one off.
    stiction_velocity : float
        Speed (deg/s) below which friction holds the link.
    seed : int
        Seed of the noise generator.
    description : dict
        Free-form facts about the truth recorded in every record's ``source`` (e.g. the equation).
    """

    plant: Any
    controller: PDController
    dt: float = 0.004
    noise_std: float = 0.0
    quantum: float = 0.0
    saturation: float = math.inf
    friction: float = 0.0
    stiction_velocity: float = 1.0
    seed: int = 0
    description: dict = field(default_factory=dict)

    def __post_init__(self):
        plant = check_siso(self.plant, "plant")
        if not is_continuous(plant):
            raise ModelError("'plant': discrete; the rig needs the continuous plant it samples by ZOH")
        if np.any(np.asarray(as_statespace(plant).D) != 0):
            raise ModelError("'plant': has direct feedthrough; expected a strictly proper plant "
                             "(the encoder reads the position before the new command acts)")
        if not isinstance(self.controller, (PDController, LTIController)):
            raise ConfigError(f"'controller': {type(self.controller).__name__}; expected a PDController or an "
                              "LTIController")
        for name in ("dt", "noise_std", "quantum", "saturation", "friction", "stiction_velocity"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value >= 0 and not math.isnan(value)):
                raise ConfigError(f"rig '{name}': {value!r}; expected a number >= 0")
        if not (0 < self.dt < math.inf and self.saturation > 0):
            raise ConfigError(f"rig: dt {self.dt!r} and saturation {self.saturation!r}; expected both positive")

    def settings(self) -> dict[str, Any]:
        """The rig's configuration as JSON values (``saturation`` ``None`` when off)."""
        return {"dt": self.dt, "noise_std": self.noise_std, "quantum": self.quantum,
                "saturation": None if math.isinf(self.saturation) else self.saturation,
                "friction": self.friction, "stiction_velocity": self.stiction_velocity,
                "seed": self.seed, "plant_discretization": "zoh (exact)"}

    def closed_loop(self) -> control.StateSpace:
        """The linear discrete closed loop T(z) from set-point to position, without non-idealities."""
        Gd = control.c2d(as_statespace(self.plant), self.dt, "zoh")
        return control.feedback(Gd * control.ss(self.controller.discrete(self.dt)), 1)

    def settling_time(self, swing: float = 30.0, tolerance: float = 0.02) -> float:
        """Settling time of the rig itself after a set-point swing of ``swing`` degrees.

        The rig (noise off, every other non-ideality on) first settles at -swing/2, then the
        set-point steps to +swing/2; the result is the time after which the position stays
        within ``tolerance * swing`` of where it comes to rest. For a linear rig this is the
        closed loop's step-response settling time; saturation and friction lengthen it.
        """
        if not (swing > 0 and 0 < tolerance < 1):
            raise ConfigError(f"settling_time: swing {swing!r}, tolerance {tolerance!r}; expected swing > 0 "
                              "and 0 < tolerance < 1")
        hold = int(math.ceil(10.0 * settling_time(self.closed_loop(), tolerance) / self.dt)) + 1
        r = np.r_[np.full(hold, -swing / 2.0), np.full(hold, swing / 2.0)]
        y = replace(self, noise_std=0.0)._simulate(r)[1][hold:]
        outside = np.flatnonzero(np.abs(y - y[-1]) > tolerance * swing)
        return float((outside[-1] + 1) * self.dt) if outside.size else 0.0

    def run(self, setpoint, *, name: str = "rig", metadata: Mapping[str, Any] | None = None) -> Record:
        """Run one experiment from rest with the set-point samples ``setpoint`` (deg).

        Returns
        -------
        Record
            ``u`` is the command the DAC applied (after saturation), ``y`` the measured position.
        """
        r = np.asarray(setpoint, dtype=float)
        if r.ndim != 1 or r.size < 2 or not np.all(np.isfinite(r)):
            raise ConfigError("'setpoint': expected a 1-D array of at least 2 finite samples (deg)")
        u, y = self._simulate(r)
        meta = {"units": dict(UNITS), "controller": self.controller.to_dict(),
                "source": {"rig": self.settings(), "truth": dict(self.description)}}
        for key, value in (metadata or {}).items():
            meta[key] = {**meta[key], **value} if isinstance(meta.get(key), dict) and isinstance(value, dict) else value
        return Record(t=np.arange(r.size) * self.dt, r=r, u=u, y=y, dt=self.dt, metadata=meta, name=name)

    def _simulate(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        plant = as_statespace(self.plant)
        Gd = control.c2d(plant, self.dt, "zoh")
        A, B, C = (np.asarray(M, dtype=float) for M in (Gd.A, Gd.B, Gd.C))
        velocity = (np.asarray(plant.C) @ np.asarray(plant.A)).ravel()
        K = control.ss(self.controller.discrete(self.dt))
        Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
        noise = np.random.default_rng(self.seed).standard_normal(r.size) * self.noise_std
        if not self.quantum and math.isinf(self.saturation) and not self.friction:
            return _linear_loop(A, B, C, Ak, Bk, Ck, Dk, r, noise)
        return _loop(A, B[:, 0], C[0], velocity, Ak, Bk[:, 0], Ck[0], float(Dk[0, 0]), r, noise,
                     self.quantum, self.saturation, self.friction, self.stiction_velocity)


def _linear_loop(A, B, C, Ak, Bk, Ck, Dk, r, noise):
    """The loop without quantization, saturation or friction: an LTI system from (r, noise) to (u, y).

    With z = (x, xk), y = C x + n and e = r - y, u = Ck xk + Dk e, it is simulated by
    :func:`sysid.fit._step_ss` (the same response as stepping the loop, in a few matrix products),
    which makes records of minutes cheap.
    """
    n, m = A.shape[0], Ak.shape[0]
    Az = np.block([[A - B @ Dk @ C, B @ Ck], [-Bk @ C, Ak]])
    Br = np.vstack([B @ Dk, Bk])                      # the noise enters as -Br
    Cy, Cu = np.hstack([C, np.zeros((1, m))]), np.hstack([-Dk @ C, Ck])
    zero = np.zeros((1, 1))
    y = _step_ss(Az, Br, Cy, zero, r) - _step_ss(Az, Br, Cy, zero, noise) + noise
    u = _step_ss(Az, Br, Cu, Dk, r) - _step_ss(Az, Br, Cu, Dk, noise)
    return u, y


def _loop(A, B, C, velocity, Ak, Bk, Ck, Dk, r, noise, quantum, saturation, friction, v_stick):
    n = r.size
    x, xk = np.zeros(A.shape[0]), np.zeros(Ak.shape[0])
    u_out, y_out = np.empty(n), np.empty(n)
    for k in range(n):
        y = C @ x + noise[k]
        if quantum:
            y = quantum * np.round(y / quantum)
        e = r[k] - y
        u = min(max(Ck @ xk + Dk * e, -saturation), saturation)
        xk = Ak @ xk + Bk * e
        drive = u
        if friction:
            v = velocity @ x
            drive = u - friction * math.copysign(1.0, v) if abs(v) > v_stick else u - min(max(u, -friction), friction)
        x = A @ x + B * drive
        u_out[k], y_out[k] = u, y
    return u_out, y_out
