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

A ``minimum`` weight (e.g. the thesis's W2 (5.10)) keeps an assumption the data cannot test:
the target is the larger of the envelope and |W_min|, so the cover is at least W_min and
still covers every plant.

**Digital loop** (``dt``). A design at sample time T (:func:`robust.design_rilc` with ``dt``)
takes the ZOH models G_d of the plants and of the nominal and discretizes W2 by Tustin, so
the cover must hold on the unit circle:

    |W2(j nu)| >= max_i |G_d,i / G_d,n - 1|(e^{j omega T}),   nu = (2/T) tan(omega T / 2),

because Tustin maps s = j nu onto z = e^{j omega T} exactly (:mod:`robust.bilinear`). The
envelope is computed on a grid below the Nyquist frequency pi/T and the fit is made at the
w-plane frequencies nu, so the continuous W2 returned covers the data once discretized
(a ZOH model has content up to pi/T only; its mirror images above are not the plant's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import control
import numpy as np

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import ConfigError, DataError
from ilcbase.lti import as_lti, check_siso, freqresp, is_continuous, poles

from .bilinear import w_frequency
from .dfit import fit_magnitude
from .sampled import zoh
from .weights import check_weight

__all__ = ["CoverResult", "Shortfall", "ucover", "TIGHTNESS", "FIT_POINTS"]

TIGHTNESS = 1.0            # dB of mean over-bound an extra order must save to be taken
FIT_POINTS = 300           # frequencies the magnitude fit sees (step 2)
_REWEIGHTS = 2             # upper-fit passes (step 2)
_UNDER_WEIGHT = 20.0       # weight growth per unit of log under-bound
_GRID = (1e-2, 1e4, 2000)


@dataclass(frozen=True, eq=False)
class Shortfall:
    """Where a given weight fails to cover the data a cover was made from.

    Attributes
    ----------
    ratio : ndarray
        envelope / |W| on the cover's grid (above 1: a plant of the set lies outside W).
    peak, frequency : float
        Its maximum and where (rad/s).
    bands : tuple of (float, float)
        Grid intervals (rad/s) where the ratio exceeds 1, edges at the first and last grid
        point of each run.
    """

    ratio: np.ndarray
    peak: float
    frequency: float
    bands: tuple

    @property
    def covers(self) -> bool:
        return not self.bands

    def to_dict(self) -> dict[str, Any]:
        return {"peak": self.peak, "frequency": self.frequency, "bands": [list(b) for b in self.bands],
                "covers": self.covers}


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
        The grid (rad/s); for a digital cover, frequencies on the unit circle below pi/dt.
    envelope : ndarray
        max_i |G_i / Gn - 1| on the grid (before the floor and the minimum).
    weight : ndarray
        |W2(j omega)|; for a digital cover |W2(j nu)|, the Tustin image on the unit circle.
    peak_ratio : float
        max envelope / |W2| over the grid; at most 1 (covered).
    overbound : float
        Mean over the grid of 20 log10(|W2| / target), dB (target: the floored envelope,
        raised to the minimum weight).
    tried : tuple of (int, float)
        (order, overbound dB) of every order fitted.
    n_plants : int
    relative : ndarray
        |G_i / Gn - 1| of each plant on the grid, shape (len(omega), n_plants).
    dt : float or None
        Sample time of a digital cover (ZOH models on the unit circle), None for continuous.
    minimum : ndarray or None
        |W_min| on the grid when a minimum weight was given.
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
    relative: np.ndarray | None = None
    dt: float | None = None
    minimum: np.ndarray | None = None

    def covers(self, responses, nominal_response) -> np.ndarray:
        """|G/Gn - 1| / |W2| on the grid for frequency responses given there (<= 1: covered)."""
        g, n = np.asarray(responses), np.asarray(nominal_response)
        rel = np.abs(g / (n[:, None] if g.ndim == 2 else n) - 1)
        return rel / (self.weight[:, None] if g.ndim == 2 else self.weight)

    def shortfall(self, weight) -> Shortfall:
        """How far a weight W (e.g. the thesis's W2 (5.10)) is from covering this cover's data;
        a digital cover compares W's Tustin image on the unit circle, as the design sees it."""
        W = check_weight(weight, "shortfall 'weight'")
        fit_omega = self.omega if self.dt is None else w_frequency(self.omega, self.dt)
        ratio = self.envelope / np.abs(freqresp(W, fit_omega)[:, 0, 0])
        above = np.flatnonzero(ratio > 1.0)
        runs = np.split(above, np.flatnonzero(np.diff(above) > 1) + 1) if above.size else []
        bands = tuple((float(self.omega[r[0]]), float(self.omega[r[-1]])) for r in runs)
        k = int(np.argmax(ratio))
        return Shortfall(ratio, float(ratio[k]), float(self.omega[k]), bands)

    def to_dict(self) -> dict[str, Any]:
        optional = {name: None if getattr(self, name) is None else encode_array(getattr(self, name))
                    for name in ("relative", "minimum")}
        return {"system": encode_system(self.system), "order": self.order, "omega": encode_array(self.omega),
                "envelope": encode_array(self.envelope), "weight": encode_array(self.weight),
                "peak_ratio": self.peak_ratio, "overbound": self.overbound,
                "tried": [list(t) for t in self.tried], "n_plants": self.n_plants, "dt": self.dt, **optional}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "CoverResult":
        optional = {name: None if data.get(name) is None else decode_array(data[name]) for name in ("relative", "minimum")}
        return cls(decode_system(data["system"], "cover 'system'"), int(data["order"]), decode_array(data["omega"]),
                   decode_array(data["envelope"]), decode_array(data["weight"]), float(data["peak_ratio"]),
                   float(data["overbound"]), tuple(tuple(t) for t in data["tried"]), int(data["n_plants"]),
                   dt=None if data.get("dt") is None else float(data["dt"]), **optional)


def ucover(plants, nominal, order: int = 3, *, omega=None, floor: float = 1e-6, dt: float | None = None,
           minimum=None) -> CoverResult:
    """The lowest-order stable minimum-phase W2 covering |G_i/Gn - 1| of every plant (module docstring).

    Parameters
    ----------
    plants : sequence of systems, or ndarray of shape (len(omega), n)
        The plants G_i (python-control systems, continuous or discrete), or their frequency
        responses on ``omega`` (columns), e.g. an identification artifact's stored set; with
        ``dt``, continuous plants are taken by their ZOH models and responses are those on the
        unit circle, G_d(e^{j omega dt}).
    nominal : system or ndarray
        Gn, or its frequency response on ``omega`` (the same way as the plants).
    order : int
        Highest order of W2 tried (MATLAB's ``ord``).
    omega : array_like, optional
        The grid (rad/s), strictly increasing and positive; default 2,000 points from 1e-2 to
        1e4 rad/s (with ``dt``: to just below the Nyquist frequency pi/dt). Required with
        frequency responses.
    floor : float
        Relative floor of the envelope (step 1).
    dt : float, optional
        Cover for the digital loop at this sample time (module docstring): W2 is returned
        continuous, to be discretized by Tustin as the digital design does.
    minimum : system, optional
        A continuous weight the cover may not fall below (e.g. the thesis's W2 (5.10)); with
        ``dt`` compared through its Tustin image.

    Returns
    -------
    CoverResult
    """
    if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
        raise ConfigError(f"ucover: 'order': {order!r}; expected an integer >= 0")
    if not (isinstance(floor, (int, float)) and 0 < floor < 1):
        raise ConfigError(f"ucover: 'floor': {floor!r}; expected a fraction in (0, 1)")
    dt = _sample_time(dt)
    omega = _grid(omega, plants, dt)
    responses, nominal_response = _responses(plants, nominal, omega, dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.abs(responses / nominal_response[:, None] - 1.0)
        envelope = np.max(relative, axis=1)
    if not np.all(np.isfinite(envelope)):
        k = int(np.argmax(~np.isfinite(envelope)))
        raise DataError(f"ucover: the nominal plant is zero (or a plant infinite) at {omega[k]:.6g} rad/s; "
                        "|G/Gn - 1| is undefined there; expected a nominal without zeros on the grid")
    if np.max(envelope) <= 1e-12:   # rounding of G/Gn: the plants are the nominal
        raise DataError("ucover: every plant equals the nominal on the grid; there is no uncertainty to cover")
    fit_omega = omega if dt is None else w_frequency(omega, dt)
    target = np.maximum(envelope, floor * np.max(envelope))
    lowest = None if minimum is None else _minimum(minimum, fit_omega)
    if lowest is not None:
        target = np.maximum(target, lowest)
    covers = [_cover(fit_omega, target, k) for k in range(int(order) + 1)]
    best = min(c[2] for c in covers)
    k = next(i for i, c in enumerate(covers) if c[2] <= best + TIGHTNESS)
    system, weight, overbound = covers[k]
    return CoverResult(system, k, omega, envelope, weight, float(np.max(envelope / weight)), overbound,
                       tuple((i, c[2]) for i, c in enumerate(covers)), responses.shape[1], relative=relative,
                       dt=dt, minimum=lowest)


def _sample_time(dt):
    if dt is None:
        return None
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"ucover: 'dt': {dt!r}; expected a positive sample time in seconds (or None: continuous)")
    return float(dt)


def _minimum(weight, fit_omega) -> np.ndarray:
    """|W_min| at the fit's frequencies (the w-plane ones for a digital cover: Tustin's image)."""
    W = check_weight(weight, "ucover: 'minimum'")
    if poles(W).size and not is_continuous(W):
        raise ConfigError(f"ucover: 'minimum': expected a continuous weight (a digital cover compares its Tustin "
                          f"image), got dt={W.dt}")
    return np.abs(freqresp(W, fit_omega)[:, 0, 0])


def _grid(omega, plants, dt) -> np.ndarray:
    nyquist = math.inf if dt is None else math.pi / dt
    if omega is None:
        if isinstance(plants, np.ndarray):
            raise ConfigError("ucover: plants given as frequency responses need their grid 'omega'")
        if dt is None:
            return np.logspace(math.log10(_GRID[0]), math.log10(_GRID[1]), _GRID[2])
        # the last point below pi/dt, where nu = (2/dt) tan(omega dt / 2) is infinite
        return np.logspace(math.log10(_GRID[0]), math.log10(nyquist), _GRID[2] + 1)[:-1]
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or omega.size < 3 or not np.all(np.isfinite(omega)) or np.any(omega <= 0) \
            or np.any(np.diff(omega) <= 0):
        raise DataError("ucover: 'omega': expected a strictly increasing 1-D grid of at least 3 positive frequencies")
    if omega[-1] >= nyquist:
        raise DataError(f"ucover: 'omega' ends at {omega[-1]:.6g} rad/s; a digital cover at dt = {dt:g} s needs "
                        f"frequencies below the Nyquist frequency {nyquist:.6g} rad/s")
    return omega


def _responses(plants, nominal, omega, dt):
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
        responses = np.column_stack([_response(G, f"plants[{i}]", omega, dt) for i, G in enumerate(plants)])
    if isinstance(nominal, np.ndarray):
        nominal_response = np.asarray(nominal, dtype=complex).ravel()
        if nominal_response.size != omega.size:
            raise DataError(f"ucover: the nominal response has {nominal_response.size} points for {omega.size} "
                            "frequencies")
    else:
        nominal_response = _response(nominal, "nominal", omega, dt)
    if not np.all(np.isfinite(responses)):
        raise DataError("ucover: a plant's frequency response is not finite on the grid (a pole on the j-axis?)")
    return responses, nominal_response


def _response(G, name, omega, dt) -> np.ndarray:
    """G(j omega), or for a digital cover the ZOH model's G_d(e^{j omega dt})."""
    G = check_siso(as_lti(G, name), name)
    return freqresp(G if dt is None else zoh(G, dt, name=name), omega)[:, 0, 0]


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
