"""Actuator saturation and Coulomb friction: the two nonlinearities of a position rig's loop.

Saturation: the DAC clips the controller's command at its rails. It is detected in the record
itself: a rail is an extreme value of u that the record holds for at least
:data:`SATURATION_FRACTION` of its samples, and at least :data:`SATURATION_SAMPLES` (an
unsaturated record reaches its extremes once).
Under saturation the loop is not T = GC/(1 + GC), so the indirect method (4.1) is inconsistent.

Coulomb friction with stiction (Karnopp 1985) acts at the plant input: while the link moves,
the drive is u - c sgn(v); while it is held (|v| at most a threshold), friction cancels up to c
of the command, drive = u - clip(u, -c, c). With ``s = sgn(v)`` when moving and
``s = clip(u/c, -1, 1)`` when held, drive = u - c s in both cases. On a near-integrating link
the friction dominates the low-frequency relation between u and y (the thesis's link 1 has a
DC gain of 100 deg/V, so 0.3 V of friction is 30 deg of drift), so the direct route can model
it. Whether the link moves is read from the measured position: the velocity is the central
difference over +-w samples, w = round(20 ms / dt); the threshold is set above what the
measurement's own resolution can fake (1.5 quanta of a quantized encoder, 4.2 standard
deviations of white noise, both over the difference's span 2 w dt).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import numpy as np

from ilcbase.errors import ConfigError

__all__ = ["SATURATION_FRACTION", "SATURATION_SAMPLES", "Saturation", "detect_saturation", "CoulombFriction", "motion",
           "measurement_resolution"]

SATURATION_FRACTION = 0.01
SATURATION_SAMPLES = 5     # and at least this many samples, so a short record's one extreme is no rail
_RAIL_RTOL = 1e-9          # samples this close (relative to the range of u) to an extreme are at it
_WINDOW_SECONDS = 0.02     # half-span of the velocity difference
_QUANTA, _SIGMAS = 1.5, 3.0 * math.sqrt(2.0)


@dataclass(frozen=True)
class Saturation:
    """What the record says about actuator saturation.

    Attributes
    ----------
    lower, upper : float or None
        The rails (V) of u, None for an extreme the record does not hold.
    fraction : float
        Fraction of the samples at a rail.
    saturated : bool
        ``fraction >= SATURATION_FRACTION``.
    """

    lower: float | None
    upper: float | None
    fraction: float
    saturated: bool

    @property
    def rails(self) -> tuple[float, float] | None:
        """(lower, upper) for the loop simulation, an absent rail at -/+ inf; None if not saturated."""
        if not self.saturated:
            return None
        return (-math.inf if self.lower is None else self.lower, math.inf if self.upper is None else self.upper)

    def describe(self) -> str:
        if self.lower is None and self.upper is None:
            return f"u holds no rail (no extreme value in {100 * SATURATION_FRACTION:g} % of the samples or more)"
        rails = " and ".join(f"{v:g} V" for v in (self.lower, self.upper) if v is not None)
        return f"u at its rails ({rails}) in {100 * self.fraction:.1f} % of the samples"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Saturation":
        return cls(**dict(data))


def detect_saturation(u) -> Saturation:
    """Rails of the command u and the fraction of samples at them (module docstring)."""
    u = np.asarray(u, dtype=float)
    span = float(np.ptp(u)) if u.size else 0.0
    tol = _RAIL_RTOL * max(span, np.max(np.abs(u), initial=0.0), 1e-300)
    at_low, at_high = u <= u.min() + tol, u >= u.max() - tol
    rails = {}
    for name, mask, value in (("lower", at_low, float(u.min())), ("upper", at_high, float(u.max()))):
        held = np.mean(mask) >= SATURATION_FRACTION and np.sum(mask) >= SATURATION_SAMPLES
        rails[name] = value if held and span > 0 else None
    fraction = float(np.mean((at_low & (rails["lower"] is not None)) | (at_high & (rails["upper"] is not None))))
    return Saturation(rails["lower"], rails["upper"], fraction, fraction >= SATURATION_FRACTION)


def measurement_resolution(y) -> tuple[float, float]:
    """(quantum, noise standard deviation) of a measured position.

    The quantum is the smallest step of a quantized signal (0 when the steps are not whole
    multiples of one); the noise is estimated from the second differences, robustly (their MAD),
    which are white noise's with variance 6 sigma^2 and nearly zero for the motion itself.
    """
    y = np.asarray(y, dtype=float)
    steps = np.abs(np.diff(y))
    steps = steps[steps > 1e-12 * max(np.max(np.abs(y), initial=0.0), 1e-300)]
    quantum = 0.0
    if steps.size:
        q = float(np.min(steps))
        if np.all(np.abs(steps / q - np.round(steps / q)) < 1e-6):
            quantum = q
    second = np.diff(y, 2)
    sigma = float(np.median(np.abs(second - np.median(second))) / 0.6745 / math.sqrt(6.0)) if second.size else 0.0
    return quantum, sigma


def motion(y, dt: float, threshold: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(moving mask, sign of the velocity, threshold) from a measured position (module docstring)."""
    y = np.asarray(y, dtype=float)
    w = max(1, int(round(_WINDOW_SECONDS / dt)))
    v = np.zeros(y.size)
    if y.size > 2 * w:
        v[w:-w] = (y[2 * w:] - y[:-2 * w]) / (2 * w * dt)
    if threshold is None:
        quantum, sigma = measurement_resolution(y)
        threshold = max(_QUANTA * quantum, _SIGMAS * sigma) / (2 * w * dt)
    return np.abs(v) > threshold, np.sign(v), float(threshold)


@dataclass(frozen=True)
class CoulombFriction:
    """Coulomb friction with stiction at the plant input (module docstring).

    Attributes
    ----------
    level : float
        c (V, the units of u), >= 0.
    threshold : float
        Speed (units of y per s) at or below which the link is held.
    """

    level: float
    threshold: float

    def __post_init__(self):
        for name in ("level", "threshold"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"friction '{name}': {value!r}; expected a finite number >= 0")

    def drive(self, u, moving, direction) -> np.ndarray:
        """The plant's input u - c s for the command ``u`` and the measured motion."""
        u = np.asarray(u, dtype=float)
        c = self.level
        return np.where(moving, u - c * direction, u - np.clip(u, -c, c))

    def input_map(self, u, moving, direction):
        """p -> (drive of a friction of level p, its derivative in p), for a joint fit of the level."""
        u = np.asarray(u, dtype=float)
        sign_u = np.sign(u)

        def at(p: float):
            held = np.abs(u) > p
            return (np.where(moving, u - p * direction, u - np.clip(u, -p, p)),
                    np.where(moving, -direction, -sign_u * held))
        return at

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "CoulombFriction":
        return cls(float(data["level"]), float(data["threshold"]))
