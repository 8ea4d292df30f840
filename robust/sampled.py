"""The controller in its digital loop: sampled-data stability, margins and robust performance.

On the rig the controller runs as a discrete system at the sample time T, its command held
by the DAC (zero-order hold) and the plant's output sampled every T. At the samples the loop
is exactly discrete (Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, 3rd
ed., sec. 4.3.3 and 6.2): the plant is replaced by its ZOH equivalent

    G_d(z):  Phi = e^{A T},  Gamma = int_0^T e^{A s} ds B,  same C and D,

and the loop L(z) = C_d(z) F_d(z) G_d(z) closes with unity negative feedback. A continuous
controller (and filter) is discretized exactly as ``ilc export`` does (Tustin, optionally
prewarped: :func:`robust.discretize`). :func:`sampled_loop` reports the closed-loop poles and
their largest |z|, the gain margins (the gains k at which a pole of 1 + k L reaches the unit
circle: where L(e^{j omega T}) is real and negative), the phase margin at the gain
crossovers, the modulus margin min |1 + L| and the robust performance curve
|W1 S| + |W2 T| of (5.1) with the weights discretized by Tustin, all on the unit circle up
to the Nyquist frequency pi/T (a dense log grid, crossings and extrema refined between grid
points by Brent's method).

The margins are computed here rather than by python-control 0.10.2's ``stability_margins``,
which reports 15.2 and 42.7 deg for the thesis controller on (4.5) at 4 ms where the
closed-loop poles show a gain margin of 27.7 (issue 9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
import scipy.optimize

from ilcbase.artifacts import decode_array, decode_system, encode_array, encode_system
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import as_statespace, check_siso, freqresp, is_continuous, sample_time

from .bilinear import tustin
from .stability import closed_loop_poles
from .weights import check_weight

__all__ = ["DigitalLoop", "sampled_loop", "zoh"]

_GRID_POINTS, _GRID_LOW = 4000, 1e-3
_XTOL = 1e-12


def zoh(G, dt: float, *, name: str = "G") -> control.StateSpace:
    """ZOH equivalent of a continuous system: exact at the samples for inputs held over each period.

    A discrete ``G`` with sample time ``dt`` is returned as it is (it is taken to be the
    sampled plant already).
    """
    G = as_statespace(check_siso(G, name), name)
    dt = _check_dt(dt)
    if not is_continuous(G) and G.nstates:
        if not math.isclose(sample_time(G), dt, rel_tol=1e-12):
            raise ModelError(f"'{name}' is discrete with dt={G.dt}, but the loop samples at dt={dt}")
        return G
    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    n = A.shape[0]
    if n == 0:
        return control.ss([], [], [], D, dt)
    # Equilibrate first: canonical forms of transfer functions with coefficients ~1e9 lose
    # digits in the matrix exponential.
    A, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    B, C = B / scale[:, None], C * scale[None, :]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n:] = A * dt, B * dt
    E = scipy.linalg.expm(block)
    return control.ss(E[:n, :n], E[:n, n:], C, D, dt)


@dataclass(frozen=True, eq=False)
class DigitalLoop:
    """A controller in the sampled-data loop with a plant at one sample time.

    Attributes
    ----------
    dt : float
        Sample time, s.
    discretization : str
        How the controller became discrete: "tustin", "tustin prewarped at W rad/s", or
        "discrete" (given discrete).
    controller, plant : StateSpace
        The discrete controller C_d and the ZOH plant G_d that were analysed.
    filter : StateSpace or None
        A discrete filter in the loop (L = C_d F_d G_d), or None.
    poles : ndarray, complex
        Closed-loop poles in z.
    max_pole : float
        Their largest |z|; the loop is stable when it is below 1.
    gain_margin, gain_margin_frequency : float
        Smallest gain k > 1 at which the loop k L loses stability, and where (rad/s); inf
        and None when no gain increase destabilizes it.
    gain_margin_lower, gain_margin_lower_frequency : float
        Largest gain k < 1 at which a loop k L is unstable (a conditionally stable loop, which
        a saturating actuator can reach); 0 and None when none.
    phase_margin, phase_margin_frequency : float or None
        Smallest phase margin (deg) over the gain crossovers |L| = 1, and where; None when
        |L| never crosses 1.
    modulus_margin, modulus_margin_frequency : float
        min |1 + L(e^{j omega T})| and where: the distance of the Nyquist curve from -1.
    omega : ndarray
        The grid (rad/s), ending at the Nyquist frequency pi/T.
    sensitivity : ndarray
        |S| = 1 / |1 + L| on the grid.
    rp : ndarray or None
        |W1 S| + |W2 T| on the grid (weights by Tustin), None without weights.
    rp_peak, rp_peak_frequency : float or None
        Its peak (refined between grid points) and where.
    """

    dt: float
    discretization: str
    controller: control.StateSpace
    plant: control.StateSpace
    filter: control.StateSpace | None
    poles: np.ndarray
    max_pole: float
    gain_margin: float
    gain_margin_frequency: float | None
    gain_margin_lower: float
    gain_margin_lower_frequency: float | None
    phase_margin: float | None
    phase_margin_frequency: float | None
    modulus_margin: float
    modulus_margin_frequency: float
    omega: np.ndarray
    sensitivity: np.ndarray
    rp: np.ndarray | None
    rp_peak: float | None
    rp_peak_frequency: float | None

    @property
    def stable(self) -> bool:
        """True when every closed-loop pole lies strictly inside the unit circle."""
        return self.max_pole < 1.0

    @property
    def nyquist(self) -> float:
        return math.pi / self.dt

    def summary(self) -> dict:
        """The scalar figures (no arrays, no systems), for artifacts and reports."""
        return {name: getattr(self, name) for name in _SCALARS} | {"stable": self.stable}

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        record = {name: getattr(self, name) for name in _SCALARS}
        record.update({name: None if getattr(self, name) is None else encode_system(getattr(self, name))
                       for name in _SYSTEMS})
        record.update({name: None if getattr(self, name) is None else encode_array(getattr(self, name))
                       for name in _ARRAYS})
        return record

    @classmethod
    def from_dict(cls, record: dict) -> "DigitalLoop":
        fields = {name: record[name] for name in _SCALARS}
        fields.update({name: None if record[name] is None else decode_system(record[name], f"digital loop '{name}'")
                       for name in _SYSTEMS})
        fields.update({name: None if record[name] is None else decode_array(record[name]) for name in _ARRAYS})
        return cls(**fields)

    def to_frd(self, which: str = "loop") -> control.FrequencyResponseData:
        """A response of the analysed loop on its grid ``omega``, as python-control frequency response data.

        Parameters
        ----------
        which : {"loop", "sensitivity", "complementary"}
            L = C_d F_d G_d, S = 1/(1 + L) or T = L/(1 + L) on the unit circle (``dt`` set).
            ``rp`` is a sum of magnitudes, not a response: it stays an array.
        """
        from ilcbase._plotting import check_choice, frd

        check_choice(which, "which", _RESPONSES)
        parts = [self.controller, self.plant] + ([self.filter] if self.filter is not None else [])
        L = np.prod([freqresp(p, self.omega) for p in parts], axis=0)
        response = {"loop": L, "sensitivity": 1.0 / (1.0 + L), "complementary": L / (1.0 + L)}[which]
        return frd(response, self.omega, self.dt, name=_RESPONSE_NAMES[which])

    def plot(self, plot_type: str = "sensitivity", *, ax=None):
        """|S| and |W1 S| + |W2 T| of the digital loop up to the Nyquist frequency, or the Bode plot of L.

        Parameters
        ----------
        plot_type : {"sensitivity", "bode"}
            "sensitivity" (axes 1 x 1): |S| with its peak 1/(modulus margin), the robust
            performance curve and the bound 1 when the loop was analysed with weights, the
            Nyquist frequency. "bode": :func:`control.bode_plot` of :meth:`to_frd` ("loop"),
            axes 2 x 1.
        ax : matplotlib Axes or array of Axes, optional
            Axes to draw into (the shape above); default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (2-D array of Axes), ``.lines`` (the Line2D drawn, per axes), ``.figure``.
        """
        from ilcbase._plotting import Canvas, bode, check_choice

        if check_choice(plot_type, "plot_type", ("sensitivity", "bode")) == "bode":
            return bode([self.to_frd("loop")], [f"L (dt = {self.dt:g} s, {self.discretization})"], ax)
        canvas = Canvas(ax)
        a = canvas[0, 0]
        a.loglog(self.omega, self.sensitivity, color="C0", linewidth=1.2, label="|S|")
        a.plot([self.modulus_margin_frequency], [1.0 / self.modulus_margin], "v", color="C0",
               label=f"peak |S| = 1/{self.modulus_margin:.4g} at {self.modulus_margin_frequency:.4g} rad/s")
        if self.rp is not None:
            a.loglog(self.omega, self.rp, color="C1", linewidth=1.2, label="|W1 S| + |W2 T|")
            a.plot([self.rp_peak_frequency], [self.rp_peak], "v", color="C1",
                   label=f"peak {self.rp_peak:.4g} at {self.rp_peak_frequency:.4g} rad/s")
            a.axhline(1.0, color="k", linestyle=":", linewidth=0.9, label="bound 1")
        a.axvline(self.nyquist, color="0.5", linestyle="--", linewidth=0.8, label=f"Nyquist {self.nyquist:.4g} rad/s")
        a.set_xlabel("frequency (rad/s)")
        a.set_ylabel("magnitude")
        state = "stable" if self.stable else "UNSTABLE"
        return canvas.finish(title=f"digital loop at dt = {self.dt:g} s ({state}, max |z| = {self.max_pole:.4g})")


_RESPONSES = ("loop", "sensitivity", "complementary")
_RESPONSE_NAMES = {"loop": "L", "sensitivity": "S", "complementary": "T"}


_SCALARS = ("dt", "discretization", "max_pole", "gain_margin", "gain_margin_frequency", "gain_margin_lower",
            "gain_margin_lower_frequency", "phase_margin", "phase_margin_frequency", "modulus_margin",
            "modulus_margin_frequency", "rp_peak", "rp_peak_frequency")
_SYSTEMS = ("controller", "plant", "filter")
_ARRAYS = ("poles", "omega", "sensitivity", "rp")


def sampled_loop(C, G, dt: float, W1=None, W2=None, *, prewarp: float | None = None, filter=None,
                 omega=None) -> DigitalLoop:
    """Analyse a controller in the sampled-data loop with a plant at sample time ``dt``.

    Parameters
    ----------
    C : TransferFunction or StateSpace
        The controller: continuous (discretized by Tustin, with ``prewarp``, as ``ilc export``
        does) or discrete with sample time ``dt`` (taken as it is).
    G : TransferFunction or StateSpace
        The plant, continuous (ZOH at ``dt``: the DAC holds the command, the encoder samples
        the output), or discrete at ``dt`` (taken as the sampled plant).
    dt : float
        Sample time, s (the thesis rig: 0.004).
    W1, W2 : TransferFunction or StateSpace, optional
        Weights of the robust performance condition (5.1), discretized by Tustin; both or
        neither.
    prewarp : float, optional
        Prewarp frequency (rad/s) of the controller's Tustin map (ignored for a discrete C).
    filter : TransferFunction or StateSpace, optional
        A filter in series with the controller, run digitally (Tustin like the controller).
    omega : array_like, optional
        Frequencies (rad/s, increasing, positive, up to pi/dt); default 4,000 log-spaced
        points from 1e-3 rad/s to the Nyquist frequency.

    Returns
    -------
    DigitalLoop
        Also for an unstable loop (``stable`` False): the figures say how far from stable.
    """
    dt = _check_dt(dt)
    Cd, how = _discrete_controller(C, dt, prewarp)
    Gd = zoh(G, dt)
    Fd = None if filter is None else _discrete_controller(filter, dt, None, "filter")[0]
    weights = _check_weights(W1, W2, dt)
    omega = _check_grid(omega, dt)
    poles = closed_loop_poles(Cd, Gd, Fd)
    parts = [Cd, Gd] + ([Fd] if Fd is not None else [])

    def loop(w):
        return np.prod([freqresp(p, np.atleast_1d(w))[:, 0, 0] for p in parts], axis=0)

    L = loop(omega)
    upper, lower = _gain_margins(loop, omega, L, math.pi / dt)
    phase = _phase_margin(loop, omega, L)
    modulus = _refine_extremum(lambda w: abs(1.0 + loop(w)[0]), omega, np.abs(1.0 + L), maximum=False)
    rp, rp_peak = _robust_performance(weights, loop, omega, L)
    return DigitalLoop(
        dt=dt, discretization=how, controller=Cd, plant=Gd, filter=Fd, poles=poles,
        max_pole=float(np.max(np.abs(poles))) if poles.size else 0.0,
        gain_margin=upper[0], gain_margin_frequency=upper[1], gain_margin_lower=lower[0],
        gain_margin_lower_frequency=lower[1], phase_margin=phase[0], phase_margin_frequency=phase[1],
        modulus_margin=modulus[0], modulus_margin_frequency=modulus[1], omega=omega,
        sensitivity=1.0 / np.abs(1.0 + L), rp=rp, rp_peak=rp_peak[0], rp_peak_frequency=rp_peak[1],
    )


def _check_dt(dt) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt': expected a positive sample time in seconds, got {dt!r}")
    return float(dt)


def _discrete_controller(C, dt, prewarp, name="C"):
    C = as_statespace(check_siso(C, name), name)
    if not C.nstates or is_continuous(C):
        if not np.all(np.isfinite(np.concatenate([C.A.ravel(), C.B.ravel(), C.C.ravel(), C.D.ravel()]))):
            raise ModelError(f"'{name}': state-space matrices contain NaN or infinite entries")
        how = "tustin" if prewarp is None else f"tustin prewarped at {prewarp:.6g} rad/s"
        return tustin(C, dt, prewarp=prewarp, name=name), how
    if not math.isclose(sample_time(C), dt, rel_tol=1e-12):
        raise ModelError(f"'{name}' is discrete with dt={C.dt}, but the loop samples at dt={dt}; a discrete "
                         "controller runs at the sample time it was designed for")
    return C, "discrete"


def _check_weights(W1, W2, dt):
    if (W1 is None) != (W2 is None):
        raise ConfigError("'W1' and 'W2': give both weights of (5.1) or neither")
    if W1 is None:
        return None
    return tuple(_discrete_controller(check_weight(W, name), dt, None, name)[0] for W, name in ((W1, "W1"), (W2, "W2")))


def _check_grid(omega, dt) -> np.ndarray:
    nyquist = math.pi / dt
    if omega is None:
        grid = np.logspace(math.log10(min(_GRID_LOW, nyquist / 1e4)), math.log10(nyquist), _GRID_POINTS)
        grid[-1] = nyquist
        return grid
    try:
        grid = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"'omega': expected an array of frequencies (rad/s), got {omega!r}") from None
    if grid.ndim != 1 or grid.size < 3 or not np.all(np.isfinite(grid)) or np.any(grid <= 0) \
            or np.any(np.diff(grid) <= 0) or grid[-1] > nyquist * (1 + 1e-12):
        raise ConfigError(f"'omega': expected at least 3 increasing, positive, finite frequencies up to the "
                          f"Nyquist frequency {nyquist:.6g} rad/s")
    return grid


def _brent(f, a, b) -> float:
    return float(scipy.optimize.brentq(f, a, b, xtol=_XTOL * max(b, 1.0), rtol=4 * np.finfo(float).eps))


def _gain_margins(loop, omega, L, nyquist):
    """(k, w) of the upper and lower gain margins from the negative real crossings of L."""
    crossings = []
    imag = L.imag
    for k in np.flatnonzero(np.sign(imag[:-1]) * np.sign(imag[1:]) < 0):
        w = _brent(lambda x: loop(x)[0].imag, omega[k], omega[k + 1])
        crossings.append((loop(w)[0].real, w))
    if math.isclose(omega[-1], nyquist, rel_tol=1e-12):
        # L(-1) is real for a real system (only rounding makes its imaginary part nonzero)
        crossings.append((L[-1].real, float(omega[-1])))
    gains = [(-1.0 / re, w) for re, w in crossings if re < 0.0]
    above = [g for g in gains if g[0] > 1.0]
    below = [g for g in gains if g[0] < 1.0]
    upper = min(above) if above else (math.inf, None)
    lower = max(below) if below else (0.0, None)
    return (float(upper[0]), upper[1]), (float(lower[0]), lower[1])


def _phase_margin(loop, omega, L):
    """Smallest phase margin (deg) over the crossings of |L| = 1, and where."""
    excess = np.log(np.abs(L))
    margins = []
    for k in np.flatnonzero(np.sign(excess[:-1]) * np.sign(excess[1:]) < 0):
        w = _brent(lambda x: math.log(abs(loop(x)[0])), omega[k], omega[k + 1])
        margin = (180.0 + math.degrees(np.angle(loop(w)[0]))) % 360.0
        margins.append((margin - 360.0 if margin > 180.0 else margin, w))
    if not margins:
        return None, None
    best = min(margins)
    return float(best[0]), float(best[1])


def _refine_extremum(f, omega, values, maximum=True):
    """(value, w) of the largest (or smallest) of f, refined between the grid's neighbours."""
    k = int(np.argmax(values) if maximum else np.argmin(values))
    lo, hi = omega[max(k - 1, 0)], omega[min(k + 1, omega.size - 1)]
    sign = -1.0 if maximum else 1.0
    best = scipy.optimize.minimize_scalar(lambda x: sign * f(x), bounds=(lo, hi), method="bounded",
                                          options={"xatol": _XTOL * hi})
    if sign * best.fun < sign * values[k]:
        return float(sign * best.fun), float(best.x)
    return float(values[k]), float(omega[k])


def _robust_performance(weights, loop, omega, L):
    if weights is None:
        return None, (None, None)
    W1d, W2d = weights

    def curve(w, Lw):
        w = np.atleast_1d(w)
        return (np.abs(freqresp(W1d, w)[:, 0, 0] / (1.0 + Lw))
                + np.abs(freqresp(W2d, w)[:, 0, 0] * Lw / (1.0 + Lw)))

    rp = curve(omega, L)
    return rp, _refine_extremum(lambda w: curve(w, loop(w))[0], omega, rp)
