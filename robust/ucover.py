"""Uncertainty weight from data: the cover of a set of plants by multiplicative uncertainty (MATLAB ``ucover``).

Given plants G_i and a nominal Gn, the multiplicative model G = (1 + Delta W2) Gn with
||Delta||_inf <= 1 (thesis sec. 5.1) contains every G_i exactly when

    |W2(j w)| >= e(w) = max_i |G_i(j w) / Gn(j w) - 1|     for every w,

so W2 is a stable, minimum-phase rational function whose magnitude lies above the envelope
e(w) (Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd ed., sec. 7.4.3; MATLAB
``ucover``). The plants are typically the identification's uncertainty set: the stable plants
of the order sweep, the selected plant and bootstrap re-identifications.

Method, on a dense log-spaced grid:

1. The envelope, floored at ``floor`` times its peak (a log fit cannot follow an exact zero,
   e.g. the DC match of a singular perturbation approximation; a floor only raises the weight).
2. For every order 0 .. ``order``, a least-squares fit of log|W2| to log e by
   :func:`robust.dfit.fit_magnitude` (stable, minimum-phase, biproper by construction),
   refitted a few times with more weight where it falls below the envelope (an upper fit).
   The fit uses at most :data:`FIT_POINTS` frequencies, each the envelope's maximum over its
   slice of the grid, so no peak between them is lost.
3. The fit scaled by (1 + 1e-9) max_w e / |W2| over the whole grid, which makes it cover the
   envelope at every grid point (the margin absorbs the rounding of the ratio).
4. The lowest order whose cover is within :data:`TIGHTNESS` dB (mean over the grid) of the
   tightest of the orders tried: extra states are taken only when they buy a tighter cover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import control
import numpy as np

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import ConfigError, DataError
from ilcbase.lti import as_lti, check_siso, freqresp

from .dfit import fit_magnitude

__all__ = ["CoverResult", "ucover", "TIGHTNESS", "FIT_POINTS"]

TIGHTNESS = 1.0            # dB of mean over-bound an extra order must save to be taken
FIT_POINTS = 300           # frequencies the magnitude fit sees (step 2)
_REWEIGHTS = 2             # upper-fit passes (step 2)
_UNDER_WEIGHT = 20.0       # weight growth per unit of log under-bound
_GRID = (1e-2, 1e4, 2000)


@dataclass(frozen=True, eq=False)
class CoverResult:
    """A multiplicative uncertainty weight covering a set of plants.

    Attributes
    ----------
    system : StateSpace
        W2(s), stable and minimum phase.
    order : int
        Its number of poles.
    omega : ndarray
        The grid (rad/s).
    envelope : ndarray
        max_i |G_i / Gn - 1| on the grid (before the floor).
    weight : ndarray
        |W2(j omega)|.
    peak_ratio : float
        max envelope / |W2| over the grid; at most 1 (covered).
    overbound : float
        Mean over the grid of 20 log10(|W2| / max(envelope, floor)), dB.
    tried : tuple of (int, float)
        (order, overbound dB) of every order fitted.
    n_plants : int
    """

    system: control.StateSpace
    order: int
    omega: np.ndarray
    envelope: np.ndarray
    weight: np.ndarray
    peak_ratio: float
    overbound: float
    tried: tuple
    n_plants: int

    def covers(self, responses, nominal_response) -> np.ndarray:
        """|G/Gn - 1| / |W2| on the grid for frequency responses given there (<= 1: covered)."""
        g, n = np.asarray(responses), np.asarray(nominal_response)
        rel = np.abs(g / (n[:, None] if g.ndim == 2 else n) - 1)
        return rel / (self.weight[:, None] if g.ndim == 2 else self.weight)

    def to_dict(self) -> dict[str, Any]:
        return {"system": encode_system(self.system), "order": self.order, "omega": encode_array(self.omega),
                "envelope": encode_array(self.envelope), "weight": encode_array(self.weight),
                "peak_ratio": self.peak_ratio, "overbound": self.overbound,
                "tried": [list(t) for t in self.tried], "n_plants": self.n_plants}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "CoverResult":
        return cls(decode_system(data["system"], "cover 'system'"), int(data["order"]), decode_array(data["omega"]),
                   decode_array(data["envelope"]), decode_array(data["weight"]), float(data["peak_ratio"]),
                   float(data["overbound"]), tuple(tuple(t) for t in data["tried"]), int(data["n_plants"]))


def ucover(plants, nominal, order: int = 3, *, omega=None, floor: float = 1e-6) -> CoverResult:
    """The lowest-order stable minimum-phase W2 covering |G_i/Gn - 1| of every plant (module docstring).

    Parameters
    ----------
    plants : sequence of systems, or ndarray of shape (len(omega), n)
        The plants G_i (python-control systems, continuous or discrete), or their frequency
        responses on ``omega`` (columns), e.g. an identification artifact's stored set.
    nominal : system or ndarray
        Gn, or its frequency response on ``omega``.
    order : int
        Highest order of W2 tried (MATLAB's ``ord``).
    omega : array_like, optional
        The grid (rad/s), strictly increasing and positive; default 2,000 points from 1e-2 to
        1e4 rad/s. Required with frequency responses.
    floor : float
        Relative floor of the envelope (step 1).

    Returns
    -------
    CoverResult
    """
    if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
        raise ConfigError(f"ucover: 'order': {order!r}; expected an integer >= 0")
    if not (isinstance(floor, (int, float)) and 0 < floor < 1):
        raise ConfigError(f"ucover: 'floor': {floor!r}; expected a fraction in (0, 1)")
    omega = _grid(omega, plants)
    responses, nominal_response = _responses(plants, nominal, omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        envelope = np.max(np.abs(responses / nominal_response[:, None] - 1.0), axis=1)
    if not np.all(np.isfinite(envelope)):
        k = int(np.argmax(~np.isfinite(envelope)))
        raise DataError(f"ucover: the nominal plant is zero (or a plant infinite) at {omega[k]:.6g} rad/s; "
                        "|G/Gn - 1| is undefined there; expected a nominal without zeros on the grid")
    if np.max(envelope) <= 1e-12:   # rounding of G/Gn: the plants are the nominal
        raise DataError("ucover: every plant equals the nominal on the grid; there is no uncertainty to cover")
    target = np.maximum(envelope, floor * np.max(envelope))
    covers = [_cover(omega, target, k) for k in range(int(order) + 1)]
    best = min(c[2] for c in covers)
    k = next(i for i, c in enumerate(covers) if c[2] <= best + TIGHTNESS)
    system, weight, overbound = covers[k]
    return CoverResult(system, k, omega, envelope, weight, float(np.max(envelope / weight)), overbound,
                       tuple((i, c[2]) for i, c in enumerate(covers)), responses.shape[1])


def _grid(omega, plants) -> np.ndarray:
    if omega is None:
        if isinstance(plants, np.ndarray):
            raise ConfigError("ucover: plants given as frequency responses need their grid 'omega'")
        return np.logspace(math.log10(_GRID[0]), math.log10(_GRID[1]), _GRID[2])
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or omega.size < 3 or not np.all(np.isfinite(omega)) or np.any(omega <= 0) \
            or np.any(np.diff(omega) <= 0):
        raise DataError("ucover: 'omega': expected a strictly increasing 1-D grid of at least 3 positive frequencies")
    return omega


def _responses(plants, nominal, omega):
    if isinstance(plants, np.ndarray):
        responses = np.asarray(plants, dtype=complex)
        if responses.ndim == 1:
            responses = responses[:, None]
        if responses.shape[0] != omega.size:
            raise DataError(f"ucover: plant responses have {responses.shape[0]} rows for {omega.size} frequencies; "
                            "expected one row per frequency of 'omega'")
    else:
        if isinstance(plants, (control.TransferFunction, control.StateSpace)):
            plants = [plants]
        if not isinstance(plants, Sequence) or not plants:
            raise ConfigError(f"ucover: 'plants': {type(plants).__name__}; expected a non-empty sequence of systems "
                              "or an array of frequency responses")
        responses = np.column_stack([freqresp(check_siso(as_lti(G, f"plants[{i}]"), f"plants[{i}]"), omega)[:, 0, 0]
                                     for i, G in enumerate(plants)])
    if isinstance(nominal, np.ndarray):
        nominal_response = np.asarray(nominal, dtype=complex).ravel()
        if nominal_response.size != omega.size:
            raise DataError(f"ucover: the nominal response has {nominal_response.size} points for {omega.size} "
                            "frequencies")
    else:
        nominal_response = freqresp(check_siso(as_lti(nominal, "nominal"), "nominal"), omega)[:, 0, 0]
    if not np.all(np.isfinite(responses)):
        raise DataError("ucover: a plant's frequency response is not finite on the grid (a pole on the j-axis?)")
    return responses, nominal_response


def _coarse(omega, target):
    """At most FIT_POINTS frequencies, each carrying the envelope's maximum over its slice."""
    if omega.size <= FIT_POINTS:
        return omega, target
    edges = np.linspace(0, omega.size, FIT_POINTS + 1).astype(int)
    slices = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
    peaks = [s.start + int(np.argmax(target[s])) for s in slices]
    return omega[peaks], target[peaks]


def _cover(omega, target, order):
    """(W2, |W2| on the grid, mean over-bound dB) of one order: upper fit, then scaled to cover."""
    w_fit, t_fit = _coarse(omega, target)
    weights = np.ones_like(w_fit)
    fit = None
    for _ in range(_REWEIGHTS + 1):
        fit = fit_magnitude(w_fit, t_fit, order, weight=weights)
        under = np.log(t_fit / fit.fitted)
        weights = weights * (1.0 + _UNDER_WEIGHT * np.maximum(under, 0.0))
        weights /= np.mean(weights)
    magnitude = np.abs(fit.response(omega))
    scale = float(np.max(target / magnitude)) * (1.0 + 1e-9)
    system = control.ss(fit.system) * scale
    magnitude = magnitude * scale
    overbound = float(np.mean(20.0 * np.log10(magnitude / target)))
    return system, magnitude, overbound
