"""Weights of the robust ILC design: uncertainty weight W2 (5.10) and performance weight W1.

W2 bounds the relative model error, G = (1 + Delta W2) Gn with ||Delta||_inf <= 1; W1 is the
ILC filter of V_{k+1} = W1 (V_k + U_k), which also weights the sensitivity in the robust
performance condition (5.1). Both must be stable and proper: a weight enters the generalized
plant M_Q (5.8), so an unstable or improper weight makes the problem ill posed.
"""

from __future__ import annotations

import re

import control
import numpy as np

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_lti, check_siso, freqresp, is_stable, poles, sample_time

from .tfparse import parse_tf

__all__ = [
    "uncertainty_weight",
    "performance_weight",
    "W1_PRESETS",
    "parse_weight",
    "check_weight",
]

# Thesis sec. 5.5: W1 = 1/(0.09 s + 1) (design), 1 (zero limit error), 4/(0.1 s + 1).
W1_PRESETS: dict[str, tuple[list[float], list[float]]] = {
    "thesis": ([1.0], [0.09, 1.0]),
    "unity": ([1.0], [1.0]),
    "high": ([4.0], [0.1, 1.0]),
}

_KEYWORD = re.compile(r"^\s*([A-Za-z_]\w*)\s*=\s*(\S+?)\s*$")
_W2_KEYS = ("tau", "r0", "rinf")


def uncertainty_weight(tau: float, r0: float, rinf: float) -> control.TransferFunction:
    """Multiplicative uncertainty weight W2(s) = (tau s + r0) / ((tau / rinf) s + 1), thesis eq. (5.10).

    Parameters
    ----------
    tau : float
        1/tau is roughly the frequency (rad/s) where the relative uncertainty reaches 100 %.
    r0 : float
        Relative uncertainty at steady state, |W2(0)|.
    rinf : float
        Magnitude of the weight at high frequency, |W2(inf)| (the thesis: "typically > 2").

    Returns
    -------
    TransferFunction
        Continuous, stable, proper first-order weight.
    """
    values = {"tau": tau, "r0": r0, "rinf": rinf}
    for key, value in values.items():
        if not isinstance(value, (int, float, np.integer, np.floating)) or not np.isfinite(value) or value <= 0:
            raise ConfigError(f"uncertainty weight: '{key}' must be a positive finite number, got {value!r}")
    return control.tf([float(tau), float(r0)], [float(tau) / float(rinf), 1.0])


def performance_weight(preset: str = "thesis") -> control.TransferFunction:
    """The thesis's performance weights W1 (sec. 5.5) by name.

    ``"thesis"``: 1/(0.09 s + 1), used for the design; ``"unity"``: 1, which drives the
    limit error (5.2) to zero; ``"high"``: 4/(0.1 s + 1), better first trial, larger
    limit error.
    """
    if preset not in W1_PRESETS:
        raise ConfigError(f"performance weight: unknown preset {preset!r}; expected one of {', '.join(W1_PRESETS)}")
    return control.tf(*W1_PRESETS[preset])


def parse_weight(spec: str, *, name: str = "weight") -> control.TransferFunction:
    """A weight from text: a W1 preset name, ``"tau=0.01,r0=0.5,rinf=2"`` (5.10), or a TF expression.

    Parameters
    ----------
    spec : str
        ``"thesis"``, ``"unity"`` or ``"high"`` (see :func:`performance_weight`); or the three
        parameters of :func:`uncertainty_weight` as comma-separated ``key=value`` pairs; or a
        transfer function in ``s`` such as ``"(0.01s+0.5)/(0.005s+1)"`` or ``"1"``.
    name : str
        What the weight is (``"--w2"``, ``"W1"``), used in error messages.

    Returns
    -------
    TransferFunction
        The weight, checked by :func:`check_weight`.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError(f"{name}: expected a weight such as 'tau=0.01,r0=0.5,rinf=2', "
                          f"'(0.01s+0.5)/(0.005s+1)' or a preset ({', '.join(W1_PRESETS)}), got {spec!r}")
    text = spec.strip()
    if text in W1_PRESETS:
        weight = performance_weight(text)
    elif "=" in text:
        weight = uncertainty_weight(**_parse_keywords(text, name))
    else:
        weight = parse_tf(text, name=name)
    return check_weight(weight, name)


def _parse_keywords(text: str, name: str) -> dict[str, float]:
    values: dict[str, float] = {}
    for item in text.split(","):
        match = _KEYWORD.match(item)
        if match is None:
            raise ConfigError(f"{name} {text!r}: item {item.strip()!r} is not of the form key=value")
        key, raw = match.groups()
        if key not in _W2_KEYS:
            raise ConfigError(f"{name} {text!r}: unknown parameter {key!r}; expected {', '.join(_W2_KEYS)} (eq. 5.10)")
        if key in values:
            raise ConfigError(f"{name} {text!r}: parameter {key!r} given twice")
        try:
            values[key] = float(raw)
        except ValueError:
            raise ConfigError(f"{name} {text!r}: {key}={raw!r} is not a number") from None
    missing = [k for k in _W2_KEYS if k not in values]
    if missing:
        raise ConfigError(f"{name} {text!r}: missing {', '.join(missing)}; eq. (5.10) needs tau, r0 and rinf")
    return values


def check_weight(weight, name: str = "weight") -> control.LTI:
    """Return ``weight`` if it is a SISO, proper, stable, nonzero system; else raise naming the defect."""
    weight = check_siso(as_lti(weight, name), name)
    if isinstance(weight, control.TransferFunction):
        num, den = np.trim_zeros(weight.num[0][0], "f"), np.trim_zeros(weight.den[0][0], "f")
        if num.size > den.size:
            raise ModelError(
                f"{name} is improper (numerator degree {num.size - 1} > denominator degree {den.size - 1}); "
                "a weight must stay bounded as omega -> inf: add a pole above the bandwidth of interest"
            )
    if not is_stable(weight):
        p = poles(weight)
        unstable = p[np.abs(p) >= 1.0] if sample_time(weight) else p[p.real >= 0.0]
        raise ModelError(f"{name} has poles {np.round(unstable, 6).tolist()} outside the stability region; "
                         "a weight must be stable")
    if not np.any(np.abs(freqresp(weight, [0.0, 1.0, 1e3])) > 0):
        raise ModelError(f"{name} is identically zero; a weight must be nonzero")
    return weight
