"""Reference trajectories of the thesis's simulations and experiments.

- the robust ILC reference y_d = 100 sin(0.1571 t), t in [0, 20 s] (sec. 5.5);
- the adaptive ILC circle x = 0.5 + 0.3 cos(w t), y = 0.3 sin(w t), w = 2 pi / T, T = 20 s
  (sec. 6.2), with joint references from inverse kinematics and exact derivatives
  (q' = J^-1 p', q'' = J^-1 (p'' - J' q')) instead of numerical ones;
- a reference of one's own from a file (:func:`read_reference`: CSV with columns t, y_d).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ilcbase.errors import ConfigError, DataError

from ._checks import check_dt
from .kinematics import inverse_kinematics, jacobian

__all__ = ["CartesianPath", "JointReference", "sine_reference", "read_reference", "REFERENCE_COLUMNS", "circle",
           "joint_reference"]

REFERENCE_COLUMNS = ("t", "y_d")
# A reference file's time steps may differ from the trial's dt by this much (relative): the
# rounding of t printed with 9 significant digits.
_DT_RTOL = 1e-6


@dataclass(frozen=True)
class CartesianPath:
    """End-effector path p(t) with its derivatives, m, m/s, m/s^2; arrays of shape (N, 2)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class JointReference:
    """Joint reference q_d(t) in degrees with derivatives in deg/s, deg/s^2; shape (N, 2)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def sine_reference(amplitude: float = 100.0, omega: float = 0.1571, duration: float = 20.0,
                   dt: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """(t, y_d) with y_d = amplitude sin(omega t), t = 0, dt, .., duration (sec. 5.5)."""
    t = _time(duration, dt)
    return t, amplitude * np.sin(omega * t)


def circle(center=(0.5, 0.0), radius: float = 0.3, period: float = 20.0, dt: float = 0.004) -> CartesianPath:
    """The circle of sec. 6.2, once around in ``period`` seconds starting at angle 0."""
    if not radius > 0 or not period > 0:
        raise ConfigError(f"circle: radius = {radius!r} m and period = {period!r} s must be positive")
    t = _time(period, dt)
    w = 2 * np.pi / period
    c, s = np.cos(w * t), np.sin(w * t)
    return CartesianPath(
        t=t,
        position=np.stack([center[0] + radius * c, center[1] + radius * s], axis=1),
        velocity=radius * w * np.stack([-s, c], axis=1),
        acceleration=-radius * w**2 * np.stack([c, s], axis=1),
    )


def joint_reference(path: CartesianPath, a1: float, a2: float, *, elbow: str = "up") -> JointReference:
    """Joint angles, velocities and accelerations (degrees) that follow ``path``."""
    q = inverse_kinematics(path.position[:, 0], path.position[:, 1], a1, a2, elbow=elbow, degrees=False)
    J = jacobian(q, a1, a2, degrees=False)
    qd = np.linalg.solve(J, path.velocity[..., None])[..., 0]
    w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    jdot_qd = np.stack([-a1 * np.cos(q1) * w1**2 - a2 * np.cos(q12) * w12**2,
                        -a1 * np.sin(q1) * w1**2 - a2 * np.sin(q12) * w12**2], axis=1)
    qdd = np.linalg.solve(J, (path.acceleration - jdot_qd)[..., None])[..., 0]
    return JointReference(path.t, np.degrees(q), np.degrees(qd), np.degrees(qdd))


def _time(duration: float, dt: float) -> np.ndarray:
    dt = check_dt(dt)
    if not duration > 0:
        raise ConfigError(f"'duration' = {duration!r}: expected a positive trial length in s")
    return np.arange(int(round(duration / dt)) + 1) * dt


def read_reference(path, dt: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(t, y_d, dt) of a reference trajectory file (``ilc simulate --reference``).

    The file is CSV with a header row naming the columns ``t`` (s) and ``y_d`` (deg); other
    columns are ignored. The samples must start at t = 0 and be uniform; with ``dt`` their step
    must be ``dt`` (to 1e-6 relative). They are used as they are, not resampled: the trials run
    at the samples, and an interpolated reference would be another reference than the file's.

    Raises
    ------
    DataError
        Naming the file, the row or column, the value and what was expected.
    """
    path = Path(path)
    name = f"reference '{path}'"
    try:
        lines = [line for line in path.read_text(encoding="utf-8-sig").splitlines() if line.strip()]
    except FileNotFoundError:
        raise DataError(f"{name}: file not found") from None
    except UnicodeDecodeError as exc:
        raise DataError(f"{name}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start})") from None
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    missing = [c for c in REFERENCE_COLUMNS if c not in header]
    if missing:
        raise DataError(f"{name}: no column {', '.join(map(repr, missing))}; the header has "
                        f"{', '.join(header) or 'nothing'}; expected a header naming columns t (s) and y_d (deg)")
    columns = [header.index(c) for c in REFERENCE_COLUMNS]
    data = np.empty((len(lines) - 1, 2))
    for row, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != len(header):
            raise DataError(f"{name}: line {row} has {len(fields)} fields; expected {len(header)} ({', '.join(header)})")
        for j, (column, k) in enumerate(zip(REFERENCE_COLUMNS, columns)):
            try:
                data[row - 2, j] = float(fields[k])
            except ValueError:
                raise DataError(f"{name}: line {row}, column '{column}': {fields[k].strip()!r} is not a number") from None
    return _checked_reference(name, data[:, 0], data[:, 1], dt)


def _checked_reference(name, t, yd, dt):
    if t.size < 2 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(yd))):
        what = f"{t.size} samples" if t.size < 2 else "non-finite values"
        raise DataError(f"{name}: {what}; expected at least 2 finite samples of t and y_d")
    step = np.diff(t)
    typical = float(np.median(step))
    if typical <= 0 or abs(t[0]) > _DT_RTOL * typical:
        raise DataError(f"{name}: t starts at {t[0]:g} s with a typical step of {typical:g} s; expected "
                        "t = 0, dt, 2 dt, ... (uniform samples from 0)")
    off = np.abs(step - typical) > _DT_RTOL * typical
    if off.any():
        k = int(np.argmax(off))
        raise DataError(f"{name}: the step from t = {t[k]:.9g} s (line {k + 2}) is {step[k]:.9g} s, the typical step "
                        f"{typical:.9g} s; expected uniform samples")
    if dt is not None and abs(typical - dt) > _DT_RTOL * dt:
        raise DataError(f"{name}: sampled every {typical:.9g} s; the trials run at dt = {dt:g} s, and the reference is "
                        "not resampled: write it at that sample time, or give --dt to match the file")
    return t, yd, float((t[-1] - t[0]) / (t.size - 1)) if dt is None else float(dt)
