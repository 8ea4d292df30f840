"""Decimation of closed-loop records for loops that are slow against their sample rate.

A loop whose bandwidth w_b is small against the sample rate has its poles crowded at z = 1:
w_b dt = 0.002 puts the dominant pole at |z| = 0.998. A fit at that rate spends its parameters
on the band above the loop's, where only noise is, and its polynomial coefficients lose
digits. Sampling guidelines put w_b h between 0.1 and 0.6 (Astrom & Wittenmark, *Computer-
Controlled Systems*, 3rd ed., sec. 7.3); the decimated sample time here is h = D dt with the
integer factor D = floor(0.15 / (w_b dt)), the fine end of that range, kept so at least
:data:`MIN_SAMPLES` samples remain.

Both r and y pass the same causal anti-alias filter from rest (Chebyshev type I, order 8,
0.05 dB ripple, cut-off at half the new Nyquist frequency, an octave below it, so a square
wave's edges alias little; the filter's own response cancels since both signals carry it), so the filtered signals obey
exactly the loop relation y_f = T r_f, and every D-th sample is kept. The decimated model T_h
then matches the loop's response at the record's rate, T_h(e^{jwh}) = T(e^{jw dt}), on the
band below the new Nyquist frequency; the loop's one-sample delay is no delay at the coarse
rate, so T_h is fitted with nk = 0. It is brought back to the record's sample time through
continuous time by ZOH both ways (exact pole mapping). A ZOH model at h carries a hold delay
of h/2 where the band-limited signals had none, so the conversion adds the difference, a
delay tau = (h - dt)/2, as the strictly proper lag 1/(1 + s tau + (s tau)^2/2) (the result is
strictly proper like the loop it models); its gain and phase errors, (w tau)^4/8 and
(w tau)^3/6 rad, stay below 0.01 dB and 0.1 degree over the loop's band (w tau < 0.25).
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.signal

from ilcbase.errors import ConfigError
from ilcbase.lti import as_statespace, freqresp, sample_time

from .d2c import d2c

__all__ = ["loop_bandwidth", "decimation_factor", "decimate", "to_sample_time", "MIN_SAMPLES"]

MIN_SAMPLES = 200
_OMEGA_H = 0.15
_ORDER, _RIPPLE, _CUTOFF = 8, 0.05, 0.5


def loop_bandwidth(T) -> float:
    """Frequency (rad/s) where |T| first falls below |T(0)|/sqrt(2); the Nyquist frequency if never."""
    dt = sample_time(T)
    nyquist = math.pi / dt if dt else 1e6
    omega = np.logspace(math.log10(nyquist) - 6, math.log10(nyquist * 0.999), 1200)
    mag = np.abs(freqresp(T, omega)[:, 0, 0])
    below = np.flatnonzero(mag < mag[0] / math.sqrt(2.0))
    return float(omega[below[0]]) if below.size else float(nyquist)


def decimation_factor(bandwidth: float, dt: float, n_samples: int) -> int:
    """D = floor(0.15 / (w_b dt)), at least 1, at most n_samples / MIN_SAMPLES (module docstring)."""
    if not (bandwidth > 0 and math.isfinite(bandwidth)):
        raise ConfigError(f"'bandwidth': {bandwidth!r}; expected a positive frequency in rad/s")
    factor = int(math.floor(_OMEGA_H / (bandwidth * dt)))
    return max(1, min(factor, n_samples // MIN_SAMPLES))


def decimate(x, factor: int) -> np.ndarray:
    """Every ``factor``-th sample of x after the causal anti-alias filter of the module docstring."""
    x = np.asarray(x, dtype=float)
    if not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ConfigError(f"'factor': {factor!r}; expected an integer >= 1")
    if factor == 1:
        return x.copy()
    # second-order sections: at a cut-off of a few thousandths of the sample rate the polynomial
    # form of an eighth-order filter has lost its digits (it diverges)
    sos = scipy.signal.cheby1(_ORDER, _RIPPLE, _CUTOFF / factor, output="sos")
    return scipy.signal.sosfilt(sos, x)[::factor]


def to_sample_time(T_h, dt: float) -> control.StateSpace:
    """The decimated model T_h at the record's sample time ``dt`` (module docstring)."""
    h = sample_time(T_h)
    continuous = d2c(as_statespace(T_h), "zoh", negative_real="pair")
    tau = (h - dt) / 2.0
    if tau > 0:
        continuous = continuous * control.ss(control.tf([1.0], [tau * tau / 2.0, tau, 1.0]))
    return control.c2d(continuous, dt, "zoh")
