"""Set-point signals of the identification experiments (thesis sec. 4.2, Figure 4.3).

The square wave is the thesis's: 0.25 Hz, amplitude 15 degrees. The varying square wave keeps
the amplitude and varies the pulse widths, each long enough for the output to settle before
the next change; the widths are derived from the closed loop's settling time
(:func:`settling_time`), never fixed numbers.
"""

from __future__ import annotations

import math

import control
import numpy as np

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import check_siso, is_stable, sample_time

__all__ = ["square_wave", "varying_square_wave", "settling_time"]


def _check_positive(name: str, value) -> float:
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise ConfigError(f"'{name}': {value!r}; expected a positive finite number")
    return float(value)


def _sample_count(duration: float, dt: float) -> int:
    n = int(round(duration / dt))
    if n < 2:
        raise ConfigError(f"'duration' {duration} s at dt {dt} s gives {n} samples; expected at least 2")
    return n


def square_wave(duration: float, dt: float, *, frequency: float = 0.25, amplitude: float = 15.0):
    """Square-wave set-point, +amplitude for the first half period (thesis sec. 4.2).

    Parameters
    ----------
    duration, dt : float
        Length of the experiment and sample time (s); ``round(duration/dt)`` samples.
    frequency : float
        In Hz; the thesis uses 0.25 Hz.
    amplitude : float
        In degrees; the thesis uses 15.

    Returns
    -------
    t, r : ndarray
        Sample times ``k dt`` and the set-point.
    """
    dt = _check_positive("dt", dt)
    frequency = _check_positive("frequency", frequency)
    amplitude = _check_positive("amplitude", amplitude)
    n = _sample_count(_check_positive("duration", duration), dt)
    k = np.arange(n)
    # half periods counted in samples, so edges fall on the same sample on every machine
    half = k * dt * 2.0 * frequency
    phase = np.floor(half + 1e-9).astype(int)
    return k * dt, np.where(phase % 2 == 0, amplitude, -amplitude)


def varying_square_wave(duration: float, dt: float, settle: float, *, amplitude: float = 15.0,
                        widths: tuple[float, float] = (1.5, 4.0), seed: int = 0):
    """Varying square wave: alternating +-amplitude with pulse widths drawn from multiples of ``settle``.

    Each width is ``settle`` times a factor drawn uniformly from ``widths`` (seeded), rounded
    to whole samples, so the output settles (to the tolerance ``settle`` was computed with)
    before every set-point change, as sec. 4.2 requires.

    Parameters
    ----------
    duration, dt : float
        Length and sample time (s).
    settle : float
        Settling time of the closed loop (s), e.g. from :func:`settling_time`.
    amplitude : float
        In degrees.
    widths : (float, float)
        Range of pulse widths in units of ``settle``; the lower end must be at least 1.
    seed : int
        Seed of the generator that draws the widths.

    Returns
    -------
    t, r : ndarray
    """
    dt = _check_positive("dt", dt)
    settle = _check_positive("settle", settle)
    amplitude = _check_positive("amplitude", amplitude)
    n = _sample_count(_check_positive("duration", duration), dt)
    low, high = widths
    if not (1.0 <= low <= high):
        raise ConfigError(f"'widths': {widths!r}; expected (low, high) with 1 <= low <= high "
                          "so every pulse lasts at least one settling time")
    rng = np.random.default_rng(seed)
    r = np.empty(n)
    start, level = 0, amplitude
    while start < n:
        width = max(1, int(math.ceil(settle * rng.uniform(low, high) / dt)))
        r[start:start + width] = level
        start, level = start + width, -level
    return np.arange(n) * dt, r


def settling_time(sys, tolerance: float = 0.02, horizon: float | None = None) -> float:
    """Time after which the unit-step response stays within ``tolerance`` of its final value.

    Parameters
    ----------
    sys : TransferFunction or StateSpace
        A stable SISO system, continuous or discrete (e.g. the closed loop T).
    tolerance : float
        Relative band; 0.02 is the usual 2 % settling time.
    horizon : float, optional
        Simulated time; default 10 times the slowest time constant.

    Returns
    -------
    float
        Settling time in s.
    """
    sys = check_siso(sys, "sys")
    if not is_stable(sys):
        raise ModelError("'sys': unstable, so its step response never settles; expected a stable closed loop")
    if not 0 < tolerance < 1:
        raise ConfigError(f"'tolerance': {tolerance!r}; expected a fraction in (0, 1)")
    dt = sample_time(sys)
    if horizon is None:
        p = np.asarray(sys.poles())
        rates = -p.real if dt == 0.0 else -np.log(np.abs(p)) / dt
        horizon = 10.0 / max(float(np.min(rates)), 1e-6) if p.size else 1.0
    step = dt if dt else horizon / 20000.0
    t = np.arange(0.0, horizon + step / 2, step)
    y = np.asarray(control.step_response(sys, t).outputs).ravel()
    final = float(sys.dcgain())
    outside = np.flatnonzero(np.abs(y - final) > tolerance * abs(final))
    return 0.0 if outside.size == 0 else float(t[min(outside[-1] + 1, t.size - 1)])
